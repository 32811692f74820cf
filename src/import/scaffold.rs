//! `--scaffold`: a leaves file with every leaf of the tree and a
//! placeholder in every field to fill. A placeholder starts with
//! [`PLACEHOLDER`]; the import refuses a leaves file that still holds one
//! (naming the leaf, field, line and column), and so does `ctbt check`
//! (`TODO` is no known name).

use super::btcpp::check_structure;
use super::{ErrorKind, ImportError, ImportErrors, LeafUse, Limits, Options, Walked, Warning};
use crate::knob::Knob;
use crate::spec::raw::{RawLeaf, RawNode, RawSpec};
use indexmap::IndexMap;

/// How every placeholder value starts.
pub const PLACEHOLDER: &str = "TODO";

/// A scaffolded leaves file.
#[derive(Clone, Debug)]
pub struct Scaffold {
    /// Pretty JSON.
    pub text: String,
    /// The leaves listed.
    pub leaves: usize,
    pub warnings: Vec<Warning>,
}

/// The scaffold of `xml`'s main tree, or every structural problem of the
/// file (the same the import would report; a scaffold cannot fix them).
pub fn scaffold(
    xml: &str,
    file: &str,
    opts: &Options,
    limits: Limits,
) -> Result<Scaffold, ImportErrors> {
    let walked = check_structure(xml, file, opts, limits)?;
    let text = crate::spec::leaves_file_text(&leaves_file(&walked, file)).map_err(|message| {
        ImportErrors::from(ImportError {
            kind: ErrorKind::Spec,
            file: file.into(),
            line: 1,
            column: 1,
            message,
            help: None,
        })
    })?;
    Ok(Scaffold {
        text,
        leaves: walked.leaves.len(),
        warnings: walked.warnings,
    })
}

/// The states to declare: the names the preconditions' scripts read, in
/// order, else a placeholder `x`; and whether they came from the scripts.
fn states(walked: &Walked) -> (Vec<String>, bool) {
    let mut states: Vec<String> = Vec::new();
    for n in &walked.script_names {
        if !states.contains(n) {
            states.push(n.clone());
        }
    }
    let from_scripts = !states.is_empty();
    if !from_scripts {
        states.push("x".into());
    }
    (states, from_scripts)
}

/// The leaves file of the scaffold: every leaf of the tree, placeholders
/// in every field to fill.
fn leaves_file(walked: &Walked, file: &str) -> RawSpec {
    let (states, from_scripts) = states(walked);
    let dynamics: IndexMap<String, String> = states
        .iter()
        .map(|s| {
            let text =
                format!("{PLACEHOLDER}: d/dt of `{s}`, an expression of the states and inputs");
            (s.clone(), text)
        })
        .collect();
    let origin = if from_scripts {
        "the names the preconditions' scripts read"
    } else {
        "a placeholder: rename it"
    };
    let description = format!(
        "Leaves of {file} (BehaviorTree `{}`), written by `ctbt import bt-cpp {scaffold}`. Replace every value that starts with {PLACEHOLDER} (ctbt refuses them), declare the states (here {origin}) and inputs, give each state its dynamics and a domain, then run `ctbt import bt-cpp {file} {leaves} THIS_FILE`. See docs/import.md.",
        walked.main,
        scaffold = Knob::Scaffold,
        leaves = Knob::Leaves
    );
    RawSpec {
        schema: None,
        ctbt: crate::spec::SPEC_VERSION,
        name: walked.main.clone(),
        description: Some(description),
        state: states,
        input: Vec::new(),
        params: IndexMap::new(),
        define: IndexMap::new(),
        dynamics,
        domain: IndexMap::new(),
        periodic: Vec::new(),
        constraint: None,
        idle: IndexMap::new(),
        // Not written: a leaves file has no tree (the import makes it).
        tree: RawNode::leaf(""),
        leaves: walked
            .leaves
            .iter()
            .map(|l| (l.name.clone(), leaf_placeholder(l, file)))
            .collect(),
        prepares: Vec::new(),
    }
}

/// `{"condition": "TODO: …"}` or `{"control": {}, "success": "TODO: …"}`,
/// the placeholder naming the XML node, its position and its ports.
fn leaf_placeholder(l: &LeafUse, file: &str) -> RawLeaf {
    let ports = if l.ports.is_empty() {
        String::new()
    } else {
        let list: Vec<String> = l
            .ports
            .iter()
            .map(|(k, v)| format!("{k}=\"{v}\""))
            .collect();
        format!("; ports {}", list.join(", "))
    };
    let node = format!("{} at {file}:{}:{}{ports}", l.shown, l.line, l.column);
    if l.condition {
        RawLeaf::condition(format!(
            "{PLACEHOLDER}: where {node} holds, a boolean expression over the state"
        ))
    } else {
        // An action leaf writes its (empty) `control`: where it goes.
        RawLeaf {
            success: Some(format!("{PLACEHOLDER}: where {node} succeeds, a boolean expression over the state (add `failure`, `control` and `exit_time` as needed)")),
            ..RawLeaf::default()
        }
    }
}
