//! The architecture's invariants that a scan of the source can check
//! (ARCHITECTURE.md "Invariants"): which modules may name which crates.
//! Comment lines are skipped: the invariants are about code, and a comment
//! may well say why a module does *not* use a crate.

use std::path::{Path, PathBuf};

/// A crate and the parts of src/ (directories end in `/`) that may use it.
struct Confined {
    name: &'static str,
    allowed: &'static [&'static str],
    why: &'static str,
}

const CONFINED: [Confined; 4] = [
    Confined {
        name: "serde_json",
        allowed: &["spec/", "report/", "cli/"],
        why: "JSON in and out only in `spec` and `report` (the CLI asks them)",
    },
    Confined {
        name: "z3",
        allowed: &["smt/"],
        why: "`smt` is the only module that knows z3",
    },
    Confined {
        name: "clap",
        allowed: &["cli/", "main.rs"],
        why: "the library never depends on the CLI's flag parser",
    },
    Confined {
        name: "indicatif",
        allowed: &["cli/", "main.rs"],
        why: "the library never draws progress bars",
    },
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// Whether `line` names crate `name` as a path (`serde_json::`, `use z3`,
/// `z3::`), not inside a longer identifier (`my_z3`, `z3_solver`).
fn names_crate(line: &str, name: &str) -> bool {
    line.match_indices(name).any(|(at, _)| {
        let before = line[..at].chars().next_back();
        let after = line[at + name.len()..].chars().next();
        let ident = |c: char| c.is_alphanumeric() || c == '_';
        !before.is_some_and(ident) && !after.is_some_and(ident) && {
            let rest = &line[at + name.len()..];
            rest.starts_with("::") || line[..at].trim_end().ends_with("use")
        }
    })
}

/// Every `file:line: text` of src/ where a confined crate appears outside
/// its modules.
fn violations() -> Vec<String> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    assert!(files.len() > 20, "src/ was not found: {}", src.display());
    let mut found = Vec::new();
    for file in files {
        let relative = file
            .strip_prefix(&src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let text = std::fs::read_to_string(&file).unwrap();
        for c in &CONFINED {
            if c.allowed.iter().any(|a| relative.starts_with(a)) {
                continue;
            }
            for (i, line) in text.lines().enumerate() {
                if !line.trim_start().starts_with("//") && names_crate(line, c.name) {
                    found.push(format!(
                        "src/{relative}:{}: `{}` outside {:?} ({}): {}",
                        i + 1,
                        c.name,
                        c.allowed,
                        c.why,
                        line.trim()
                    ));
                }
            }
        }
    }
    found
}

#[test]
fn confined_crates_appear_only_in_their_modules() {
    let found = violations();
    assert!(found.is_empty(), "\n{}", found.join("\n"));
}

#[test]
fn the_scan_sees_uses_and_paths_but_not_longer_names() {
    assert!(names_crate("use serde_json::Value;", "serde_json"));
    assert!(names_crate(
        "    let v = serde_json::from_str(t)?;",
        "serde_json"
    ));
    assert!(names_crate("use z3;", "z3"));
    assert!(names_crate("fn f(c: &z3::Context) {}", "z3"));
    assert!(!names_crate("let my_z3 = 1;", "z3"));
    assert!(!names_crate("let z3_time = 1;", "z3"));
    assert!(!names_crate("engine: \"z3\"", "z3"));
    assert!(!names_crate("let clapped = clap_count;", "clap"));
}
