//! Bad input exits 2 with a message that names the place and the fix —
//! never a panic, never a hang.

mod common;
use common::*;
use predicates::prelude::*;

/// Runs `ctbt check` on `text`; asserts exit 2, no panic, and that stderr
/// contains every one of `needles`.
fn refused(text: &str, needles: &[&str]) {
    let (_d, path) = temp_spec(text);
    let out = ctbt()
        .arg("check")
        .arg(&path)
        .timeout(std::time::Duration::from_secs(60))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    assert!(err.contains("spec.json"), "no file name in: {err}");
    for n in needles {
        assert!(err.contains(n), "missing `{n}` in: {err}");
    }
}

const LEAVES: &str = r#"{"a": {"control": {"u": "1"}, "success": "x > 0"}}"#;

#[test]
fn unknown_name_suggests_the_nearest() {
    let text = r#"{"ctbt": 1, "name": "t", "state": ["omega"], "dynamics": {"omega": "0"},
      "tree": "a", "leaves": {"a": {"success": "omga > 0"}}}"#;
    refused(
        text,
        &[
            "unknown name `omga`",
            "did you mean `omega`?",
            "leaves.a.success",
            "column 1",
            ":2:",
        ],
    );
}

#[test]
fn unknown_function_and_wrong_arity() {
    refused(
        &minimal("\"a\"", r#"{"a": {"success": "sine(x) > 0"}}"#),
        &["unknown function `sine`", "did you mean `sin`?"],
    );
    refused(
        &minimal("\"a\"", r#"{"a": {"success": "sat(x) > 0"}}"#),
        &["`sat` takes 2 arguments, found 1", "sat(x, m)"],
    );
}

#[test]
fn type_errors_name_the_column() {
    refused(
        &minimal("\"a\"", r#"{"a": {"success": "x + 1"}}"#),
        &["expected a boolean, found a number"],
    );
    refused(
        &minimal(
            "\"a\"",
            r#"{"a": {"control": {"u": "x > 1"}, "success": "true"}}"#,
        ),
        &["expected a number, found a boolean", "leaves.a.control.u"],
    );
    refused(
        &minimal("\"a\"", r#"{"a": {"success": "x > 1 > 0"}}"#),
        &["comparisons cannot be chained", "column 7"],
    );
}

#[test]
fn inputs_are_refused_outside_dynamics() {
    refused(
        &minimal("\"a\"", r#"{"a": {"success": "u > 0"}}"#),
        &["`u` cannot be used here", "only in `dynamics`"],
    );
}

#[test]
fn unknown_fields_suggest_the_field() {
    refused(
        &minimal("\"a\"", r#"{"a": {"sucess": "x > 0"}}"#),
        &[
            "unknown field `sucess`",
            "did you mean `success`?",
            "leaves.a",
        ],
    );
}

#[test]
fn unknown_and_duplicate_leaves() {
    refused(
        &minimal("{\"sequence\": [\"aa\"]}", LEAVES),
        &["unknown leaf `aa`", "did you mean `a`?", "tree.sequence[0]"],
    );
    refused(
        &minimal("{\"sequence\": [\"a\", \"a\"]}", LEAVES),
        &["leaf `a` is used twice", "tree.sequence[1]"],
    );
    refused(
        &minimal("{\"sequnce\": [\"a\"]}", LEAVES),
        &["unknown node kind `sequnce`", "did you mean `sequence`?"],
    );
    refused(
        &minimal("{\"fallback\": []}", LEAVES),
        &["needs at least one child"],
    );
}

#[test]
fn version_domain_and_dynamics_are_validated() {
    refused(
        &minimal("\"a\"", LEAVES).replace("\"ctbt\": 1", "\"ctbt\": 2"),
        &["unsupported spec version 2", "\"ctbt\": 1"],
    );
    refused(
        &minimal("\"a\"", LEAVES).replace("[-10, 10]", "[10, -10]"),
        &["domain of `x`", "lo <= hi"],
    );
    refused(
        &minimal("\"a\"", LEAVES).replace("\"dynamics\": {\"x\": \"u\"}", "\"dynamics\": {}"),
        &["state `x` has no dynamics"],
    );
    refused(
        &minimal("\"a\"", LEAVES).replace(
            "\"dynamics\": {\"x\": \"u\"}",
            "\"dynamics\": {\"x\": \"u\", \"y\": \"0\"}",
        ),
        &["`y` is not a state variable", "dynamics.y"],
    );
}

#[test]
fn malformed_json_names_line_and_column() {
    refused("{\"ctbt\": 1,\n \"name\": }", &["spec.json:2:"]);
    refused("", &["spec.json"]);
}

#[test]
fn huge_numbers_are_refused() {
    refused(
        &minimal("\"a\"", LEAVES).replace(
            "\"name\": \"t\"",
            "\"name\": \"t\", \"params\": {\"k\": 1e999}",
        ),
        &["params"],
    );
    refused(
        &minimal("\"a\"", r#"{"a": {"success": "x > 1e999"}}"#),
        &["too large"],
    );
}

#[test]
fn deep_expression_nesting_is_refused_without_overflow() {
    let deep = format!("{}x{} > 0", "(".repeat(200_000), ")".repeat(200_000));
    refused(
        &minimal("\"a\"", &format!(r#"{{"a": {{"success": "{deep}"}}}}"#)),
        &["nests deeper than 256"],
    );
}

#[test]
fn deep_tree_nesting_is_refused_without_overflow() {
    let tree = format!(
        "{}\"a\"{}",
        "{\"not\": ".repeat(100_000),
        "}".repeat(100_000)
    );
    refused(&minimal(&tree, LEAVES), &["deeper than 512"]);
}

#[test]
fn a_hundred_level_tree_is_accepted() {
    let tree = format!(
        "{}\"a\"{}",
        "{\"sequence\": [".repeat(100),
        "]}".repeat(100)
    );
    let (_d, path) = temp_spec(&minimal(&tree, LEAVES));
    let out = ctbt()
        .args(["check", "--format", "json"])
        .arg(&path)
        .output()
        .unwrap();
    // Analysed, not refused: 1 because the leaf has no exit-time certificate.
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["nodes"].as_array().unwrap().len(), 101);
}

#[test]
fn a_huge_exponent_is_analysed_or_refused_cleanly() {
    let (_d, path) = temp_spec(&minimal(
        "\"a\"",
        r#"{"a": {"control": {"u": "1"}, "success": "x^1000000000 > 2", "failure": "x < -9"}}"#,
    ));
    let out = ctbt()
        .args(["check", "--timeout", "5"])
        .arg(&path)
        .timeout(std::time::Duration::from_secs(120))
        .output()
        .unwrap();
    let code = out.status.code();
    assert!(code == Some(0) || code == Some(1), "{out:?}");
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

#[test]
fn bad_flags_and_files_exit_2() {
    ctbt()
        .args(["check", "--timeout", "-1"])
        .arg(spec("thermostat.json"))
        .assert()
        .code(2)
        .stderr(predicate::str::contains("--timeout"));
    ctbt()
        .args(["check", "--jobs", "0"])
        .arg(spec("thermostat.json"))
        .assert()
        .code(2);
    ctbt()
        .args(["check", "no/such/spec.json"])
        .assert()
        .code(2)
        .stderr(predicate::str::contains("cannot read the spec"));
    ctbt()
        .args(["check", "--format", "yaml"])
        .arg(spec("thermostat.json"))
        .assert()
        .code(2);
    ctbt().arg("frobnicate").assert().code(2);
}

/// The library's states readers refuse with the spec's typed diagnostic:
/// file, line and column, JSON path.
#[test]
fn states_errors_are_typed_diagnostics() {
    let e = ctbt::spec::parse_states("[\n {\"x\": 1, \"y\": 2}]", "s.json", &["x"]).unwrap_err();
    let d = &e.diagnostics[0];
    assert_eq!(
        (d.file.as_str(), d.pos.line, d.pos.column, d.path.as_str()),
        ("s.json", 2, 16, "[0].y")
    );
    assert_eq!(d.help.as_deref(), Some("the states are x"));
    let lines = "{\"x\": 1}\n{\"x\": null}\n";
    let mut reader = ctbt::spec::StateReader::new(lines.as_bytes(), "s.jsonl", &["x"]).unwrap();
    assert_eq!(reader.next_state().unwrap(), Some(&[1.0][..]));
    let e = reader.next_state().unwrap_err();
    let d = &e.diagnostics[0];
    assert_eq!((d.pos.line, d.pos.column, d.path.as_str()), (2, 7, "$.x"));
    assert_eq!(d.message, "`x` is not a finite number");
}

#[test]
fn eval_states_are_validated() {
    let run = |stdin: &str| {
        ctbt()
            .args(["eval", "--states", "-"])
            .arg(spec("thermostat.json"))
            .write_stdin(stdin.to_string())
            .assert()
            .code(2)
    };
    // Each refusal names what is wrong and where: file:line:column, and the
    // JSON path of a JSON value (`[0].y` in an array, `$.y` in a JSON line).
    let refusals: [(&str, &[&str]); 9] = [
        (
            r#"[{"y": 1}]"#,
            &[
                "error: `y` is not a state variable",
                "--> <stdin>:1:8 at [0].y",
            ],
        ),
        (
            r#"[{}]"#,
            &["error: no value for `x`", "--> <stdin>:1:2 at [0]"],
        ),
        (
            "[{\"x\": \"hot\"}]",
            &["`x` is not a finite number", "--> <stdin>:1:8 at [0].x"],
        ),
        (
            "{\"x\": 1}\n{\"y\": 1}",
            &["`y` is not a state variable", "--> <stdin>:2:7 at $.y"],
        ),
        (
            "{\"x\": 1, \"x\": 2}",
            &["duplicate key \"x\"", "--> <stdin>:1:10 at $.x"],
        ),
        (
            "{\n\"x\": 1}",
            &["error: not JSON", "--> <stdin>:1:1", "one object per line"],
        ),
        (
            "x\n1\nhot",
            &[
                "error: `hot` (column `x`) is not a finite number",
                "--> <stdin>:3:1",
            ],
        ),
        (
            "x\n1,2",
            &["error: more fields than the header's 1", "--> <stdin>:2:3"],
        ),
        (
            "x,x\n1,1",
            &["error: column `x` is given twice", "--> <stdin>:1:3"],
        ),
    ];
    for (input, needles) in refusals {
        let stderr = String::from_utf8(run(input).get_output().stderr.clone()).unwrap();
        for needle in needles {
            assert!(
                stderr.contains(needle),
                "{input:?}: no `{needle}` in\n{stderr}"
            );
        }
    }
    run("xx\n1").stderr(
        predicate::str::contains("column `xx` of the CSV header is not a state variable")
            .and(predicate::str::contains("did you mean `x`?")),
    );
    run("x\ninf").stderr(predicate::str::contains(
        "`inf` (column `x`) is not a finite number",
    ));
}
