//! Reports are never lost (issues 11.5 and 12.4): nothing is written to an
//! output file before the run has succeeded far enough to write it, files
//! are replaced atomically (no temporary left behind), and a closed pipe on
//! standard output ends the program quietly with its usual exit code.

mod common;
use common::*;
use std::path::Path;
use std::process::{Command as StdCommand, Stdio};
use std::time::Duration;

const OLD: &str = "{\"previous\": \"report\"}\n";

/// Files in `dir` other than `keep`: temporaries would show up here.
fn others(dir: &Path, keep: &[&str]) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .filter(|n| !keep.contains(&n.as_str()))
        .collect()
}

#[test]
fn check_on_bad_input_keeps_the_existing_report() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"ctbt\": 1, \"name\": 3}").unwrap();
    let report = dir.path().join("report.json");
    for format in ["json", "text"] {
        std::fs::write(&report, OLD).unwrap();
        let out = ctbt()
            .args(["check", bad.to_str().unwrap(), "--format", format, "-o"])
            .arg(&report)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("not written"), "{err}");
        assert_eq!(std::fs::read_to_string(&report).unwrap(), OLD);
    }
    // A usage error (bad flag) never touches it either.
    let out = ctbt()
        .args(["check", bad.to_str().unwrap(), "--timeout", "-1", "-o"])
        .arg(&report)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&report).unwrap(), OLD);
    assert_eq!(
        others(dir.path(), &["bad.json", "report.json"]),
        Vec::<String>::new()
    );
}

#[test]
fn regions_replaces_the_output_whole() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("regions.json");
    std::fs::write(&report, "x".repeat(100_000)).unwrap();
    ctbt()
        .args(["regions", "--format", "json", "-o"])
        .arg(&report)
        .arg(spec("thermostat.json"))
        .assert()
        .success();
    let text = std::fs::read_to_string(&report).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).expect("whole JSON, no leftovers");
    assert!(v.is_object());
    assert_eq!(others(dir.path(), &["regions.json"]), Vec::<String>::new());
}

#[test]
fn simulate_writes_nothing_when_a_flag_is_bad() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let out_file = dir.path().join("out.json");
    std::fs::write(&csv, OLD).unwrap();
    for bad in [
        vec!["--rtol", "-1"],
        vec!["--timeout", "-1"],
        vec!["--horizon", "0"],
        vec!["--jobs", "0"],
    ] {
        let out = ctbt()
            .arg("simulate")
            .arg(spec("thermostat.json"))
            .args(["--from", "x=10", "--trajectories"])
            .arg(&csv)
            .arg("-o")
            .arg(&out_file)
            .args(&bad)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        assert_eq!(std::fs::read_to_string(&csv).unwrap(), OLD, "{bad:?}");
        assert!(!out_file.exists(), "{bad:?}");
    }
    // A bad --from is found after the spec is read, still before writing.
    let out = ctbt()
        .arg("simulate")
        .arg(spec("thermostat.json"))
        .args(["--from", "nope=1", "--trajectories"])
        .arg(&csv)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), OLD);
    // The two outputs may not be one file.
    let out = ctbt()
        .arg("simulate")
        .arg(spec("thermostat.json"))
        .args(["--from", "x=10", "--trajectories"])
        .arg(&csv)
        .arg("-o")
        .arg(&csv)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), OLD);
    // And a good run writes both.
    ctbt()
        .arg("simulate")
        .arg(spec("thermostat.json"))
        .args(["--from", "x=10", "--horizon", "5", "--trajectories"])
        .arg(&csv)
        .arg("-o")
        .arg(&out_file)
        .assert()
        .success();
    assert!(std::fs::read_to_string(&csv).unwrap().starts_with("run,"));
    assert!(out_file.exists());
    assert_eq!(
        others(dir.path(), &["t.csv", "out.json"]),
        Vec::<String>::new()
    );
}

#[test]
fn import_failure_keeps_the_existing_output() {
    let dir = tempfile::tempdir().unwrap();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/btcpp");
    let out_file = dir.path().join("spec.json");
    std::fs::write(&out_file, OLD).unwrap();
    let out = ctbt()
        .args(["import", "bt-cpp"])
        .arg(fixtures.join("parallel.xml"))
        .arg("--leaves")
        .arg(fixtures.join("leaves.json"))
        .arg("-o")
        .arg(&out_file)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(std::fs::read_to_string(&out_file).unwrap(), OLD);
}

#[test]
fn unwritable_output_is_exit_2_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = ctbt()
        .args(["regions", "-o"])
        .arg(dir.path().join("missing/dir/out.txt"))
        .arg(spec("thermostat.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write"));
    let out = ctbt()
        .args(["regions", "-o"])
        .arg(dir.path())
        .arg(spec("thermostat.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("is a directory"));
}

/// Runs the binary with stdout a pipe whose read end is already closed;
/// returns (exit code, stderr).
fn with_closed_stdout(args: &[&str]) -> (Option<i32>, String) {
    let bin = assert_cmd::cargo::cargo_bin("ctbt");
    let mut child = StdCommand::new(bin)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before any output
    let start = std::time::Instant::now();
    let out = child.wait_with_output().unwrap();
    assert!(start.elapsed() < Duration::from_secs(120));
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn a_closed_pipe_ends_quietly() {
    let s = spec("thermostat.json");
    let s = s.to_str().unwrap();
    for args in [
        vec!["regions", s],
        vec!["graph", s],
        vec!["schema", "spec"],
        vec!["simulate", s, "--from", "x=10", "--horizon", "5"],
    ] {
        let (code, err) = with_closed_stdout(&args);
        assert_eq!(code, Some(0), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!err.contains("failed printing"), "{args:?}: {err}");
    }
    // check keeps its verdict's exit code.
    let expected = ctbt().args(["check", s]).output().unwrap().status.code();
    let (code, err) = with_closed_stdout(&["check", s]);
    assert_eq!(code, expected, "{err}");
    assert!(matches!(code, Some(0) | Some(1)));
    assert!(!err.contains("panicked"), "{err}");
}

/// Standard error that cannot be written (full, or a pipe whose reader
/// has gone) loses the messages, not the exit code: 2 for bad input, the
/// verdict's code otherwise, never a panic (101).
#[test]
fn an_unwritable_standard_error_keeps_the_exit_code() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"ctbt\": 1,}").unwrap();
    let bad = bad.to_str().unwrap().to_string();
    let s = spec("thermostat.json");
    let s = s.to_str().unwrap().to_string();
    let expected = ctbt().args(["check", &s]).output().unwrap().status.code();
    let cases: [(Vec<&str>, Option<i32>); 4] = [
        (vec!["check", &bad], Some(2)),
        (vec!["check", &s, "--jobs", "64"], expected),
        (vec!["check", &s], expected),
        (vec!["simulate", &s, "--horizon", "-1"], Some(2)),
    ];
    for (args, want) in &cases {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let bin = assert_cmd::cargo::cargo_bin("ctbt");
        let out = StdCommand::new(&bin)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::from(full))
            .status()
            .unwrap();
        assert_eq!(out.code(), *want, "{args:?} with standard error full");
        // A pipe whose reader is gone before anything is written.
        let mut child = StdCommand::new(&bin)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stderr.take());
        assert_eq!(
            child.wait().unwrap().code(),
            *want,
            "{args:?} with standard error closed"
        );
    }
}
