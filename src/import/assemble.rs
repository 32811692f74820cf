//! The import against a leaves file: read the leaves file, walk the XML,
//! and insert the tree; every problem of both files is listed, and the
//! result is validated as a spec (errors inside synthesised precondition
//! leaves reported at their XML attribute).

use super::btcpp::{walk, WalkOutput};
use super::scaffold::PLACEHOLDER;
use super::{ErrorKind, ImportError, ImportErrors, Imported, Limits, Options, Walked};
use crate::spec::source::{scan, SourceMap};
use serde_json::{Map, Value};

/// Imports BehaviorTree.CPP XML (v3 or v4) against a leaves file, with the
/// default [`Limits`].
pub fn bt_cpp_with(
    xml: &str,
    file: &str,
    leaves_text: &str,
    opts: &Options,
) -> Result<Imported, ImportErrors> {
    bt_cpp_limited(xml, file, leaves_text, opts, Limits::default())
}

/// The structure check alone, before a leaves file exists: every problem
/// of the XML that no leaves file can fix (every leaf is accepted).
pub fn check_structure(
    xml: &str,
    file: &str,
    opts: &Options,
    limits: Limits,
) -> Result<Walked, ImportErrors> {
    walk(xml, file, None, opts, limits)
        .map(|w| w.walked)
        .map_err(|(e, _)| ImportErrors(e))
}

/// [`bt_cpp_with`] with explicit [`Limits`].
pub fn bt_cpp_limited(
    xml: &str,
    file: &str,
    leaves_text: &str,
    opts: &Options,
    limits: Limits,
) -> Result<Imported, ImportErrors> {
    let leaves_file = opts.leaves_file.clone().unwrap_or_else(|| "leaves".into());
    let (design, source, mut leaves_errors) = read_leaves(leaves_text, &leaves_file);
    let Some(mut design) = design else {
        // Still list the XML's own problems.
        let mut errors = check_structure(xml, file, opts, limits)
            .err()
            .map_or_else(Vec::new, |e| e.0);
        errors.extend(leaves_errors);
        return Err(ImportErrors(errors));
    };
    leaves_errors.extend(placeholders(&design, &source, &leaves_file));
    let out = match walk(xml, file, Some(&design), opts, limits) {
        Ok(out) if leaves_errors.is_empty() => out,
        Ok(_) => return Err(ImportErrors(leaves_errors)),
        Err((mut errors, _)) => {
            errors.extend(leaves_errors);
            return Err(ImportErrors(errors));
        }
    };
    let mut warnings = design_warnings(&design, &leaves_file);
    let text = insert_tree(&mut design, &out);
    if let Err(e) = crate::spec::parse_str(&text, &leaves_file) {
        let errors = e
            .diagnostics
            .iter()
            .map(|d| located_diagnostic(d, &out, &source, file, &leaves_file))
            .collect();
        return Err(ImportErrors(errors));
    }
    warnings.extend(out.walked.warnings);
    Ok(Imported {
        spec: text,
        warnings,
    })
}

/// The leaves file as a JSON object with its source map, or its problems.
fn read_leaves(
    text: &str,
    leaves_file: &str,
) -> (Option<Map<String, Value>>, SourceMap, Vec<ImportError>) {
    let err = |line: usize, column: usize, message: String, help: Option<String>| ImportError {
        kind: ErrorKind::Spec,
        file: leaves_file.into(),
        line: line as u32,
        column: column as u32,
        message,
        help,
    };
    // The same strict scan as a spec (duplicate keys, trailing content,
    // depth) before serde, which keeps the last of two equal keys silently.
    let source = match scan(text) {
        Ok(s) => s,
        Err(errors) => {
            let errors = errors
                .into_iter()
                .map(|e| err(e.pos.line, e.pos.column, e.message, e.help))
                .collect();
            return (None, SourceMap::default(), errors);
        }
    };
    let problem = match serde_json::from_str::<Value>(text) {
        Ok(Value::Object(m)) => match m.get("leaves") {
            None | Some(Value::Object(_)) => return (Some(m), source, Vec::new()),
            Some(_) => err(
                1,
                1,
                "`leaves` in the leaves file is not an object".into(),
                Some("write \"leaves\": {\"name\": {...}}".into()),
            ),
        },
        Ok(_) => err(
            1,
            1,
            "the leaves file is not a JSON object".into(),
            Some("write a spec without `tree` (or make one with --scaffold)".into()),
        ),
        Err(e) => err(
            e.line(),
            e.column(),
            format!("the leaves file is not JSON: {e}"),
            None,
        ),
    };
    (None, source, vec![problem])
}

/// Every value of the leaves file still holding a scaffold placeholder.
fn placeholders(
    design: &Map<String, Value>,
    source: &SourceMap,
    leaves_file: &str,
) -> Vec<ImportError> {
    let mut found = Vec::new();
    collect_placeholders(&Value::Object(design.clone()), "", &mut found);
    found
        .into_iter()
        .map(|(path, text)| {
            let pos = source.nearest(&path);
            let what = match path.strip_prefix("leaves.").and_then(|p| p.split_once('.')) {
                Some((leaf, field)) => format!("leaf `{leaf}`: `{field}`"),
                None => format!("`{path}`"),
            };
            ImportError {
                kind: ErrorKind::Spec,
                file: leaves_file.into(),
                line: pos.line as u32,
                column: pos.column as u32,
                message: format!("{what} is still the scaffold's placeholder \"{text}\""),
                help: Some("replace it with an expression over the state (docs/spec-format.md, docs/import.md#scaffold)".into()),
            }
        })
        .collect()
}

fn collect_placeholders(v: &Value, path: &str, out: &mut Vec<(String, String)>) {
    match v {
        Value::String(s) if s.starts_with(PLACEHOLDER) => out.push((path.to_string(), s.clone())),
        Value::Object(m) => {
            for (k, v) in m {
                collect_placeholders(v, &crate::spec::source::key_path(path, k), out);
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                collect_placeholders(v, &crate::spec::source::index_path(path, i), out);
            }
        }
        _ => {}
    }
}

fn design_warnings(design: &Map<String, Value>, leaves_file: &str) -> Vec<super::Warning> {
    if !design.contains_key("tree") {
        return Vec::new();
    }
    vec![super::Warning {
        file: leaves_file.into(),
        line: 1,
        message: "the leaves file already has a `tree`; it is replaced".into(),
    }]
}

/// The leaves file with `tree` inserted before `leaves`, and the
/// synthesised and copied leaves added.
fn insert_tree(design: &mut Map<String, Value>, out: &WalkOutput) -> String {
    design.shift_remove("tree");
    let leaves = match design.get("leaves") {
        Some(Value::Object(m)) => m.clone(),
        _ => Map::new(),
    };
    let mut leaves_out = leaves.clone();
    for (name, def) in &out.synthesised {
        leaves_out.insert(name.clone(), def.clone());
    }
    for (copy, orig) in &out.copies {
        leaves_out.insert(copy.clone(), leaves[orig].clone());
    }
    let mut spec = Map::new();
    let mut placed = false;
    for (k, v) in std::mem::take(design) {
        if k == "leaves" {
            spec.insert("tree".into(), out.tree.clone());
            spec.insert("leaves".into(), Value::Object(leaves_out.clone()));
            placed = true;
        } else {
            spec.insert(k, v);
        }
    }
    if !placed {
        spec.insert("tree".into(), out.tree.clone());
        spec.insert("leaves".into(), Value::Object(leaves_out));
    }
    serde_json::to_string_pretty(&Value::Object(spec)).unwrap_or_default() + "\n"
}

/// A diagnostic of the imported spec, at the XML attribute of a synthesised
/// leaf, else at its place in the leaves file.
fn located_diagnostic(
    d: &crate::spec::Diagnostic,
    out: &WalkOutput,
    source: &SourceMap,
    file: &str,
    leaves_file: &str,
) -> ImportError {
    let leaf = d
        .path
        .strip_prefix("leaves.")
        .map(|p| p.split(['.', '[']).next().unwrap_or(p));
    let at = d.snippet.as_ref().map_or(String::new(), |s| {
        format!(" (column {} of `{}`)", s.column, s.text)
    });
    if let Some((line, column, what)) = leaf.and_then(|l| out.origin(l)) {
        return ImportError {
            kind: ErrorKind::Spec,
            file: file.into(),
            line,
            column,
            message: format!("{what}: {}{at}", d.message),
            help: d.help.clone().or(Some(
                "a precondition's script must be a boolean expression over the leaves file's states, params and defines".into(),
            )),
        };
    }
    let pos = source.nearest(&d.path);
    let path = if d.path.is_empty() {
        String::new()
    } else {
        format!(" at {}", d.path)
    };
    ImportError {
        kind: ErrorKind::Spec,
        file: leaves_file.into(),
        line: pos.line as u32,
        column: pos.column as u32,
        message: format!("the imported spec is not valid{path}: {}{at}", d.message),
        help: d.help.clone(),
    }
}
