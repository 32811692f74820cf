//! The leaves file of `ctbt import bt-cpp` (docs/import.md): a spec
//! without `tree`, read as the user wrote it so the imported spec keeps
//! every value byte for byte (numbers as written, keys in their order), and
//! the spec made from it with an imported tree and leaves from the typed
//! [`raw`](super::raw) model.

use super::raw::{RawLeaf, RawNode, RawSpec};
use super::source::{index_path, key_path, scan, Pos, SourceError, SourceMap};
use crate::knob::Knob;
use serde_json::{Map, Value};
use std::collections::HashSet;

/// A leaves file, read: a JSON object whose `leaves` (if any) is an object.
#[derive(Clone, Debug)]
pub struct LeavesFile {
    doc: Map<String, Value>,
    leaves: Map<String, Value>,
    source: SourceMap,
}

/// A problem of the leaves file at 1:1 (the document as a whole).
fn whole(message: &str, help: &str) -> Vec<SourceError> {
    vec![SourceError {
        pos: Pos { line: 1, column: 1 },
        path: String::new(),
        message: message.into(),
        help: Some(help.into()),
    }]
}

impl LeavesFile {
    /// Reads `text` with the strict scan of a spec (duplicate keys,
    /// trailing content, depth) before serde, which would keep the last of
    /// two equal keys silently. Only the shape is checked here: the spec
    /// made from it is validated whole.
    pub fn read(text: &str) -> Result<LeavesFile, Vec<SourceError>> {
        let source = scan(text)?;
        let doc = match serde_json::from_str::<Value>(text) {
            Ok(Value::Object(doc)) => doc,
            Ok(_) => {
                return Err(whole(
                    "the leaves file is not a JSON object",
                    &format!(
                        "write a spec without `tree` (or make one with {})",
                        Knob::Scaffold
                    ),
                ))
            }
            Err(e) => {
                return Err(vec![SourceError {
                    pos: Pos {
                        line: e.line(),
                        column: e.column(),
                    },
                    path: String::new(),
                    message: format!("the leaves file is not JSON: {e}"),
                    help: None,
                }])
            }
        };
        let leaves = match doc.get("leaves") {
            None => Map::new(),
            Some(Value::Object(m)) => m.clone(),
            Some(_) => {
                return Err(whole(
                    "`leaves` in the leaves file is not an object",
                    "write \"leaves\": {\"name\": {...}}",
                ))
            }
        };
        Ok(LeavesFile {
            doc,
            leaves,
            source,
        })
    }

    /// Where each value of the file sits.
    pub fn source(&self) -> &SourceMap {
        &self.source
    }

    /// The leaves' names, in the file's order.
    pub fn leaf_names(&self) -> Vec<String> {
        self.leaves.keys().cloned().collect()
    }

    pub fn has_leaf(&self, name: &str) -> bool {
        self.leaves.contains_key(name)
    }

    /// Whether leaf `name` is a condition leaf (has a `condition`).
    pub fn is_condition(&self, name: &str) -> bool {
        self.leaves
            .get(name)
            .and_then(|l| l.get("condition"))
            .is_some_and(|c| !c.is_null())
    }

    /// Whether the file already has a `tree` (the import replaces it).
    pub fn has_tree(&self) -> bool {
        self.doc.contains_key("tree")
    }

    /// The states, params and defines the file declares.
    pub fn declared_names(&self) -> HashSet<String> {
        let mut names = HashSet::new();
        if let Some(Value::Array(states)) = self.doc.get("state") {
            names.extend(states.iter().filter_map(Value::as_str).map(str::to_string));
        }
        for key in ["params", "define"] {
            if let Some(Value::Object(m)) = self.doc.get(key) {
                names.extend(m.keys().cloned());
            }
        }
        names
    }

    /// Every string value starting with `prefix`: (JSON path, the string).
    pub fn strings_starting_with(&self, prefix: &str) -> Vec<(String, String)> {
        let mut found = Vec::new();
        for (k, v) in &self.doc {
            collect_strings(v, k, prefix, &mut found);
        }
        found
    }

    /// The spec: this file with `tree` put before `leaves` (or at the end),
    /// `added` leaves appended, and each `(copy, original)` leaf copied
    /// from the file; pretty-printed with a final line break.
    pub fn with_tree(
        &self,
        tree: &RawNode,
        added: &[(String, RawLeaf)],
        copies: &[(String, String)],
    ) -> Result<String, String> {
        let written = |e: serde_json::Error| format!("the imported spec cannot be written: {e}");
        let tree = serde_json::to_value(tree).map_err(written)?;
        let mut leaves = self.leaves.clone();
        for (name, leaf) in added {
            leaves.insert(name.clone(), serde_json::to_value(leaf).map_err(written)?);
        }
        for (copy, original) in copies {
            if let Some(def) = self.leaves.get(original) {
                leaves.insert(copy.clone(), def.clone());
            }
        }
        let mut spec = Map::new();
        let mut tail = Some((tree, Value::Object(leaves)));
        for (k, v) in &self.doc {
            match k.as_str() {
                "tree" => {}
                "leaves" => insert_tree_and_leaves(&mut spec, &mut tail),
                _ => {
                    spec.insert(k.clone(), v.clone());
                }
            }
        }
        insert_tree_and_leaves(&mut spec, &mut tail);
        pretty(&Value::Object(spec)).map_err(written)
    }
}

fn insert_tree_and_leaves(spec: &mut Map<String, Value>, tail: &mut Option<(Value, Value)>) {
    if let Some((tree, leaves)) = tail.take() {
        spec.insert("tree".into(), tree);
        spec.insert("leaves".into(), leaves);
    }
}

fn collect_strings(v: &Value, path: &str, prefix: &str, out: &mut Vec<(String, String)>) {
    match v {
        Value::String(s) if s.starts_with(prefix) => out.push((path.to_string(), s.clone())),
        Value::Object(m) => {
            for (k, v) in m {
                collect_strings(v, &key_path(path, k), prefix, out);
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                collect_strings(v, &index_path(path, i), prefix, out);
            }
        }
        _ => {}
    }
}

fn pretty(value: &impl serde::Serialize) -> Result<String, serde_json::Error> {
    serde_json::to_string_pretty(value).map(|t| t + "\n")
}

/// `spec` without its `tree`, pretty-printed: a leaves file (what
/// `ctbt import bt-cpp --scaffold` writes; the tree comes from the XML).
pub fn leaves_file_text(spec: &RawSpec) -> Result<String, String> {
    let written = |e: serde_json::Error| format!("the leaves file cannot be written: {e}");
    let mut value = serde_json::to_value(spec).map_err(written)?;
    if let Value::Object(m) = &mut value {
        m.shift_remove("tree");
    }
    pretty(&value).map_err(written)
}
