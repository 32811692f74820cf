//! ctbt spec → BehaviorTree.CPP v4 XML.

use super::{ErrorKind, ImportError};
use serde_json::{Map, Value};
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

fn is_condition(leaves: &Map<String, Value>, name: &str) -> bool {
    leaves
        .get(name)
        .and_then(|l| l.get("condition"))
        .is_some_and(|c| !c.is_null())
}

fn node(out: &mut String, v: &Value, leaves: &Map<String, Value>, depth: usize) {
    let pad = "  ".repeat(depth);
    let leaf = |out: &mut String, name: &str| {
        let tag = if is_condition(leaves, name) {
            "Condition"
        } else {
            "Action"
        };
        let _ = writeln!(out, "{pad}<{tag} ID=\"{}\"/>", escape(name));
    };
    match v {
        Value::String(name) => leaf(out, name),
        Value::Object(m) => {
            if let Some(Value::String(name)) = m.get("leaf") {
                return leaf(out, name);
            }
            let name = m
                .get("name")
                .and_then(Value::as_str)
                .map(|n| format!(" name=\"{}\"", escape(n)))
                .unwrap_or_default();
            for (key, tag) in [
                ("sequence", "ReactiveSequence"),
                ("fallback", "ReactiveFallback"),
                ("not", "Inverter"),
                ("force_success", "ForceSuccess"),
                ("force_failure", "ForceFailure"),
            ] {
                if let Some(c) = m.get(key) {
                    let _ = writeln!(out, "{pad}<{tag}{name}>");
                    match c {
                        Value::Array(cs) => cs.iter().for_each(|c| node(out, c, leaves, depth + 1)),
                        c => node(out, c, leaves, depth + 1),
                    }
                    let _ = writeln!(out, "{pad}</{tag}>");
                    return;
                }
            }
        }
        _ => {}
    }
}

/// BehaviorTree.CPP v4 XML of a spec's tree: `ReactiveSequence`,
/// `ReactiveFallback`, `Inverter`, `ForceSuccess`, `ForceFailure`, and each
/// leaf as `<Condition ID=.../>` or `<Action ID=.../>` by its kind, with a
/// `TreeNodesModel` listing the leaves (for Groot). The spec is validated
/// first, so the XML imports back (against the spec as leaves file) to the
/// same tree.
pub fn export_bt_cpp(spec: &str, file: &str) -> Result<String, ImportError> {
    if let Err(e) = crate::spec::parse_str(spec, file) {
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
    let v: Value = serde_json::from_str(spec).unwrap_or(Value::Null);
    let empty = Map::new();
    let leaves = v.get("leaves").and_then(Value::as_object).unwrap_or(&empty);
    let name = v.get("name").and_then(Value::as_str).unwrap_or("MainTree");
    let id = escape(name);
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
    node(&mut out, v.get("tree").unwrap_or(&Value::Null), leaves, 2);
    out.push_str("  </BehaviorTree>\n  <TreeNodesModel>\n");
    for l in leaves.keys() {
        let tag = if is_condition(leaves, l) {
            "Condition"
        } else {
            "Action"
        };
        let _ = writeln!(out, "    <{tag} ID=\"{}\"/>", escape(l));
    }
    out.push_str("  </TreeNodesModel>\n</root>\n");
    Ok(out)
}
