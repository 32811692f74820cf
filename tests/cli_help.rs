//! What `--help` and the completions promise: each command's `--format`
//! lists exactly the formats it writes, and clap refuses the others (exit 2)
//! naming the valid ones.

mod common;
use common::*;

/// Every command with `--format`, its arguments for a run that gets past
/// parsing, and the formats it writes.
fn commands() -> Vec<(&'static str, Vec<String>, &'static [&'static str])> {
    let s = spec("thermostat.json").display().to_string();
    vec![
        ("check", vec![s.clone()], &["text", "json", "sarif", "html"]),
        ("regions", vec![s.clone()], &["text", "json"]),
        ("graph", vec![s.clone()], &["text", "json"]),
        (
            "simulate",
            vec![s.clone(), "--from".into(), "x=10".into()],
            &["text", "json"],
        ),
        (
            "eval",
            vec![s, "--states".into(), "-".into()],
            &["text", "json", "jsonl", "csv"],
        ),
    ]
}

fn stdout_of(args: &[&str]) -> String {
    let out = ctbt().args(args).output().expect("ctbt runs");
    assert_eq!(out.status.code(), Some(0), "{args:?}");
    String::from_utf8(out.stdout).expect("utf-8 help")
}

/// The `--format` entry of a help text: from its line to the next option.
fn format_entry(help: &str) -> String {
    let start = help
        .find("--format <FORMAT>")
        .unwrap_or_else(|| panic!("no --format in:\n{help}"));
    let rest = &help[start..];
    let end = rest[1..].find("\n  -").map_or(rest.len(), |i| i + 1);
    rest[..end].to_string()
}

/// The possible values a help entry lists, inline (`-h`, or `--help`
/// without value descriptions) or as a `Possible values:` list.
fn listed_values(entry: &str) -> Vec<String> {
    if let Some(i) = entry.find("[possible values: ") {
        let tail = &entry[i + "[possible values: ".len()..];
        let list = &tail[..tail.find(']').expect("closing ]")];
        return list.split(", ").map(str::to_string).collect();
    }
    let i = entry.find("Possible values:").expect("a list of values");
    entry[i..]
        .lines()
        .skip(1)
        .map_while(|l| l.trim().strip_prefix("- "))
        .map(|l| l.split(':').next().unwrap().trim().to_string())
        .collect()
}

#[test]
fn each_commands_help_lists_exactly_its_formats() {
    for (cmd, _, formats) in commands() {
        for flag in ["-h", "--help"] {
            let help = stdout_of(&[cmd, flag]);
            let values = listed_values(&format_entry(&help));
            assert_eq!(values, formats, "`ctbt {cmd} {flag}` lists {values:?}");
        }
    }
}

#[test]
fn an_unsupported_format_is_refused_by_clap_with_the_valid_ones() {
    for (cmd, args, formats) in commands() {
        for bad in ["sarif", "html", "csv", "xml"] {
            if formats.contains(&bad) {
                continue;
            }
            let out = ctbt()
                .arg(cmd)
                .args(&args)
                .args(["--format", bad])
                .write_stdin("[]")
                .output()
                .expect("ctbt runs");
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{cmd} --format {bad}: {err}");
            assert!(
                err.contains(&format!("invalid value '{bad}' for '--format <FORMAT>'")),
                "{cmd} --format {bad}: {err}"
            );
            let listed = format!("[possible values: {}]", formats.join(", "));
            assert!(err.contains(&listed), "{cmd} --format {bad}: {err}");
            if matches!(bad, "sarif" | "html") {
                let tip = format!("tip: --format {bad} is for `ctbt check`");
                assert!(err.contains(&tip), "{cmd} --format {bad}: {err}");
            }
        }
    }
}

#[test]
fn every_supported_format_is_accepted() {
    let dir = tempfile::tempdir().unwrap();
    for (cmd, args, formats) in commands() {
        for format in formats {
            // check --format html needs no terminal; every output to a file.
            let out_file = dir.path().join(format!("{cmd}.{format}"));
            let out = ctbt()
                .arg(cmd)
                .args(&args)
                .args(["--format", format, "-o"])
                .arg(&out_file)
                .write_stdin("[{\"x\": 25}]")
                .output()
                .expect("ctbt runs");
            // The thermostat's gate fails (exit 1): still a written report.
            let expected = if cmd == "check" { Some(1) } else { Some(0) };
            assert_eq!(
                out.status.code(),
                expected,
                "{cmd} --format {format}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(out_file.exists(), "{cmd} --format {format} wrote nothing");
        }
    }
}

/// The fish completions name, per command, the values of its `--format`.
#[test]
fn completions_offer_each_commands_own_formats() {
    let script = stdout_of(&["completions", "fish"]);
    for (cmd, _, formats) in commands() {
        let needle = format!("__fish_ctbt_using_subcommand {cmd}\" -l format");
        let start = script
            .find(&needle)
            .unwrap_or_else(|| panic!("no fish completion of {cmd} --format"));
        let rest = &script[start..];
        let values_at = rest.find(" -a \"").expect("a value list") + " -a \"".len();
        let list = &rest[values_at..];
        let list = &list[..list.find("\"\n").expect("end of the value list")];
        let values: Vec<&str> = list
            .lines()
            .map(|l| l.split("\\t").next().unwrap())
            .collect();
        assert_eq!(values, formats, "fish completion of {cmd} --format");
    }
}

/// The commands that sample states or simulate, and one default each.
#[test]
fn every_command_shows_the_same_seed_and_horizon_defaults() {
    for cmd in ["check", "simulate", "plot"] {
        let help = stdout_of(&[cmd, "-h"]);
        for (flag, default) in [
            ("--seed <S>", "[default: 0]"),
            ("--horizon <T>", "[default: 30]"),
        ] {
            let line = help
                .lines()
                .find(|l| l.contains(flag))
                .unwrap_or_else(|| panic!("no {flag} in `ctbt {cmd} -h`"));
            assert!(line.ends_with(default), "`ctbt {cmd} -h`: {line}");
        }
    }
}

/// The defaults are the ones used: `check --simulate` without `--seed` or
/// `--horizon` reports seed 0 and horizon 30, and `simulate` without them
/// runs as with `--seed 0 --horizon 30`.
#[test]
fn the_default_seed_and_horizon_are_the_ones_used() {
    let s = spec("thermostat.json");
    let out = ctbt()
        .args(["check", "--format", "json", "--simulate", "3"])
        .arg(&s)
        .output()
        .unwrap();
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("a JSON report");
    assert_eq!(report["evidence"]["seed"], 0, "{}", report["evidence"]);
    assert_eq!(
        report["evidence"]["horizon"], 30.0,
        "{}",
        report["evidence"]
    );
    let out = ctbt()
        .args(["simulate", "--format", "json", "--samples", "1"])
        .arg(&s)
        .output()
        .unwrap();
    let sim: serde_json::Value = serde_json::from_slice(&out.stdout).expect("a JSON simulation");
    let explicit = ctbt()
        .args([
            "simulate",
            "--format",
            "json",
            "--samples",
            "1",
            "--seed",
            "0",
            "--horizon",
            "30",
        ])
        .arg(&s)
        .output()
        .unwrap();
    let explicit: serde_json::Value = serde_json::from_slice(&explicit.stdout).unwrap();
    assert_eq!(sim, explicit, "the defaults are --seed 0 --horizon 30");
    assert_eq!(sim["runs"][0]["t_end"], 30.0);
}
