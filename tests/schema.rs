//! The JSON Schemas in specs/ are what `ctbt schema` prints, every shipped
//! spec validates against the spec schema, and every report ctbt writes
//! validates against the report schema.

mod common;
use common::*;

fn schema(which: &str) -> serde_json::Value {
    let out = ctbt().args(["schema", which]).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let printed: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let shipped: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(spec(&format!("schema/{which}.schema.json"))).unwrap(),
    )
    .unwrap();
    assert_eq!(
        printed, shipped,
        "specs/schema/{which}.schema.json is stale: run `ctbt schema {which} > specs/schema/{which}.schema.json`"
    );
    printed
}

fn shipped_specs() -> Vec<std::path::PathBuf> {
    let mut out: Vec<_> = std::fs::read_dir(spec(""))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension().is_some_and(|e| e == "json")
                && !p.to_string_lossy().ends_with(".schema.json")
        })
        .collect();
    out.sort();
    out
}

#[test]
fn shipped_specs_validate() {
    let validator = jsonschema::validator_for(&schema("spec")).unwrap();
    let specs = shipped_specs();
    assert!(specs.len() >= 4);
    for path in specs {
        let value: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
        let errors: Vec<String> = validator
            .iter_errors(&value)
            .map(|e| format!("{} at {}", e, e.instance_path))
            .collect();
        assert!(errors.is_empty(), "{}: {errors:?}", path.display());
    }
    let bad = serde_json::json!({"ctbt": 1, "name": "x", "state": ["x"], "dynamics": {"x": "0"}, "tree": {"sequnce": ["a"]}, "leaves": {}});
    assert!(
        !validator.is_valid(&bad),
        "a misspelt node kind must not validate"
    );
}

#[test]
fn reports_validate() {
    let validator = jsonschema::validator_for(&schema("report")).unwrap();
    for name in ["thermostat.json", "kitchen.json"] {
        let out = ctbt()
            .args(["check", "--format", "json"])
            .arg(spec(name))
            .output()
            .unwrap();
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let errors: Vec<String> = validator
            .iter_errors(&report)
            .map(|e| format!("{} at {}", e, e.instance_path))
            .collect();
        assert!(errors.is_empty(), "{name}: {errors:?}");
    }
}
