//! `ctbt check --format sarif`: SARIF 2.1.0 for code scanning.
//!
//! Layout (decided here, documented in examples/ci/README.md):
//! - **One run for all specs.** The specs of one `ctbt check` are one tool
//!   execution; code-scanning hosts (GitHub) refuse several runs of the same
//!   tool and category in one upload, and one run keeps one rule table. Each
//!   spec file is an entry of `artifacts`; every result points at its file.
//! - **Results are the findings only**: every check that is refuted or
//!   unknown. Proved checks and exit times taken from the spec (`assumed`)
//!   are not results (they are not findings; the JSON report lists them).
//!   `level` is `error` for error-severity checks and `warning` for
//!   warning-severity ones, whatever `--strict` says (the exit code carries
//!   the gate).
//! - The location is the spec file as given on the command line (forward
//!   slashes) and the line and column where the JSON value of the
//!   responsible element (`Check::path`, e.g. `leaves.balance`) starts.
//!   Columns count characters, hence `columnKind: unicodeCodePoints`.
//! - Specs that cannot be read become `toolExecutionNotifications` of the
//!   run's invocation (with their file and line) and make
//!   `executionSuccessful` false.
//! - No `informationUri`/`helpUri`: the crate has no published home yet.

use crate::checks::{Analysis, Check, CheckKind, Verdict};
use crate::design::Design;
use crate::spec::SpecError;
use indexmap::{IndexMap, IndexSet};
use serde_json::{json, Value};

const SCHEMA: &str = "https://json.schemastore.org/sarif-2.1.0.json";

/// The SARIF log of one `ctbt check` invocation.
#[derive(Debug, Default)]
pub struct SarifLog {
    rules: IndexSet<CheckKind>,
    artifacts: IndexSet<String>,
    results: Vec<Value>,
    notifications: Vec<Value>,
}

/// A file name as a relative SARIF URI: forward slashes, no leading `./`;
/// absolute paths become `file://` URIs.
pub fn artifact_uri(file: &str) -> String {
    let mut s = file.replace('\\', "/");
    while let Some(rest) = s.strip_prefix("./") {
        s = rest.to_string();
    }
    let escaped: String = s
        .chars()
        .map(|c| match c {
            ' ' => "%20".to_string(),
            '%' => "%25".to_string(),
            '#' => "%23".to_string(),
            '?' => "%3F".to_string(),
            c => c.to_string(),
        })
        .collect();
    if s.starts_with('/') {
        format!("file://{escaped}")
    } else if s.len() > 2 && s.as_bytes()[1] == b':' {
        format!("file:///{escaped}")
    } else {
        escaped
    }
}

fn fmt_num(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

impl SarifLog {
    pub fn new() -> SarifLog {
        SarifLog::default()
    }

    /// Adds the findings of one analysed spec.
    pub fn add(&mut self, design: &Design, analysis: &Analysis) {
        let uri = artifact_uri(&design.model.file);
        let (index, _) = self.artifacts.insert_full(uri.clone());
        let names = design.model.state_names();
        for c in analysis
            .checks
            .iter()
            .filter(|c| matches!(c.verdict, Verdict::Refuted | Verdict::Unknown))
        {
            let (rule_index, _) = self.rules.insert_full(c.name);
            let pos = design.model.source.nearest(&c.path);
            let mut properties = json!({
                "verdict": c.verdict.name(),
                "severity": severity(c),
                "subject": c.subject,
                "path": c.path,
                "engine": c.engine.name(),
            });
            if let Some(w) = &c.witness {
                let witness: IndexMap<String, f64> = names
                    .iter()
                    .map(|n| n.to_string())
                    .zip(w.iter().copied())
                    .collect();
                properties["witness"] = json!(witness);
            }
            self.results.push(json!({
                "ruleId": c.name.name(),
                "ruleIndex": rule_index,
                "level": severity(c),
                "message": {"text": message(c, &names)},
                "locations": [{
                    "physicalLocation": {
                        "artifactLocation": {"uri": uri, "index": index},
                        "region": {"startLine": pos.line.max(1), "startColumn": pos.column.max(1)}
                    },
                    "logicalLocations": [{"fullyQualifiedName": c.path, "kind": "element"}]
                }],
                "partialFingerprints": {
                    "ctbtCheck/v1": format!("{}:{}:{}", c.name, c.path, c.subject.join(","))
                },
                "properties": properties,
            }));
        }
    }

    /// Records a spec that could not be read (exit code 2).
    pub fn add_failure(&mut self, file: &str, error: &SpecError) {
        let uri = artifact_uri(file);
        let (index, _) = self.artifacts.insert_full(uri.clone());
        for d in &error.diagnostics {
            let text = match &d.help {
                Some(h) => format!("{} (at {}; {h})", d.message, d.path),
                None if d.path.is_empty() => d.message.clone(),
                None => format!("{} (at {})", d.message, d.path),
            };
            self.notifications.push(json!({
                "level": "error",
                "message": {"text": text},
                "locations": [{
                    "physicalLocation": {
                        "artifactLocation": {"uri": artifact_uri(&d.file), "index": index},
                        "region": {"startLine": d.pos.line.max(1), "startColumn": d.pos.column.max(1)}
                    }
                }]
            }));
        }
        if error.diagnostics.is_empty() {
            self.notifications.push(json!({
                "level": "error",
                "message": {"text": format!("cannot read {file}")},
            }));
        }
    }

    /// The number of results so far.
    pub fn result_count(&self) -> usize {
        self.results.len()
    }

    pub fn to_value(&self) -> Value {
        let rules: Vec<Value> = self
            .rules
            .iter()
            .map(|&kind| {
                let (short, full) = kind.rule();
                let level = kind.severity().name();
                let name = kind.name();
                json!({
                    "id": name,
                    "name": name,
                    "shortDescription": {"text": short},
                    "fullDescription": {"text": full},
                    "defaultConfiguration": {"level": level},
                })
            })
            .collect();
        let artifacts: Vec<Value> = self
            .artifacts
            .iter()
            .map(|uri| json!({"location": {"uri": uri}, "mimeType": "application/json"}))
            .collect();
        let mut invocation = json!({"executionSuccessful": self.notifications.is_empty()});
        if !self.notifications.is_empty() {
            invocation["toolExecutionNotifications"] = json!(self.notifications);
        }
        json!({
            "$schema": SCHEMA,
            "version": "2.1.0",
            "runs": [{
                "tool": {"driver": {
                    "name": "ctbt",
                    "version": env!("CARGO_PKG_VERSION"),
                    "semanticVersion": env!("CARGO_PKG_VERSION"),
                    "rules": rules,
                }},
                "invocations": [invocation],
                "artifacts": artifacts,
                "columnKind": "unicodeCodePoints",
                "results": self.results,
            }]
        })
    }

    /// The log as pretty JSON, with a final newline.
    pub fn to_json(&self) -> Result<String, super::JsonError> {
        super::pretty(&self.to_value())
    }
}

fn severity(c: &Check) -> &'static str {
    c.severity().name()
}

/// subject + verdict + detail (+ witness).
fn message(c: &Check, names: &[&str]) -> String {
    let subject = if c.subject.is_empty() {
        String::new()
    } else {
        format!(" for {}", c.subject.join(", "))
    };
    let mut text = format!("{}{subject}: {}", c.name, c.verdict.name());
    if !c.detail.is_empty() {
        text += &format!(": {}", c.detail);
    }
    if let Some(w) = &c.witness {
        let state: Vec<String> = names
            .iter()
            .zip(w)
            .map(|(n, x)| format!("{n} = {}", fmt_num(*x)))
            .collect();
        text += &format!(" (witness: {})", state.join(", "));
    }
    text
}
