//! The scaling targets of issue 8 at CI size (the full sizes are in
//! benches/check.rs): large designs are checked completely — no check is
//! left unknown because the abstraction was cut short or a query timed
//! out — and the staircase (a balanced binary tree) is proved.

mod common;

use ctbt::checks::{analyse, Settings, Verdict};
use ctbt::Design;
use std::time::Duration;

fn settings() -> Settings {
    Settings {
        timeout: Duration::from_secs(20),
        jobs: 2,
    }
}

fn design(text: &str) -> Design {
    Design::new(ctbt::spec::parse_str(text, "scale.json").unwrap_or_else(|e| panic!("{e}")))
}

#[test]
fn staircase_binary_tree_is_proved() {
    // 64 leaves, 127 nodes (the bench runs 512 leaves, 1 023 nodes).
    let d = design(&common::trees::staircase(6));
    let t = std::time::Instant::now();
    let a = analyse(&d, &settings());
    eprintln!("staircase 64: {:?}, {} queries", t.elapsed(), a.queries);
    assert_eq!(a.active_leaves.len(), 64, "every leaf runs");
    assert!(a.abstraction_incomplete.is_none());
    let open: Vec<_> = a
        .checks
        .iter()
        .filter(|c| c.verdict != Verdict::Proved)
        .map(|c| format!("{} {:?} {:?}: {}", c.name, c.subject, c.verdict, c.detail))
        .collect();
    assert!(open.is_empty(), "{open:#?}");
}

/// A flat fallback of 40 000 leaves: its region formulas share prefix
/// blocks (a spliced prefix per leaf stored K²/2 terms and ran out of
/// memory) and its pathways are read by sibling position (a search per
/// question took minutes). Building the design must take seconds.
#[test]
fn a_forty_thousand_leaf_fallback_builds_in_seconds() {
    let k = 40_000;
    let leaves: Vec<String> = (0..k)
        .map(|i| {
            format!(
                r#""l{i}": {{"control": {{"u": "1"}}, "success": "x >= {}"}}"#,
                i + 1
            )
        })
        .collect();
    let names: Vec<String> = (0..k).map(|i| format!("\"l{i}\"")).collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "fb", "state": ["x"], "input": ["u"], "dynamics": {{"x": "u"}},
            "domain": {{"x": [0, {}]}}, "tree": {{"fallback": [{}]}}, "leaves": {{{}}}}}"#,
        k + 1,
        names.join(", "),
        leaves.join(", ")
    );
    let t = std::time::Instant::now();
    let d = design(&text);
    let terminal: usize = (0..d.tree.len())
        .filter(|&i| d.tree.success_pathway(i))
        .count();
    let elapsed = t.elapsed();
    eprintln!("fallback of {k}: design and pathways in {elapsed:?}");
    assert_eq!(
        terminal,
        k + 1,
        "every leaf's success reaches the root of a fallback"
    );
    assert!(elapsed < Duration::from_secs(60), "took {elapsed:?}");
}
