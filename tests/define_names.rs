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
