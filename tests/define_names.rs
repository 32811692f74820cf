//! Messages keep the names of `define`s: a leaf that says `b >= need` is
//! quoted as `b >= need`, not with `need` expanded. Only the text changes:
//! the analysis of the same spec with the define expanded by hand is the
//! same, check for check.

mod common;
use common::*;

/// A battery-like design: `need` is defined; the refuted certificate and
/// the surface between the two leaves both involve it.
fn design(need: &str) -> String {
    let define = if need == "need" {
        r#""define": {"need": "0.5 * k + x"},"#
    } else {
        ""
    };
    format!(
        r#"{{"ctbt": 1, "name": "defined", "state": ["b", "x"], "input": ["u", "v"],
 "params": {{"k": 2}}, {define}
 "dynamics": {{"b": "u", "x": "v"}}, "domain": {{"b": [0, 10], "x": [0, 1]}},
 "tree": {{"fallback": ["charged", "charge"]}},
 "leaves": {{"charged": {{"condition": "b >= {need}"}},
            "charge": {{"control": {{"u": "1", "v": "0"}}, "success": "b >= {need} + 1", "failure": "b < 0",
                       "exit_time": {{"progress": {{"V": "{need} + 1 - b", "rate": 2}}}}}}}}}}"#
    )
}

const EXPANDED: &str = "0.5 * k + x";

fn run(args: &[&str], spec: &std::path::Path) -> (Option<i32>, String) {
    let out = ctbt().args(args).arg(spec).output().unwrap();
    (out.status.code(), String::from_utf8(out.stdout).unwrap())
}

#[test]
fn check_messages_quote_the_define_by_name() {
    let (_d, path) = temp_spec(&design("need"));
    let (code, text) = run(&["check"], &path);
    assert_eq!(code, Some(1), "{text}");
    let refuted = text
        .lines()
        .find(|l| l.contains("REFUTED theorem4.exit_time"))
        .unwrap_or_else(|| panic!("the certificate is refuted:\n{text}"));
    assert!(refuted.contains("(V = need + 1 - b)"), "{refuted}");
    let surface = text
        .lines()
        .find(|l| l.contains("theorem3.surface"))
        .unwrap_or_else(|| panic!("a surface check:\n{text}"));
    assert!(surface.contains("charge, charged, b >= need:"), "{surface}");
    assert!(
        !text.contains(EXPANDED),
        "the define is expanded somewhere:\n{text}"
    );
}

#[test]
fn regions_print_the_predicates_as_written() {
    let (_d, path) = temp_spec(&design("need"));
    let (code, text) = run(&["regions"], &path);
    assert_eq!(code, Some(0), "{text}");
    for line in [
        "success := b >= need\n",
        "failure := not (b >= need)\n",
        "success := b >= need + 1\n",
        "failure := b < 0\n",
    ] {
        assert!(text.contains(line), "no `{}` in:\n{text}", line.trim_end());
    }
    let (_, json) = run(&["regions", "--format", "json"], &path);
    let json: serde_json::Value = serde_json::from_str(&json).unwrap();
    let charged = json["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["name"] == "charged")
        .expect("the condition's node");
    assert_eq!(charged["predicates"]["success"], "b >= need", "{charged}");
}

/// The same verdicts, subjects aside, with the define written out.
#[test]
fn naming_changes_no_verdict() {
    let verdicts = |spec: &str| {
        let (_d, path) = temp_spec(spec);
        let (code, json) = run(&["check", "--format", "json"], &path);
        let report: serde_json::Value = serde_json::from_str(&json).unwrap();
        let checks: Vec<(String, String)> = report["checks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| (c["check"].to_string(), c["verdict"].to_string()))
            .collect();
        (code, report["verdict"].clone(), checks)
    };
    let named = verdicts(&design("need"));
    let expanded = verdicts(&design(&format!("({EXPANDED})")));
    assert_eq!(named, expanded);
    assert!(!named.2.is_empty());
}

/// A thermostat whose set point `T` is a define over a second state, so it
/// cannot fold to a constant: the refuted invariance (a Lie derivative of
/// the surface), the controller's switch of `heat` and the plot's surfaces
/// all involve `T`.
const THERMOSTAT: &str = r#"{"ctbt": 1, "name": "thermo", "state": ["x", "y"], "input": ["u"],
 "define": {"T": "20 + y"},
 "dynamics": {"x": "u", "y": "0"}, "domain": {"x": [0, 40], "y": [0, 1]},
 "tree": {"fallback": [{"sequence": ["too_cold", "heat"]}, "cool"]},
 "leaves": {"too_cold": {"condition": "x <= T"},
  "heat": {"control": {"u": "if(x < T - 5, 2, 1)"}, "success": "x >= T"},
  "cool": {"control": {"u": "-1"}, "success": "x <= T"}}}"#;

/// How `T` would print expanded (either order of the sum).
fn expands_t(text: &str) -> bool {
    text.contains("20 + y") || text.contains("y + 20")
}

#[test]
fn solver_messages_name_the_define_in_derived_terms() {
    let (_d, path) = temp_spec(THERMOSTAT);
    let (code, text) = run(&["check"], &path);
    assert_eq!(code, Some(1), "{text}");
    let line = |needle: &str| {
        text.lines()
            .find(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("no `{needle}` line in:\n{text}"))
            .to_string()
    };
    // d/dt of the surface `T - x`, not of `20 + y - x`; the rate in its
    // shortest form (was `1.0000`).
    let invariance = line("REFUTED theorem4.invariance");
    assert!(invariance.contains("d/dt (T - x) = 1 > 0"), "{invariance}");
    // The controller's discontinuity of `heat`, a surface ctbt derives.
    let switch = line("theorem3.manifold    heat, switch");
    assert!(switch.contains("switch T - 5 - x = 0"), "{switch}");
    assert!(!expands_t(&text), "`T` is expanded somewhere:\n{text}");
    let (_, json) = run(&["check", "--format", "json"], &path);
    assert!(json.contains("d/dt (T - x)"), "{json}");
    assert!(
        !expands_t(&json),
        "`T` is expanded in the JSON report:\n{json}"
    );
}

#[test]
fn plot_surfaces_and_discontinuities_name_the_define() {
    let (dir, path) = temp_spec(THERMOSTAT);
    let svg_path = dir.path().join("thermo.svg");
    let out = ctbt()
        .args(["plot", "--x", "x", "--y", "y", "-o"])
        .arg(&svg_path)
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    for drawn in [
        r#"data-atom="x &lt;= T""#,
        r#"data-atom="x &gt;= T""#,
        r#"data-term="T - 5 - x = 0""#,
    ] {
        assert!(svg.contains(drawn), "no {drawn} in the SVG");
    }
    // The legend keys of what is drawn, the surfaces and the switch among them.
    for key in [r#"data-key="surface""#, r#"data-key="discontinuity""#] {
        assert!(svg.contains(key), "no legend entry {key}");
    }
    assert!(!expands_t(&svg), "`T` is expanded in the SVG");
}

#[test]
fn the_html_report_keeps_the_define_name() {
    let (dir, path) = temp_spec(THERMOSTAT);
    let html = dir.path().join("thermo.html");
    let out = ctbt()
        .args(["check", "--format", "html", "-o"])
        .arg(&html)
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let html = std::fs::read_to_string(&html).unwrap();
    assert!(html.contains("d/dt (T - x)"), "the refutation is shown");
    assert!(!expands_t(&html), "`T` is expanded in the HTML report");
}
