//! `ctbt check --format sarif`: the output validates against the official
//! SARIF 2.1.0 schema (tests/fixtures/sarif-schema-2.1.0.json, as shipped in
//! the serde-sarif crate), deserialises into serde-sarif's types, and puts
//! each finding on the line of the spec element responsible.

mod common;
use common::*;
use serde_json::Value;

const MANIFEST: &str = env!("CARGO_MANIFEST_DIR");

/// Runs `ctbt` in the crate root (so spec paths stay relative) and returns
/// the exit code and the SARIF on stdout.
fn sarif(args: &[&str]) -> (i32, Value) {
    let out = ctbt()
        .current_dir(MANIFEST)
        .args(args)
        .args(["--format", "sarif"])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let value: Value = serde_json::from_str(&text).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {text}\nstderr: {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code().unwrap(), value)
}

/// Validates against the SARIF 2.1.0 schema, deserialises with serde-sarif
/// and checks the structure ctbt promises on top of the schema.
fn schema_errors(log: &Value) -> Vec<String> {
    let schema: Value = serde_json::from_str(
        &std::fs::read_to_string(format!("{MANIFEST}/tests/fixtures/sarif-schema-2.1.0.json"))
            .unwrap(),
    )
    .unwrap();
    let validator = jsonschema::validator_for(&schema).unwrap();
    validator
        .iter_errors(log)
        .map(|e| format!("{} at {}", e, e.instance_path))
        .collect()
}

fn validate(log: &Value) {
    let errors = schema_errors(log);
    assert!(errors.is_empty(), "SARIF schema violations: {errors:#?}");

    let typed: serde_sarif::sarif::Sarif = serde_json::from_value(log.clone()).unwrap();
    assert_eq!(typed.runs.len(), 1, "one run for all specs");

    assert_eq!(log["version"], "2.1.0");
    assert_eq!(
        log["$schema"],
        "https://json.schemastore.org/sarif-2.1.0.json"
    );
    let run = &log["runs"][0];
    let driver = &run["tool"]["driver"];
    assert_eq!(driver["name"], "ctbt");
    assert_eq!(driver["version"], env!("CARGO_PKG_VERSION"));
    let rules = driver["rules"].as_array().unwrap();
    let ids: Vec<&str> = rules.iter().map(|r| r["id"].as_str().unwrap()).collect();
    let mut unique = ids.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), ids.len(), "one rule per check name");
    for r in rules {
        assert!(r["shortDescription"]["text"].is_string());
        assert!(r["fullDescription"]["text"].is_string());
        assert!(r["defaultConfiguration"]["level"].is_string());
    }
    let results = run["results"].as_array().unwrap();
    for r in results {
        let id = r["ruleId"].as_str().unwrap();
        let index = r["ruleIndex"].as_u64().unwrap() as usize;
        assert_eq!(ids[index], id, "ruleIndex points at the rule");
        assert!(["error", "warning"].contains(&r["level"].as_str().unwrap()));
        assert!(!r["message"]["text"].as_str().unwrap().is_empty());
        let loc = &r["locations"][0]["physicalLocation"];
        let uri = loc["artifactLocation"]["uri"].as_str().unwrap();
        assert!(!uri.contains('\\'), "forward slashes: {uri}");
        assert!(loc["region"]["startLine"].as_u64().unwrap() >= 1);
        assert!(loc["region"]["startColumn"].as_u64().unwrap() >= 1);
        let artifact = loc["artifactLocation"]["index"].as_u64().unwrap() as usize;
        assert_eq!(run["artifacts"][artifact]["location"]["uri"], uri);
    }
}

/// 1-based line and column of the `{` that starts `"key": {` after `after`.
fn position_of_object(text: &str, after: &str, key: &str) -> (usize, usize) {
    let start = text.find(after).expect("section");
    let at = start + text[start..].find(&format!("\"{key}\"")).expect("key");
    let brace = at + text[at..].find('{').unwrap();
    let line = text[..brace].matches('\n').count() + 1;
    let line_start = text[..brace].rfind('\n').map_or(0, |i| i + 1);
    let column = text[line_start..brace].chars().count() + 1;
    (line, column)
}

#[test]
fn published_pendulum_points_at_balance() {
    let (code, log) = sarif(&["check", "specs/pendulum-published.json"]);
    assert_eq!(code, 1, "exit code as with --format text");
    validate(&log);
    let text = std::fs::read_to_string(spec("pendulum-published.json")).unwrap();
    let (line, column) = position_of_object(&text, "\"leaves\"", "balance");
    let results = log["runs"][0]["results"].as_array().unwrap();
    let hit = results
        .iter()
        .find(|r| {
            r["ruleId"] == "theorem4.invariance"
                && r["properties"]["subject"] == serde_json::json!(["balance"])
        })
        .expect("a theorem4.invariance result for balance");
    assert_eq!(hit["level"], "error");
    let loc = &hit["locations"][0]["physicalLocation"];
    assert_eq!(
        loc["artifactLocation"]["uri"],
        "specs/pendulum-published.json"
    );
    assert_eq!(loc["region"]["startLine"], line as u64);
    assert_eq!(loc["region"]["startColumn"], column as u64);
    let message = hit["message"]["text"].as_str().unwrap();
    assert!(
        message.contains("balance") && message.contains("refuted"),
        "{message}"
    );
    assert!(message.contains("witness: theta = "), "{message}");
    // Theorem 3 findings are warnings; every listed result is a finding.
    assert!(results
        .iter()
        .filter(|r| r["ruleId"].as_str().unwrap().starts_with("theorem3."))
        .all(|r| r["level"] == "warning"));
    assert!(results
        .iter()
        .all(|r| ["refuted", "unknown"].contains(&r["properties"]["verdict"].as_str().unwrap())));
    assert_eq!(
        log["runs"][0]["invocations"][0]["executionSuccessful"],
        true
    );
    // The schema check has teeth: a level SARIF does not know is refused.
    let mut broken = log.clone();
    broken["runs"][0]["results"][0]["level"] = "fatal".into();
    assert!(!schema_errors(&broken).is_empty());
}

#[test]
fn kitchen_has_no_results_and_passes() {
    let out = tempfile::tempdir().unwrap();
    let file = out.path().join("ctbt.sarif");
    let status = ctbt()
        .current_dir(MANIFEST)
        .args(["check", "specs/kitchen.json", "--format", "sarif", "-o"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(status.status.code(), Some(0));
    assert!(status.stdout.is_empty(), "-o writes to the file only");
    let log: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    validate(&log);
    assert_eq!(log["runs"][0]["results"].as_array().unwrap().len(), 0);
    assert_eq!(
        log["runs"][0]["artifacts"][0]["location"]["uri"],
        "specs/kitchen.json"
    );
}

#[test]
fn several_specs_share_one_run_and_bad_input_is_a_notification() {
    let (_dir, bad) = temp_spec(r#"{"ctbt": 1, "name": "bad", "state": ["x"]"#);
    let bad = bad.to_str().unwrap().to_string();
    let (code, log) = sarif(&[
        "check",
        "./specs/kitchen.json",
        "specs/pendulum-published.json",
        &bad,
    ]);
    assert_eq!(code, 2, "bad input wins, as with --format text");
    validate(&log);
    let run = &log["runs"][0];
    let uris: Vec<&str> = run["artifacts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["location"]["uri"].as_str().unwrap())
        .collect();
    assert_eq!(
        uris[..2],
        ["specs/kitchen.json", "specs/pendulum-published.json"]
    );
    assert!(uris[2].starts_with("file://"), "{}", uris[2]);
    let invocation = &run["invocations"][0];
    assert_eq!(invocation["executionSuccessful"], false);
    assert_eq!(
        invocation["toolExecutionNotifications"][0]["level"],
        "error"
    );
    assert!(run["results"]
        .as_array()
        .unwrap()
        .iter()
        .all(|r| r["locations"][0]["physicalLocation"]["artifactLocation"]["index"] == 1));
}

#[test]
fn sarif_is_for_check_only() {
    for args in [
        vec!["regions", "specs/kitchen.json"],
        vec!["graph", "specs/kitchen.json"],
        vec!["eval", "specs/kitchen.json", "--states", "-"],
        vec!["simulate", "specs/kitchen.json", "--samples", "1"],
    ] {
        let out = ctbt()
            .current_dir(MANIFEST)
            .args(&args)
            .args(["--format", "sarif"])
            .write_stdin("[]")
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("sarif is for `ctbt check`"),
            "{args:?}: {stderr}"
        );
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn artifact_uris_are_relative_with_forward_slashes() {
    use ctbt::report::artifact_uri;
    assert_eq!(artifact_uri("specs/a.json"), "specs/a.json");
    assert_eq!(
        artifact_uri("./specs\\dir\\a b.json"),
        "specs/dir/a%20b.json"
    );
    assert_eq!(artifact_uri("/abs/x.json"), "file:///abs/x.json");
    assert_eq!(artifact_uri("C:\\x\\y.json"), "file:///C:/x/y.json");
}

/// Every rule's default level is its check's severity, which every result
/// of the rule repeats, and its text is the check's own (a dead leaf is a
/// warning-severity `operating.nonempty`, not a generic obligation).
#[test]
fn rule_levels_are_the_check_severities() {
    let text = minimal(
        r#"{"fallback": ["a", "b"]}"#,
        r#"{"a": {"control": {"u": "0"}, "success": "true"}, "b": {"control": {"u": "-1"}, "success": "x > 0"}}"#,
    );
    let (_d, path) = temp_spec(&text);
    let (code, log) = sarif(&["check", path.to_str().unwrap()]);
    assert_eq!(code, 0, "a warning alone passes the gate");
    validate(&log);
    let run = &log["runs"][0];
    let rules = run["tool"]["driver"]["rules"].as_array().unwrap();
    let dead = rules
        .iter()
        .find(|r| r["id"] == "operating.nonempty")
        .expect("the dead leaf's rule");
    assert_eq!(dead["defaultConfiguration"]["level"], "warning");
    assert_eq!(
        dead["shortDescription"]["text"],
        "A leaf's operating region should be non-empty."
    );
    for r in run["results"].as_array().unwrap() {
        let rule = &rules[r["ruleIndex"].as_u64().unwrap() as usize];
        assert_eq!(r["level"], rule["defaultConfiguration"]["level"], "{r}");
        let engine = r["properties"]["engine"].as_str().unwrap();
        assert!(
            ["z3", "intervals", "graph", "syntax", "spec", "simulation"].contains(&engine),
            "{engine}"
        );
    }
}
