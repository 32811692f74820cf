//! Strict input (issue 12.3): what serde or the evaluator would accept
//! silently is exit 2 with the file, line:column, JSON path and the fix —
//! duplicate keys, trailing content, broken leaves the tree does not use,
//! constant subexpressions that are not finite, and flags out of range in
//! every command that takes them.

mod common;
use common::*;
use std::time::Duration;

/// Runs ctbt with `args`; asserts exit 2, no panic, and every needle in
/// stderr. Returns stderr.
fn refused_with(args: &[&str], needles: &[&str]) -> String {
    let out = ctbt()
        .args(args)
        .timeout(Duration::from_secs(60))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert_eq!(out.status.code(), Some(2), "args {args:?}; stderr: {err}");
    assert!(!err.contains("panicked"), "panic: {err}");
    for n in needles {
        assert!(err.contains(n), "missing `{n}` in: {err}");
    }
    err
}

/// `ctbt regions` (no solver work beyond the regions) on `text`.
fn spec_refused(text: &str, needles: &[&str]) -> String {
    let (_d, path) = temp_spec(text);
    refused_with(&["regions", path.to_str().unwrap()], needles)
}

fn spec_accepted(text: &str) {
    let (_d, path) = temp_spec(text);
    let out = ctbt()
        .args(["graph", path.to_str().unwrap()])
        .timeout(Duration::from_secs(60))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

const OK_LEAVES: &str = r#"{"a": {"control": {"u": "1"}, "success": "x > 0"}}"#;

#[test]
fn duplicate_param_names_both_lines() {
    let text = "{\"ctbt\": 1, \"name\": \"t\", \"state\": [\"x\"], \"input\": [\"u\"],\n \"params\": {\"T\": 20,\n   \"T\": 50},\n \"dynamics\": {\"x\": \"u\"}, \"tree\": \"a\",\n \"leaves\": {\"a\": {\"success\": \"x > T\"}}}";
    spec_refused(
        text,
        &[
            "duplicate key \"T\" in params (first at line 2:13); remove one",
            "spec.json:3:4",
            "at params.T",
        ],
    );
}

#[test]
fn duplicate_keys_everywhere_are_refused() {
    // (where, the spec) for every map of the format and a tree node.
    let base = |params: &str, define: &str, dynamics: &str, tree: &str, leaves: &str| {
        format!(
            r#"{{"ctbt": 1, "name": "t", "state": ["x"], "input": ["u"], "params": {params}, "define": {define}, "dynamics": {dynamics}, "domain": {{"x": [-1, 1]}}, "tree": {tree}, "leaves": {leaves}}}"#
        )
    };
    let cases = [
        (
            "in define",
            base(
                "{}",
                r#"{"E": "x", "E": "2*x"}"#,
                r#"{"x": "u"}"#,
                "\"a\"",
                OK_LEAVES,
            ),
        ),
        (
            "in dynamics",
            base("{}", "{}", r#"{"x": "u", "x": "-u"}"#, "\"a\"", OK_LEAVES),
        ),
        (
            "in leaves.a.control",
            base(
                "{}",
                "{}",
                r#"{"x": "u"}"#,
                "\"a\"",
                r#"{"a": {"control": {"u": "1", "u": "2"}, "success": "x > 0"}}"#,
            ),
        ),
        (
            "in leaves",
            base(
                "{}",
                "{}",
                r#"{"x": "u"}"#,
                "\"a\"",
                r#"{"a": {"success": "x > 0"}, "a": {"success": "x > 1"}}"#,
            ),
        ),
        (
            "in leaves.a",
            base(
                "{}",
                "{}",
                r#"{"x": "u"}"#,
                "\"a\"",
                r#"{"a": {"success": "x > 0", "success": "x > 1"}}"#,
            ),
        ),
        (
            "in tree.sequence[1]",
            base(
                "{}",
                "{}",
                r#"{"x": "u"}"#,
                r#"{"sequence": ["a", {"not": "b", "not": "c"}]}"#,
                r#"{"a": {"success": "x > 0"}, "b": {"success": "x > 1"}, "c": {"success": "x > 2"}}"#,
            ),
        ),
        (
            "at the top level",
            base("{}", "{}", r#"{"x": "u"}"#, "\"a\"", OK_LEAVES).replacen(
                "\"name\": \"t\"",
                "\"name\": \"t\", \"name\": \"u\"",
                1,
            ),
        ),
    ];
    for (place, text) in cases {
        spec_refused(&text, &["duplicate key", place, "remove one"]);
    }
    // A domain given twice for one variable.
    let text = minimal("\"a\"", OK_LEAVES).replace(
        r#""domain": {"x": [-10, 10]}"#,
        r#""domain": {"x": [-10, 10], "x": [0, 1]}"#,
    );
    spec_refused(&text, &["duplicate key \"x\" in domain"]);
    // The same key in two different objects is not a duplicate.
    spec_accepted(&minimal(
        "{\"sequence\": [\"a\", \"b\"]}",
        r#"{"a": {"success": "x > 0"}, "b": {"success": "x > 1"}}"#,
    ));
}

#[test]
fn duplicate_keys_in_the_states_file() {
    let dir = tempfile::tempdir().unwrap();
    let states = dir.path().join("states.json");
    std::fs::write(&states, "[{\"x\": 1},\n {\"x\": 2, \"x\": 3}]").unwrap();
    refused_with(
        &[
            "eval",
            spec("thermostat.json").to_str().unwrap(),
            "--states",
            states.to_str().unwrap(),
        ],
        &[
            "states.json:2:11",
            "duplicate key \"x\" in [1] (first at line 2:3); remove one",
        ],
    );
}

/// JSON lines and CSV states files too. Found by the issue-12 audit: in
/// JSON lines the first key was placed on line 1 whatever its line.
#[test]
fn duplicate_keys_in_json_lines_and_csv_states() {
    let dir = tempfile::tempdir().unwrap();
    let thermostat = spec("thermostat.json");
    let eval = |name: &str, text: &str, needles: &[&str]| {
        let path = dir.path().join(name);
        std::fs::write(&path, text).unwrap();
        refused_with(
            &[
                "eval",
                thermostat.to_str().unwrap(),
                "--states",
                path.to_str().unwrap(),
            ],
            needles,
        );
    };
    eval(
        "states.jsonl",
        "{\"x\": 1}\n{\"y\": 2, \"x\": 3, \"x\": 4}\n",
        &[
            "states.jsonl:2:18",
            "duplicate key \"x\" at the top level (first at line 2:10); remove one",
        ],
    );
    eval(
        "states.csv",
        "x,x\n1,2\n",
        &["states.csv:1:3", "column `x` is given twice"],
    );
    eval(
        "trailing.jsonl",
        "{\"x\": 1}\n{\"x\": 2} junk\n",
        &["trailing.jsonl:2:10", "unexpected content after the end"],
    );
    eval(
        "trailing.json",
        "[{\"x\": 1}] [{\"x\": 2}]",
        &["trailing.json:1:12", "unexpected content after the end"],
    );
}

#[test]
fn trailing_content_is_refused() {
    let text = minimal("\"a\"", OK_LEAVES) + "\n\n  {\"more\": 1}\n";
    spec_refused(
        &text,
        &[
            "unexpected content after the end of the top-level JSON value",
            "spec.json:3:3",
        ],
    );
    // Trailing whitespace is fine.
    spec_accepted(&(minimal("\"a\"", OK_LEAVES) + "\n \t\n"));
}

#[test]
fn unused_leaves_are_validated() {
    let leaves =
        r#"{"a": {"success": "x > 0"}, "spare": {"success": "x >", "control": {"u": "sine(x)"}}}"#;
    let err = spec_refused(
        &minimal("\"a\"", leaves),
        &["leaves.spare.success", "leaves.spare.control.u"],
    );
    assert!(err.contains("unknown function `sine`"), "{err}");
    // A valid unused leaf is a warning only.
    let (_d, path) = temp_spec(&minimal(
        "\"a\"",
        r#"{"a": {"success": "x > 0"}, "spare": {"success": "x > 1"}}"#,
    ));
    ctbt()
        .args(["graph", path.to_str().unwrap()])
        .assert()
        .success()
        .stderr(predicates::str::contains(
            "leaf `spare` is not used in the tree",
        ));
}

#[test]
fn non_finite_constants_are_refused_with_their_column() {
    let with = |params: &str, define: &str, dynamics: &str, success: &str| {
        format!(
            r#"{{"ctbt": 1, "name": "t", "state": ["x"], "input": ["u"], "params": {params}, "define": {define}, "dynamics": {{"x": "{dynamics}"}}, "tree": "a", "leaves": {{"a": {{"success": "{success}"}}}}}}"#
        )
    };
    spec_refused(
        &with("{}", "{}", "u + 1e308*1e308", "x > 0"),
        &[
            "`1e308*1e308` is a constant that evaluates to inf",
            "at dynamics.x, column 5 of the expression",
        ],
    );
    spec_refused(
        &with("{}", r#"{"L": "log(-1)"}"#, "u", "x > L"),
        &["`log(-1)`", "NaN", "at define.L, column 1"],
    );
    spec_refused(
        &with(r#"{"k": 0}"#, "{}", "u", "x > 2 + 1/k"),
        &["`1/k`", "inf", "at leaves.a.success, column 9"],
    );
    // Through a constant define: K = 2k = 0 makes sqrt(K - 1) NaN.
    spec_refused(
        &with(r#"{"k": 0}"#, r#"{"K": "2*k"}"#, "u * sqrt(K - 1)", "x > 0"),
        &["`sqrt(K - 1)`", "column 5"],
    );
    // Overflow of a parameter product.
    spec_refused(
        &with(r#"{"big": 1e300}"#, "{}", "u + big * big", "x > 0"),
        &["`big * big`", "inf", "column 5"],
    );
    // Accepted: finite constants, state-dependent expressions (someone else
    // checks those: `domain.defined`), and a guarded branch that a constant
    // condition never takes.
    spec_accepted(&with(r#"{"k": 0}"#, "{}", "u + 1/x", "x > log(2)"));
    spec_accepted(&with(
        r#"{"k": 0}"#,
        r#"{"M": "if(k > 0, 1/k, 0)"}"#,
        "u + M",
        "x > 0",
    ));
}

#[test]
fn common_flags_are_validated_by_every_command() {
    let s = spec("thermostat.json");
    let s = s.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let states = dir.path().join("states.json");
    std::fs::write(&states, "[{\"x\": 20}]").unwrap();
    let states = states.to_str().unwrap();
    for cmd in [
        vec!["check", s],
        vec!["regions", s],
        vec!["graph", s],
        vec!["eval", s, "--states", states],
        vec!["simulate", s, "--from", "x=10"],
    ] {
        for (flag, value, needle) in [
            ("--timeout", "-1", "--timeout -1 is not a number of seconds"),
            ("--timeout", "0", "--timeout 0 is not"),
            ("--timeout", "NaN", "--timeout NaN is not"),
            ("--jobs", "0", "--jobs 0 must be between 1 and 1024"),
            ("--jobs", "5000", "--jobs 5000 must be between"),
        ] {
            let mut args = cmd.clone();
            args.extend([flag, value]);
            refused_with(&args, &[needle]);
        }
    }
    // Formats a command does not write are clap's refusal, listing the
    // command's own (tests/cli_help.rs checks every command).
    refused_with(
        &["simulate", s, "--from", "x=10", "--format", "sarif"],
        &[
            "invalid value 'sarif'",
            "[possible values: text, json]",
            "--format sarif is for `ctbt check`",
        ],
    );
    refused_with(
        &["eval", s, "--states", states, "--format", "sarif"],
        &[
            "invalid value 'sarif'",
            "[possible values: text, json, jsonl, csv]",
            "--format sarif is for `ctbt check`",
        ],
    );
    refused_with(
        &["check", s, "--horizon=-5", "--simulate", "3"],
        &["--horizon -5 is not a time"],
    );
}

#[test]
fn sample_counts_are_capped_with_the_limit_named() {
    let s = spec("thermostat.json");
    let s = s.to_str().unwrap();
    refused_with(
        &["check", s, "--simulate", "18446744073709551615"],
        &[
            "--simulate 18446744073709551615 is more runs than the limit of 1000000000",
            "docs/limits.md",
        ],
    );
    refused_with(
        &["simulate", s, "--samples", "1000000001"],
        &["--samples 1000000001 is more runs than the limit of 1000000000"],
    );
    refused_with(
        &["simulate", s, "--samples", "0"],
        &["--samples 0: give at least one run"],
    );
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    refused_with(
        &[
            "simulate",
            s,
            "--samples",
            "1000001",
            "--trajectories",
            csv.to_str().unwrap(),
        ],
        &["with --trajectories is more than the limit of 1000000 recorded runs"],
    );
    assert!(!csv.exists());
}
