//! `ctbt eval` at scale: streamed input (JSON lines, CSV) and output (JSON
//! lines, CSV with chosen columns) say exactly what the report's
//! per-state object says; `-o` is written whole or not at all; a closed
//! pipe ends the command quietly.

mod common;

use common::*;
use ctbt::eval::{FieldEvaluator, Point, PointEvaluator};
use ctbt::report::PointReport;
use std::io::{BufRead, BufReader, Write};
use std::process::Stdio;

/// States over the shipped spec's domain, some on round values where
/// predicates tie.
fn states(design: &ctbt::Design, n: usize) -> Vec<Vec<f64>> {
    let mut rng = ctbt::sim::SplitMix64::new(11);
    (0..n)
        .map(|_| {
            design
                .model
                .domain
                .iter()
                .map(|b| {
                    let (lo, hi) = b.expect("shipped specs have a domain");
                    let u = rng.next_f64();
                    if u < 0.2 {
                        lo + (hi - lo) * (u * 20.0).floor() / 4.0
                    } else {
                        lo + u * (hi - lo)
                    }
                })
                .collect()
        })
        .collect()
}

/// The per-state objects as the report serialises them, one per line:
/// what `ctbt eval --format json` printed before it streamed.
fn report_lines(design: &ctbt::Design, states: &[Vec<f64>]) -> String {
    let mut evaluator = PointEvaluator::new(design);
    let fields = FieldEvaluator::new(design);
    let mut point = Point::new(design);
    let mut out = String::new();
    for s in states {
        evaluator.evaluate(s, &mut point);
        let r = PointReport::new(design, &fields, s, &point);
        out += &(serde_json::to_string(&r).unwrap() + "\n");
    }
    out
}

fn as_csv(names: &[&str], states: &[Vec<f64>]) -> String {
    let mut out = names.join(",") + "\n";
    for s in states {
        let row: Vec<String> = s.iter().map(|x| x.to_string()).collect();
        out += &(row.join(",") + "\n");
    }
    out
}

fn as_json_lines(names: &[&str], states: &[Vec<f64>]) -> String {
    states
        .iter()
        .map(|s| {
            let obj: serde_json::Map<String, serde_json::Value> = names
                .iter()
                .zip(s)
                .map(|(n, x)| (n.to_string(), serde_json::json!(x)))
                .collect();
            serde_json::to_string(&obj).unwrap() + "\n"
        })
        .collect()
}

fn as_json_array(names: &[&str], states: &[Vec<f64>]) -> String {
    let lines = as_json_lines(names, states);
    format!("[{}]", lines.trim_end().replace('\n', ",\n"))
}

fn eval(spec_path: &std::path::Path, input: &str, args: &[&str]) -> String {
    let out = ctbt()
        .args(["eval", "--states", "-"])
        .arg(spec_path)
        .args(args)
        .write_stdin(input.to_string())
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn streamed_output_equals_the_report_objects_for_every_input_format() {
    for name in ["kitchen.json", "pendulum-published.json"] {
        let design = ctbt::Design::new(ctbt::spec::load(&spec(name)).unwrap());
        let xs = states(&design, 300);
        let want = report_lines(&design, &xs);
        let names = design.model.state_names();
        for input in [
            as_json_array(&names, &xs),
            as_json_lines(&names, &xs),
            as_csv(&names, &xs),
        ] {
            for format in ["json", "jsonl"] {
                let got = eval(&spec(name), &input, &["--format", format]);
                assert_eq!(
                    got,
                    want,
                    "{name}, --format {format}, input {}",
                    &input[..20]
                );
            }
        }
    }
}

#[test]
fn chosen_columns_in_csv_and_json_lines_agree_with_the_full_objects() {
    let design = ctbt::Design::new(ctbt::spec::load(&spec("kitchen.json")).unwrap());
    let xs = states(&design, 200);
    let full: Vec<serde_json::Value> = report_lines(&design, &xs)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let names = design.model.state_names();
    let input = as_csv(&names, &xs);

    let active = eval(
        &spec("kitchen.json"),
        &input,
        &["--format", "csv", "--only", "active"],
    );
    let mut lines = active.lines();
    assert_eq!(lines.next(), Some("active"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), xs.len());
    for (row, obj) in rows.iter().zip(&full) {
        assert_eq!(*row, obj["active"].as_str().unwrap());
    }

    // Columns come in their fixed order whatever order --only lists them.
    let picked = eval(
        &spec("kitchen.json"),
        &input,
        &["--format", "jsonl", "--only", "operating,state"],
    );
    for (line, obj) in picked.lines().zip(&full) {
        let want = serde_json::json!({"state": obj["state"], "operating": obj["operating"]});
        assert_eq!(line, serde_json::to_string(&want).unwrap());
    }

    // CSV with every column: the state as given, statuses by node name.
    let csv = eval(&spec("kitchen.json"), &input, &["--format", "csv"]);
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for (line, obj) in lines.zip(&full) {
        let fields: Vec<&str> = line.split(',').collect();
        assert_eq!(fields.len(), header.len());
        for (h, f) in header.iter().zip(&fields) {
            let want = match h.split_once('.') {
                Some((group, key)) => obj[group][key].clone(),
                None if *h == "operating" => {
                    let leaves: Vec<&str> = obj["operating"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|l| l.as_str().unwrap())
                        .collect();
                    serde_json::json!(leaves.join(";"))
                }
                None if *h == "active" => obj["active"].clone(),
                None => obj["state"][*h].clone(),
            };
            match want {
                serde_json::Value::String(s) => assert_eq!(*f, s, "{h}"),
                v => assert_eq!(f.parse::<f64>().unwrap(), v.as_f64().unwrap(), "{h}"),
            }
        }
    }
}

#[test]
fn only_is_refused_with_text_output() {
    ctbt()
        .args(["eval", "--states", "-", "--only", "active"])
        .arg(spec("thermostat.json"))
        .write_stdin("[]")
        .assert()
        .code(2)
        .stderr(predicates::str::contains("--only chooses the columns"));
    ctbt()
        .args([
            "eval", "--states", "-", "--format", "csv", "--only", "nosuch",
        ])
        .arg(spec("thermostat.json"))
        .write_stdin("[]")
        .assert()
        .code(2)
        .stderr(predicates::str::contains(
            "possible values: state, status, active",
        ));
}

#[test]
fn an_output_file_is_written_whole_or_not_at_all() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("out.csv");
    std::fs::write(&target, "old\n").unwrap();
    let run = |input: &str| {
        ctbt()
            .args([
                "eval", "--states", "-", "--format", "csv", "--only", "active",
            ])
            .arg(spec("thermostat.json"))
            .arg("-o")
            .arg(&target)
            .write_stdin(input.to_string())
            .output()
            .unwrap()
    };
    // A bad state after many good ones: exit 2, the old file untouched.
    let mut input = "x\n".to_string() + &"20\n".repeat(100_000);
    input += "hot\n";
    let out = run(&input);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("`hot` (column `x`)") && stderr.contains("<stdin>:100002:1"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "old\n");
    let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "a temporary file was left behind");

    let out = run("x\n10\n25\n");
    assert_eq!(out.status.code(), Some(0));
    assert!(out.stdout.is_empty());
    assert_eq!(
        std::fs::read_to_string(&target).unwrap(),
        "active\nheat\ncool\n"
    );
}

#[test]
fn a_closed_pipe_ends_the_stream_quietly() {
    let bin = assert_cmd::cargo::cargo_bin("ctbt");
    let mut child = std::process::Command::new(bin)
        .args(["eval", "--states", "-", "--format", "jsonl"])
        .arg(spec("thermostat.json"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // More output than any pipe buffers, so the writer meets the closed pipe.
    let feeder = std::thread::spawn(move || {
        let _ = stdin.write_all(b"x\n");
        for _ in 0..200_000 {
            if stdin.write_all(b"21.5\n").is_err() {
                break;
            }
        }
    });
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    assert!(first.starts_with("{\"state\":"), "{first}");
    // The reader is dropped here: the pipe is closed.
    let out = child.wait_with_output().unwrap();
    feeder.join().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(String::from_utf8_lossy(&out.stderr), "");
}

/// A value that is not a finite number (here `-exp(100 x)` overflowing) is
/// written as the format allows and said once on standard error, with
/// the first state and the value; finite output says nothing.
#[test]
fn non_finite_values_are_said_once() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(spec("thermostat.json"))
        .unwrap()
        .replace(r#""u": "-1""#, r#""u": "-exp(x*100)""#);
    assert!(
        text.contains("-exp(x*100)"),
        "the thermostat's cool leaf drives u = -1"
    );
    let path = dir.path().join("overflow.json");
    std::fs::write(&path, text).unwrap();
    for format in ["json", "csv", "text"] {
        let out = ctbt()
            .arg("eval")
            .arg(&path)
            .args(["--states", "-", "--format", format])
            .write_stdin(r#"[{"x": 25}, {"x": 10}, {"x": 30}]"#)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.matches("warning:").count(), 1, "{format}: {err}");
        assert!(err.contains("2 of 3 states"), "{format}: {err}");
        assert!(err.contains("first: state 1, u = -inf"), "{format}: {err}");
    }
    let out = ctbt()
        .arg("eval")
        .arg(&path)
        .args(["--states", "-", "--format", "csv"])
        .write_stdin(r#"[{"x": 10}]"#)
        .output()
        .unwrap();
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
