//! The import against a leaves file: read the leaves file, walk the XML,
//! and insert the tree; every problem of both files is listed, and the
//! result is validated as a spec (errors inside synthesised precondition
//! leaves reported at their XML attribute).

use super::btcpp::{check_structure, walk, WalkOutput};
use super::scaffold::PLACEHOLDER;
use super::{ErrorKind, ImportError, ImportErrors, Imported, Limits, Options};
use crate::spec::source::{SourceError, SourceMap};
use crate::spec::LeavesFile;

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

/// [`bt_cpp_with`] with explicit [`Limits`].
pub fn bt_cpp_limited(
    xml: &str,
    file: &str,
    leaves_text: &str,
    opts: &Options,
    limits: Limits,
) -> Result<Imported, ImportErrors> {
    let leaves_file = opts.leaves_file.clone().unwrap_or_else(|| "leaves".into());
    let design = match LeavesFile::read(leaves_text) {
        Ok(design) => design,
        Err(problems) => {
            // Still list the XML's own problems.
            let mut errors = check_structure(xml, file, opts, limits)
                .err()
                .map_or_else(Vec::new, |e| e.0);
            errors.extend(problems.into_iter().map(|e| leaves_error(e, &leaves_file)));
            return Err(ImportErrors(errors));
        }
    };
    let leaves_errors = placeholders(&design, &leaves_file);
    let out = match walk(xml, file, Some(&design), opts, limits) {
        Ok(out) if leaves_errors.is_empty() => out,
        Ok(_) => return Err(ImportErrors(leaves_errors)),
        Err((mut errors, _)) => {
            errors.extend(leaves_errors);
            return Err(ImportErrors(errors));
        }
    };
    let mut warnings = design_warnings(&design, &leaves_file);
    let text = design
        .with_tree(&out.tree, &out.synthesised, &out.copies)
        .map_err(|message| ImportError {
            kind: ErrorKind::Spec,
            file: leaves_file.clone(),
            line: 1,
            column: 1,
            message,
            help: None,
        })?;
    if let Err(e) = crate::spec::parse_str(&text, &leaves_file) {
        let errors = e
            .diagnostics
            .iter()
            .map(|d| located_diagnostic(d, &out, design.source(), file, &leaves_file))
            .collect();
        return Err(ImportErrors(errors));
    }
    warnings.extend(out.walked.warnings);
    Ok(Imported {
        spec: text,
        warnings,
    })
}

/// A problem of the leaves file's JSON, as an import error.
fn leaves_error(e: SourceError, leaves_file: &str) -> ImportError {
    ImportError {
        kind: ErrorKind::Spec,
        file: leaves_file.into(),
        line: e.pos.line as u32,
        column: e.pos.column as u32,
        message: e.message,
        help: e.help,
    }
}

/// Every value of the leaves file still holding a scaffold placeholder.
fn placeholders(design: &LeavesFile, leaves_file: &str) -> Vec<ImportError> {
    design
        .strings_starting_with(PLACEHOLDER)
        .into_iter()
        .map(|(path, text)| {
            let pos = design.source().nearest(&path);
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

fn design_warnings(design: &LeavesFile, leaves_file: &str) -> Vec<super::Warning> {
    if !design.has_tree() {
        return Vec::new();
    }
    vec![super::Warning {
        file: leaves_file.into(),
        line: 1,
        message: "the leaves file already has a `tree`; it is replaced".into(),
    }]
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
    if let Some(origin) = leaf.and_then(|l| out.origin(l)) {
        return ImportError {
            kind: ErrorKind::Spec,
            file: file.into(),
            line: origin.line,
            column: origin.column,
            message: format!("{}: {}{at}", origin.what, d.message),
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
