//! `ctbt graph` pictures (DOT snapshot, longest chain) and coloured
//! `ctbt check` text.

mod common;

use common::*;

fn stdout(args: &[&str], spec_name: &str) -> String {
    let out = ctbt()
        .args(args)
        .arg(spec(spec_name))
        .env_remove("NO_COLOR")
        .output()
        .unwrap();
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn kitchen_tree_dot_snapshot() {
    let dot = stdout(&["graph"], "kitchen.json");
    insta::assert_snapshot!("kitchen_tree_dot", dot);
}

#[test]
fn kitchen_tree_dot_styles_nodes_by_kind_with_preorder_ids() {
    let dot = stdout(&["graph"], "kitchen.json");
    assert!(dot.contains(r##""0" [label="0: →", shape=box, style="filled", fillcolor="#cfe2ff"]"##));
    assert!(dot.contains(r##""2" [label="2: ?", shape=box, style="filled", fillcolor="#ffe5b4"]"##));
    assert!(dot.contains(r##""3" [label="3: lamp_a", shape=box, style="rounded,filled""##));
}

#[test]
fn kitchen_longest_chain_in_dot_and_json() {
    let dot = stdout(&["graph", "--what", "prepares"], "kitchen.json");
    let red = "[color=\"red\", penwidth=2.5, style=bold];";
    assert!(
        dot.contains(&format!("\"go_to_kitchen\" -> \"lamp_a\" {red}")),
        "{dot}"
    );
    assert!(
        dot.contains(&format!("\"lamp_a\" -> \"lamp_b\" {red}")),
        "{dot}"
    );
    // The edge that skips lamp_a is not on the chain.
    assert!(dot.contains("\"go_to_kitchen\" -> \"lamp_b\";\n"), "{dot}");
    assert!(dot.contains("longest chain: go_to_kitchen → lamp_a → lamp_b"));
    for leaf in ["go_to_kitchen", "lamp_a", "lamp_b"] {
        let line = dot
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("\"{leaf}\" [")))
            .unwrap();
        assert!(
            line.contains("color=\"red\"") && line.contains("bold"),
            "{line}"
        );
        assert!(line.contains("τ = "), "{line}");
    }
    let json = stdout(
        &["graph", "--what", "prepares", "--format", "json"],
        "kitchen.json",
    );
    let g: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(
        g["longest_chain"],
        serde_json::json!(["go_to_kitchen", "lamp_a", "lamp_b"])
    );
    assert!(g.get("note").is_none());
}

#[test]
fn cyclic_prepares_graph_gets_a_note_and_no_chain() {
    let dot = stdout(&["graph", "--what", "prepares"], "thermostat.json");
    assert!(dot.contains("the prepares graph is cyclic"), "{dot}");
    assert!(!dot.contains("color=\"red\""), "{dot}");
    let json = stdout(
        &["graph", "--what", "prepares", "--format", "json"],
        "thermostat.json",
    );
    let g: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(g["longest_chain"], serde_json::json!([]));
    assert!(g["note"].as_str().unwrap().contains("cyclic"));
}

#[test]
fn tree_json_has_no_chain_field() {
    let json = stdout(&["graph", "--format", "json"], "kitchen.json");
    let g: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(g.get("longest_chain").is_none());
    assert_eq!(g["nodes"][2]["label"], "2: ?");
}

#[test]
fn check_colours_only_when_asked_or_on_a_terminal() {
    let esc = '\x1b';
    let always = stdout(&["check", "--color", "always"], "kitchen.json");
    assert!(always.contains("\x1b[32mok     \x1b[0m"), "{always}");
    assert!(always.contains("\x1b[32mproved\x1b[0m"), "{always}");
    let refuted = stdout(&["check", "--color", "always"], "thermostat.json");
    assert!(refuted.contains("\x1b[1;31mREFUTED\x1b[0m"), "{refuted}");
    // A pipe (the test harness captures stdout) with the default `auto`.
    let piped = stdout(&["check"], "kitchen.json");
    assert!(!piped.contains(esc), "{piped}");
    assert!(piped.contains("verdict: proved"));
    let never = stdout(&["check", "--color", "never"], "kitchen.json");
    assert!(!never.contains(esc));
    let out = ctbt()
        .args(["check", "--color", "auto"])
        .arg(spec("kitchen.json"))
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    assert!(!String::from_utf8(out.stdout).unwrap().contains(esc));
    // JSON is never coloured.
    let json = stdout(
        &["check", "--color", "always", "--format", "json"],
        "kitchen.json",
    );
    assert!(!json.contains(esc));
    ctbt()
        .args(["check", "--color", "sometimes"])
        .arg(spec("kitchen.json"))
        .assert()
        .code(2);
}

#[test]
fn prepares_graph_draws_as_svg() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("g.svg");
    common::ctbt()
        .args(["graph", "--what", "prepares", "-o"])
        .arg(&out)
        .arg(common::spec("kitchen.json"))
        .assert()
        .code(0);
    let text = std::fs::read_to_string(&out).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let class = |c: &str| {
        doc.descendants()
            .filter(|n| n.attribute("class") == Some(c))
            .count()
    };
    assert_eq!(class("node"), 3);
    assert_eq!(class("edge"), 3);
    assert!(text.contains("τ = 9.000 (proved)"));
}
