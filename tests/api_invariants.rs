//! The public API is curated: lib.rs re-exports what a library user needs,
//! and a module is public only for a reason written down here. The binary's
//! dependencies (clap, indicatif) stay in the binary, behind the `cli`
//! feature, so the library builds without them.
//!
//! These tests read the sources (src/, Cargo.toml) as text.

mod common;

use common::sources::{root, sources};
use std::fs;

/// The modules declared `pub mod` for good, each with why it is public.
const PUBLIC: [(&str, &str); 10] = [
    (
        "checks",
        "analyse and its variants, Settings, Check, Verdict (also at the top)",
    ),
    (
        "eval",
        "pointwise evaluation of states (Point, PointEvaluator, FieldEvaluator)",
    ),
    (
        "expr",
        "the expression language: a Model's terms live in its ExprPool",
    ),
    (
        "import",
        "BehaviorTree.CPP XML to a spec (its Options, Limits, errors)",
    ),
    (
        "plot",
        "phase portraits and timelines (PlotSettings, Role, PlotError)",
    ),
    (
        "report",
        "the report, a compatibility promise: JSON, text, SARIF, HTML, schemas",
    ),
    (
        "sim",
        "the simulator; its Settings and Run would clash at the top",
    ),
    (
        "spec",
        "reading a spec: load, parse_str, Model, diagnostics",
    ),
    (
        "spec::raw",
        "the typed input format, serialisable: what spec::parse_raw returns and import writes",
    ),
    (
        "internals",
        "hidden: this crate's own tests, benches and examples test the kernel, the \
         integrator, the SMT layer and the abstraction directly (no compatibility promise)",
    ),
];

/// Modules public only because src/cli imports them by path (`#[doc(hidden)]`
/// at the top, their items re-exported on curated paths): none now. When one
/// is needed, list it as ("module::path", "ctbt::module::path::"); the test
/// says when the binary stops naming it.
const FOR_THE_BINARY: [(&str, &str); 0] = [];

fn is_binary(rel: &str) -> bool {
    rel == "main.rs" || rel.starts_with("cli/")
}

/// The module path a file's `mod` declarations live in: `sim/mod.rs` and
/// `sim.rs` → `sim`, `lib.rs` → ``.
fn module_of(rel: &str) -> String {
    let stem = rel.trim_end_matches(".rs");
    let stem = stem.strip_suffix("/mod").unwrap_or(stem);
    if stem == "lib" {
        String::new()
    } else {
        stem.replace('/', "::")
    }
}

/// `(module path, line number, previous line)` of every `pub mod NAME` in
/// the library's sources (the inline ones of lib.rs count as `internals::`).
fn pub_mods() -> Vec<(String, usize, String)> {
    let mut found = Vec::new();
    for (rel, text) in sources().iter().filter(|(rel, _)| !is_binary(rel)) {
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let Some(rest) = line.trim_start().strip_prefix("pub mod ") else {
                continue;
            };
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            let parent = module_of(rel);
            let path = if line.starts_with(char::is_whitespace) {
                // An inline module: lib.rs has them only inside `internals`.
                if rel == "lib.rs" {
                    format!("internals::{name}")
                } else {
                    format!("{parent}::(inline) {name}")
                }
            } else if parent.is_empty() {
                name
            } else {
                format!("{parent}::{name}")
            };
            let previous = if i > 0 {
                lines[i - 1].trim().to_string()
            } else {
                String::new()
            };
            found.push((path, i + 1, previous));
        }
    }
    found
}

#[test]
fn every_pub_mod_has_a_listed_reason() {
    let listed = |path: &str| {
        PUBLIC.iter().any(|(m, _)| *m == path) || FOR_THE_BINARY.iter().any(|(m, _)| *m == path)
    };
    let unlisted: Vec<String> = pub_mods()
        .into_iter()
        .filter(|(path, _, _)| !listed(path) && !path.starts_with("internals::"))
        .map(|(path, line, _)| format!("{path} (line {line})"))
        .collect();
    assert!(
        unlisted.is_empty(),
        "public modules without a reason in tests/api_invariants.rs: {unlisted:?}\n\
         make them `mod x;` or `pub(crate) mod x;` and re-export what users need from lib.rs"
    );
}

#[test]
fn every_listed_module_is_declared_public() {
    let declared: Vec<String> = pub_mods().into_iter().map(|(p, _, _)| p).collect();
    for (module, _) in PUBLIC.iter().chain(FOR_THE_BINARY.iter()) {
        assert!(
            declared.iter().any(|d| d == module),
            "`{module}` is listed in tests/api_invariants.rs but not declared `pub mod`: drop it from the list"
        );
    }
}

#[test]
fn modules_public_for_the_binary_are_still_needed_and_hidden() {
    let cli: String = sources()
        .into_iter()
        .filter(|(rel, _)| is_binary(rel))
        .map(|(_, text)| text)
        .collect();
    for (module, path) in FOR_THE_BINARY {
        assert!(
            cli.contains(path),
            "src/cli no longer imports `{path}`: make `{module}` private and drop it from FOR_THE_BINARY"
        );
    }
    for (path, line, previous) in pub_mods() {
        if !path.contains("::") && FOR_THE_BINARY.iter().any(|(m, _)| *m == path) {
            assert_eq!(
                previous, "#[doc(hidden)]",
                "src/lib.rs:{line}: `pub mod {path}` is not hidden"
            );
        }
    }
}

#[test]
fn only_the_binary_names_clap_or_indicatif() {
    let mut offenders = Vec::new();
    for (rel, text) in sources().iter().filter(|(rel, _)| !is_binary(rel)) {
        for (i, line) in text.lines().enumerate() {
            if line.contains("clap") || line.contains("indicatif") {
                offenders.push(format!("src/{rel}:{}: {}", i + 1, line.trim()));
            }
        }
    }
    assert!(
        offenders.is_empty(),
        "the library names the binary's dependencies (they are optional, behind the `cli` feature):\n{}",
        offenders.join("\n")
    );
    // ... and the binary does use them, so the scan reads the right files.
    let cli: String = sources()
        .into_iter()
        .filter(|(r, _)| is_binary(r))
        .map(|(_, t)| t)
        .collect();
    assert!(cli.contains("clap") && cli.contains("indicatif"));
}

#[test]
fn binary_dependencies_are_optional_behind_the_default_cli_feature() {
    let manifest = fs::read_to_string(root().join("Cargo.toml")).unwrap();
    for dep in ["clap", "clap_complete", "clap_mangen", "indicatif"] {
        let line = manifest
            .lines()
            .find(|l| l.starts_with(&format!("{dep} ")) || l.starts_with(&format!("{dep}=")))
            .unwrap_or_else(|| panic!("Cargo.toml: no dependency line for {dep}"));
        assert!(
            line.contains("optional = true"),
            "Cargo.toml: {dep} is not optional: {line}"
        );
        assert!(
            manifest.contains(&format!("\"dep:{dep}\"")),
            "Cargo.toml: the cli feature lacks dep:{dep}"
        );
    }
    assert!(
        manifest.contains("default = [\"cli\"]"),
        "Cargo.toml: `cli` is not a default feature"
    );
    assert!(
        manifest.contains("required-features = [\"cli\"]"),
        "Cargo.toml: the ctbt binary does not require the cli feature"
    );
}
