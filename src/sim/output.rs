//! The trajectory CSV of `ctbt simulate --trajectories` (the JSON and text
//! reports live in `report::simulation`).

use super::record::Run;
use super::System;

/// CSV of recorded trajectories: `run,t,<states>,leaf`.
pub fn trajectories_csv(sys: &System, runs: &[Run]) -> String {
    let mut out = trajectories_csv_header(sys);
    for (i, r) in runs.iter().enumerate() {
        out += &trajectory_rows(sys, i, r);
    }
    out
}

/// The CSV header line.
pub fn trajectories_csv_header(sys: &System) -> String {
    let mut out = String::from("run,t");
    for n in sys.state_names() {
        out += ",";
        out += &csv_field(n);
    }
    out += ",leaf\n";
    out
}

/// The CSV rows of run `i`.
pub fn trajectory_rows(sys: &System, i: usize, r: &Run) -> String {
    let mut out = String::new();
    for s in &r.trajectory {
        out += &format!("{i},{}", s.t);
        for x in &s.state {
            out += &format!(",{x}");
        }
        out += ",";
        out += &csv_field(&sys.leaf_names()[s.leaf]);
        out += "\n";
    }
    out
}

// Not report's `rows::csv_field`: sim must not depend on report (report
// depends on sim). The trajectory CSV belongs in report; then one function.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
