//! BehaviorTree.CPP import/export (CONTRACT.md "Import").

use assert_cmd::Command;
use ctbt::import::{
    bt_cpp, bt_cpp_with, export_bt_cpp, ErrorKind, ImportError, ImportErrors, Options,
};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/btcpp")
        .join(name)
}

fn read(name: &str) -> String {
    std::fs::read_to_string(fixture(name)).unwrap()
}

fn import(name: &str) -> Result<String, ImportErrors> {
    bt_cpp(&read(name), name, &read("leaves.json"))
}

fn tree_of(spec: &str) -> Value {
    let v: Value = serde_json::from_str(spec).unwrap();
    v["tree"].clone()
}

/// The one problem of a file refused for a single reason.
fn refusal(name: &str) -> ImportError {
    let e = import(name).expect_err("must be refused");
    assert_eq!(e.len(), 1, "{e}");
    e[0].clone()
}

/// The first problem of an import that must fail.
fn first(r: Result<String, ImportErrors>) -> ImportError {
    r.expect_err("must be refused")[0].clone()
}

#[test]
fn v4_compact_form_picks_main_tree() {
    let spec = import("v4_compact.xml").unwrap();
    ctbt::spec::parse_str(&spec, "out.json").unwrap();
    assert_eq!(
        tree_of(&spec),
        json!({"fallback": [{"sequence": ["too_cold", "heat"]}, "cool"], "name": "root"})
    );
    // The leaves file's keys keep their order, with `tree` before `leaves`.
    let v: Value = serde_json::from_str(&spec).unwrap();
    let keys: Vec<&String> = v.as_object().unwrap().keys().collect();
    assert_eq!(keys[keys.len() - 2..], ["tree", "leaves"]);
}

#[test]
fn v3_explicit_form_with_subtree_and_decorators() {
    let spec = import("v3_explicit.xml").unwrap();
    ctbt::spec::parse_str(&spec, "out.json").unwrap();
    // `<Action ID="Cooler" name="cool"/>` is matched by its name.
    assert_eq!(
        tree_of(&spec),
        json!({"fallback": [
            {"sequence": ["too_cold", {"force_success": {"not": {"force_failure": "heat"}}}]},
            "cool"
        ]})
    );
}

#[test]
fn subtree_cycle_is_named() {
    let e = refusal("cycle.xml");
    assert_eq!(e.kind, ErrorKind::Cycle);
    assert_eq!(e.line, 11);
    assert_eq!(
        e.to_string(),
        "cycle.xml:11:7: error: <SubTree ID=\"A\"> forms a cycle: A → B → A\n  help: a tree cannot include itself; break the cycle\n"
    );
}

#[test]
fn plain_sequence_refused_with_line() {
    // Both memory nodes are listed, each at its line:column.
    let all = import("plain_sequence.xml").unwrap_err();
    assert_eq!(all.len(), 2, "{all}");
    assert_eq!((all[1].line, all[1].column), (4, 7));
    assert!(all.to_string().ends_with("\n2 problems\n"), "{all}");
    let e = all[0].clone();
    assert_eq!(e.kind, ErrorKind::Memory);
    assert_eq!((e.line, e.column), (3, 5));
    assert_eq!(
        e.to_string(),
        "plain_sequence.xml:3:5: error: <Fallback> at line 3 keeps memory between ticks (a running child is resumed without re-checking the earlier ones); a continuous-time tree re-evaluates every child at every instant\n  help: use <ReactiveFallback> in the XML, or pass --treat-as-reactive to read it as ReactiveFallback\n"
    );
}

#[test]
fn treat_as_reactive_maps_and_warns() {
    let opts = Options {
        treat_as_reactive: true,
        ..Options::default()
    };
    let got = bt_cpp_with(
        &read("plain_sequence.xml"),
        "plain_sequence.xml",
        &read("leaves.json"),
        &opts,
    )
    .unwrap();
    assert_eq!(
        tree_of(&got.spec),
        json!({"fallback": [{"sequence": ["too_cold", "heat"]}, "cool"]})
    );
    let w: Vec<String> = got.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(
        w,
        [
            "plain_sequence.xml:3: warning: <Fallback> read as ReactiveFallback (--treat-as-reactive): its memory between ticks is ignored",
            "plain_sequence.xml:4: warning: <Sequence> read as ReactiveSequence (--treat-as-reactive): its memory between ticks is ignored",
        ]
    );
}

#[test]
fn retry_v3_refused_by_name() {
    let e = refusal("retry_v3.xml");
    assert_eq!(e.kind, ErrorKind::Unsupported);
    assert_eq!(e.line, 4);
    assert_eq!(
        e.message,
        "<RetryUntilSuccesful> has no continuous-time meaning: it counts attempts over discrete ticks; a continuous-time tree has no ticks to count"
    );
}

#[test]
fn parallel_refused() {
    let e = refusal("parallel.xml");
    assert_eq!(e.kind, ErrorKind::Unsupported);
    assert_eq!(e.line, 3);
    assert_eq!(
        e.message,
        "<Parallel> has no continuous-time meaning: it ticks several children at once with a success threshold; a continuous-time tree has exactly one active leaf"
    );
}

const LEAVES: &str = r#"{"ctbt": 1, "name": "t", "state": ["x"], "input": ["u"],
  "dynamics": {"x": "u"}, "domain": {"x": [0, 1]},
  "leaves": {"heat": {"control": {"u": "1"}, "success": "x >= 1"},
             "cool": {"control": {"u": "-1"}, "success": "x <= 0"}}}"#;

fn xml(body: &str) -> String {
    format!("<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"M\">\n{body}\n</BehaviorTree>\n</root>")
}

#[test]
fn unknown_leaf_suggests_a_name() {
    let e = first(bt_cpp(
        &xml("<ReactiveFallback><heta/><cool/></ReactiveFallback>"),
        "t.xml",
        LEAVES,
    ));
    assert_eq!(e.kind, ErrorKind::UnknownLeaf);
    assert_eq!(e.line, 3);
    assert_eq!(
        e.message,
        "<heta> matches no leaf of the leaves file (looked for `heta`)"
    );
    assert_eq!(
        e.help.as_deref(),
        Some("did you mean `heat`? known leaves: heat, cool")
    );
}

#[test]
fn duplicate_leaf_refused_or_copied() {
    let x = xml("<ReactiveFallback>\n<heat/>\n<cool/>\n<heat/>\n</ReactiveFallback>");
    let e = first(bt_cpp(&x, "t.xml", LEAVES));
    assert_eq!(e.kind, ErrorKind::DuplicateLeaf);
    assert_eq!(e.line, 6);
    assert!(e.message.contains("first used at line 4"), "{}", e.message);
    let opts = Options {
        copy_duplicate_leaves: true,
        ..Options::default()
    };
    let got = bt_cpp_with(&x, "t.xml", LEAVES, &opts).unwrap();
    assert_eq!(
        tree_of(&got.spec),
        json!({"fallback": ["heat", "cool", "heat_2"]})
    );
    let v: Value = serde_json::from_str(&got.spec).unwrap();
    assert_eq!(v["leaves"]["heat_2"], v["leaves"]["heat"]);
}

#[test]
fn always_success_is_synthesised() {
    let got = bt_cpp_with(
        &xml("<ReactiveFallback><AlwaysFailure/><heat/><AlwaysFailure/><cool/></ReactiveFallback>"),
        "t.xml",
        LEAVES,
        &Options::default(),
    )
    .unwrap();
    assert_eq!(
        tree_of(&got.spec),
        json!({"fallback": ["AlwaysFailure", "heat", "AlwaysFailure_2", "cool"]})
    );
    let v: Value = serde_json::from_str(&got.spec).unwrap();
    assert_eq!(
        v["leaves"]["AlwaysFailure_2"],
        json!({"condition": "false"})
    );
    assert_eq!(got.warnings.len(), 2);
    ctbt::spec::parse_str(&got.spec, "t.json").unwrap();
}

#[test]
fn structural_errors() {
    let e = first(bt_cpp(
        "<root><BehaviorTree ID=\"M\"><heat/>",
        "t.xml",
        LEAVES,
    ));
    assert_eq!(e.kind, ErrorKind::Xml);
    assert_eq!(e.line, 1);
    let e = first(bt_cpp(
        "<root main_tree_to_execute=\"Mian\"><BehaviorTree ID=\"Main\"><heat/></BehaviorTree></root>",
        "t.xml",
        LEAVES,
    ));
    assert_eq!(e.help.as_deref(), Some("did you mean `Main`?"));
    let e = first(bt_cpp(&xml("<Action/>"), "t.xml", LEAVES));
    assert_eq!(e.message, "<Action> has no ID attribute");
    let e = first(bt_cpp(
        &xml("<Inverter><heat/><cool/></Inverter>"),
        "t.xml",
        LEAVES,
    ));
    assert_eq!(e.message, "<Inverter> has 2 child nodes");
    let e = first(bt_cpp(
        &xml("<Control ID=\"MyControl\"><heat/></Control>"),
        "t.xml",
        LEAVES,
    ));
    assert_eq!(e.kind, ErrorKind::Unsupported);
    assert!(e
        .message
        .starts_with("<Control ID=\"MyControl\"> is a control node"));
}

fn round_trip(spec: &str) {
    let xml = export_bt_cpp(spec, "s.json").unwrap();
    assert!(xml.contains("BTCPP_format=\"4\""));
    roxmltree::Document::parse(&xml).unwrap();
    let back = bt_cpp(&xml, "s.xml", spec).unwrap();
    let a: Value = serde_json::from_str(spec).unwrap();
    let b: Value = serde_json::from_str(&back).unwrap();
    assert_eq!(a, b, "{xml}");
    // And once more: export(import(export(spec))) is the same XML.
    assert_eq!(export_bt_cpp(&back, "s.json").unwrap(), xml);
}

#[test]
fn round_trip_import_export_import() {
    let spec = import("v3_explicit.xml").unwrap();
    let xml = export_bt_cpp(&spec, "s.json").unwrap();
    assert!(xml.contains("<Condition ID=\"too_cold\"/>"));
    assert!(xml.contains("<Action ID=\"heat\"/>"));
    assert!(xml.contains("<ForceSuccess>"));
    let again = bt_cpp(&xml, "s.xml", &read("leaves.json")).unwrap();
    let a: Value = serde_json::from_str(&spec).unwrap();
    let b: Value = serde_json::from_str(&again).unwrap();
    assert_eq!(a, b);
    round_trip(&import("v4_compact.xml").unwrap());
}

#[test]
fn round_trip_shipped_specs() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        if !name.ends_with(".json") || name.ends_with(".schema.json") {
            continue;
        }
        let text = std::fs::read_to_string(&p).unwrap();
        if ctbt::spec::parse_str(&text, &name).is_err() {
            continue;
        }
        // Compare trees in ctbt's canonical form: `{"leaf": n}` reads as `n`.
        let xml = export_bt_cpp(&text, &name).unwrap();
        let back = bt_cpp(&xml, &name, &text).unwrap();
        let b: Value = serde_json::from_str(&back).unwrap();
        let a: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(normalise(&a["tree"]), b["tree"], "{name}");
        n += 1;
    }
    assert!(n > 0);
}

/// `{"leaf": n}` → `n` (the two forms mean the same).
fn normalise(v: &Value) -> Value {
    match v {
        Value::Object(m) if m.len() == 1 && m.contains_key("leaf") => m["leaf"].clone(),
        Value::Object(m) => {
            Value::Object(m.iter().map(|(k, v)| (k.clone(), normalise(v))).collect())
        }
        Value::Array(a) => Value::Array(a.iter().map(normalise).collect()),
        v => v.clone(),
    }
}

#[test]
fn cli_import_and_export() {
    let out = Command::cargo_bin("ctbt")
        .unwrap()
        .args(["import", "bt-cpp"])
        .arg(fixture("v4_compact.xml"))
        .arg("--leaves")
        .arg(fixture("leaves.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let spec = String::from_utf8(out.stdout).unwrap();
    ctbt::spec::parse_str(&spec, "out.json").unwrap();

    let out = Command::cargo_bin("ctbt")
        .unwrap()
        .args(["import", "bt-cpp"])
        .arg(fixture("plain_sequence.xml"))
        .arg("--leaves")
        .arg(fixture("leaves.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("plain_sequence.xml:3:5: error: <Fallback> at line 3 keeps memory"),
        "{err}"
    );
    assert!(err.contains("help: use <ReactiveFallback>"), "{err}");

    let out = Command::cargo_bin("ctbt")
        .unwrap()
        .args(["import", "bt-cpp", "--treat-as-reactive"])
        .arg(fixture("plain_sequence.xml"))
        .arg("--leaves")
        .arg(fixture("leaves.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("plain_sequence.xml:4: warning: <Sequence> read as ReactiveSequence"),
        "{err}"
    );

    let dir = tempfile::tempdir().unwrap();
    let spec_path = dir.path().join("s.json");
    std::fs::write(&spec_path, &spec).unwrap();
    let xml_path = dir.path().join("s.xml");
    let out = Command::cargo_bin("ctbt")
        .unwrap()
        .args(["export", "bt-cpp"])
        .arg(&spec_path)
        .arg("-o")
        .arg(&xml_path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let xml = std::fs::read_to_string(&xml_path).unwrap();
    assert!(xml.contains("<ReactiveFallback name=\"root\">"), "{xml}");
}

/// Every distinct leaf-like name of a file, as a trivial action leaf.
fn auto_leaves(xml: &str) -> String {
    let mut names = indexmap::IndexSet::new();
    if let Ok(doc) = roxmltree::Document::parse(&ctbt::import::tolerant_text(xml)) {
        for n in doc.descendants().filter(|n| n.is_element()) {
            names.insert(n.tag_name().name().to_string());
            for a in ["ID", "name"] {
                if let Some(v) = n.attribute(a) {
                    names.insert(v.to_string());
                }
            }
        }
    }
    let leaves: serde_json::Map<String, Value> = names
        .into_iter()
        .map(|n| (n, json!({"success": "true"})))
        .collect();
    json!({"ctbt": 1, "name": "corpus", "state": ["x"], "dynamics": {"x": "0"},
           "domain": {"x": [0, 1]}, "leaves": leaves})
    .to_string()
}

/// What importing every file of a corpus directory gave.
#[derive(Debug, Default, PartialEq)]
struct CorpusCounts {
    files: usize,
    malformed: usize,
    /// Imported as is.
    strict: usize,
    /// Imported with --treat-as-reactive.
    reactive: usize,
    /// With --copy-duplicate-leaves, without and with --treat-as-reactive.
    copies_strict: usize,
    copies_reactive: usize,
    /// Refusals that remain with both options, by kind.
    kinds: std::collections::BTreeMap<String, usize>,
}

/// Imports every file of `dir` four ways (with and without
/// --treat-as-reactive and --copy-duplicate-leaves): never a panic, every
/// accepted result a valid spec, every refusal at a line and (unless the
/// file is not a BT.CPP tree) naming its node. `CTBT_CORPUS_VERBOSE=1`
/// prints one line per file.
fn import_corpus(dir: &Path) -> CorpusCounts {
    let entries = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("corpus directory {}: {e}", dir.display()));
    let mut files: Vec<PathBuf> = entries
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "xml"))
        .collect();
    files.sort();
    let verbose = std::env::var_os("CTBT_CORPUS_VERBOSE").is_some();
    let mut counts = CorpusCounts {
        files: files.len(),
        ..CorpusCounts::default()
    };
    for p in &files {
        let name = p.file_name().unwrap().to_string_lossy().to_string();
        let bytes = std::fs::read(p).unwrap();
        let xml = String::from_utf8_lossy(&bytes).to_string();
        let leaves = auto_leaves(&xml);
        let run = |treat_as_reactive: bool, copy_duplicate_leaves: bool| {
            let opts = Options {
                treat_as_reactive,
                copy_duplicate_leaves,
                leaves_file: None,
            };
            std::panic::catch_unwind(|| bt_cpp_with(&xml, &name, &leaves, &opts))
                .unwrap_or_else(|_| panic!("{name}: import panicked"))
        };
        let check = |r: &Result<ctbt::import::Imported, ImportErrors>| match r {
            Ok(i) => {
                ctbt::spec::parse_str(&i.spec, &name).unwrap_or_else(|e| panic!("{name}: {e}"));
            }
            Err(es) => {
                for e in es.iter() {
                    assert!(e.line >= 1, "{name}: {e}");
                    assert!(e
                        .to_string()
                        .starts_with(&format!("{name}:{}:{}: error: ", e.line, e.column)));
                    // A refusal names the node (its tag) unless the file is not
                    // a BT.CPP tree at all.
                    if !matches!(
                        e.kind,
                        ErrorKind::Xml | ErrorKind::Structure | ErrorKind::Spec
                    ) {
                        assert!(e.message.contains('<'), "{name}: {e}");
                    }
                }
            }
        };
        let a = run(false, false);
        check(&a);
        if matches!(&a, Err(e) if e[0].kind == ErrorKind::Xml) {
            counts.malformed += 1;
            if verbose {
                eprintln!("corpus-file {name} malformed");
            }
            continue;
        }
        let b = run(true, false);
        check(&b);
        let c = run(false, true);
        check(&c);
        let d = run(true, true);
        check(&d);
        counts.strict += a.is_ok() as usize;
        counts.reactive += b.is_ok() as usize;
        counts.copies_strict += c.is_ok() as usize;
        counts.copies_reactive += d.is_ok() as usize;
        let kind = |r: &Result<ctbt::import::Imported, ImportErrors>| match r {
            Ok(_) => "ok".to_string(),
            Err(e) => format!("{:?}", e[0].kind),
        };
        if verbose {
            eprintln!(
                "corpus-file {name} {} {} {} {}",
                kind(&a),
                kind(&b),
                kind(&c),
                kind(&d)
            );
        }
        if d.is_err() {
            *counts.kinds.entry(kind(&d)).or_insert(0) += 1;
        }
    }
    counts
}

/// The shipped subset of the corpus (tests/fixtures/btcpp/corpus/, see its
/// README.md): runs everywhere, CI included, and pins what is accepted.
#[test]
fn corpus_fixtures_import_as_pinned() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/btcpp/corpus");
    let counts = import_corpus(&dir);
    eprintln!("corpus fixtures: {counts:?}");
    assert_eq!(counts.files, FIXTURE_FILES);
    // Pinned so a change in what is accepted is noticed (update with care).
    assert_eq!(counts, fixture_counts());
}

/// The full corpus (595 files, outside the repository): `cargo test --test
/// import -- --ignored` where /work/shared/corpus (or CTBT_CORPUS) exists.
#[test]
#[ignore = "needs the full corpus outside the repository (CTBT_CORPUS or ../shared/corpus/btcpp)"]
fn full_corpus_never_panics_and_every_refusal_has_a_line() {
    let dir = std::env::var_os("CTBT_CORPUS").map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/corpus/btcpp"),
        PathBuf::from,
    );
    let counts = import_corpus(&dir);
    eprintln!("corpus: {counts:?}");
    assert_eq!(counts.files, 595);
    // Only mismatched tags, which tinyxml2 refuses too (before the tolerant
    // reading: 16, with `--` in comments and `<` in attribute values).
    assert_eq!(counts.malformed, 4);
    // Pinned so a change in what is accepted is noticed (update with care).
    // Before the Nav2 and memory-node readings: (16, 124) and (17, 197).
    assert_eq!((counts.strict, counts.reactive), (16, 192));
    assert_eq!((counts.copies_strict, counts.copies_reactive), (17, 309));
}

/// Files in tests/fixtures/btcpp/corpus/ (35 from the corpus, 4 written v4).
const FIXTURE_FILES: usize = 39;

/// What the fixture subset gives today (see its README.md for the files of
/// each outcome).
fn fixture_counts() -> CorpusCounts {
    CorpusCounts {
        files: FIXTURE_FILES,
        malformed: 0,
        strict: 8,
        reactive: 17,
        copies_strict: 9,
        copies_reactive: 22,
        kinds: [
            ("Structure".to_string(), 4),
            ("Unsupported".to_string(), 13),
        ]
        .into_iter()
        .collect(),
    }
}

/// Thousands of warnings would bury the result: the first 100 are printed,
/// then how many more.
#[test]
fn many_warnings_are_counted_not_all_printed() {
    let dir = tempfile::tempdir().unwrap();
    let body = "<Sequence><too_cold/><heat/></Sequence>".repeat(150);
    let xml_path = dir.path().join("wide.xml");
    std::fs::write(
        &xml_path,
        format!(
            r#"<root BTCPP_format="4"><BehaviorTree ID="Main"><Fallback>{body}<cool/></Fallback></BehaviorTree></root>"#
        ),
    )
    .unwrap();
    let out = Command::cargo_bin("ctbt")
        .unwrap()
        .args([
            "import",
            "bt-cpp",
            "--treat-as-reactive",
            "--copy-duplicate-leaves",
        ])
        .arg(&xml_path)
        .arg("--leaves")
        .arg(fixture("leaves.json"))
        .args(["-o"])
        .arg(dir.path().join("wide.json"))
        .output()
        .unwrap();
    let err = String::from_utf8(out.stderr).unwrap();
    assert_eq!(out.status.code(), Some(0), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 101, "{err}");
    assert!(lines[..100].iter().all(|l| l.contains("warning:")), "{err}");
    // 449 in all: the fallback, 150 sequences, and 2 × 149 copied leaves.
    assert_eq!(
        lines[100], "warning: 349 more warnings like these, not printed",
        "{err}"
    );
}
