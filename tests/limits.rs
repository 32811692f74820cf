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
    // One warning per synthesised leaf, each with its own line and name.
    assert!(err.contains(&format!("tree.xml:{}: warning", n + 1)));
    assert!(err.contains(&format!("`AlwaysFailure_{n}`")));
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
