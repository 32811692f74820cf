//! Builds a behavior tree in Rust (as spec JSON), verifies it with the
//! library, and prints what a CI gate would look at.
//!
//! `cargo run --release --example verify_in_rust`

use ctbt::{analyse, Design, Report, Settings, Verdict};
use serde_json::json;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A cart parks at x = 5 unless it is already there; a second leaf takes
    // over if the parking controller ever fails (it cannot here).
    let spec = json!({
        "ctbt": 1,
        "name": "park-or-stop",
        "state": ["x"],
        "input": ["v"],
        "dynamics": {"x": "v"},
        "domain": {"x": [0, 10]},
        "tree": {"fallback": ["park", "stop"]},
        "leaves": {
            "park": {
                "control": {"v": "5 - x"},
                "success": "x >= 4.9 and x <= 5.1",
                "exit_time": {"decay": {"V": "(x - 5)^2", "rate": 2}}
            },
            "stop": {"control": {"v": "0"}, "success": "true"}
        }
    });
    let model = ctbt::spec::parse_str(&spec.to_string(), "park-or-stop.json")?;
    let design = Design::new(model);
    let analysis = analyse(&design, &Settings::default());
    for check in &analysis.checks {
        println!(
            "{:8} {:22} {}",
            check.verdict.name(),
            check.name,
            check.detail
        );
    }
    let report = Report::new(&design, &analysis, Default::default());
    println!("verdict: {}", report.verdict);
    assert!(analysis
        .checks
        .iter()
        .filter(|c| c.name.starts_with("theorem4."))
        .all(|c| c.verdict == Verdict::Proved));
    Ok(())
}
