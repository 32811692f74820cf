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
    let mut d = design(&common::trees::staircase(6));
    let t = std::time::Instant::now();
    let a = analyse(&mut d, &settings());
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
