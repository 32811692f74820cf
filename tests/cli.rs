//! The commands end to end: output shapes, exit codes.

mod common;
use common::*;
use predicates::prelude::*;

#[test]
fn check_kitchen_passes_the_gate() {
    ctbt()
        .args(["check"])
        .arg(spec("kitchen.json"))
        .assert()
        .code(0)
        .stdout(predicate::str::contains("verdict: proved"))
        .stdout(predicate::str::contains("bounds: N = 3"));
}

#[test]
fn check_thermostat_fails_the_gate_on_its_switching_cycle() {
    // Heat and cool slide on x = T: cool → heat is a certified crossing
    // (H1 of cool refuted); heat → cool stands for the sliding and is not
    // certified, so acyclicity is unknown, not refuted.
    ctbt()
        .args(["check"])
        .arg(spec("thermostat.json"))
        .assert()
        .code(1)
        .stdout(predicate::str::contains("UNKNOWN theorem4.acyclic"))
        .stdout(predicate::str::contains(
            "REFUTED theorem4.invariance  cool",
        ))
        .stdout(predicate::str::contains(
            "sufficient for Theorem 4, not necessary",
        ))
        .stdout(predicate::str::contains("verdict: refuted"));
}

#[test]
fn check_json_report_follows_the_contract() {
    let out = ctbt()
        .args(["check", "--format", "json"])
        .arg(spec("kitchen.json"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["ctbt_report"], 1);
    assert_eq!(r["spec"], "kitchen-lamps");
    assert_eq!(r["verdict"], "proved");
    let nodes = r["nodes"].as_array().unwrap();
    assert_eq!(nodes.len(), 5);
    assert_eq!(nodes[2]["name"], "turn_on_a_lamp");
    assert_eq!(nodes[2]["children"], serde_json::json!([3, 4]));
    assert_eq!(nodes[1]["success_pathway"], false);
    assert_eq!(nodes[3]["failure_pathway"], false);
    assert_eq!(
        r["active_leaves"],
        serde_json::json!(["go_to_kitchen", "lamp_a", "lamp_b"])
    );
    let names: Vec<&str> = r["checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["check"].as_str().unwrap())
        .collect();
    for n in [
        "leaf.partition",
        "operating.nonempty",
        "operating.disjoint",
        "operating.cover",
    ] {
        assert!(names.contains(&n), "missing {n} in {names:?}");
    }
    for c in r["checks"].as_array().unwrap() {
        assert_eq!(c["verdict"], "proved", "{c}");
        // Proved by the solver, intervals, the graph or the terms alone
        // (engines_say_where_each_verdict_came_from says which).
        let engine = c["engine"].as_str().unwrap();
        assert!(
            ["z3", "intervals", "graph", "syntax"].contains(&engine),
            "{c}"
        );
        assert!(c["severity"] == "error" || c["severity"] == "warning");
    }
    assert_eq!(r["not_run"], serde_json::json!([]));
    for n in [
        "theorem4.acyclic",
        "theorem4.sinks",
        "theorem4.invariance",
        "theorem4.exit_time",
        "domain.invariance",
        "theorem3.surface",
        "theorem3.manifold",
    ] {
        assert!(names.contains(&n), "missing {n} in {names:?}");
    }
    assert_eq!(
        r["prepares"]["edges"],
        serde_json::json!([
            ["go_to_kitchen", "lamp_a"],
            ["go_to_kitchen", "lamp_b"],
            ["lamp_a", "lamp_b"]
        ])
    );
    assert_eq!(r["prepares"]["acyclic"], true);
    assert_eq!(r["prepares"]["claimed_order_holds"], true);
    assert_eq!(r["bounds"]["N"], 3);
    assert_eq!(r["bounds"]["t_prime_verdict"], "proved");
}

#[test]
fn check_several_specs_gives_a_json_array() {
    let out = ctbt()
        .args(["check", "--format", "json"])
        .arg(spec("thermostat.json"))
        .arg(spec("kitchen.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "the thermostat fails the gate");
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r.as_array().unwrap().len(), 2);
}

#[test]
fn check_writes_to_a_file_with_o() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r.json");
    ctbt()
        .args(["check", "--format", "json", "-o"])
        .arg(&out)
        .arg(spec("thermostat.json"))
        .assert()
        .code(1)
        .stdout("");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
    assert_eq!(r["spec"], "thermostat");
}

#[test]
fn a_refuted_leaf_partition_fails_the_gate_with_a_witness() {
    let text = minimal(
        r#"{"sequence": ["a"]}"#,
        r#"{"a": {"control": {"u": "1"}, "success": "x > 0", "failure": "x > 5"}}"#,
    );
    let (_d, path) = temp_spec(&text);
    let out = ctbt()
        .args(["check", "--format", "json"])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["verdict"], "refuted");
    let c = r["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["check"] == "leaf.partition")
        .unwrap();
    assert_eq!(c["verdict"], "refuted");
    let x = c["witness"]["x"].as_f64().unwrap();
    assert!(
        x > 5.0 && x <= 10.0,
        "witness x = {x} must lie in both regions and the domain"
    );
    assert!(c["detail"]
        .as_str()
        .unwrap()
        .contains("success and failure hold"));
}

#[test]
fn a_dead_leaf_is_a_warning_that_fails_only_when_strict() {
    let text = minimal(
        r#"{"fallback": ["a", "b"]}"#,
        r#"{"a": {"control": {"u": "0"}, "success": "true"}, "b": {"control": {"u": "-1"}, "success": "x > 0"}}"#,
    );
    let (_d, path) = temp_spec(&text);
    let out = ctbt()
        .args(["check", "--format", "json"])
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let c = r["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["check"] == "operating.nonempty" && c["subject"][0] == "b")
        .unwrap();
    assert_eq!(c["verdict"], "refuted");
    assert_eq!(c["severity"], "warning");
    assert_eq!(r["active_leaves"], serde_json::json!(["a"]));
    ctbt()
        .args(["check", "--strict"])
        .arg(&path)
        .assert()
        .code(1);
}

#[test]
fn regions_prints_the_corrected_kitchen_regions() {
    ctbt()
        .arg("regions")
        .arg(spec("kitchen.json"))
        .assert()
        .code(0)
        .stdout(predicate::str::contains(
            "Ω = S(go_to_kitchen) and F(lamp_a)",
        ))
        .stdout(predicate::str::contains(
            "Ω = S(go_to_kitchen) and (R(lamp_a) or S(lamp_a))",
        ))
        .stdout(predicate::str::contains(
            "P (leaves with non-empty Ω) = {go_to_kitchen, lamp_a, lamp_b}",
        ));
}

#[test]
fn regions_json_has_every_node() {
    let out = ctbt()
        .args(["regions", "--format", "json"])
        .arg(spec("thermostat.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["nodes"].as_array().unwrap().len(), 5);
    assert_eq!(r["nodes"][3]["operating"], "S(too_cold)");
    assert_eq!(r["nodes"][2]["operating"], "false");
    assert_eq!(r["active_leaves"], serde_json::json!(["heat", "cool"]));
}

#[test]
fn eval_reports_active_and_operating_per_state() {
    let out = ctbt()
        .args(["eval", "--format", "json", "--states", "-"])
        .arg(spec("thermostat.json"))
        .write_stdin(r#"[{"x": 10}, {"x": 20}, {"x": 25}]"#)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    let expect = [("heat", 1.0), ("heat", 1.0), ("cool", -1.0)];
    for (l, (leaf, flow)) in lines.iter().zip(expect) {
        assert_eq!(l["active"], leaf);
        assert_eq!(l["operating"], serde_json::json!([leaf]));
        assert_eq!(l["flow"]["x"], flow);
        assert_eq!(l["control"]["u"], flow);
    }
    assert_eq!(lines[0]["status"]["too_cold"], "success");
    assert_eq!(lines[2]["status"]["too_cold"], "failure");
    assert_eq!(lines[1]["status"]["heat"], "success");
}

#[test]
fn eval_text_reads_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let states = dir.path().join("s.json");
    std::fs::write(&states, r#"[{"theta": 3.0, "omega": 0.0}]"#).unwrap();
    ctbt()
        .args(["eval", "--states"])
        .arg(&states)
        .arg(spec("pendulum-published.json"))
        .assert()
        .code(0)
        .stdout(predicate::str::contains("active swing_up"));
}

#[test]
fn help_lists_examples_and_exit_codes() {
    ctbt()
        .arg("--help")
        .assert()
        .code(0)
        .stdout(predicate::str::contains("Exit codes"));
}

#[test]
fn graph_prints_the_tree_and_the_prepares_graph() {
    ctbt()
        .arg("graph")
        .arg(spec("kitchen.json"))
        .assert()
        .code(0)
        .stdout(predicate::str::contains(
            "\"2\" [label=\"2: ? turn_on_a_lamp\"",
        ))
        .stdout(predicate::str::contains("\"2\" -> \"4\";"));
    ctbt()
        .args(["graph", "--what", "prepares"])
        .arg(spec("kitchen.json"))
        .assert()
        .code(0)
        .stdout(predicate::str::contains("\"go_to_kitchen\" -> \"lamp_b\";"))
        .stdout(predicate::str::contains("τ = 9.000 (proved)"));
    let out = ctbt()
        .args(["graph", "--what", "prepares", "--format", "json"])
        .arg(spec("kitchen.json"))
        .output()
        .unwrap();
    let g: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        g["edges"],
        serde_json::json!([
            ["go_to_kitchen", "lamp_a"],
            ["go_to_kitchen", "lamp_b"],
            ["lamp_a", "lamp_b"]
        ])
    );
}

#[test]
fn check_with_simulation_adds_evidence_that_agrees_with_the_proof() {
    let out = ctbt()
        .args([
            "check",
            "--format",
            "json",
            "--simulate",
            "60",
            "--seed",
            "7",
        ])
        .arg(spec("kitchen.json"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let e = &r["evidence"];
    assert_eq!(e["runs"], 60);
    assert_eq!(e["transitions_checked"], true);
    assert_eq!(e["unexpected_transition_count"], 0);
    assert_eq!(e["contradicted_assumption_count"], 0);
    // No simulated run needs more than N − 1 = 2 transitions or longer than t′.
    assert!(e["max_transitions"].as_u64().unwrap() <= 2);
    let t_prime = r["bounds"]["t_prime"].as_f64().unwrap();
    assert!(e["max_time_to_success"].as_f64().unwrap() <= t_prime);
    assert_eq!(r["verdict"], "proved");
}

#[test]
fn check_reads_a_spec_from_standard_input() {
    let text = std::fs::read_to_string(spec("kitchen.json")).unwrap();
    ctbt()
        .args(["check", "-"])
        .write_stdin(text)
        .assert()
        .code(0)
        .stdout(predicate::str::contains("kitchen-lamps (<stdin>)"))
        .stdout(predicate::str::contains("verdict: proved"));
}

#[test]
fn several_specs_end_with_a_summary_line() {
    ctbt()
        .arg("check")
        .arg(spec("kitchen.json"))
        .arg(spec("thermostat.json"))
        .assert()
        .code(1)
        .stdout(predicate::str::contains(
            "summary: 2 specs: 1 proved, 1 refuted",
        ));
}

#[test]
fn an_unreadable_spec_names_the_file_without_a_position() {
    ctbt()
        .args(["check", "no-such-spec.json"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--> no-such-spec.json\n"))
        .stderr(predicate::str::contains(":0:0").not());
}

#[test]
fn completions_and_man_page_come_from_the_flags() {
    let out = ctbt().args(["completions", "bash"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let script = String::from_utf8_lossy(&out.stdout);
    assert!(
        script.contains("--time-limit") && script.contains("check"),
        "{script}"
    );
    let out = ctbt().arg("man").output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let page = String::from_utf8_lossy(&out.stdout);
    assert!(
        page.starts_with(".ie") && page.contains(".SH NAME"),
        "{page}"
    );
    ctbt().args(["completions", "nosuch"]).assert().code(2);
}

/// (check id, verdict, engine) of every check in the JSON report of a
/// shipped spec.
fn engines(name: &str) -> Vec<(String, String, String)> {
    let out = ctbt()
        .args(["check", "--format", "json"])
        .arg(spec(name))
        .output()
        .unwrap();
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    r["checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let s = |k: &str| c[k].as_str().unwrap().to_string();
            (s("check"), s("verdict"), s("engine"))
        })
        .collect()
}

#[test]
fn engines_say_where_each_verdict_came_from() {
    let kitchen = engines("kitchen.json");
    let engine_of = |checks: &[(String, String, String)], id: &str| -> Vec<String> {
        checks
            .iter()
            .filter(|(c, _, _)| c == id)
            .map(|(_, _, e)| e.clone())
            .collect()
    };
    // A cycle search of the prepares graph, not a query of its own.
    assert_eq!(engine_of(&kitchen, "theorem4.acyclic"), ["graph"]);
    // Kitchen's terms have no partial operation: nothing was asked.
    let defined = engine_of(&kitchen, "domain.defined");
    assert!(
        !defined.is_empty() && defined.iter().all(|e| e == "syntax"),
        "{defined:?}"
    );
    // Theorem 2 queries: z3, or interval propagation alone.
    for id in [
        "operating.cover",
        "operating.disjoint",
        "operating.nonempty",
    ] {
        let e = engine_of(&kitchen, id);
        assert!(!e.is_empty(), "{id}");
        assert!(
            e.iter().all(|e| e == "z3" || e == "intervals"),
            "{id}: {e:?}"
        );
    }
    assert!(engine_of(&kitchen, "operating.nonempty").contains(&"intervals".to_string()));
    assert!(engine_of(&kitchen, "operating.cover").contains(&"z3".to_string()));
    // An exit time taken from the spec is the spec's word.
    let repaired = engines("pendulum-repaired.json");
    let assumed: Vec<_> = repaired
        .iter()
        .filter(|(c, v, _)| c == "theorem4.exit_time" && v == "assumed")
        .collect();
    assert!(!assumed.is_empty());
    assert!(assumed.iter().all(|(_, _, e)| e == "spec"), "{assumed:?}");
    assert!(repaired
        .iter()
        .any(|(c, v, e)| c == "theorem4.exit_time" && v == "proved" && e == "z3"));
}

// ---- Issue 10: the messages a new user met ------------------------------

/// stdout and stderr of `ctbt ARGS SPEC` for a spec written to a file.
fn run_on(text: &str, args: &[&str]) -> (Option<i32>, String, String) {
    let (_d, path) = temp_spec(text);
    let out = ctbt().args(args).arg(&path).output().unwrap();
    let text = |b: Vec<u8>| String::from_utf8(b).unwrap();
    (out.status.code(), text(out.stdout), text(out.stderr))
}

#[test]
fn the_spec_argument_has_help_in_every_command() {
    for command in [
        &["check"][..],
        &["regions"],
        &["graph"],
        &["simulate"],
        &["eval"],
        &["plot"],
        &["export", "bt-cpp"],
    ] {
        let out = ctbt().args(command).arg("--help").output().unwrap();
        let help = String::from_utf8(out.stdout).unwrap();
        let arguments = help
            .split("Arguments:\n")
            .nth(1)
            .unwrap_or_else(|| panic!("no arguments in {command:?}:\n{help}"));
        let spec = arguments.split("\n\n").next().unwrap();
        assert!(spec.contains("<SPEC>"), "{command:?}: {spec}");
        assert!(
            spec.contains("docs/spec-format.md"),
            "{command:?}: the SPEC argument has no help:\n{spec}"
        );
    }
}

#[test]
fn a_control_of_a_non_input_says_an_input() {
    let spec = minimal(
        "\"a\"",
        r#"{"a": {"control": {"w": "1"}, "success": "x > 0"}}"#,
    );
    let (code, _, err) = run_on(&spec, &["check"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("`w` is not an input"), "{err}");
    assert!(
        err.contains("spec.json:1:") && err.contains("at leaves.a.control.w"),
        "{err}"
    );
}

/// "did you mean `vx`?" for a predicate, where inputs are refused, would
/// send the user from one error to the next.
#[test]
fn no_input_is_suggested_where_inputs_are_not_allowed() {
    let spec = r#"{"ctbt": 1, "name": "t", "state": ["x"], "input": ["vx"], "dynamics": {"x": "vx"},
 "domain": {"x": [-10, 10]}, "tree": "a", "leaves": {"a": {"control": {"vx": "1"}, "success": "vz > 0"}}}"#;
    let (code, _, err) = run_on(spec, &["check"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("unknown name `vz`"), "{err}");
    assert!(!err.contains("`vx`"), "an input is suggested: {err}");
    // In dynamics, where inputs belong, it still is.
    let spec = spec.replace(r#""dynamics": {"x": "vx"}"#, r#""dynamics": {"x": "vz"}"#);
    let (_, _, err) = run_on(&spec, &["check"]);
    assert!(err.contains("did you mean `vx`?"), "{err}");
}

#[test]
fn broken_json_names_its_line_and_column_and_path() {
    let (code, _, err) = run_on("{\"ctbt\": 1,\n \"name\": }\n", &["check"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("spec.json:2:10 at name"), "{err}");
    assert!(!err.contains(":2:0") && !err.contains("at ?"), "{err}");
}

/// One edge, one transition: no `(1 edges)` or `at most 1 transitions`.
#[test]
fn counts_of_one_are_singular() {
    let spec = minimal(
        r#"{"fallback": ["done", "go"]}"#,
        r#"{"done": {"condition": "x >= 1"}, "go": {"control": {"u": "1"}, "success": "x >= 1", "exit_time": {"progress": {"V": "1 - x", "rate": 1}}}}"#,
    );
    let (code, out, err) = run_on(&spec, &["check", "--simulate", "20"]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("acyclic (1 edge)"), "{out}");
    assert!(out.contains("at most 1 transition,"), "{out}");
    assert!(
        !out.contains("1 edges") && !out.contains("1 transitions"),
        "{out}"
    );
}

/// A surface `omega >= -4` is the term `omega - -4`: messages print it as
/// `omega + 4`, and a controller's switch `omega > -2` as `omega + 2`.
#[test]
fn surfaces_with_negative_constants_read_as_sums() {
    let spec = r#"{"ctbt": 1, "name": "om", "state": ["omega"], "input": ["u"], "dynamics": {"omega": "u"},
 "domain": {"omega": [-10, 10]}, "tree": {"fallback": [{"sequence": ["too_hot", "cool"]}, "heat"]},
 "leaves": {"too_hot": {"condition": "omega >= -4"},
  "cool": {"control": {"u": "if(omega > -2, -2, -1)"}, "success": "omega <= -4"},
  "heat": {"control": {"u": "1"}, "success": "omega >= -4"}}}"#;
    let (code, out, _) = run_on(spec, &["check"]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("d/dt (omega + 4) = 1 > 0"), "{out}");
    assert!(out.contains("switch omega + 2 = 0"), "{out}");
    assert!(!out.contains("- -"), "{out}");
}

/// A certificate whose V cannot be bounded says what to give.
#[test]
fn an_unbounded_certificate_suggests_a_domain_or_bounds() {
    let spec = r#"{"ctbt": 1, "name": "t", "state": ["x"], "input": ["u"], "dynamics": {"x": "u"},
 "tree": {"fallback": ["done", "go"]},
 "leaves": {"done": {"condition": "x >= 1"},
  "go": {"control": {"u": "1"}, "success": "x >= 1", "exit_time": {"progress": {"V": "1 - x", "rate": 1}}}}}"#;
    let (code, out, err) = run_on(spec, &["check"]);
    assert_eq!(code, Some(1), "{out}{err}");
    let line = out
        .lines()
        .find(|l| l.contains("theorem4.exit_time   go:"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(line.contains("V is unbounded above"), "{line}");
    assert!(
        line.contains("`domain`") && line.contains("\"bounds\""),
        "{line}"
    );
}
