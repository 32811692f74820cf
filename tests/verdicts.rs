//! A verdict states a fact about the real numbers, or it is unknown: the
//! gate's exit code per verdict class, every unknown path, and the defects
//! of issues 9 and 12 with their true verdicts, end to end.

mod common;
use common::*;
use predicates::prelude::*;
use serde_json::Value;
use std::path::PathBuf;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/verdicts")
        .join(name)
}

/// `ctbt check ARGS... --format json` → (exit code, report, stderr).
fn check_json(spec: &std::path::Path, args: &[&str]) -> (i32, Value, String) {
    let out = ctbt()
        .arg("check")
        .arg(spec)
        .args(args)
        .args(["--format", "json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let report =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {stderr}"));
    (out.status.code().unwrap(), report, stderr)
}

fn check_named<'a>(report: &'a Value, name: &str) -> Vec<&'a Value> {
    report["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["check"] == name)
        .collect()
}

/// The number after `t′ = ` in the text report.
fn text_t_prime(text: &str) -> String {
    let line = text.lines().find(|l| l.contains("bounds:")).unwrap();
    let rest = line.split("t′ = ").nth(1).unwrap();
    rest.split(' ').next().unwrap().to_string()
}

// ---- The gate's exit code for each verdict class -------------------------

#[test]
fn proved_exits_0() {
    let (code, r, _) = check_json(&fixture("decay-proved.json"), &[]);
    assert_eq!(code, 0);
    assert_eq!(r["verdict"], "proved");
    assert_eq!(r["bounds"]["t_prime_verdict"], "proved");
}

#[test]
fn proved_with_assumptions_exits_0() {
    let (code, r, _) = check_json(&fixture("assumed-ok.json"), &[]);
    assert_eq!(code, 0);
    assert_eq!(r["verdict"], "proved-with-assumptions");
    assert_eq!(r["bounds"]["t_prime_verdict"], "assumed");
    assert_eq!(r["bounds"]["t_prime"], 5.0);
}

/// Affine queries on a line are decided exactly, without z3 (`smt/sweep.rs`):
/// even a 1 ms solver limit leaves nothing unknown, and the engine says so.
#[test]
fn an_affine_one_state_design_needs_no_solver_time() {
    let (code, r, _) = check_json(&fixture("decay-proved.json"), &["--timeout", "0.001"]);
    assert_eq!(code, 0);
    assert_eq!(r["verdict"], "proved");
    let engines: Vec<&str> = r["checks"]
        .as_array()
        .expect("checks")
        .iter()
        .map(|c| c["engine"].as_str().expect("engine"))
        .collect();
    assert!(engines.contains(&"exact"), "{engines:?}");
    assert!(!engines.contains(&"z3"), "{engines:?}");
}

#[test]
fn refuted_exits_1() {
    ctbt()
        .arg("check")
        .arg(fixture("overlap.json"))
        .assert()
        .code(1)
        .stdout(predicate::str::contains("REFUTED leaf.partition"))
        .stdout(predicate::str::contains("verdict: refuted"));
}

#[test]
fn unknown_exits_1_and_allow_unknown_lets_it_pass() {
    // A run whose time limit has passed before its first query leaves
    // every check that needs one unknown, on any machine (a 1 ms query
    // limit did too, until a fast machine decided this fixture within it).
    let spec = fixture("decay-cubic.json");
    let (code, r, _) = check_json(&spec, &["--time-limit", "0.001"]);
    assert_eq!(code, 1);
    assert_eq!(r["verdict"], "unknown");
    let (code, r, _) = check_json(&spec, &["--time-limit", "0.001", "--allow-unknown"]);
    assert_eq!(code, 0);
    assert_eq!(r["verdict"], "unknown");
    // --allow-unknown never lets a refutation through.
    ctbt()
        .arg("check")
        .arg(fixture("overlap.json"))
        .arg("--allow-unknown")
        .assert()
        .code(1);
}

#[test]
fn bad_input_exits_2() {
    ctbt()
        .arg("check")
        .arg(fixture("empty-constraint.json"))
        .assert()
        .code(2);
    ctbt()
        .arg("check")
        .arg(fixture("cyclic-claim.json"))
        .assert()
        .code(2);
}

// ---- Unknowns are honest (9.6, 9.7) --------------------------------------

#[test]
fn timeout_makes_solver_checks_unknown_and_names_the_flag() {
    // The repaired pendulum needs z3 (trigonometry): at 1 ms per query
    // what intervals cannot decide is unknown — never refuted, never proved.
    let (code, r, _) = check_json(&spec("pendulum-repaired.json"), &["--timeout", "0.001"]);
    assert_eq!(code, 1);
    assert_eq!(r["verdict"], "unknown");
    let checks = r["checks"].as_array().unwrap();
    assert!(!checks.is_empty());
    // Each check either decides as at the default limit (a fast machine
    // decides some queries within 1 ms) or is unknown: a short limit never
    // turns a verdict into another.
    let (_, full, _) = check_json(&spec("pendulum-repaired.json"), &[]);
    let verdict_at_default = |c: &Value| {
        full["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|d| d["check"] == c["check"] && d["subject"] == c["subject"])
            .map(|d| d["verdict"].clone())
    };
    // (A check the default run does not make — its premises were decided
    // there — may only be unknown, proved or assumed.)
    for c in checks {
        let v = &c["verdict"];
        let default = verdict_at_default(c);
        let same = match &default {
            Some(d) => d == v,
            None => v == "proved" || v == "assumed",
        };
        assert!(
            v == "unknown" || same,
            "{c} (at the default limit: {:?})",
            verdict_at_default(c)
        );
    }
    assert!(checks.iter().filter(|c| c["verdict"] == "unknown").count() >= 3);
    assert!(
        checks.iter().any(|c| c["detail"]
            .as_str()
            .unwrap()
            .contains("timeout after 0.001 s (raise --timeout)")),
        "{checks:?}"
    );
    for c in checks {
        let d = c["detail"].as_str().unwrap();
        if d.contains("timeout after") {
            assert!(d.contains("timeout after 0.001 s (raise --timeout)"), "{d}");
        }
    }
    // Graph facts resting on undecided moves are unknown; undecided moves
    // are kept as edges, so the edge set still over-approximates.
    let p = &r["prepares"];
    assert_eq!(p["acyclic"], Value::Null);
    assert_eq!(p["claimed_order_holds"], Value::Null, "{p}");
    assert_eq!(r["bounds"]["t_prime_verdict"], "unknown");
}

#[test]
fn timeout_text_says_the_graph_is_unknown() {
    let out = ctbt()
        .arg("check")
        .arg(spec("pendulum-repaired.json"))
        .args(["--timeout", "0.001"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!text.contains("prepares graph: no edges"), "{text}");
    assert!(text.contains("UNKNOWN theorem4.acyclic"), "{text}");
    assert!(text.contains("(unknown)"), "{text}");
}

#[test]
fn a_complete_graph_is_not_marked_unknown() {
    let out = ctbt()
        .arg("check")
        .arg(fixture("decay-proved.json"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("prepares graph: no edges"), "{text}");
    let (_, r, _) = check_json(&fixture("decay-proved.json"), &[]);
    assert_eq!(r["prepares"]["edges_complete"], true);
    assert_eq!(r["prepares"]["acyclic"], true);
}

#[test]
fn theorem4_is_not_run_on_a_refuted_theorem2() {
    let (code, r, _) = check_json(&fixture("overlap.json"), &[]);
    assert_eq!(code, 1);
    assert_eq!(r["verdict"], "refuted");
    // Nothing of Theorems 3 and 4 is run, let alone proved.
    for c in r["checks"].as_array().unwrap() {
        let name = c["check"].as_str().unwrap();
        assert!(
            !name.starts_with("theorem") && !name.starts_with("domain.invariance"),
            "{c}"
        );
    }
    let not_run: Vec<&str> = r["not_run"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n["check"].as_str().unwrap())
        .collect();
    for n in [
        "theorem4.acyclic",
        "theorem4.sinks",
        "theorem4.invariance",
        "theorem4.exit_time",
        "domain.invariance",
        "theorem3.surface",
    ] {
        assert!(not_run.contains(&n), "{n} missing from {not_run:?}");
    }
    assert!(r["not_run"][0]["reason"]
        .as_str()
        .unwrap()
        .contains("Theorem 2 is refuted (leaf.partition of go)"));
    // No t′ is claimed, proved or otherwise.
    assert!(
        r.get("bounds").is_none() || r["bounds"]["t_prime_verdict"] != "proved",
        "{}",
        r["bounds"]
    );
}

#[test]
fn jobs_above_the_cores_are_capped_with_a_warning() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = (cores + 1).to_string();
    ctbt()
        .arg("check")
        .arg(fixture("decay-proved.json"))
        .args(["--jobs", &jobs])
        .assert()
        .code(0)
        .stderr(predicate::str::contains(format!(
            "warning: --jobs {jobs} is more than the {cores} available core(s); using {cores}"
        )));
    // At the number of cores: no warning.
    ctbt()
        .arg("check")
        .arg(fixture("decay-proved.json"))
        .args(["--jobs", &cores.to_string()])
        .assert()
        .code(0)
        .stderr(predicate::str::contains("--jobs").not());
}

/// 512 MiB per solver thread: 1 024 threads need 512 GiB, more than any
/// machine this runs on has available, so the memory cap applies first
/// (read from /proc/meminfo, hence Linux only), then the core cap.
#[cfg(target_os = "linux")]
#[test]
fn jobs_beyond_the_memory_are_capped_with_a_warning() {
    let out = ctbt()
        .arg("check")
        .arg(fixture("decay-proved.json"))
        .args(["--jobs", "1024"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("warning: --jobs 1024 needs more memory than is available ("),
        "{err}"
    );
    // -q prints nothing but errors.
    let out = ctbt()
        .arg("check")
        .arg(fixture("decay-proved.json"))
        .args(["--jobs", "1024", "-q"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

// ---- Bounds are upper bounds (9.4, 12.1) ---------------------------------

/// A fixture whose only τ overflows f64: the exit time, τ and t′ are
/// unknown, never proved.
fn assert_tau_is_not_finite(name: &str) {
    let (code, r, _) = check_json(&fixture(name), &[]);
    assert_eq!(code, 1);
    assert_eq!(r["verdict"], "unknown");
    let exit = check_named(&r, "theorem4.exit_time");
    assert_eq!(exit.len(), 1);
    assert_eq!(exit[0]["verdict"], "unknown");
    assert!(
        exit[0]["detail"]
            .as_str()
            .unwrap()
            .contains("not a finite number"),
        "{}",
        exit[0]
    );
    assert_eq!(
        r["bounds"]["tau"]["go"],
        serde_json::json!({"value": null, "source": "unknown"})
    );
    assert_eq!(r["bounds"]["t_prime"], Value::Null);
    assert_eq!(r["bounds"]["t_prime_verdict"], "unknown");
}

#[test]
fn an_infinite_tau_is_never_proved() {
    // progress rate 5e-324: τ = 8 / 5e-324 = ∞.
    assert_tau_is_not_finite("tiny-rate.json");
}

/// The other way to an infinite τ: bounds of V too wide for f64
/// (1e308 − (−1e308) overflows) at an ordinary rate.
#[test]
fn bounds_too_wide_for_f64_give_no_exit_time() {
    assert_tau_is_not_finite("huge-bounds.json");
}

#[test]
fn an_unknown_tau_on_a_chain_makes_its_t_prime_unknown() {
    // lamp_b has no exit time; lamp_a ≤ lamp_b and go_to_kitchen ≤ both.
    let (code, r, _) = check_json(&fixture("kitchen-no-tau.json"), &[]);
    assert_eq!(code, 1);
    let b = &r["bounds"];
    assert_eq!(b["tau"]["lamp_b"]["value"], Value::Null);
    assert_eq!(b["tau"]["lamp_a"]["source"], "proved");
    assert_eq!(b["per_leaf"]["lamp_b"]["t_prime"], Value::Null);
    assert_eq!(b["per_leaf"]["lamp_a"]["t_prime"], Value::Null, "{b}");
    assert_eq!(
        b["per_leaf"]["go_to_kitchen"]["t_prime"],
        Value::Null,
        "{b}"
    );
    assert_eq!(b["t_prime"], Value::Null);
    assert_eq!(b["t_prime_verdict"], "unknown");
}

#[test]
fn t_prime_is_printed_upward_in_text_and_json() {
    // The kitchen's t′ = 9 + 1 + 0.9…/0.35 = 12.5714…: `{:.4}` printed
    // 12.5714, below the bound.
    let (code, r, _) = check_json(&spec("kitchen.json"), &[]);
    assert_eq!(code, 0);
    let json_t = r["bounds"]["t_prime"].as_f64().unwrap();
    let tau: f64 = ["go_to_kitchen", "lamp_a", "lamp_b"]
        .iter()
        .map(|k| r["bounds"]["tau"][k]["value"].as_f64().unwrap())
        .sum();
    assert!(json_t >= tau, "{json_t} < {tau}");
    assert!(json_t > 12.5714, "{json_t}");
    let out = ctbt()
        .arg("check")
        .arg(spec("kitchen.json"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let printed = text_t_prime(&text);
    assert!(printed != "12.5714", "truncated: {text}");
    let value: f64 = printed.parse().unwrap();
    assert!(value >= json_t, "{printed} < {json_t}");
    // Exactly, not just after rounding the decimal back to a float.
    assert!(ctbt::internals::checks::decimal_ge(&printed, json_t));
    let raw = serde_json::to_string(&r["bounds"]["t_prime"]).unwrap();
    assert!(ctbt::internals::checks::decimal_ge(&raw, json_t), "{raw}");
}

#[test]
fn every_printed_bound_is_at_least_its_value() {
    let (_, r, _) = check_json(&fixture("decay-proved.json"), &[]);
    let t = r["bounds"]["t_prime"].as_f64().unwrap();
    assert!(t >= 9f64.ln(), "{t}");
    let out = ctbt()
        .arg("check")
        .arg(fixture("decay-proved.json"))
        .output()
        .unwrap();
    let printed = text_t_prime(&String::from_utf8_lossy(&out.stdout));
    assert!(
        ctbt::internals::checks::decimal_ge(&printed, 9f64.ln()),
        "{printed}"
    );
    assert!(
        ctbt::internals::checks::decimal_ge(&printed, t),
        "{printed} < {t}"
    );
}

// ---- Claimed order and empty spaces are bad input ------------------------

#[test]
fn a_cyclic_claimed_order_is_refused_with_its_path() {
    for command in [
        vec!["check"],
        vec!["graph", "--what", "prepares"],
        vec!["regions"],
    ] {
        ctbt()
            .args(&command)
            .arg(fixture("cyclic-claim.json"))
            .assert()
            .code(2)
            .stderr(predicate::str::contains("cyclic-claim.json:"))
            .stderr(predicate::str::contains("at prepares["))
            .stderr(
                predicate::str::contains("heat → cool → heat")
                    .or(predicate::str::contains("cool → heat → cool")),
            );
    }
}

#[test]
fn an_empty_analysed_space_is_refused_not_proved() {
    // The thermostat with "constraint": "false" was `verdict: proved`, t′ = 0.
    for command in [vec!["check"], vec!["graph", "--what", "prepares"]] {
        ctbt()
            .args(&command)
            .arg(fixture("empty-constraint.json"))
            .assert()
            .code(2)
            .stdout(predicate::str::contains("proved").not())
            .stderr(predicate::str::contains("empty-constraint.json:"))
            .stderr(predicate::str::contains("at constraint"))
            .stderr(predicate::str::contains(
                "domain box ∩ constraint) is empty",
            ));
    }
    // A constraint that misses the box is just as empty.
    let text = std::fs::read_to_string(spec("thermostat.json"))
        .unwrap()
        .replace("\"domain\"", "\"constraint\": \"x > 50\", \"domain\"");
    let (_dir, path) = temp_spec(&text);
    ctbt()
        .arg("check")
        .arg(&path)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("at constraint"));
    // SARIF: a tool notification, still exit 2.
    ctbt()
        .arg("check")
        .arg(fixture("empty-constraint.json"))
        .args(["--format", "sarif"])
        .assert()
        .code(2)
        .stdout(predicate::str::contains("is empty"));
}

// ---- Evidence wins over assumptions (9.5) --------------------------------

#[test]
fn a_contradicted_assumption_fails_the_gate_as_unknown() {
    // τ = 1 assumed; from x near 0 the leaf needs ln 9 ≈ 2.2. Simulation
    // is evidence, not a certified witness: unknown, never refuted.
    let (code, r, stderr) = check_json(&fixture("assumed-wrong.json"), &["--simulate", "200"]);
    assert_eq!(code, 1, "{stderr}");
    assert_eq!(r["verdict"], "unknown");
    let exit = check_named(&r, "theorem4.exit_time");
    assert_eq!(exit[0]["verdict"], "unknown", "{}", exit[0]);
    assert_eq!(exit[0]["engine"], "simulation");
    let x0 = exit[0]["witness"]["x"].as_f64().unwrap();
    assert!((0.0..9.0 - std::f64::consts::E).contains(&x0), "{x0}");
    let detail = exit[0]["detail"].as_str().unwrap();
    assert!(detail.contains("τ = 1 assumed"), "{detail}");
    assert!(detail.contains("stayed"), "{detail}");
    let leaf = &r["evidence"]["contradicted_leaves"][0];
    assert_eq!(leaf["leaf"], "go");
    assert!(leaf["runs"].as_u64().unwrap() > 0);
    assert_eq!(leaf["initial"]["x"].as_f64().unwrap(), x0);
    // The observed stay, printed short and rounded down (it lasted at least that).
    let observed = leaf["observed"].as_f64().unwrap();
    let stayed = format!(
        "stayed {} in",
        ctbt::internals::decimal::lower_short(observed)
    );
    assert!(detail.contains(&stayed), "{detail}");
    assert_eq!(r["bounds"]["t_prime"], Value::Null);
    assert_eq!(r["bounds"]["t_prime_verdict"], "unknown");
    assert_eq!(r["bounds"]["tau"]["go"]["value"], Value::Null);
    // The text agrees.
    ctbt()
        .arg("check")
        .arg(fixture("assumed-wrong.json"))
        .args(["--simulate", "200"])
        .assert()
        .code(1)
        .stdout(predicate::str::contains("UNKNOWN theorem4.exit_time"))
        .stdout(predicate::str::contains("t′ = unknown"))
        .stdout(predicate::str::contains("verdict: unknown"));
}

#[test]
fn an_assumption_the_evidence_agrees_with_stays_assumed() {
    let (code, r, _) = check_json(&fixture("assumed-ok.json"), &["--simulate", "100"]);
    assert_eq!(code, 0);
    assert_eq!(r["verdict"], "proved-with-assumptions");
    assert_eq!(
        check_named(&r, "theorem4.exit_time")[0]["verdict"],
        "assumed"
    );
    assert_eq!(r["evidence"]["contradicted_assumption_count"], 0);
    assert_eq!(r["bounds"]["t_prime"], 5.0);
}

#[test]
fn without_simulation_a_wrong_assumption_is_only_assumed() {
    // Nothing contradicts it: assumptions are allowed and listed.
    let (code, r, _) = check_json(&fixture("assumed-wrong.json"), &[]);
    assert_eq!(code, 0);
    assert_eq!(r["verdict"], "proved-with-assumptions");
    assert_eq!(r["bounds"]["t_prime_verdict"], "assumed");
}

#[test]
fn apply_evidence_works_through_the_library_too() {
    let model = ctbt::spec::load(&fixture("assumed-wrong.json")).unwrap();
    let design = ctbt::Design::new(model);
    let settings = ctbt::Settings {
        timeout: std::time::Duration::from_secs(10),
        jobs: 1,
    };
    let mut analysis = ctbt::checks::analyse_checked(&design, &settings).unwrap();
    let go = design.model.leaf_index("go").unwrap();
    assert_eq!(analysis.tau[go], (Some(1.0), ctbt::Verdict::Assumed));
    let mut tau = vec![None; design.model.leaves.len()];
    tau[go] = Some(1.0);
    let ev = ctbt::sim::evidence(&design, 50, 3, 10.0, 1, None, &tau).unwrap();
    assert!(ev.contradicted_assumption_count > 0);
    // One complete entry per contradicted leaf, the longest stay.
    assert_eq!(ev.contradicted_leaves.len(), 1);
    let leaf = &ev.contradicted_leaves[0];
    assert_eq!(leaf.runs, ev.contradicted_assumption_count);
    let longest = ev
        .contradicted_assumptions
        .iter()
        .map(|c| c.observed)
        .fold(0f64, f64::max);
    assert_eq!(leaf.observed, longest);
    ctbt::checks::apply_evidence(&design, &mut analysis, &ev);
    assert_eq!(analysis.tau[go].1, ctbt::Verdict::Unknown);
    let b = analysis.bounds.as_ref().unwrap();
    assert_eq!(b.t_prime, None);
    assert_eq!(b.t_prime_verdict, ctbt::Verdict::Unknown);
    let report = ctbt::report::Report::new(&design, &analysis, Default::default());
    assert_eq!(report.verdict.name(), "unknown");
}

#[test]
fn an_incomplete_abstraction_is_unknown_never_proved() {
    // Nine switching surfaces in one field: more than the abstraction
    // splits into modes, so it is incomplete and says so.
    let (code, r, _) = check_json(&fixture("too-many-switches.json"), &[]);
    assert_eq!(code, 1);
    assert_eq!(r["verdict"], "unknown");
    let checks = r["checks"].as_array().unwrap();
    let incomplete: Vec<&Value> = checks
        .iter()
        .filter(|c| c["detail"].as_str().unwrap().contains("incomplete"))
        .collect();
    assert!(!incomplete.is_empty(), "{checks:?}");
    for c in &incomplete {
        assert_eq!(c["verdict"], "unknown", "{c}");
    }
    assert!(checks
        .iter()
        .filter(|c| c["check"].as_str().unwrap().starts_with("theorem4."))
        .all(|c| c["verdict"] != "proved" || c["check"] == "theorem4.exit_time"));
    // --allow-unknown lets it pass the gate.
    let (code, _, _) = check_json(&fixture("too-many-switches.json"), &["--allow-unknown"]);
    assert_eq!(code, 0);
}

#[test]
fn the_run_time_limit_makes_the_rest_unknown() {
    // A microsecond for the whole run: every solver question after it is
    // unknown (the gate fails, nothing is refuted or proved by the solver).
    let (code, r, _) = check_json(
        &spec("pendulum-repaired.json"),
        &["--time-limit", "0.000001"],
    );
    assert_eq!(code, 1);
    assert_eq!(r["verdict"], "unknown");
    let checks = r["checks"].as_array().unwrap();
    assert!(checks.iter().any(|c| c["detail"]
        .as_str()
        .unwrap()
        .contains("the run's time limit had passed")));
    assert!(
        checks.iter().all(|c| c["verdict"] != "refuted"),
        "{checks:?}"
    );
    ctbt()
        .arg("check")
        .arg(spec("kitchen.json"))
        .args(["--time-limit", "-1"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--time-limit"));
}

#[test]
fn a_huge_degree_is_unknown_within_the_time_limit() {
    // A degree-2048 polynomial: nlsat ignores interrupts on such terms (one
    // query once took 49 s under --timeout 2); it is refused before z3.
    let start = std::time::Instant::now();
    let (code, r, _) = check_json(&fixture("high-degree.json"), &["--timeout", "2"]);
    assert!(
        start.elapsed() < std::time::Duration::from_secs(30),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(code, 1);
    let checks = r["checks"].as_array().unwrap();
    assert!(checks
        .iter()
        .all(|c| c["verdict"] != "proved" || !c["detail"].as_str().unwrap().contains("degree")));
}

/// Red-team regression: V ∈ [0.2, 0.3] with rate 1 is τ = 1/10 over the
/// decimals the user wrote; 0.3 − 0.2 in f64 is 0.09999999999999998, below
/// it. Bounds that are not their decimal are widened before τ.
#[test]
fn tau_is_not_below_the_decimal_bound() {
    let text = r#"{"ctbt": 1, "name": "tenth", "state": ["x"], "input": ["u"], "dynamics": {"x": "u"},
        "domain": {"x": [0, 1]}, "tree": "go",
        "leaves": {"go": {"control": {"u": "-1"}, "success": "not (x >= 0.2 and x <= 0.3)",
                          "exit_time": {"progress": {"V": "x", "rate": 1}}}}}"#;
    let (_dir, path) = temp_spec(text);
    let (_, r, stderr) = check_json(&path, &[]);
    let tau = r["bounds"]["tau"]["go"]["value"]
        .as_f64()
        .unwrap_or_else(|| panic!("{stderr}\n{r}"));
    assert!(tau >= 0.1, "τ = {tau}");
    assert!(tau < 0.1000001, "τ = {tau}");
}

// ---- Witnesses say how they are certified (issue 11) ----------------------

/// Every witness of the analysis names its provenance (`point`, `box` with
/// the box's size, or `exact`); simulation evidence names none.
#[test]
fn every_witness_says_how_it_is_certified() {
    let mut specs: Vec<PathBuf> = ["thermostat.json", "pendulum-published.json", "kitchen.json"]
        .iter()
        .map(|s| spec(s))
        .collect();
    specs.extend(
        std::fs::read_dir(fixture(""))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "json")),
    );
    let mut witnessed = 0;
    for path in &specs {
        let (code, r, _) = check_json(path, &[]);
        if code == 2 {
            continue; // refused input: no report
        }
        for c in r["checks"].as_array().unwrap() {
            if c.get("witness").is_none() {
                assert!(c.get("witness_certified").is_none(), "{c}");
                continue;
            }
            witnessed += 1;
            let how = c["witness_certified"]
                .as_str()
                .unwrap_or_else(|| panic!("{c}"));
            match how {
                "box" => {
                    let within = c["witness_within"].as_f64().unwrap();
                    assert!(within > 0.0 && within <= 1e-3, "{c}");
                }
                "point" | "exact" => assert!(c.get("witness_within").is_none(), "{c}"),
                other => panic!("{other}: {c}"),
            }
        }
    }
    assert!(witnessed >= 5, "{witnessed} witnesses");
    // The thermostat's refuted H1 rests on a crossing certified on a box.
    let (_, r, _) = check_json(&spec("thermostat.json"), &[]);
    let h1: Vec<&Value> = r["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["verdict"] == "refuted")
        .collect();
    assert!(h1.iter().any(|c| c["witness_certified"] == "box"), "{h1:?}");
    // Simulation evidence certifies nothing.
    let (_, r, _) = check_json(&fixture("assumed-wrong.json"), &["--simulate", "200"]);
    let exit = check_named(&r, "theorem4.exit_time");
    assert_eq!(exit[0]["engine"], "simulation");
    assert!(exit[0].get("witness").is_some());
    assert!(exit[0].get("witness_certified").is_none(), "{}", exit[0]);
}

/// An incomplete abstraction may miss switching surfaces: Theorem 3 says
/// so with an unknown check instead of passing on the surfaces it found.
#[test]
fn theorem3_is_unknown_where_the_abstraction_is_incomplete() {
    let (_, r, _) = check_json(&fixture("too-many-switches.json"), &[]);
    let t3 = check_named(&r, "theorem3.surface");
    let missing: Vec<&&Value> = t3
        .iter()
        .filter(|c| c["detail"].as_str().unwrap().contains("may be missing"))
        .collect();
    assert_eq!(missing.len(), 1, "{t3:?}");
    assert_eq!(missing[0]["verdict"], "unknown");
    assert_eq!(missing[0]["severity"], "warning");
    // A complete abstraction adds no such check.
    let (_, r, _) = check_json(&spec("kitchen.json"), &[]);
    assert!(check_named(&r, "theorem3.surface")
        .iter()
        .all(|c| !c["detail"].as_str().unwrap().contains("may be missing")));
}
