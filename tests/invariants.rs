//! The architecture's invariants that a scan of the source can check
//! (ARCHITECTURE.md "Invariants"): which modules may name which crates, and
//! that only building the model borrows the design or its pool mutably
//! (with a compile-level check of the same: analysis on a `&Design`).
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

/// The files of src/ that may borrow a pool (or a design) mutably, each
/// with why: building the model, before any analysis runs. Everything else
/// reads the design through `&Design` and interns through `&ExprPool`.
const BUILDING: [(&str, &str); 2] = [
    (
        "regions/mod.rs",
        "Regions::compute adds one flag variable per leaf status (add_var), inside Design::new",
    ),
    (
        "expr/compile.rs",
        "its unit tests build pools of their own variables",
    ),
];

/// Whether `line` names `mut` before the type `name` (`&mut Design`,
/// `&'a mut crate::expr::ExprPool`), not a longer identifier (`DesignError`).
fn borrows_mutably(line: &str, name: &str) -> bool {
    line.match_indices("mut ").any(|(at, _)| {
        let mut rest = &line[at + 4..];
        while let Some(path) = ["crate::", "ctbt::", "expr::", "design::"]
            .iter()
            .find(|p| rest.starts_with(**p))
        {
            rest = &rest[path.len()..];
        }
        rest.strip_prefix(name)
            .is_some_and(|after| !after.starts_with(|c: char| c.is_alphanumeric() || c == '_'))
    })
}

#[test]
fn only_building_borrows_the_design_or_its_pool_mutably() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(files.len() > 20, "src/ was not found: {}", src.display());
    let mut found = Vec::new();
    for file in files {
        let relative = file
            .strip_prefix(&src)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if BUILDING.iter().any(|(f, _)| *f == relative) {
            continue;
        }
        let text = std::fs::read_to_string(&file).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = !line.trim_start().starts_with("//");
            let mutable = ["Design", "ExprPool"]
                .iter()
                .any(|t| borrows_mutably(line, t));
            let copies = ["pool.clone()", "design.clone()"]
                .iter()
                .any(|c| line.contains(c));
            if code && (mutable || copies) {
                found.push(format!("src/{relative}:{}: {}", i + 1, line.trim()));
            }
        }
    }
    assert!(
        found.is_empty(),
        "analysis reads `&Design` and interns through `&ExprPool`, and nothing copies \
         the pool or the design (only {BUILDING:?} build):\n{}",
        found.join("\n")
    );
}

#[test]
fn the_mutable_borrow_scan_sees_paths_and_lifetimes_but_not_longer_names() {
    assert!(borrows_mutably("fn f(d: &mut Design) {}", "Design"));
    assert!(borrows_mutably("    design: &'a mut Design,", "Design"));
    assert!(borrows_mutably(
        "fn f(p: &mut crate::expr::ExprPool)",
        "ExprPool"
    ));
    assert!(borrows_mutably("let f = |p: &mut ExprPool| 1;", "ExprPool"));
    assert!(!borrows_mutably(
        "fn f(d: &Design, e: &mut DesignError)",
        "Design"
    ));
    assert!(!borrows_mutably("fn f(d: &Design) {}", "Design"));
}

/// The compile-level half: every analysis takes a shared design (the
/// binding below is not `mut`), and a design can be analysed from two
/// threads at once, with the same verdicts as alone.
#[test]
fn analysis_runs_on_a_shared_design() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/thermostat.json"),
    )
    .unwrap();
    let design = ctbt::Design::new(ctbt::spec::parse_str(&text, "thermostat.json").unwrap());
    let settings = ctbt::Settings {
        timeout: std::time::Duration::from_secs(10),
        jobs: 1,
    };
    let terms_before = design.model.pool.len();
    let verdicts =
        |d: &ctbt::Design| -> Vec<(ctbt::checks::CheckKind, Vec<String>, ctbt::Verdict)> {
            let analysis = ctbt::checks::analyse(d, &settings);
            analysis
                .checks
                .into_iter()
                .map(|c| (c.name, c.subject, c.verdict))
                .collect()
        };
    let alone = verdicts(&design);
    assert!(
        design.model.pool.len() > terms_before,
        "the analysis interned its queries in the shared pool"
    );
    assert!(alone.iter().any(|(_, _, v)| *v == ctbt::Verdict::Proved));
    let shared = &design;
    let together: Vec<_> = std::thread::scope(|s| {
        let a = s.spawn(|| verdicts(shared));
        let b = s.spawn(|| verdicts(shared));
        vec![a.join().unwrap(), b.join().unwrap()]
    });
    assert_eq!(together[0], alone);
    assert_eq!(together[1], alone);
}
