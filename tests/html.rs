//! `ctbt check --format html`: one self-contained page, checked strictly
//! here: well-formed (it parses as XML), the verdict and every check row of
//! the JSON report, witnesses, inline SVGs, no external URLs. How it renders
//! and whether its filter works in a real browser: tests/html_browser.rs.

mod common;
use common::*;

struct Page {
    html: String,
    json: serde_json::Value,
}

/// The HTML page and the JSON report of the same run.
fn check_both(spec_name: &str, code: i32) -> Page {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report.html");
    ctbt()
        .args(["check", "--format", "html", "-o"])
        .arg(&out)
        .arg(spec(spec_name))
        .assert()
        .code(code);
    let json = ctbt()
        .args(["check", "--format", "json"])
        .arg(spec(spec_name))
        .output()
        .unwrap();
    Page {
        html: std::fs::read_to_string(&out).unwrap(),
        json: serde_json::from_slice(&json.stdout).unwrap(),
    }
}

/// The page as XML (with its `<!DOCTYPE html>`): it must be well-formed.
fn parse(html: &str) -> roxmltree::Document<'_> {
    let options = roxmltree::ParsingOptions {
        allow_dtd: true,
        ..Default::default()
    };
    roxmltree::Document::parse_with_options(html, options).expect("the page is well-formed")
}

fn with_class<'a>(doc: &'a roxmltree::Document, class: &str) -> Vec<roxmltree::Node<'a, 'a>> {
    doc.descendants()
        .filter(|n| {
            n.attribute("class")
                .is_some_and(|c| c.split(' ').any(|w| w == class))
        })
        .collect()
}

fn text_of(n: &roxmltree::Node) -> String {
    n.descendants()
        .filter(|d| d.is_text())
        .filter_map(|d| d.text())
        .collect()
}

/// Nothing is loaded from elsewhere: no src/href/url() to another host, no
/// stylesheet links, no imports (namespace names are not fetched).
fn assert_self_contained(html: &str, doc: &roxmltree::Document) {
    for n in doc.descendants().filter(|n| n.is_element()) {
        assert!(n.attribute("src").is_none(), "{:?}", n.tag_name());
        if let Some(href) = n.attribute("href") {
            assert!(href.starts_with('#'), "external link {href}");
        }
        assert!(!n.has_tag_name("link") && !n.has_tag_name("iframe"));
    }
    let without_namespaces = html
        .replace("xmlns=\"http://www.w3.org/1999/xhtml\"", "")
        .replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    for needle in ["http://", "https://", "@import", "url(http", "//cdn"] {
        assert!(!without_namespaces.contains(needle), "{needle}");
    }
}

#[test]
fn a_refuted_design_gets_a_page_with_verdict_checks_witnesses_and_pictures() {
    let page = check_both("pendulum-published.json", 1);
    let doc = parse(&page.html);
    assert_eq!(doc.root_element().tag_name().name(), "html");
    assert_self_contained(&page.html, &doc);

    // The verdict, as the JSON report has it.
    let verdict = &with_class(&doc, "verdict")[0];
    assert_eq!(verdict.attribute("data-verdict"), Some("refuted"));
    assert_eq!(page.json["verdict"], "refuted");

    // Every check, in order, with its verdict; witnesses on refuted ones.
    let rows = with_class(&doc, "check");
    let checks = page.json["checks"].as_array().unwrap();
    assert_eq!(rows.len(), checks.len());
    for (row, c) in rows.iter().zip(checks) {
        let cells: Vec<_> = row.children().filter(|n| n.has_tag_name("td")).collect();
        assert_eq!(text_of(&cells[0]), c["check"].as_str().unwrap());
        assert_eq!(row.attribute("data-verdict"), c["verdict"].as_str());
        let witness = with_class(&doc, "witness")
            .into_iter()
            .find(|w| w.ancestors().any(|a| a == *row));
        match c.get("witness") {
            Some(w) => {
                let shown = text_of(&witness.expect("a witness is shown"));
                // "witness: theta = -3.14…, omega = 0": the same numbers.
                let pairs: Vec<(String, f64)> = shown
                    .trim_start_matches("witness: ")
                    .split(", ")
                    .map(|p| {
                        let (n, v) = p.split_once(" = ").unwrap();
                        (n.to_string(), v.parse().unwrap())
                    })
                    .collect();
                let expected: Vec<(String, f64)> = w
                    .as_object()
                    .unwrap()
                    .iter()
                    .map(|(n, v)| (n.clone(), v.as_f64().unwrap()))
                    .collect();
                assert_eq!(pairs, expected);
            }
            None => assert!(witness.is_none()),
        }
    }

    // A filter box per verdict present, and the script that uses them.
    let mut present: Vec<&str> = checks
        .iter()
        .map(|c| c["verdict"].as_str().unwrap())
        .collect();
    present.sort_unstable();
    present.dedup();
    let mut boxes: Vec<&str> = doc
        .descendants()
        .filter_map(|n| n.attribute("data-filter"))
        .collect();
    boxes.sort_unstable();
    assert_eq!(boxes, present);
    let script = doc
        .descendants()
        .find(|n| n.has_tag_name("script"))
        .unwrap();
    assert!(text_of(&script).contains("data-filter"));

    // The prepares graph and the portrait, inline.
    for class in ["prepares", "portrait"] {
        let figure = &with_class(&doc, class)[0];
        let svg = figure.children().find(|n| n.has_tag_name("svg")).unwrap();
        assert!(svg.descendants().count() > 10, "{class} is drawn");
    }
    let portrait = &with_class(&doc, "portrait")[0];
    assert!(!with_class(&doc, "region").is_empty());
    // Ids are made unique per picture.
    let clip = portrait
        .descendants()
        .find(|n| n.has_tag_name("clipPath"))
        .unwrap();
    assert_eq!(clip.attribute("id"), Some("s0-portrait-plot-area"));
}

#[test]
fn a_one_state_design_has_a_graph_but_no_portrait() {
    let page = check_both("thermostat.json", 1);
    let doc = parse(&page.html);
    assert_self_contained(&page.html, &doc);
    let verdict = &with_class(&doc, "verdict")[0];
    assert_eq!(
        verdict.attribute("data-verdict"),
        page.json["verdict"].as_str()
    );
    assert_eq!(with_class(&doc, "prepares").len(), 1);
    assert!(with_class(&doc, "portrait").is_empty());
    assert!(with_class(&doc, "scc").len() == 1, "the cycle is grouped");
}

#[test]
fn several_specs_share_one_page_with_a_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("all.html");
    ctbt()
        .args(["check", "--format", "html", "-o"])
        .arg(&out)
        .arg(spec("thermostat.json"))
        .arg(spec("pendulum-published.json"))
        .assert()
        .code(1);
    let html = std::fs::read_to_string(&out).unwrap();
    let doc = parse(&html);
    assert_eq!(with_class(&doc, "spec").len(), 2);
    let summary = &with_class(&doc, "summary")[0];
    let names: Vec<String> = summary
        .descendants()
        .filter(|n| n.has_tag_name("a"))
        .map(|a| text_of(&a))
        .collect();
    assert_eq!(names, ["thermostat", "pendulum-published"]);
}

#[test]
fn html_is_for_check_only() {
    ctbt()
        .args(["graph", "--format", "html"])
        .arg(spec("thermostat.json"))
        .assert()
        .code(2)
        .stderr(predicates::str::contains(
            "--format html is for `ctbt check`",
        ));
}
