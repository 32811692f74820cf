//! Reading a spec file: JSON → raw serde types → a validated [`Model`];
//! and the other inputs ctbt reads as JSON: the states `ctbt eval`
//! evaluates ([`StateReader`]) and the leaves file of `ctbt import`
//! ([`LeavesFile`]).
//!
//! Invariants: only `spec` knows the input JSON (and writes the specs that
//! `ctbt import` makes, from the typed [`raw`] model); every rejection is a
//! [`Diagnostic`] that names the file, the line and column, the JSON path
//! and (inside expressions) the column, with a suggested fix.

mod diag;
mod leaves_file;
mod model;
// The typed input format (what `parse_raw` returns, `ctbt import` writes).
pub mod raw;
pub(crate) mod source;
pub(crate) mod states;
mod validate;

pub use diag::{Diagnostic, Snippet, SpecError};
pub use leaves_file::{leaves_file_text, LeavesFile};
pub use model::*;
pub use states::{parse_states, StateReader, StatesFormat};
pub use validate::{MAX_TREE_DEPTH, SPEC_VERSION};

use source::Pos;

/// Reads and validates a spec file.
pub fn load(path: &std::path::Path) -> Result<Model, SpecError> {
    let stdin = path.as_os_str() == "-";
    let file = if stdin {
        "<stdin>".to_string()
    } else {
        path.display().to_string()
    };
    let read = if stdin {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut std::io::stdin(), &mut text).map(|_| text)
    } else {
        std::fs::read_to_string(path)
    };
    let text = read.map_err(|e| SpecError {
        diagnostics: vec![Diagnostic {
            file: file.clone(),
            pos: Pos { line: 0, column: 0 },
            path: String::new(),
            message: format!("cannot read the spec: {e}"),
            help: Some("check the path".into()),
            snippet: None,
        }],
    })?;
    parse_str(&text, &file)
}

/// Validates spec text; `file` names it in diagnostics.
///
/// [`load`] reads a file, or standard input when the path is `-`.
pub fn parse_str(text: &str, file: &str) -> Result<Model, SpecError> {
    let (raw, map) = read_raw(text, file)?;
    validate::validate(raw, file, map).map_err(|diagnostics| SpecError { diagnostics })
}

/// Spec text read into the typed [`raw`] model, without validating names
/// and expressions (the form of every tree node is not checked either:
/// an ill-formed one is a [`raw::RawNode::Invalid`]).
pub fn parse_raw(text: &str, file: &str) -> Result<raw::RawSpec, SpecError> {
    read_raw(text, file).map(|(raw, _)| raw)
}

fn read_raw(text: &str, file: &str) -> Result<(raw::RawSpec, source::SourceMap), SpecError> {
    let one = |pos, path, message, help| SpecError::one(file, pos, path, message, help);
    let map = source::scan(text).map_err(|errors| scan_errors(errors, file))?;
    let mut de = serde_json::Deserializer::from_str(text);
    de.disable_recursion_limit();
    let raw: raw::RawSpec = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let path = if path == "." { String::new() } else { path };
        let inner = e.into_inner();
        let pos = Pos {
            line: inner.line(),
            column: inner.column(),
        };
        let message = inner.to_string();
        let message = message
            .split(" at line ")
            .next()
            .unwrap_or(&message)
            .to_string();
        let help = unknown_field_help(&message);
        one(pos, path, message, help)
    })?;
    // The scanner refuses trailing content first; this is the safety net.
    de.end().map_err(|e| {
        one(
            Pos {
                line: e.line(),
                column: e.column(),
            },
            String::new(),
            "unexpected content after the end of the top-level JSON value".into(),
            Some("a file holds one JSON value: remove what follows its closing bracket".into()),
        )
    })?;
    Ok((raw, map))
}

fn scan_errors(errors: Vec<source::SourceError>, file: &str) -> SpecError {
    SpecError {
        diagnostics: errors
            .into_iter()
            .map(|e| Diagnostic {
                file: file.to_string(),
                pos: e.pos,
                path: e.path,
                help: e.help,
                message: e.message,
                snippet: None,
            })
            .collect(),
    }
}

/// For serde's "unknown field `x`, expected one of `a`, `b`": the nearest.
fn unknown_field_help(message: &str) -> Option<String> {
    let rest = message.strip_prefix("unknown field `")?;
    let (field, expected) = rest.split_once('`')?;
    let known: Vec<String> = expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(String::from)
        .collect();
    crate::expr::suggest(field, &known).map(|s| format!("did you mean `{s}`?"))
}
