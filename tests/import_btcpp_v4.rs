//! `import bt-cpp`: every problem in one run, `--scaffold`, v4
//! preconditions (checked by executing the translated tree against
//! BehaviorTree.CPP's semantics), tinyxml2-tolerant XML and Nav2's nodes.

use assert_cmd::Command;
use ctbt::eval::{Point, PointEvaluator};
use ctbt::import::{bt_cpp_with, scaffold, ErrorKind, Limits, Options, PLACEHOLDER};
use ctbt::Status;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/btcpp")
        .join(name)
}

fn read(name: &str) -> String {
    std::fs::read_to_string(fixture(name)).unwrap()
}

fn reactive() -> Options {
    Options {
        treat_as_reactive: true,
        ..Options::default()
    }
}

// ---------------------------------------------------------------- problems

#[test]
fn every_problem_of_a_file_is_listed_with_line_and_column() {
    let e = bt_cpp_with(
        &read("many_problems.xml"),
        "many_problems.xml",
        &read("precondition_leaves.json"),
        &Options::default(),
    )
    .unwrap_err();
    let got: Vec<(ErrorKind, u32, u32)> = e.iter().map(|e| (e.kind, e.line, e.column)).collect();
    assert_eq!(
        got,
        [
            (ErrorKind::Memory, 4, 5),
            (ErrorKind::UnknownLeaf, 5, 7),
            (ErrorKind::Unsupported, 6, 7),
            (ErrorKind::UnknownLeaf, 7, 9),
            (ErrorKind::Unsupported, 9, 5),
            (ErrorKind::Unsupported, 10, 5),
        ],
        "{e}"
    );
    assert!(e.to_string().ends_with("6 problems\n"), "{e}");
    // The unknown leaves are reported even though the tree is refused.
    assert!(e[1].message.contains("`mystery`"), "{}", e[1]);
}

#[test]
fn structural_problems_are_reported_without_a_leaves_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::cargo_bin("ctbt")
        .unwrap()
        .args(["import", "bt-cpp"])
        .arg(fixture("many_problems.xml"))
        .arg("--leaves")
        .arg(dir.path().join("missing.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(
        err.contains("many_problems.xml:4:5: error: <Sequence>"),
        "{err}"
    );
    assert!(
        err.contains("many_problems.xml:9:5: error: <Parallel>"),
        "{err}"
    );
    // No unknown-leaf complaints: there is no leaves file to miss them in.
    assert!(!err.contains("matches no leaf"), "{err}");
    assert!(err.contains("cannot read the file"), "{err}");
    assert!(err.contains("--scaffold"), "{err}");
}

// ---------------------------------------------------------------- scaffold

/// Replaces every placeholder of a scaffold with a provable design: heat
/// up to 10, then drive towards 30.
fn fill(scaffold: &str) -> String {
    let mut v: Value = serde_json::from_str(scaffold).unwrap();
    let leaves = v["leaves"].as_object_mut().unwrap();
    for (name, leaf) in leaves.iter_mut() {
        *leaf = match name.as_str() {
            "too_cold" => serde_json::json!({"condition": "x <= T"}),
            "heat" => serde_json::json!({"control": {"u": "1"}, "success": "x >= T",
                "exit_time": {"progress": {"V": "T - x", "rate": 1}}}),
            "cool" => serde_json::json!({"control": {"u": "30 - x"}, "success": "x >= 29",
                "exit_time": {"assume": 30}}),
            other => panic!("unexpected leaf {other}"),
        };
    }
    v["state"] = serde_json::json!(["x"]);
    v["input"] = serde_json::json!(["u"]);
    v["params"] = serde_json::json!({"T": 10});
    v["dynamics"] = serde_json::json!({"x": "u"});
    v["domain"] = serde_json::json!({"x": [0, 40]});
    serde_json::to_string_pretty(&v).unwrap()
}

#[test]
fn scaffold_round_trip_imports_and_checks() {
    let xml = read("v4_compact.xml");
    let s = scaffold(
        &xml,
        "v4_compact.xml",
        &Options::default(),
        Limits::default(),
    )
    .unwrap();
    assert_eq!(s.leaves, 3);
    let v: Value = serde_json::from_str(&s.text).unwrap();
    let names: Vec<&String> = v["leaves"].as_object().unwrap().keys().collect();
    assert_eq!(names, ["too_cold", "heat", "cool"]);
    // The placeholder names the node, its position and is refused as is.
    let cool = v["leaves"]["cool"]["success"].as_str().unwrap();
    assert!(cool.starts_with(PLACEHOLDER), "{cool}");
    assert!(cool.contains("<cool> at v4_compact.xml:12:7"), "{cool}");
    let e = bt_cpp_with(&xml, "v4_compact.xml", &s.text, &Options::default()).unwrap_err();
    assert_eq!(e.len(), 4, "{e}");
    assert!(e.iter().all(|e| e.kind == ErrorKind::Spec), "{e}");
    assert!(
        e.to_string()
            .contains("leaf `heat`: `success` is still the scaffold's placeholder"),
        "{e}"
    );

    // Filled in, the CLI imports it and `check` proves it.
    let dir = tempfile::tempdir().unwrap();
    let leaves = dir.path().join("leaves.json");
    let out = Command::cargo_bin("ctbt")
        .unwrap()
        .args(["import", "bt-cpp"])
        .arg(fixture("v4_compact.xml"))
        .arg("--scaffold")
        .arg(&leaves)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(&leaves).unwrap(),
        s.text.replace(
            "v4_compact.xml",
            &fixture("v4_compact.xml").display().to_string()
        )
    );
    // A second scaffold refuses to overwrite what was filled in.
    std::fs::write(&leaves, fill(&s.text)).unwrap();
    let again = Command::cargo_bin("ctbt")
        .unwrap()
        .args(["import", "bt-cpp"])
        .arg(fixture("v4_compact.xml"))
        .arg("--scaffold")
        .arg(&leaves)
        .output()
        .unwrap();
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    let spec = dir.path().join("spec.json");
    let out = Command::cargo_bin("ctbt")
        .unwrap()
        .args(["import", "bt-cpp"])
        .arg(fixture("v4_compact.xml"))
        .arg("--leaves")
        .arg(&leaves)
        .arg("-o")
        .arg(&spec)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = Command::cargo_bin("ctbt")
        .unwrap()
        .args(["check"])
        .arg(&spec)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
}

#[test]
fn scaffold_proposes_the_states_scripts_read() {
    let s = scaffold(
        &read("preconditions.xml"),
        "preconditions.xml",
        &reactive(),
        Limits::default(),
    )
    .unwrap();
    let v: Value = serde_json::from_str(&s.text).unwrap();
    assert_eq!(v["state"], serde_json::json!(["y", "x"]));
    assert!(v["dynamics"]["x"]
        .as_str()
        .unwrap()
        .starts_with(PLACEHOLDER));
}

// ----------------------------------------------------------- preconditions

/// BT.CPP's statuses, SKIPPED included.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Bt {
    S,
    F,
    R,
    Skipped,
}

/// `name op number` (the fixture's scripts), at state (x, y).
fn script(s: &str, x: f64, y: f64) -> bool {
    let t: Vec<&str> = s.split_whitespace().collect();
    let v = match t[0] {
        "x" => x,
        "y" => y,
        other => panic!("script name {other}"),
    };
    let c: f64 = t[2].parse().unwrap();
    match t[1] {
        "<" => v < c,
        ">" => v > c,
        "<=" => v <= c,
        ">=" => v >= c,
        op => panic!("op {op}"),
    }
}

/// The leaves of precondition_leaves.json, as BT.CPP nodes would return.
fn leaf(name: &str, x: f64, y: f64) -> Bt {
    let b = |c: bool| if c { Bt::S } else { Bt::F };
    match name {
        "c1" => b(x >= 5.0),
        "c2" => b(y >= 5.0),
        "act" | "act2" => {
            if x >= 8.0 {
                Bt::S
            } else if y >= 9.0 {
                Bt::F
            } else {
                Bt::R
            }
        }
        other => panic!("leaf {other}"),
    }
}

/// One tick from idle under BT.CPP v4's semantics (tree_node.cpp
/// checkPreConditions; reactive_sequence.cpp / reactive_fallback.cpp;
/// inverter_node.cpp).
fn tick(n: roxmltree::Node, x: f64, y: f64) -> Bt {
    let holds = |a: &str| n.attribute(a).map(|s| script(s, x, y));
    if holds("_failureIf") == Some(true) {
        return Bt::F;
    }
    if holds("_successIf") == Some(true) {
        return Bt::S;
    }
    if holds("_skipIf") == Some(true) || holds("_while") == Some(false) {
        return Bt::Skipped;
    }
    let kids: Vec<_> = n.children().filter(|c| c.is_element()).collect();
    let composite = |stop: Bt, pass: Bt| {
        let mut all_skipped = true;
        for c in &kids {
            match tick(*c, x, y) {
                Bt::Skipped => {}
                s if s == stop || s == Bt::R => return s,
                _ => all_skipped = false,
            }
        }
        if all_skipped {
            Bt::Skipped
        } else {
            pass
        }
    };
    match n.tag_name().name() {
        "ReactiveSequence" => composite(Bt::F, Bt::S),
        "ReactiveFallback" => composite(Bt::S, Bt::F),
        "Inverter" => match tick(kids[0], x, y) {
            Bt::S => Bt::F,
            Bt::F => Bt::S,
            s => s,
        },
        name => leaf(name, x, y),
    }
}

fn ctbt_status(s: Status) -> Bt {
    match s {
        Status::Success => Bt::S,
        Status::Failure => Bt::F,
        Status::Running => Bt::R,
    }
}

/// Imports each `<BehaviorTree>` of the fixture and compares its root
/// status, executed by `Tree::statuses` (Definitions 3–4), with BT.CPP's at
/// every state of a grid; returns the trees compared.
fn compare_with_btcpp(opts: &Options) -> usize {
    let xml = read("preconditions.xml");
    let text = ctbt::import::tolerant_text(&xml);
    let doc = roxmltree::Document::parse(&text).unwrap();
    let leaves = read("precondition_leaves.json");
    let mut compared = 0;
    for tree in doc
        .root_element()
        .children()
        .filter(|c| c.has_tag_name("BehaviorTree"))
    {
        let id = tree.attribute("ID").unwrap();
        let one = xml.replacen(
            "<root BTCPP_format=\"4\">",
            &format!("<root BTCPP_format=\"4\" main_tree_to_execute=\"{id}\">"),
            1,
        );
        let got = bt_cpp_with(&one, "preconditions.xml", &leaves, opts)
            .unwrap_or_else(|e| panic!("{id}: {e}"));
        let model = ctbt::spec::parse_str(&got.spec, id).unwrap();
        let design = ctbt::Design::new(model);
        let mut eval = PointEvaluator::new(&design);
        let mut point = Point::new(&design);
        let mut statuses = vec![Status::Running; design.tree.len()];
        let root = tree.children().find(|c| c.is_element()).unwrap();
        for i in 0..=20 {
            for j in 0..=20 {
                let (x, y) = (i as f64 * 0.5, j as f64 * 0.5);
                eval.evaluate_statuses(&[x, y], &mut point);
                design.tree.statuses(&point.leaf_status, &mut statuses);
                let want = tick(root, x, y);
                assert_ne!(want, Bt::Skipped, "{id}: a skipped root");
                assert_eq!(
                    ctbt_status(statuses[0]),
                    want,
                    "{id} at x={x}, y={y}\n{}",
                    got.spec
                );
            }
        }
        compared += 1;
    }
    compared
}

#[test]
fn preconditions_translate_to_the_tree_btcpp_executes() {
    assert_eq!(compare_with_btcpp(&reactive()), 6);
}

#[test]
fn preconditions_on_a_running_node_need_the_flag() {
    let e = bt_cpp_with(
        &read("preconditions.xml"),
        "preconditions.xml",
        &read("precondition_leaves.json"),
        &Options::default(),
    );
    // Main (the first tree) puts _failureIf on an action: refused.
    let e = e.unwrap_err();
    assert_eq!(e[0].kind, ErrorKind::Memory, "{e}");
    assert!(
        e[0].message
            .contains("checks `_failureIf` only when the node starts"),
        "{e}"
    );
    assert!(e[0]
        .help
        .as_deref()
        .unwrap()
        .contains("--treat-as-reactive"));
}

fn leaves_with(
    xml_body: &str,
    opts: &Options,
) -> Result<ctbt::import::Imported, ctbt::import::ImportErrors> {
    let xml = format!(
        "<root BTCPP_format=\"4\">\n<BehaviorTree ID=\"M\">\n{xml_body}\n</BehaviorTree>\n</root>"
    );
    bt_cpp_with(&xml, "t.xml", &read("precondition_leaves.json"), opts)
}

#[test]
fn scripts_that_are_not_expressions_are_refused_at_their_node() {
    let e = leaves_with(
        "<ReactiveSequence>\n<c1 _skipIf=\"mode == 'dock'\"/>\n<c2 _while=\"x > 1; y > 2\"/>\n<act _successIf=\"nosuch > 1\"/>\n</ReactiveSequence>",
        &reactive(),
    )
    .unwrap_err();
    assert_eq!(e.len(), 2, "{e}");
    assert_eq!((e[0].line, e[0].column), (4, 1));
    assert!(
        e[0].message
            .contains("is not an expression over the state: it uses a string literal"),
        "{e}"
    );
    assert!(e[1].message.contains("it has several statements"), "{e}");
    // A name the design does not declare: refused at the node, by the spec
    // validator's message.
    let e = leaves_with(
        "<ReactiveSequence>\n<c1/>\n<act _successIf=\"nosuch > 1\"/>\n</ReactiveSequence>",
        &reactive(),
    )
    .unwrap_err();
    assert_eq!((e[0].file.as_str(), e[0].line), ("t.xml", 5), "{e}");
    assert!(
        e[0].message.contains("_successIf=\"nosuch > 1\" of <act>"),
        "{e}"
    );
    assert!(e[0].message.contains("nosuch"), "{e}");
}

#[test]
fn a_skippable_root_is_refused() {
    let e = leaves_with("<c1 _skipIf=\"x > 1\"/>", &Options::default()).unwrap_err();
    assert!(e[0].message.contains("the root node can be skipped"), "{e}");
}

#[test]
fn postconditions_are_dropped_with_a_warning_or_refused() {
    let got = leaves_with(
        "<ReactiveSequence>\n<c1 _onSuccess=\"visited := true\"/>\n<act/>\n</ReactiveSequence>",
        &Options::default(),
    )
    .unwrap();
    assert!(
        got.warnings.iter().any(|w| w
            .message
            .contains("_onSuccess=\"visited := true\" of <c1> dropped")),
        "{:?}",
        got.warnings
    );
    // Assigning what a script reads, or a state: refused.
    let e = leaves_with(
        "<ReactiveSequence>\n<c1 _onSuccess=\"flag := 1\"/>\n<c2 _while=\"flag > 0\"/>\n<act _post=\"x := 3\"/>\n</ReactiveSequence>",
        &reactive(),
    )
    .unwrap_err();
    assert!(
        e[0].message.contains("assigns `flag`, read by a script"),
        "{e}"
    );
    assert!(
        e.iter()
            .any(|e| e.message.contains("assigns `x`, a name of the design")),
        "{e}"
    );
}

// ------------------------------------------------------------ tolerant XML

#[test]
fn comments_with_dashes_and_raw_less_than_are_read_as_tinyxml2_does() {
    let got = bt_cpp_with(
        &read("tolerant.xml"),
        "tolerant.xml",
        &read("precondition_leaves.json"),
        &Options::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let v: Value = serde_json::from_str(&got.spec).unwrap();
    assert_eq!(v["tree"]["sequence"][0]["fallback"][0], "c1_skipped");
    assert_eq!(v["leaves"]["c1_skipped"]["condition"], "(y < 2)");
    let w: Vec<String> = got.warnings.iter().map(|w| w.to_string()).collect();
    assert!(
        w.iter()
            .any(|w| w.starts_with("tolerant.xml:2: warning: a comment contains `--`")),
        "{w:?}"
    );
    assert!(w.iter().any(|w| w.contains("a raw `<`")), "{w:?}");
    // Mismatched tags stay refused, at the original line.
    let bad = read("tolerant.xml").replace("</ReactiveSequence>", "</ReactiveFallback>");
    let e = bt_cpp_with(
        &bad,
        "bad.xml",
        &read("precondition_leaves.json"),
        &Options::default(),
    )
    .unwrap_err();
    assert_eq!(e[0].kind, ErrorKind::Xml);
    assert_eq!(e[0].line, 8, "{e}");
}

// -------------------------------------------------------------------- Nav2

#[test]
fn nav2_nodes_are_refused_with_the_way_forward() {
    let e = bt_cpp_with(
        &read("nav2.xml"),
        "nav2.xml",
        &read("nav2_leaves.json"),
        &Options::default(),
    )
    .unwrap_err();
    let names: Vec<String> = e
        .iter()
        .map(|e| e.message.split(' ').next().unwrap().to_string())
        .collect();
    assert_eq!(
        names,
        [
            "<RecoveryNode>",
            "<PipelineSequence>",
            "<RateController>",
            "<RoundRobin>"
        ],
        "{e}"
    );
    for p in e.iter() {
        assert_eq!(p.kind, ErrorKind::Memory);
        let help = p.help.as_deref().unwrap();
        assert!(
            help.starts_with("pass --treat-as-reactive to read it as"),
            "{help}"
        );
        assert!(help.contains("what is lost:"), "{help}");
    }
}

#[test]
fn nav2_nodes_under_treat_as_reactive() {
    let got = bt_cpp_with(
        &read("nav2.xml"),
        "nav2.xml",
        &read("nav2_leaves.json"),
        &reactive(),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let v: Value = serde_json::from_str(&got.spec).unwrap();
    assert_eq!(
        v["tree"],
        serde_json::json!({"fallback": [
            {"sequence": ["compute_path", "follow_path"], "name": "NavigateWithReplanning"},
            {"force_failure": {"fallback": ["clear_costmap", "spin"], "name": "Recoveries"}}
        ], "name": "NavigateRecovery"})
    );
    assert_eq!(got.warnings.len(), 4, "{:?}", got.warnings);
    assert!(got
        .warnings
        .iter()
        .any(|w| w.message.contains("lost: the retry bound")));
    ctbt::spec::parse_str(&got.spec, "nav2.json").unwrap();
}
