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
    // Composites show their kind, or the name the spec gave them.
    assert!(dot.contains(
        r##""0" [label="0: → sequence", shape=box, style="filled", fillcolor="#cfe2ff"]"##
    ));
    assert!(dot.contains(
        r##""2" [label="2: ? turn_on_a_lamp", shape=box, style="filled", fillcolor="#ffe5b4"]"##
    ));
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
    // The cycle is picked out instead of a chain.
    assert_eq!(dot.matches("color=\"#d95f02\"").count(), 2, "{dot}");
    let json = stdout(
        &["graph", "--what", "prepares", "--format", "json"],
        "thermostat.json",
    );
    let g: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(g["longest_chain"], serde_json::json!([]));
    assert!(g["note"].as_str().unwrap().contains("cyclic"));
    // A closed cycle through both leaves (whichever it starts at).
    let cycle: Vec<&str> = g["cycle"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(cycle.len(), 3, "{cycle:?}");
    assert_eq!(cycle[0], cycle[2]);
    let mut members = cycle[..2].to_vec();
    members.sort_unstable();
    assert_eq!(members, ["cool", "heat"]);
}

#[test]
fn tree_json_has_no_chain_field() {
    let json = stdout(&["graph", "--format", "json"], "kitchen.json");
    let g: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(g.get("longest_chain").is_none());
    assert_eq!(g["nodes"][2]["label"], "2: ? turn_on_a_lamp");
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

fn svg_of(what: &str, spec_name: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("g.svg");
    common::ctbt()
        .args(["graph", "--what", what, "-o"])
        .arg(&out)
        .arg(common::spec(spec_name))
        .assert()
        .code(0);
    std::fs::read_to_string(&out).unwrap()
}

fn with_class<'a>(doc: &'a roxmltree::Document, class: &str) -> Vec<roxmltree::Node<'a, 'a>> {
    doc.descendants()
        .filter(|n| n.attribute("class") == Some(class))
        .collect()
}

fn row_of(doc: &roxmltree::Document, id: &str) -> usize {
    with_class(doc, "node")
        .iter()
        .find(|n| n.attribute("data-id") == Some(id))
        .and_then(|n| n.attribute("data-row"))
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn a_cyclic_prepares_graph_groups_its_component_and_keeps_the_note() {
    let text = svg_of("prepares", "thermostat.json");
    let doc = roxmltree::Document::parse(&text).unwrap();
    // One component, both leaves in it, side by side in one row.
    let scc = with_class(&doc, "scc");
    assert_eq!(scc.len(), 1);
    assert_eq!(scc[0].attribute("data-members"), Some("heat cool"));
    assert_eq!(row_of(&doc, "heat"), row_of(&doc, "cool"));
    // Both edges lie on the cycle and are highlighted.
    let edges = with_class(&doc, "edge");
    assert_eq!(edges.len(), 2);
    assert!(edges
        .iter()
        .all(|e| e.attribute("data-cycle") == Some("true")));
    // The two edges of the 2-cycle take different paths.
    assert_ne!(edges[0].attribute("d"), edges[1].attribute("d"));
    // Edges are drawn after (above) every box.
    let order: Vec<&str> = doc
        .descendants()
        .filter_map(|n| n.attribute("class"))
        .filter(|c| *c == "node" || *c == "edge")
        .collect();
    let last_node = order.iter().rposition(|c| *c == "node").unwrap();
    let first_edge = order.iter().position(|c| *c == "edge").unwrap();
    assert!(last_node < first_edge, "{order:?}");
    let note = with_class(&doc, "note")[0].text().unwrap();
    assert!(note.contains("cyclic"), "{note}");
}

#[test]
fn an_acyclic_prepares_graph_is_layered_along_its_chain() {
    let text = svg_of("prepares", "kitchen.json");
    let doc = roxmltree::Document::parse(&text).unwrap();
    assert_eq!(with_class(&doc, "node").len(), 3);
    assert_eq!(with_class(&doc, "edge").len(), 3);
    assert!(text.contains("τ = 9.000 (proved)"));
    assert!(with_class(&doc, "scc").is_empty());
    let rows: Vec<usize> = ["go_to_kitchen", "lamp_a", "lamp_b"]
        .iter()
        .map(|id| row_of(&doc, id))
        .collect();
    assert!(rows[0] < rows[1] && rows[1] < rows[2], "{rows:?}");
    let chain = with_class(&doc, "edge")
        .iter()
        .filter(|e| e.attribute("data-chain") == Some("true"))
        .count();
    assert_eq!(chain, 2);
    let note = with_class(&doc, "note")[0].text().unwrap();
    assert_eq!(note, "longest chain: go_to_kitchen → lamp_a → lamp_b");
}

#[test]
fn the_tree_svg_is_layered_by_depth_with_composite_names() {
    let text = svg_of("tree", "kitchen.json");
    let doc = roxmltree::Document::parse(&text).unwrap();
    assert_eq!(row_of(&doc, "0"), 0);
    assert_eq!(row_of(&doc, "2"), 1);
    assert_eq!(row_of(&doc, "4"), 2);
    assert!(text.contains("2: ? turn_on_a_lamp"));
    assert!(!text.contains(">0: →<"));
}

#[test]
fn a_png_name_gets_a_png_picture() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tree.png");
    common::ctbt()
        .args(["graph", "-o"])
        .arg(&out)
        .arg(common::spec("kitchen.json"))
        .assert()
        .code(0);
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not DOT in a .png");
    let png = resvg::tiny_skia::Pixmap::decode_png(&bytes).expect("the PNG decodes");
    // Twice the SVG's size.
    let svg = svg_of("tree", "kitchen.json");
    let doc = roxmltree::Document::parse(&svg).unwrap();
    let size = |a: &str| {
        doc.root_element()
            .attribute(a)
            .unwrap()
            .parse::<u32>()
            .unwrap()
    };
    assert_eq!(
        (png.width(), png.height()),
        (2 * size("width"), 2 * size("height"))
    );
    assert!(png
        .pixels()
        .iter()
        .any(|p| p.red() != 255 || p.green() != 255));
}
