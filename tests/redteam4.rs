//! Red-team probes of the exact witness certificate, the query cache,
//! junction flattening and sibling positions (see the redteam4 report).
//! Each test states what is true; a failing one is a finding.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use ctbt::expr::{parse, ExprId, ExprPool, Program, Resolve, Resolved, Type, VarId, VarKind};
use ctbt::internals::smt::{check_sat, Certificate, Limits, Problem, SatOutcome};

struct Names<'a>(&'a HashMap<String, VarId>);

impl Resolve for Names<'_> {
    fn resolve(&self, name: &str) -> Resolved {
        self.0
            .get(name)
            .map_or(Resolved::Unknown, |v| Resolved::Var(*v))
    }
    fn candidates(&self) -> Vec<String> {
        self.0.keys().cloned().collect()
    }
}

#[derive(Default)]
struct Space {
    pool: ExprPool,
    names: HashMap<String, VarId>,
    states: Vec<VarId>,
    domain: Vec<Option<(f64, f64)>>,
    periodic: Vec<bool>,
}

impl Space {
    fn state(mut self, name: &str, dom: Option<(f64, f64)>) -> Self {
        let v = self.pool.add_var(name, VarKind::State);
        self.names.insert(name.to_string(), v);
        self.states.push(v);
        self.domain.push(dom);
        self.periodic.push(false);
        self
    }

    fn param(mut self, name: &str, p: f64) -> Self {
        let v = self.pool.add_var(name, VarKind::Param(p));
        self.names.insert(name.to_string(), v);
        self
    }

    fn f(&mut self, src: &str) -> ExprId {
        parse(src, &self.pool, &Names(&self.names), Type::Boolean)
            .unwrap_or_else(|e| panic!("`{src}`: {e}"))
    }

    fn check_with(&mut self, src: &str, constraint: Option<&str>, secs: u64) -> SatOutcome {
        let f = self.f(src);
        let c = constraint.map(|c| self.f(c));
        let problem = Problem {
            pool: &self.pool,
            states: self.states.clone(),
            domain: self.domain.clone(),
            periodic: self.periodic.clone(),
            constraint: c,
        };
        check_sat(
            &problem,
            f,
            &Limits {
                timeout: Duration::from_secs(secs),
            },
        )
    }

    fn check(&mut self, src: &str) -> SatOutcome {
        self.check_with(src, None, 10)
    }

    fn eval(&self, f: ExprId, state: &[f64]) -> f64 {
        let mut vars: Vec<f64> = self
            .pool
            .vars()
            .iter()
            .map(|v| match v.kind {
                VarKind::Param(p) => p,
                _ => f64::NAN,
            })
            .collect();
        for (v, x) in self.states.iter().zip(state) {
            vars[v.index()] = *x;
        }
        Program::compile(&self.pool, &[f]).eval(&vars)[0]
    }
}

fn space() -> Space {
    Space::default()
}

/// Never Sat for an unsatisfiable formula: the claim that matters.
fn not_sat(out: &SatOutcome, what: &str) {
    assert!(
        !matches!(out, SatOutcome::Sat(_)),
        "`{what}` has no real solution, but ctbt says {out:?}"
    );
}

fn exact_sat(out: &SatOutcome) -> bool {
    matches!(out, SatOutcome::Sat(w) if w.certificate == Certificate::Exact)
}

/// Runs `f` on a thread and fails if it takes longer than `secs`.
fn within<T: Send + 'static>(secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(Duration::from_secs(secs))
        .unwrap_or_else(|_| panic!("still running after {secs} s (hang)"))
}

/// FINDING: the exact evaluator computes every reachable term, also ones a
/// decided `or` does not need, and a variable exponent lets z3 return a
/// model without ever computing the power. With n = 64 in the model,
/// ((((x^n)^n)^n)^n)^n at x = 1/3 is 3^-(64^5): a rational with ~5·10^8
/// digits. z3 answers in milliseconds; the exact check then runs outside
/// the watchdog, so the 10 s query limit does not stop it.
#[test]
fn exact_power_tower_is_bounded_in_time() {
    let out = within(60, || {
        let mut s = space()
            .state("x", Some((0.0, 1.0)))
            .state("n", Some((0.0, 100.0)))
            .state("y", Some((-1.0, 1.0)));
        let start = Instant::now();
        let out = s.check(
            "3*x >= 1 and 3*x <= 1 and n >= 64 and n <= 64 and (y > 0 or ((((x^n)^n)^n)^n)^n > 0)",
        );
        (out, start.elapsed())
    });
    eprintln!("{:?} in {:?}", out.0, out.1);
    assert!(out.1 < Duration::from_secs(25), "took {:?}", out.1);
}

fn show(s: &mut Space, src: &str, constraint: Option<&str>) -> SatOutcome {
    let out = s.check_with(src, constraint, 10);
    eprintln!("PROBE `{src}` | {constraint:?} => {out:?}");
    out
}

fn x3() -> Space {
    space()
        .state("x", Some((-5.0, 5.0)))
        .state("y", Some((-5.0, 5.0)))
}

/// Variants of the tower that keep the interval certificate from applying.
#[test]
fn exact_power_towers_variants() {
    for src in [
        "3*x == 1 and n == 64 and (y > 0 or ((((x^n)^n)^n)^n)^n > 0)",
        "3*x == 1 and n == 64 and y > 0 and (y > 0 or (((x^n)^n)^n)^n > 0)",
        "3*x == 1 and 2*n == 128 and (y > 0 or ((((x^n)^n)^n)^n)^n == 7)",
        "3*x == 1 and (y > 0 or (((x^64)^64)^64)^64 > 0)",
        "3*x >= 1 and 3*x <= 1 and n >= 64 and n <= 64 and (y > 0 or (((x^n)^n)^n)^n > 0)",
        "3*x >= 1 and 3*x <= 1 and n >= 64 and n <= 64 and (y > 0 or ((((x^n)^n)^n)^n)^n > 0)",
    ] {
        let out = within(60, move || {
            let mut s = space()
                .state("x", Some((0.0, 1.0)))
                .state("n", Some((0.0, 100.0)))
                .state("y", Some((-1.0, 1.0)));
            let start = Instant::now();
            let out = s.check(src);
            (out, start.elapsed())
        });
        eprintln!("TOWER `{src}` => {:?} in {:?}", out.0, out.1);
        assert!(out.1 < Duration::from_secs(25), "took {:?}", out.1);
    }
}

/// Semantics of the module doc: a comparison with an undefined operand is
/// false, so its negation is true. These formulas are satisfiable (at
/// x = 1/3 or x = 0); Unsat would be a wrong proof.
#[test]
fn undefined_comparisons_negated_are_true() {
    for src in [
        "3*x == 1 and not (1/(3*x - 1) > 0)",
        "x == 0 and not (1/x > 0)",
        "x == 0 and not (x^(-1) > 0)",
        "3*x == 1 and not (1/(3*x - 1) <= 0)",
        "3*x == 1 and 1/(3*x - 1) != 5",
        "x == 0 and not (1/x == 1/x)",
    ] {
        let out = show(&mut x3(), src, None);
        assert_ne!(out, SatOutcome::Unsat, "`{src}` holds at a real point");
    }
}

/// sat with a negative bound and clamp with lo > hi, per the documented
/// clamp(x, lo, hi) = min(max(x, lo), hi).
#[test]
fn piecewise_edge_semantics() {
    let holds = [
        "sat(x, -1) == -1 and x > 2",
        "clamp(x, 2, 1) == 1 and 3*y == 1",
        "sgn(3*x - 1) == 0",
        "sgn(x) == 0 and 3*y == 1",
        "min(3*x, 1) == 1 and max(3*x, 1) == 1",
        "x^(-1) == 3",
        "if(3*x == 1, y == 0, y > 100)",
        "if(x > 0, 3*x == 1, x < -100)",
        "(3*x - 1)^0 == 1 and 3*x == 1",
        "x^2 == 1/9 and x < 0",
    ];
    for src in holds {
        let out = show(&mut x3(), src, None);
        assert_ne!(out, SatOutcome::Unsat, "`{src}` holds at a real point");
    }
    let never = [
        "sat(x, -1) == 1",
        "sat(x, -1) > -1",
        "clamp(x, 2, 1) == 2",
        "clamp(3*x, 2, 1) > 1",
        "sgn(x) == 0 and x > 0",
        "sgn(3*x - 1) == 0 and 3*x != 1",
        "x^(-1) > 0 and x == 0",
        "if(3*x == 1, y > 100, y > 100)",
        "if(x > 0, 3*x == 1, x < -100) and x <= 0",
        "3*x == 1 and x != 1/3",
        "3*x == 1 and not (x == 1/3)",
        "x^2 == 1/9 and x < 0 and x > -1/3",
        "x^3 == -1/27 and x != -1/3",
        "(x - 1/3)^(-2) > 0 and 3*x == 1",
        "1/(3*x - 1) > 0 and 3*x == 1",
        "1/(3*x - 1) == 1/(3*x - 1) and 3*x == 1",
        "3*x == 1 and -0 == x - 1/3 and 3*y == 1 and y != x",
    ];
    for src in never {
        let out = show(&mut x3(), src, None);
        not_sat(&out, src);
    }
}

/// Literals, parameters and box bounds are their shortest decimals.
#[test]
fn decimals_params_boxes_constraints() {
    let mut s = space().state("x", Some((0.0, 0.1))).param("p", 0.1);
    for src in ["10*x == 1", "x == p", "x == 0.1", "x*10 == p*10"] {
        let out = show(&mut s, src, None);
        assert!(!matches!(out, SatOutcome::Unsat), "{src}");
    }
    for src in [
        "10*x > 1",
        "x > p",
        "x == p and 10*x != 1",
        "x > 0.1",
        "x == 0.1 + 1e-17*0 and x != p",
    ] {
        let out = show(&mut s, src, None);
        not_sat(&out, src);
    }
    let mut s = x3();
    let out = show(&mut s, "3*x == 1", Some("x > 1/3"));
    not_sat(&out, "3x = 1 with x > 1/3");
    let out = show(&mut s, "3*x == 1", Some("not (x <= 1/3)"));
    not_sat(&out, "3x = 1 with not x <= 1/3");
    let out = show(&mut s, "3*x == 1", Some("x >= 1/3 and 3*y == 2"));
    assert!(exact_sat(&out) || !matches!(out, SatOutcome::Unsat));
    let mut u = space().state("x", None).state("y", None);
    let out = show(&mut u, "3*x == 1 and 7*y == x", None);
    assert_ne!(out, SatOutcome::Unsat);
    let out = show(&mut u, "3*x == 1 and 7*y == x and 21*y != 1", None);
    not_sat(&out, "unbounded");
    // Witness state reported for an exact certificate: f64 rounding.
    let f = u.f("3*x == 1 and 7*y == x");
    let _ = u.eval(f, &[1.0 / 3.0, 1.0 / 21.0]);
}

/// Wide junctions (> 64 terms, kept whole) nested inside others.
#[test]
fn wide_junctions_in_smt() {
    let mut s = space().state("x", Some((-5.0, 5.0)));
    let wide_and: Vec<String> = (0..70).map(|i| format!("x > -{}", 1 + i)).collect();
    let wide_and = wide_and.join(" and ");
    let wide_or: Vec<String> = (0..70).map(|i| format!("x > {}", 10 + i)).collect();
    let wide_or = wide_or.join(" or ");
    let ok = [
        format!("({wide_and}) and 3*x == 1"),
        format!("3*x == 1 and ({wide_and}) and ({wide_and} and x < 1)"),
        format!("({wide_or}) or 3*x == 1"),
        format!("(({wide_or}) or 3*x == 1) and (({wide_or}) or x < 1)"),
    ];
    for src in &ok {
        let out = show(&mut s, src, None);
        assert_ne!(out, SatOutcome::Unsat, "{src}");
    }
    let bad = [
        format!("({wide_and}) and 3*x == 1 and x > 1/3"),
        format!("({wide_or}) and 3*x == 1"),
        format!("(({wide_or}) or 3*x == 1) and x != 1/3"),
        format!("({wide_and} and x < -70) and 3*x == 1"),
        format!("not ({wide_and}) and 3*x == 1"),
    ];
    for src in &bad {
        let out = show(&mut s, src, None);
        not_sat(&out, src);
    }
}

/// FINDING (hang, starves later queries): z3 sees x^n with a variable
/// exponent as an opaque value and answers at once; the exact certificate
/// then evaluates x^(64^4) at x = 1/3 (a 3^16777216 denominator) on the
/// solver thread, outside anything the watchdog can interrupt. The query
/// is reported as a timeout, but its thread keeps computing, and with the
/// solver threads taken a trivial query asked next is not even started.
/// Three levels (3^262144) certify exactly in milliseconds, so the time is
/// the exact evaluator's, not z3's.
#[test]
fn exact_tower_does_not_starve_the_next_query() {
    let tower = |levels: usize| {
        let mut p = "x".to_string();
        for _ in 0..levels {
            p = format!("({p})^n");
        }
        format!("3*x >= 1 and 3*x <= 1 and n >= 64 and n <= 64 and (y > 0 or {p} > 0)")
    };
    let mut s = space()
        .state("x", Some((0.0, 1.0)))
        .state("n", Some((0.0, 100.0)))
        .state("y", Some((-1.0, 1.0)));
    let start = Instant::now();
    let three = s.check_with(&tower(3), None, 2);
    eprintln!("3 levels: {three:?} in {:?}", start.elapsed());
    assert!(exact_sat(&three), "{three:?}");
    for _ in 0..2 {
        let start = Instant::now();
        let five = s.check_with(&tower(5), None, 2);
        eprintln!("5 levels: {five:?} in {:?}", start.elapsed());
    }
    let start = Instant::now();
    let easy = s.check_with("3*x >= 1 and 3*x <= 1 and 7*y == x", None, 2);
    eprintln!(
        "then `3*x >= 1 and 3*x <= 1 and 7*y == x`: {easy:?} in {:?}",
        start.elapsed()
    );
    assert!(
        matches!(easy, SatOutcome::Sat(_)),
        "the next query: {easy:?}"
    );
}

/// HELD (pinned): the process-wide query cache does not carry answers
/// between specs. Five specs (two differing only in a parameter, one only
/// in its box, and wide fallback/sequence trees past the flatten limit)
/// checked in one process, in both orders, give the reports each gives
/// alone (timings aside).
#[test]
fn multi_spec_check_matches_single_checks() {
    let dir = std::env::temp_dir().join(format!("ctbt-redteam4-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut files = Vec::new();
    for (name, k, lo) in [("pa", 1, 0), ("pb", -1, 0), ("pc", 1, 8)] {
        let text = format!(
            r#"{{"ctbt": 1, "name": "{name}", "state": ["x"], "input": ["u"], "params": {{"k": {k}}},
                "dynamics": {{"x": "u"}}, "domain": {{"x": [{lo}, 10]}},
                "tree": {{"fallback": ["done", "go"]}},
                "leaves": {{"done": {{"condition": "x >= 8"}},
                           "go": {{"control": {{"u": "k*(9 - x)"}}, "success": "x >= 8"}}}}}}"#
        );
        files.push(write(&dir, name, &text));
    }
    for kind in ["fallback", "sequence"] {
        let k = 70;
        let names: Vec<String> = (0..k).map(|i| format!("\"l{i}\"")).collect();
        let leaves: Vec<String> = (0..k)
            .map(|i| {
                let u = if i == 1 { -1 } else { 1 };
                format!(
                    r#""l{i}": {{"control": {{"u": "{u}"}}, "success": "x >= {}"}}"#,
                    i + 1
                )
            })
            .collect();
        let text = format!(
            r#"{{"ctbt": 1, "name": "{kind}", "state": ["x"], "input": ["u"], "dynamics": {{"x": "u"}},
                "domain": {{"x": [0, {}]}}, "tree": {{"{kind}": [{}]}}, "leaves": {{{}}}}}"#,
            k + 2,
            names.join(", "),
            leaves.join(", ")
        );
        files.push(write(&dir, kind, &text));
    }
    let single: Vec<String> = files
        .iter()
        .map(|f| reports(&[f.clone()]).remove(0))
        .collect();
    let together = reports(&files);
    assert_eq!(together, single, "checked together");
    let mut backwards = files.clone();
    backwards.reverse();
    let mut back = reports(&backwards);
    back.reverse();
    assert_eq!(back, single, "checked together, reversed");
    let _ = std::fs::remove_dir_all(&dir);
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(format!("{name}.json"));
    std::fs::write(&p, text).unwrap();
    p
}

/// Each spec's JSON report with every timing-like field removed.
fn reports(files: &[std::path::PathBuf]) -> Vec<String> {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ctbt"))
        .arg("check")
        .args(["--format", "json"])
        .args(files)
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
    let list = match v {
        serde_json::Value::Array(a) => a,
        one => vec![one],
    };
    assert_eq!(list.len(), files.len());
    list.into_iter().map(|r| strip(r).to_string()).collect()
}

fn strip(v: serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    let timing = [
        "ms", "millis", "time", "elapsed", "calls", "queries", "duration", "cache",
    ];
    match v {
        Value::Object(m) => Value::Object(
            m.into_iter()
                .filter(|(k, _)| !timing.iter().any(|t| k.contains(t)))
                .map(|(k, v)| (k, strip(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.into_iter().map(strip).collect()),
        other => other,
    }
}

/// FINDING (design level): one condition with a variable-exponent tower
/// makes unrelated checks unknown. Without the `or … > 0` disjunct the
/// design's `domain.invariance` of `go` is ok in ~1 s; with it (three
/// levels, (((x^n)^n)^n)) the run takes ~45 s and `domain.invariance`,
/// `domain.defined` and two theorem-3 checks are unknown: "not started
/// within its time limit: 2 solver threads that outlived their limit are
/// still running" — the threads are in the exact evaluator, not in z3.
#[test]
fn design_tower_starves_unrelated_checks() {
    let dir = std::env::temp_dir().join(format!("ctbt-redteam4-tower-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let spec = |tower: &str| {
        format!(
            r#"{{"ctbt": 1, "name": "tower", "state": ["x", "n", "y"], "input": ["u"],
 "dynamics": {{"x": "u", "n": "0", "y": "0"}},
 "domain": {{"x": [0, 1], "n": [0, 100], "y": [-1, 1]}},
 "tree": {{"fallback": ["probe", "go"]}},
 "leaves": {{
   "probe": {{"condition": "3*x >= 1 and 3*x <= 1 and n >= 64 and n <= 64 and (y > 0{tower})"}},
   "go": {{"control": {{"u": "1 - x"}}, "success": "x >= 0.9"}}
 }}}}"#
        )
    };
    let run = |name: &str, text: &str| {
        let file = write(&dir, name, text);
        let start = Instant::now();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_ctbt"))
            .args(["check", "--timeout", "2"])
            .arg(&file)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        (text, start.elapsed())
    };
    // `go`'s invariance does not involve the tower at all.
    let invariance_ok = |report: &str| {
        report.lines().any(|l| {
            let l = l.trim_start();
            l.starts_with("ok") && l.contains("domain.invariance") && l.contains(" go:")
        })
    };
    let (plain, t0) = run("plain", &spec(""));
    assert!(invariance_ok(&plain), "baseline:\n{plain}");
    let (towered, t3) = run("tower3", &spec(" or (((x^n)^n)^n) > 0"));
    eprintln!("baseline {t0:?}, with the tower {t3:?}");
    assert!(
        invariance_ok(&towered),
        "with the tower, in {t3:?}:\n{towered}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
