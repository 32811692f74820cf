//! ctbt spec → BehaviorTree.CPP v4 XML.

use super::{ErrorKind, ImportError};
use crate::spec::raw::{RawNode, RawSpec};
use crate::spec::{CompositeKind, DecoratorKind};
use std::fmt::Write;

fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            '\n' => o.push_str("&#10;"),
            c => o.push(c),
        }
    }
    o
}

fn is_condition(spec: &RawSpec, name: &str) -> bool {
    spec.leaves.get(name).is_some_and(|l| l.condition.is_some())
}

fn leaf_tag(spec: &RawSpec, name: &str) -> &'static str {
    if is_condition(spec, name) {
        "Condition"
    } else {
        "Action"
    }
}

fn node(out: &mut String, node: &RawNode, spec: &RawSpec, depth: usize) {
    let pad = "  ".repeat(depth);
    let (tag, name, children): (_, _, Vec<&RawNode>) = match node {
        RawNode::Leaf { leaf, .. } => {
            let _ = writeln!(
                out,
                "{pad}<{} ID=\"{}\"/>",
                leaf_tag(spec, leaf),
                escape(leaf)
            );
            return;
        }
        RawNode::Composite {
            kind,
            children,
            name,
        } => {
            let tag = match kind {
                CompositeKind::Sequence => "ReactiveSequence",
                CompositeKind::Fallback => "ReactiveFallback",
            };
            (tag, name, children.iter().collect())
        }
        RawNode::Decorator { kind, child, name } => {
            let tag = match kind {
                DecoratorKind::Not => "Inverter",
                DecoratorKind::ForceSuccess => "ForceSuccess",
                DecoratorKind::ForceFailure => "ForceFailure",
            };
            (tag, name, vec![&**child])
        }
        // Not in a validated spec.
        RawNode::Invalid(_) => return,
    };
    let name = name
        .as_ref()
        .map(|n| format!(" name=\"{}\"", escape(n)))
        .unwrap_or_default();
    let _ = writeln!(out, "{pad}<{tag}{name}>");
    for c in children {
        self::node(out, c, spec, depth + 1);
    }
    let _ = writeln!(out, "{pad}</{tag}>");
}

/// BehaviorTree.CPP v4 XML of a spec's tree: `ReactiveSequence`,
/// `ReactiveFallback`, `Inverter`, `ForceSuccess`, `ForceFailure`, and each
/// leaf as `<Condition ID=.../>` or `<Action ID=.../>` by its kind, with a
/// `TreeNodesModel` listing the leaves (for Groot). The spec is validated
/// first, so the XML imports back (against the spec as leaves file) to the
/// same tree.
pub fn export_bt_cpp(text: &str, file: &str) -> Result<String, ImportError> {
    let read = crate::spec::parse_str(text, file).and_then(|_| crate::spec::parse_raw(text, file));
    let spec = match read {
        Ok(spec) => spec,
        Err(e) => {
            let d = e.diagnostics.first();
            return Err(ImportError {
                kind: ErrorKind::Spec,
                file: file.into(),
                line: d.map_or(1, |d| d.pos.line as u32),
                column: d.map_or(1, |d| d.pos.column as u32),
                message: d.map_or("invalid spec".into(), |d| d.message.clone()),
                help: d.and_then(|d| d.help.clone()).or(Some(
                    "run `ctbt check` on the spec to see every problem".into(),
                )),
            });
        }
    };
    let id = escape(&spec.name);
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        out,
        "<!-- exported by ctbt from {} -->",
        escape(file).replace("--", "- -")
    );
    let _ = writeln!(
        out,
        "<root BTCPP_format=\"4\" main_tree_to_execute=\"{id}\">"
    );
    let _ = writeln!(out, "  <BehaviorTree ID=\"{id}\">");
    node(&mut out, &spec.tree, &spec, 2);
    out.push_str("  </BehaviorTree>\n  <TreeNodesModel>\n");
    for l in spec.leaves.keys() {
        let _ = writeln!(out, "    <{} ID=\"{}\"/>", leaf_tag(&spec, l), escape(l));
    }
    out.push_str("  </TreeNodesModel>\n</root>\n");
    Ok(out)
}
