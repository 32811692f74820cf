//! Bounded, near-linear loading and import (issues 12.2–12.4, docs/limits.md):
//! input-controlled depth never reaches the stack, inlined SubTrees are
//! bounded by a documented limit that names its flag, and large flat trees
//! load in linear time (a generous wall-clock bound guards the quadratic
//! cases, which took 30 s to minutes).

mod common;
use common::*;
use std::time::{Duration, Instant};

fn leaves_file(dir: &std::path::Path) -> std::path::PathBuf {
    let p = dir.join("leaves.json");
    std::fs::write(
        &p,
        r#"{"ctbt": 1, "name": "imp", "state": ["x"], "dynamics": {"x": "0"}, "domain": {"x": [0, 1]}, "leaves": {}}"#,
    )
    .unwrap();
    p
}

/// `ctbt import bt-cpp` on `xml` with `extra` flags: (exit code, stderr, seconds).
fn import(xml: &str, extra: &[&str]) -> (Option<i32>, String, f64) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tree.xml");
    std::fs::write(&path, xml).unwrap();
    let leaves = leaves_file(dir.path());
    let start = Instant::now();
    let out = ctbt()
        .args(["import", "bt-cpp"])
        .arg(&path)
        .arg("--leaves")
        .arg(&leaves)
        .arg("-o")
        .arg(dir.path().join("spec.json"))
        .args(extra)
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        !err.contains("panicked") && !err.contains("overflow"),
        "{err}"
    );
    (out.status.code(), err, start.elapsed().as_secs_f64())
}

fn nested_inverters(n: usize) -> String {
    format!(
        "<root BTCPP_format=\"4\"><BehaviorTree ID=\"Main\">{}<AlwaysSuccess/>{}</BehaviorTree></root>\n",
        "<Inverter>".repeat(n),
        "</Inverter>".repeat(n)
    )
}

#[test]
fn deep_xml_is_refused_without_overflowing_the_stack() {
    for n in [10_000, 200_000] {
        let (code, err, _) = import(&nested_inverters(n), &[]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains("nests elements deeper than"), "{err}");
        assert!(err.contains("tree.xml:1:"), "{err}");
    }
    // Just past the tree limit: refused at the node that crosses it.
    let (code, err, _) = import(&nested_inverters(201), &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("deeper than 200 levels"), "{err}");
    // At the limit: imported.
    let (code, err, _) = import(&nested_inverters(200), &[]);
    assert_eq!(code, Some(0), "{err}");
}

/// A file whose k SubTrees each use the next one twice: 2^(k+1) − 1 nodes.
fn doubling(k: usize) -> String {
    let mut s = String::from("<root BTCPP_format=\"4\" main_tree_to_execute=\"T0\">\n");
    for i in 0..k {
        s += &format!(
            "<BehaviorTree ID=\"T{i}\"><ReactiveSequence><SubTree ID=\"T{j}\"/><SubTree ID=\"T{j}\"/></ReactiveSequence></BehaviorTree>\n",
            j = i + 1
        );
    }
    s += &format!("<BehaviorTree ID=\"T{k}\"><AlwaysFailure/></BehaviorTree></root>\n");
    s
}

#[test]
fn inlined_subtrees_are_bounded_and_the_flag_raises_the_bound() {
    // 16 doublings (1.9 KB): 131 071 nodes, over the default of 100 000.
    let xml = doubling(16);
    assert!(xml.len() < 2000);
    let (code, err, secs) = import(&xml, &[]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("more than 100000 nodes"), "{err}");
    assert!(err.contains("--max-nodes"), "{err}");
    assert!(secs < 30.0, "took {secs} s");
    // 8 doublings: 511 nodes; refused under --max-nodes 500, read under 511.
    let (code, err, _) = import(&doubling(8), &["--max-nodes", "500"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("more than 500 nodes"), "{err}");
    let (code, err, _) = import(&doubling(8), &["--max-nodes", "511"]);
    assert_eq!(code, Some(0), "{err}");
    let (code, err, _) = import(&doubling(2), &["--max-nodes", "0"]);
    assert_eq!(code, Some(2), "{err}");
}

#[test]
fn flat_children_import_in_linear_time() {
    let n = 20_000;
    let xml = format!(
        "<root BTCPP_format=\"4\"><BehaviorTree ID=\"Main\"><ReactiveFallback>\n{}</ReactiveFallback></BehaviorTree></root>\n",
        "<AlwaysFailure/>\n".repeat(n)
    );
    let (code, err, secs) = import(&xml, &[]);
    assert_eq!(code, Some(0), "{}", &err[..err.len().min(2000)]);
    // One warning per synthesised leaf, each with its own line and name:
    // the first 100 printed, the rest counted.
    assert!(
        err.contains("tree.xml:101: warning"),
        "{}",
        &err[..err.len().min(2000)]
    );
    assert!(
        err.contains("`AlwaysFailure_100`"),
        "{}",
        &err[..err.len().min(2000)]
    );
    assert!(!err.contains("tree.xml:102: warning"));
    assert!(
        err.contains(&format!(
            "warning: {} more warnings like these, not printed",
            n - 100
        )),
        "{}",
        &err[err.len().saturating_sub(500)..]
    );
    assert!(secs < 60.0, "took {secs} s (quadratic?)");
}

#[test]
fn a_spec_with_many_leaves_loads_in_linear_time() {
    let n = 40_000;
    let names: Vec<String> = (0..n).map(|i| format!("\"l{i}\"")).collect();
    let leaves: Vec<String> = (0..n)
        .map(|i| format!("\"l{i}\": {{\"condition\": \"x > {i}\"}}"))
        .collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "big", "state": ["x"], "dynamics": {{"x": "0"}}, "domain": {{"x": [0, 1]}}, "tree": {{"fallback": [{}]}}, "leaves": {{{}}}}}"#,
        names.join(", "),
        leaves.join(", ")
    );
    let (dir, path) = temp_spec(&text);
    let start = Instant::now();
    // export reads and validates the spec, then prints the tree.
    let out = ctbt()
        .args(["export", "bt-cpp"])
        .arg(&path)
        .arg("-o")
        .arg(dir.path().join("out.xml"))
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap();
    let secs = start.elapsed().as_secs_f64();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let xml = std::fs::read_to_string(dir.path().join("out.xml")).unwrap();
    // Every leaf is in the tree (and again in TreeNodesModel).
    assert!(xml.matches("<Condition").count() >= n);
    assert!(xml.contains(&format!("<Condition ID=\"l{}\"/>", n - 1)));
    assert!(secs < 60.0, "took {secs} s (quadratic?)");
}

/// Runs `ctbt check` on `text` with `CTBT_TRACE=1` (every query with its
/// time): (exit code, the slowest query in seconds, queries, run seconds).
fn traced_check(text: &str, timeout: &str, time_limit: &str) -> (Option<i32>, f64, usize, f64) {
    let (dir, path) = temp_spec(text);
    let start = Instant::now();
    let out = ctbt()
        .arg("check")
        .arg(&path)
        .args([
            "--timeout",
            timeout,
            "--time-limit",
            time_limit,
            "--jobs",
            "2",
        ])
        .arg("-o")
        .arg(dir.path().join("report.json"))
        .env("CTBT_TRACE", "1")
        .timeout(Duration::from_secs(300))
        .output()
        .unwrap();
    let wall = start.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&out.stderr);
    let times: Vec<f64> = err
        .lines()
        .filter_map(|l| l.strip_prefix('[')?.split_once(" ms]"))
        .filter_map(|(ms, _)| ms.parse::<f64>().ok())
        .map(|ms| ms / 1000.0)
        .collect();
    assert!(!err.contains("panicked"), "{err}");
    let worst = times.iter().copied().fold(0.0, f64::max);
    (out.status.code(), worst, times.len(), wall)
}

/// Polynomials of degree 120 (just under the limit of 128), in the
/// leaves' conditions, controls and the dynamics: every query returns
/// within 2 × `--timeout` + 0.25 s (measured on a loaded 2-core machine:
/// slowest query 2.1 s under `--timeout 1`, 4.2 s under 2, where it was
/// 3.9 s and 6.7 s; docs/limits.md).
const DEGREE_120: &str = r#"{"ctbt": 1, "name": "deg120", "state": ["x", "y"], "input": ["u"],
  "dynamics": {"x": "u", "y": "-y + x^63*y^50"}, "domain": {"x": [-2, 2], "y": [-2, 2]},
  "tree": {"fallback": ["a", "b"]},
  "leaves": {"a": {"control": {"u": "1 - x^59*y^2"}, "success": "x^60*y^60 + 3*x^59*y^58 - 2*x^31*y^89 + x^7 >= 0.5", "exit_time": {"assume": 5}},
             "b": {"control": {"u": "x^61*y^3 - 1"}, "success": "(x^2 + y^2 - 0.3*x*y)^60 - x^3*y^5 >= 1.5", "exit_time": {"assume": 5}}}}"#;

#[test]
fn timeout_overshoot_is_bounded_on_degree_120_polynomials() {
    let (code, worst, queries, wall) = traced_check(DEGREE_120, "1", "5");
    // Unknown verdicts (timeouts) fail the gate: exit 1, never a crash.
    assert_eq!(code, Some(1));
    assert!(queries >= 10, "{queries} queries traced");
    // The spec is hard: some query ran into the limit.
    assert!(
        worst >= 0.9,
        "slowest query {worst} s: no query reached the timeout"
    );
    // The CPU budget is 1 s, the wall-clock cap 2 s and the grace after
    // it 0.25 s, whatever z3 does or the load is.
    assert!(worst <= 3.0, "a query took {worst} s under --timeout 1");
    // Queries running at the run's deadline are cut too.
    assert!(
        wall < 5.0 + 3.0 + 2.0,
        "the run took {wall} s under --time-limit 5"
    );
}

/// 40 products of sines and cosines in one condition: z3 (qfnra-nlsat)
/// keeps running for 25–40 s after the watchdog interrupts it. The query
/// returns anyway (the solver thread is abandoned 0.25 s after the
/// interrupt, or after the wall cap of 2 × the budget), and the run's
/// deadline cuts the queries running at it (before: slowest query 28–41 s
/// under `--timeout 1`, run 34–45 s under `--time-limit 10`; after: 2.3 s
/// and 10.2 s; docs/limits.md).
#[test]
fn timeout_overshoot_is_bounded_on_many_transcendental_terms() {
    let a: Vec<String> = (1..=40)
        .map(|k| format!("sin({k}*x)*cos({k}*y)/{k}"))
        .collect();
    let b: Vec<String> = (1..=30)
        .map(|k| format!("cos({k}*x + y)*sin({k}*y - x)"))
        .collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "trans40", "state": ["x", "y"], "input": ["u"],
  "dynamics": {{"x": "u", "y": "-y + sin(5*x)"}}, "domain": {{"x": [-2, 2], "y": [-2, 2]}},
  "tree": {{"fallback": ["a", "b"]}},
  "leaves": {{"a": {{"control": {{"u": "cos(x) - sin(3*y)"}}, "success": "{} >= 0.3", "exit_time": {{"assume": 5}}}},
             "b": {{"control": {{"u": "sin(x*y) + cos(2*x)"}}, "success": "{} <= -0.2", "exit_time": {{"assume": 5}}}}}}}}"#,
        a.join(" + "),
        b.join(" + ")
    );
    let (code, worst, queries, wall) = traced_check(&text, "1", "10");
    // Unknown verdicts (timeouts) fail the gate: exit 1, also with solver
    // threads still running at exit (no abort, no signal).
    assert_eq!(code, Some(1));
    assert!(queries >= 10, "{queries} queries traced");
    assert!(
        worst >= 0.9,
        "slowest query {worst} s: no query reached the timeout"
    );
    // The wall cap is 2 s and the grace 0.25 s, whatever z3 does.
    assert!(worst <= 3.0, "a query took {worst} s under --timeout 1");
    // Queries running at the run's deadline are cut too: the run ends
    // within one query's bound (3 s) of it, plus start-up and exit.
    assert!(
        wall < 10.0 + 3.0 + 2.0,
        "the run took {wall} s under --time-limit 10"
    );
}

#[test]
fn regions_refuses_a_report_past_the_printed_terms_limit() {
    // 120 leaves whose predicates each print 2^19 terms (a small DAG: d19
    // doubles d0 nineteen times): over 5·10⁷ terms, refused at once.
    let mut defs = vec![r#""d0": "x""#.to_string()];
    defs.extend((1..=19).map(|i| format!("\"d{i}\": \"d{j} + d{j}\"", j = i - 1)));
    let names: Vec<String> = (0..120).map(|i| format!("\"l{i}\"")).collect();
    let leaves: Vec<String> = (0..120)
        .map(|i| format!("\"l{i}\": {{\"condition\": \"d19 > {i}\"}}"))
        .collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "w", "state": ["x"], "define": {{{}}}, "dynamics": {{"x": "0"}}, "domain": {{"x": [0, 1]}}, "tree": {{"fallback": [{}]}}, "leaves": {{{}}}}}"#,
        defs.join(", "),
        names.join(", "),
        leaves.join(", ")
    );
    let (dir, path) = temp_spec(&text);
    let report = dir.path().join("regions.txt");
    let start = Instant::now();
    let out = ctbt()
        .arg("regions")
        .arg(&path)
        .arg("-o")
        .arg(&report)
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("more than the limit of 50000000"), "{err}");
    assert!(err.contains("nest wide composites"), "{err}");
    assert!(!report.exists());
    assert!(start.elapsed() < Duration::from_secs(60));
}

/// A spec whose leaf condition is `d<n> > 0` for `defines` (one per line).
fn spec_with_defines(defines: &[String], top: &str) -> String {
    format!(
        r#"{{"ctbt": 1, "name": "t", "state": ["x"], "input": ["u"], "define": {{{}}}, "dynamics": {{"x": "u"}}, "domain": {{"x": [-1, 1]}}, "tree": "a", "leaves": {{"a": {{"control": {{"u": "1"}}, "success": "{top} > 0"}}}}}}"#,
        defines.join(", ")
    )
}

/// `ctbt check` on `text` under `--timeout 1 --time-limit 20`: (exit code,
/// stderr, seconds). Asserts no crash (a stack overflow aborts: code 134).
fn check_briefly(text: &str) -> (Option<i32>, String, f64) {
    let (dir, path) = temp_spec(text);
    let start = Instant::now();
    let out = ctbt()
        .arg("check")
        .arg(&path)
        .args(["--timeout", "1", "--time-limit", "20", "-o"])
        .arg(dir.path().join("report.json"))
        .timeout(Duration::from_secs(300))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        !err.contains("overflowed its stack") && !err.contains("panicked"),
        "{}",
        &err[..err.len().min(2000)]
    );
    (out.status.code(), err, start.elapsed().as_secs_f64())
}

/// Found by the issue-12 audit: `domain.defined` walked every term
/// recursively, so a chain of 100 000 defines (`d_i = d_(i-1) + 1`; each
/// expression is short, the term is 100 000 deep) overflowed the stack of
/// `ctbt check` (abort, exit 134), as did long sums `x + x + … + x`.
#[test]
fn a_deep_chain_of_defines_is_checked_without_overflowing_the_stack() {
    let mut defines = vec![r#""d0": "x""#.to_string()];
    defines.extend((1..100_000).map(|i| format!("\"d{i}\": \"d{} + 1\"", i - 1)));
    let (code, err, _) = check_briefly(&spec_with_defines(&defines, "d99999"));
    assert_eq!(code, Some(1), "{}", &err[..err.len().min(2000)]);
}

/// Found by the issue-12 audit: the same walk visited a shared subterm once
/// per path to it, so 40 doubling defines (`d_i = d_(i-1) + d_(i-1)`, a
/// 2 KB spec) meant 2^40 visits: `ctbt check` ran past any `--time-limit`
/// (killed after 60 s). Each (term, guard) is visited once now.
#[test]
fn doubling_defines_are_checked_in_linear_time() {
    let mut defines = vec![r#""d0": "sqrt(x + 2)""#.to_string()];
    defines.extend((1..=40).map(|i| format!("\"d{i}\": \"d{j} + d{j}\"", j = i - 1)));
    let (code, err, secs) = check_briefly(&spec_with_defines(&defines, "d40"));
    assert!(matches!(code, Some(0 | 1)), "{err}");
    // sqrt(x + 2) is defined on [-1, 1]: the walk found it and proved it.
    assert!(!err.contains("error"), "{err}");
    assert!(secs < 60.0, "took {secs} s");
}

/// Found by the issue-12 audit: the subterm limit of a query was checked
/// only after interval propagation and the certification of the box's
/// centre, which run outside the watchdog: on a chain of 250 000 divisions
/// each query took seconds past `--timeout` before being refused as too big.
#[test]
fn a_query_past_the_subterm_limit_is_refused_before_any_work() {
    use ctbt::expr::{ExprPool, Op2, VarKind};
    use ctbt::internals::smt::{check_sat_with_stats, Limits, Problem, SatOutcome};
    let mut pool = ExprPool::new();
    let xv = pool.add_var("x", VarKind::State);
    let x = pool.var_ref(xv);
    let mut chain = x;
    for _ in 0..250_000 {
        chain = pool.binary(Op2::Div, chain, x);
    }
    let zero = pool.num(0.0);
    let formula = pool.binary(Op2::Gt, chain, zero);
    let problem = Problem {
        pool: &pool,
        states: vec![xv],
        domain: vec![Some((0.5, 1.0))],
        periodic: vec![false],
        constraint: None,
    };
    let limits = Limits {
        timeout: Duration::from_millis(200),
    };
    let start = Instant::now();
    let (out, _) = check_sat_with_stats(&problem, formula, &limits);
    let secs = start.elapsed().as_secs_f64();
    match out {
        SatOutcome::Unknown(why) => {
            assert!(
                why.to_string()
                    .contains("more than 200000 distinct subterms"),
                "{why}"
            )
        }
        other => panic!("expected unknown, got {other:?}"),
    }
    // Walking the term once (a debug build takes ~0.1 s); the propagation
    // and certification took 6 s in a release build.
    assert!(secs < 2.0, "took {secs} s");
}

/// Found by the issue-12 audit: the formulas of the abstraction are built
/// outside any query's limit, and on a huge surface each exit took the
/// surface's Lie derivative again (a chain of 200 000 divisions ran 28 s
/// under `--time-limit 20`). Derivatives are now taken once per term, and
/// building the moves stops at the run's deadline, leaving the checks that
/// need them unknown with the flag to raise.
#[test]
fn the_run_time_limit_also_cuts_building_the_moves() {
    let chain = format!("x{}", " / x".repeat(20_000));
    let text = format!(
        r#"{{"ctbt": 1, "name": "divisions", "state": ["x"], "input": ["u"], "dynamics": {{"x": "u"}},
            "domain": {{"x": [0.5, 2]}}, "tree": "go",
            "leaves": {{"go": {{"control": {{"u": "1"}}, "success": "{chain} > 0.5"}}}}}}"#
    );
    let (_dir, path) = temp_spec(&text);
    let start = Instant::now();
    let out = ctbt()
        .arg("check")
        .arg(&path)
        .args(["--time-limit", "1"])
        .output()
        .unwrap();
    let secs = start.elapsed().as_secs_f64();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("verdict: unknown"), "{stdout}");
    assert!(stdout.contains("raise --time-limit"), "{stdout}");
    // Parsing and the regions of a 20 000-division chain in a debug build
    // take a few seconds of their own; the moves then stop at once.
    assert!(secs < 12.0, "took {secs} s");
}

/// A progress certificate `V = d4` whose defines chain 340 000 products
/// `x*x*…` (680 KB of text): ∂V/∂x visits 340 000 subterms and builds two
/// terms for each, past the derivative size limit of 1 000 000.
fn huge_certificate_spec(products: usize) -> String {
    let per = products / 4;
    let mut defines = vec![r#""d0": "x""#.to_string()];
    defines.extend((1..=4).map(|i| format!("\"d{i}\": \"d{}{}\"", i - 1, "*x".repeat(per))));
    format!(
        r#"{{"ctbt": 1, "name": "bigv", "state": ["x"], "input": ["u"], "define": {{{}}},
            "dynamics": {{"x": "u"}}, "domain": {{"x": [0.5, 1]}}, "tree": "go",
            "leaves": {{"go": {{"control": {{"u": "-1"}}, "success": "x < 0.6",
                               "exit_time": {{"progress": {{"V": "d4", "rate": 1}}}}}}}}}}"#,
        defines.join(", ")
    )
}

/// `ctbt check` on `text` with `flags`: (exit code, stdout, seconds).
fn check_with(text: &str, flags: &[&str]) -> (Option<i32>, String, f64) {
    let (_dir, path) = temp_spec(text);
    let start = Instant::now();
    let out = ctbt()
        .arg("check")
        .arg(&path)
        .args(flags)
        .timeout(Duration::from_secs(120))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    (out.status.code(), stdout, start.elapsed().as_secs_f64())
}

/// Issue 12.2: a derivative past the size limit is not taken; the check
/// it was for is unknown, naming the limit and what to do (there is no
/// flag: the query it fed would exceed the solver's subterm limit anyway).
#[test]
fn a_derivative_past_the_size_limit_leaves_its_check_unknown() {
    let (code, stdout, secs) = check_with(&huge_certificate_spec(340_000), &["--time-limit", "60"]);
    assert_eq!(code, Some(1), "{}", &stdout[..stdout.len().min(3000)]);
    assert!(stdout.contains("verdict: unknown"), "{stdout}");
    let line = stdout
        .lines()
        .find(|l| l.contains("theorem4.exit_time"))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(line.contains("UNKNOWN"), "{line}");
    assert!(
        line.contains("could not check d/dt V <= -1: a symbolic derivative needs more than 1000000 terms (the derivative size limit, docs/limits.md)"),
        "{line}"
    );
    assert!(line.contains("simplify the design"), "{line}");
    // Reading 680 KB of expressions in a debug build takes ~4 s; the
    // derivative stops after a million terms.
    assert!(secs < 30.0, "took {secs} s");
}

/// Issue 12.2: a derivative pass looks at the run's deadline (before any
/// work and every DEADLINE_STRIDE subterms): past it, the check is unknown
/// naming `--time-limit`, not the query after it ("the run's time limit had
/// passed").
#[test]
fn the_run_time_limit_stops_a_derivative() {
    let (code, stdout, _) = check_with(&huge_certificate_spec(4_000), &["--time-limit", "0.001"]);
    assert_eq!(code, Some(1), "{stdout}");
    let line = stdout
        .lines()
        .find(|l| l.contains("theorem4.exit_time"))
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(
        line.contains("could not check d/dt V <= -1: the run's time limit (--time-limit) passed while a derivative was being taken; raise --time-limit"),
        "{line}"
    );
}

/// The pass itself, in process (the run's deadline is per process, so the
/// test hands the pass its own): a deadline that passes after the first
/// look stops the pass at the next one, DEADLINE_STRIDE subterms later; a
/// deadline stop is not remembered, a too-large one is.
#[test]
fn a_derivative_pass_looks_at_the_deadline_as_it_goes() {
    use ctbt::expr::{
        DerivativeStop, ExprPool, Op2, VarKind, DEADLINE_STRIDE, MAX_DERIVATIVE_TERMS,
    };
    use std::cell::Cell;
    let mut pool = ExprPool::new();
    let xv = pool.add_var("x", VarKind::State);
    let x = pool.var_ref(xv);
    let mut chain = x;
    for _ in 0..10 * DEADLINE_STRIDE {
        chain = pool.binary(Op2::Mul, chain, x);
    }
    let looks = Cell::new(0);
    let passed_after_first_look = || {
        looks.set(looks.get() + 1);
        looks.get() > 1
    };
    assert_eq!(
        pool.try_derivative(chain, xv, &passed_after_first_look),
        Err(DerivativeStop::RunDeadline)
    );
    assert_eq!(looks.get(), 2);
    // Not remembered: without a deadline the same derivative is taken.
    let d = pool.try_derivative(chain, xv, &|| false);
    assert!(d.is_ok(), "{d:?}");
    // Past the size limit (three terms per product): refused, remembered.
    let mut big = chain;
    for _ in 0..MAX_DERIVATIVE_TERMS / 3 {
        big = pool.binary(Op2::Mul, big, x);
    }
    let stop = pool.try_derivative(big, xv, &|| false).unwrap_err();
    assert_eq!(stop, DerivativeStop::TooLarge);
    assert!(
        stop.to_string().contains("more than 1000000 terms"),
        "{stop}"
    );
    let asked = Cell::new(false);
    let again = pool.try_derivative(big, xv, &|| {
        asked.set(true);
        false
    });
    assert_eq!(again, Err(DerivativeStop::TooLarge));
    assert!(!asked.get(), "the too-large stop was recomputed");
}

/// `--time-limit` bounds Monte Carlo too: no chunk of runs starts after
/// it, the runs made are reported (and the ones asked for), and a warning
/// says so. 10⁸ runs would take hours.
#[test]
fn the_time_limit_ends_monte_carlo() {
    let start = Instant::now();
    let out = ctbt()
        .args(["simulate"])
        .arg(spec("thermostat.json"))
        .args([
            "--samples",
            "100000000",
            "--time-limit",
            "1",
            "--format",
            "json",
        ])
        .output()
        .unwrap();
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(out.status.code(), Some(0));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--time-limit passed after"), "{err}");
    assert!(err.contains("of 100000000 runs"), "{err}");

    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r.json");
    let start = Instant::now();
    let out = ctbt()
        .args(["check"])
        .arg(spec("kitchen.json"))
        .args([
            "--simulate",
            "100000000",
            // The analysis takes about 1 s in a debug build; a loaded
            // machine must not eat the whole limit before the runs start.
            "--time-limit",
            "5",
            "--format",
            "json",
            "-o",
        ])
        .arg(&report)
        .output()
        .unwrap();
    assert!(
        start.elapsed() < Duration::from_secs(30),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    let e = &r["evidence"];
    assert_eq!(e["runs_asked"], 100_000_000, "{e}");
    let runs = e["runs"].as_u64().unwrap();
    assert!(runs > 0 && runs < 100_000_000, "{e}");
    // A complete sample says nothing of it.
    let out = ctbt()
        .args(["check"])
        .arg(spec("kitchen.json"))
        .args(["--simulate", "20", "--format", "json"])
        .output()
        .unwrap();
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        r["evidence"].get("runs_asked").is_none(),
        "{}",
        r["evidence"]
    );
}
