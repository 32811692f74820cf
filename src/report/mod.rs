//! The report: a compatibility promise (CONTRACT.md "Report"), kept apart
//! from the internal check types so those can change freely.
//!
//! Invariant: only `report` knows the report JSON and the text layout.

mod points;
mod regions;
mod text;

use crate::checks::{Analysis, Check, Severity, Verdict, NOT_YET_CHECKED};
use crate::design::Design;
use indexmap::IndexMap;
use serde::Serialize;

pub use points::PointReport;
pub use regions::{NodeRegions, RegionsReport};
pub use text::render_text;

/// Report format version.
pub const REPORT_VERSION: u32 = 1;

#[derive(Serialize, Debug, Clone)]
pub struct Report {
    pub ctbt_report: u32,
    pub spec: String,
    /// The spec file (extension to v1).
    pub file: String,
    /// `proved`, `proved-with-assumptions`, `refuted` or `unknown`.
    pub verdict: String,
    pub nodes: Vec<NodeReport>,
    pub active_leaves: Vec<String>,
    pub checks: Vec<CheckReport>,
    /// Contract checks this version does not decide (extension to v1).
    pub not_run: Vec<NotRun>,
    /// Solver queries made (extension to v1).
    pub queries: usize,
    /// Non-fatal findings about the spec itself (extension to v1).
    pub spec_warnings: Vec<String>,
}

#[derive(Serialize, Debug, Clone)]
pub struct NodeReport {
    pub id: usize,
    pub name: String,
    pub kind: String,
    pub parent: Option<usize>,
    pub children: Vec<usize>,
    pub success_pathway: bool,
    pub failure_pathway: bool,
}

#[derive(Serialize, Debug, Clone)]
pub struct CheckReport {
    pub check: String,
    pub subject: Vec<String>,
    pub verdict: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub witness: Option<IndexMap<String, f64>>,
    pub detail: String,
    pub severity: String,
    pub engine: String,
    pub millis: u64,
}

#[derive(Serialize, Debug, Clone)]
pub struct NotRun {
    pub check: String,
    pub reason: String,
}

/// How the gate treats unknowns and warnings.
#[derive(Clone, Copy, Debug, Default)]
pub struct Gate {
    /// Every obligation must be proved, warnings included.
    pub strict: bool,
    /// Unknown verdicts do not fail the gate.
    pub allow_unknown: bool,
}

/// The overall verdict over the checks that count.
pub fn overall(checks: &[Check], strict: bool) -> &'static str {
    let counted = || {
        checks
            .iter()
            .filter(|c| strict || c.severity == Severity::Error)
    };
    if counted().any(|c| c.verdict == Verdict::Refuted) {
        "refuted"
    } else if counted().any(|c| c.verdict == Verdict::Unknown) {
        "unknown"
    } else if counted().any(|c| c.verdict == Verdict::Assumed) {
        "proved-with-assumptions"
    } else {
        "proved"
    }
}

impl Report {
    pub fn new(design: &Design, analysis: &Analysis, gate: Gate) -> Report {
        let tree = &design.tree;
        let nodes = (0..tree.len())
            .map(|i| {
                let n = tree.node(i);
                NodeReport {
                    id: i,
                    name: n.name.clone(),
                    kind: n.kind.name().to_string(),
                    parent: n.parent,
                    children: n.children.clone(),
                    success_pathway: tree.success_pathway(i),
                    failure_pathway: tree.failure_pathway(i),
                }
            })
            .collect();
        let names = design.model.state_names();
        let checks = analysis
            .checks
            .iter()
            .map(|c| CheckReport {
                check: c.name.to_string(),
                subject: c.subject.clone(),
                verdict: c.verdict.name().to_string(),
                witness: c.witness.as_ref().map(|w| {
                    names
                        .iter()
                        .map(|n| n.to_string())
                        .zip(w.iter().copied())
                        .collect()
                }),
                detail: c.detail.clone(),
                severity: match c.severity {
                    Severity::Error => "error",
                    Severity::Warning => "warning",
                }
                .to_string(),
                engine: c.engine.to_string(),
                millis: c.millis,
            })
            .collect();
        Report {
            ctbt_report: REPORT_VERSION,
            spec: design.model.name.clone(),
            file: design.model.file.clone(),
            verdict: overall(&analysis.checks, gate.strict).to_string(),
            nodes,
            active_leaves: analysis
                .active_leaves
                .iter()
                .map(|&k| design.model.leaves[k].name.clone())
                .collect(),
            checks,
            not_run: NOT_YET_CHECKED
                .iter()
                .map(|(c, r)| NotRun {
                    check: c.to_string(),
                    reason: r.to_string(),
                })
                .collect(),
            queries: analysis.queries,
            spec_warnings: design
                .model
                .warnings
                .iter()
                .map(|w| format!("{}: {}", w.path, w.message))
                .collect(),
        }
    }

    /// True if the gate passes (exit code 0).
    pub fn passes(&self, gate: Gate) -> bool {
        match self.verdict.as_str() {
            "proved" | "proved-with-assumptions" => true,
            "unknown" => gate.allow_unknown,
            _ => false,
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}
