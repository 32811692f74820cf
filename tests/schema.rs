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

/// Verdicts and check ids are enums in the schema, with every id the
/// contract names (docs/verdicts.md), so a consumer can switch on them and
/// a misspelt verdict does not validate.
#[test]
fn verdicts_and_check_ids_are_enums_of_every_name() {
    let printed = schema("report");
    let defs = &printed["$defs"];
    let ids: Vec<&str> = defs["CheckKind"]["enum"]
        .as_array()
        .expect("check ids are an enum")
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let contract = [
        "leaf.partition",
        "operating.nonempty",
        "operating.disjoint",
        "operating.cover",
        "domain.nonempty",
        "domain.defined",
        "domain.invariance",
        "theorem3.manifold",
        "theorem3.surface",
        "theorem4.acyclic",
        "theorem4.sinks",
        "theorem4.invariance",
        "theorem4.exit_time",
    ];
    assert_eq!(ids, contract);
    assert_eq!(
        defs["OverallVerdict"]["enum"],
        serde_json::json!(["proved", "proved-with-assumptions", "refuted", "unknown"])
    );
    assert_eq!(
        defs["CheckVerdict"]["enum"],
        serde_json::json!(["proved", "refuted", "unknown", "assumed"])
    );
    let validator = jsonschema::validator_for(&printed).unwrap();
    let out = ctbt()
        .args(["check", "--format", "json"])
        .arg(spec("thermostat.json"))
        .output()
        .unwrap();
    let mut report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(validator.is_valid(&report));
    report["verdict"] = "prooved".into();
    assert!(!validator.is_valid(&report), "a misspelt verdict validates");
    report["verdict"] = "proved".into();
    report["checks"][0]["check"] = "leaf.partitions".into();
    assert!(
        !validator.is_valid(&report),
        "an unknown check id validates"
    );
}

/// Every property of both schemas, and every definition, has a
/// description, so an editor can explain each field as it is typed.
#[test]
fn every_schema_field_has_a_description() {
    fn walk(node: &serde_json::Value, path: &str, missing: &mut Vec<String>) {
        match node {
            serde_json::Value::Object(o) => {
                if let Some(props) = o.get("properties").and_then(|p| p.as_object()) {
                    for (key, prop) in props {
                        if prop.get("description").is_none() {
                            missing.push(format!("{path}/properties/{key}"));
                        }
                    }
                }
                for (key, child) in o {
                    walk(child, &format!("{path}/{key}"), missing);
                }
            }
            serde_json::Value::Array(items) => {
                for (i, child) in items.iter().enumerate() {
                    walk(child, &format!("{path}/{i}"), missing);
                }
            }
            _ => {}
        }
    }
    for which in ["spec", "report"] {
        let schema = schema(which);
        let mut missing = Vec::new();
        walk(&schema, "", &mut missing);
        let defs = schema["$defs"].as_object().unwrap();
        assert!(defs.len() >= 3, "{which}");
        for (name, def) in defs {
            if def.get("description").is_none() {
                missing.push(format!("$defs/{name}"));
            }
        }
        assert!(
            missing.is_empty(),
            "{which} schema: no description at {missing:?}"
        );
    }
}

/// `ctbt check A B --format json` writes an array: the schema describes it.
#[test]
fn the_report_of_several_specs_validates() {
    let validator = jsonschema::validator_for(&schema("report")).unwrap();
    let out = ctbt()
        .args(["check", "--format", "json"])
        .arg(spec("kitchen.json"))
        .arg(spec("thermostat.json"))
        .output()
        .unwrap();
    let reports: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(reports.as_array().map(Vec::len), Some(2));
    let errors: Vec<String> = validator
        .iter_errors(&reports)
        .map(|e| format!("{} at {}", e, e.instance_path))
        .collect();
    assert!(errors.is_empty(), "{errors:?}");
    // An array of something else does not.
    assert!(!validator.is_valid(&serde_json::json!([{"spec": "x"}])));
}
