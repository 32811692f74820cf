//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod random;
pub mod reference;
pub mod sources;
pub mod space;
pub mod trees;

use assert_cmd::Command;
use std::path::PathBuf;

pub fn ctbt() -> Command {
    Command::cargo_bin("ctbt").expect("the ctbt binary is built for integration tests")
}

pub fn spec(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("specs")
        .join(name)
}

/// Writes `text` to a temporary spec file and returns its directory guard and path.
pub fn temp_spec(text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("spec.json");
    std::fs::write(&path, text).expect("write spec");
    (dir, path)
}

/// A minimal valid spec with the given tree and leaves JSON.
pub fn minimal(tree: &str, leaves: &str) -> String {
    format!(
        r#"{{"ctbt": 1, "name": "t", "state": ["x"], "input": ["u"], "dynamics": {{"x": "u"}}, "domain": {{"x": [-10, 10]}}, "tree": {tree}, "leaves": {leaves}}}"#
    )
}
