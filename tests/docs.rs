//! The documentation users get: editor support (`"$schema"` in a spec is
//! accepted), no links out of the repository to internal notes, and no
//! dangling relative links in the Markdown.

mod common;
use common::*;
use predicates::prelude::*;
use std::path::{Path, PathBuf};

/// The tutorial's one-leaf spec, with a `"$schema"` key as an editor would
/// have it.
const PARK_WITH_SCHEMA: &str = r#"{
  "$schema": "schema/spec.schema.json",
  "ctbt": 1,
  "name": "park",
  "state": ["x"],
  "input": ["v"],
  "dynamics": {"x": "v"},
  "domain": {"x": [0, 10]},
  "tree": "park",
  "leaves": {
    "park": {"control": {"v": "5 - x"}, "success": "x >= 4.9 and x <= 5.1",
             "exit_time": {"decay": {"V": "(x - 5)^2", "rate": 2}}}
  }
}"#;

#[test]
fn a_schema_key_is_accepted_by_check() {
    let (_dir, path) = temp_spec(PARK_WITH_SCHEMA);
    ctbt()
        .arg("check")
        .arg(&path)
        .assert()
        .code(0)
        .stdout(predicate::str::contains("verdict: proved"));
}

#[test]
fn a_schema_key_may_be_any_string() {
    let text = PARK_WITH_SCHEMA.replace(
        "schema/spec.schema.json",
        "https://example.org/anything at all",
    );
    let (_dir, path) = temp_spec(&text);
    ctbt().arg("check").arg(&path).assert().code(0);
}

#[test]
fn other_unknown_top_level_keys_are_still_refused() {
    let text = PARK_WITH_SCHEMA.replace("\"$schema\"", "\"$schemas\"");
    let (_dir, path) = temp_spec(&text);
    ctbt()
        .arg("check")
        .arg(&path)
        .assert()
        .code(2)
        .stderr(predicate::str::contains("unknown field `$schemas`"));
}

#[test]
fn a_schema_key_validates_against_the_shipped_schema() {
    let schema: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(spec("schema/spec.schema.json")).unwrap())
            .unwrap();
    let validator = jsonschema::validator_for(&schema).unwrap();
    let value: serde_json::Value = serde_json::from_str(PARK_WITH_SCHEMA).unwrap();
    let errors: Vec<String> = validator
        .iter_errors(&value)
        .map(|e| e.to_string())
        .collect();
    assert!(errors.is_empty(), "{errors:?}");
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every file under `dir`, recursively.
fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files_under(&path, out);
        } else {
            out.push(path);
        }
    }
}

/// The user-facing documentation: README.md, docs/, specs/README.md and
/// examples/.
fn user_docs() -> Vec<PathBuf> {
    let root = root();
    let mut out = vec![root.join("README.md"), root.join("specs/README.md")];
    files_under(&root.join("docs"), &mut out);
    files_under(&root.join("examples"), &mut out);
    out.sort();
    out
}

#[test]
fn no_user_doc_points_at_internal_notes() {
    let docs = user_docs();
    assert!(docs.len() >= 8, "{docs:?}");
    for path in docs {
        // Binary files (none today) would not be read as text: skip them.
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        assert!(
            !text.contains("../shared"),
            "{} links outside the repository (../shared)",
            path.display()
        );
    }
}

/// The targets of the inline links and images of a Markdown text, outside
/// fenced code blocks and inline code.
fn link_targets(markdown: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for line in markdown.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        // Drop inline code spans: `[lo, hi](x)` inside backticks is not a link.
        let mut plain = String::new();
        let mut in_code = false;
        for c in line.chars() {
            if c == '`' {
                in_code = !in_code;
            } else if !in_code {
                plain.push(c);
            }
        }
        let mut rest = plain.as_str();
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(end) = after.find(')') else {
                break;
            };
            out.push(after[..end].trim().to_string());
            rest = &after[end..];
        }
    }
    out
}

#[test]
fn the_link_parser_finds_links_and_skips_code() {
    let md = "See [a](docs/a.md) and ![p](p.svg#x).\n`[x](not/a/link)`\n```\n[y](code)\n```\n";
    assert_eq!(link_targets(md), vec!["docs/a.md", "p.svg#x"]);
}

#[test]
fn every_relative_markdown_link_points_at_a_file() {
    let root = root();
    let mut pages = vec![root.join("README.md"), root.join("specs/README.md")];
    let mut docs = Vec::new();
    files_under(&root.join("docs"), &mut docs);
    pages.extend(
        docs.into_iter()
            .filter(|p| p.extension().is_some_and(|e| e == "md")),
    );
    assert!(pages.len() >= 8, "{pages:?}");
    let mut broken = Vec::new();
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for target in link_targets(&text) {
            if target.is_empty()
                || target.starts_with('#')
                || target.contains("://")
                || target.starts_with("mailto:")
            {
                continue;
            }
            let file = target.split('#').next().unwrap();
            let resolved = page.parent().unwrap().join(file);
            if !resolved.exists() {
                broken.push(format!("{}: ({target})", page.display()));
            }
            // A relative link must stay inside the repository.
            if let Ok(canonical) = resolved.canonicalize() {
                if !canonical.starts_with(root.canonicalize().unwrap()) {
                    broken.push(format!(
                        "{}: ({target}) leaves the repository",
                        page.display()
                    ));
                }
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
}
