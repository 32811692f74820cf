//! Bounds printed for reading (`expr::decimal`): short, and on the
//! safe side of the number they bound, exactly.

mod common;
use common::*;
use ctbt::internals::checks::decimal_ge;
use ctbt::internals::decimal::{lower_short, shortest, upper_short, SHORT_DIGITS};
use proptest::prelude::*;

/// Significant digits of a printed decimal (`1.25e-8`, `-0.0012`, `300`).
fn significant_digits(s: &str) -> usize {
    let mantissa = s.split('e').next().unwrap();
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    let digits = digits.trim_start_matches('0');
    // Trailing zeros of an integer are not significant.
    let digits = if mantissa.contains('.') {
        digits
    } else {
        digits.trim_end_matches('0')
    };
    digits.len().max(1)
}

/// `s` in fixed notation (exactly), for `decimal_ge`.
fn fixed(s: &str) -> String {
    let Some((mantissa, exp)) = s.split_once('e') else {
        return s.to_string();
    };
    let exp: i32 = exp.parse().unwrap();
    let (sign, mantissa) = match mantissa.strip_prefix('-') {
        Some(m) => ("-", m),
        None => ("", mantissa),
    };
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let digits = format!("{int}{frac}");
    // The point after `int.len() + exp` digits.
    let point = int.len() as i32 + exp;
    if point <= 0 {
        format!("{sign}0.{}{digits}", "0".repeat((-point) as usize))
    } else if point as usize >= digits.len() {
        format!(
            "{sign}{digits}{}",
            "0".repeat(point as usize - digits.len())
        )
    } else {
        let (a, b) = digits.split_at(point as usize);
        format!("{sign}{a}.{b}")
    }
}

fn any_finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("finite", |x| x.is_finite()),
        -1e6..1e6f64,
        -1.0..1.0f64,
        (0u32..=9_999_999, -12i32..12).prop_map(|(m, e)| m as f64 * 10f64.powi(e)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn an_upper_bound_prints_at_or_above_the_number(x in any_finite()) {
        let s = upper_short(x);
        prop_assert!(decimal_ge(&fixed(&s), x), "{s} < {x}");
        let back: f64 = s.parse().unwrap();
        prop_assert!(back >= x, "{s} reads back below {x}");
        prop_assert!(significant_digits(&s) <= SHORT_DIGITS, "{s}");
        prop_assert!(s.len() <= 14, "{s} is {} characters", s.len());
        // Tight: within one unit of the last of SHORT_DIGITS digits.
        if back.is_finite() && x != 0.0 {
            prop_assert!((back - x).abs() <= 1.0001e-6 * x.abs(), "{s} is far from {x}");
        }
    }

    #[test]
    fn a_lower_bound_prints_at_or_below_the_number(x in any_finite()) {
        let s = lower_short(x);
        let negated = match s.strip_prefix('-') {
            Some(m) => m.to_string(),
            None if s == "0" => s.clone(),
            None => format!("-{s}"),
        };
        prop_assert!(decimal_ge(&fixed(&negated), -x), "{s} > {x}");
        let back: f64 = s.parse().unwrap();
        prop_assert!(back <= x, "{s} reads back above {x}");
        prop_assert!(significant_digits(&s) <= SHORT_DIGITS, "{s}");
        prop_assert!(s.len() <= 14, "{s} is {} characters", s.len());
        if back.is_finite() && x != 0.0 {
            prop_assert!((back - x).abs() <= 1.0001e-6 * x.abs(), "{s} is far from {x}");
        }
    }

    /// A point reads back exactly, in no more digits than Rust's shortest
    /// form, and in at most 24 characters (no runs of zeros).
    #[test]
    fn a_point_prints_its_shortest_round_trip_form(x in any_finite()) {
        let s = shortest(x);
        prop_assert_eq!(s.parse::<f64>().unwrap(), x, "{}", s);
        let digits = |t: &str| significant_digits(&format!("{:e}", t.parse::<f64>().unwrap()));
        prop_assert_eq!(significant_digits(&s), digits(&s).max(1), "{}", s);
        prop_assert!(s.len() <= 24, "{} is {} characters", s, s.len());
    }

    /// A number that is its own short decimal prints as that decimal.
    #[test]
    fn short_exact_numbers_print_as_written(m in 0i64..=9_999_999, e in -3i32..4) {
        let x = m as f64 * 2f64.powi(e);
        if format!("{x:e}").split('e').next().unwrap().replace(['.', '-'], "").trim_end_matches('0').len() <= SHORT_DIGITS
            && ctbt::internals::checks::is_its_decimal(x)
        {
            prop_assert_eq!(upper_short(x).parse::<f64>().unwrap(), x);
            prop_assert_eq!(lower_short(x).parse::<f64>().unwrap(), x);
        }
    }
}

#[test]
fn the_fixed_helper_is_exact() {
    assert_eq!(fixed("-3.576279e-8"), "-0.00000003576279");
    assert_eq!(fixed("1.234568e7"), "12345680");
    assert_eq!(fixed("1e-300").len(), 302);
    assert_eq!(significant_digits("-0.00001234567"), 7);
    assert_eq!(significant_digits("300"), 1);
}

// ---- End to end: the messages ctbt prints ------------------------------

fn fixture(name: &str) -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/verdicts")
        .join(name)
}

fn stdout(args: &[&str], spec: &std::path::Path) -> String {
    let out = ctbt().args(args).arg(spec).output().unwrap();
    String::from_utf8(out.stdout).unwrap()
}

/// The issue's `V ∈ [-0.000000035762786843029915, 0.9000000596046447]`:
/// lamp B of the kitchen prints its V range and τ short, each on its safe
/// side of the number, and τ at or above the report's value, exactly.
#[test]
fn exit_time_messages_print_v_and_tau_short_and_outward() {
    let text = stdout(&["check"], &spec("kitchen.json"));
    let lamp_b = text
        .lines()
        .find(|l| l.contains("theorem4.exit_time   lamp_b"))
        .unwrap_or_else(|| panic!("no lamp_b line:\n{text}"));
    assert!(
        lamp_b.contains("V ∈ [-3.576279e-8, 0.9000001] there, so τ ≤ 2.571429"),
        "{lamp_b}"
    );
    let json = stdout(&["check", "--format", "json"], &spec("kitchen.json"));
    let report: serde_json::Value = serde_json::from_str(&json).unwrap();
    for line in text.lines().filter(|l| l.contains("so τ ≤ ")) {
        let leaf = line
            .split_whitespace()
            .nth(2)
            .unwrap()
            .trim_end_matches(':');
        let printed = line.rsplit("so τ ≤ ").next().unwrap();
        let tau = report["bounds"]["tau"][leaf]["value"].as_f64().unwrap();
        assert!(
            decimal_ge(&fixed(printed), tau),
            "{printed} < {tau} for {leaf}"
        );
        assert!(significant_digits(printed) <= SHORT_DIGITS, "{line}");
        let range = line
            .split("V ∈ [")
            .nth(1)
            .unwrap()
            .split(']')
            .next()
            .unwrap();
        for bound in range.split(", ") {
            assert!(significant_digits(bound) <= SHORT_DIGITS, "{line}");
        }
    }
}

/// Numbers in fixed notation with a run of leading zeros (`0.0000000596`;
/// short forms switch to `5.96e-8` below 10⁻⁵) or more digits than an f64
/// has (17) are the every-digit forms the issue saw.
fn long_numbers(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
        .filter(|t| t.chars().any(|c| c.is_ascii_digit()))
        .filter(|t| {
            let t = t.trim_start_matches('-');
            t.starts_with("0.00000") || significant_digits(t) > 17
        })
        .map(str::to_string)
        .collect()
}

/// Witnesses (points) print their shortest round-trip form: the text shows
/// the very coordinates of the JSON report, and no message prints a run of
/// zeros — with refutations, assumptions and simulation evidence.
#[test]
fn witnesses_and_evidence_print_short_and_exact() {
    let cases = [
        (spec("pendulum-published.json"), vec![]),
        (fixture("assumed-wrong.json"), vec!["--simulate", "20"]),
        (fixture("decay-proved.json"), vec!["--simulate", "20"]),
    ];
    for (path, extra) in cases {
        let mut args = vec!["check"];
        args.extend(&extra);
        let text = stdout(&args, &path);
        assert!(text.contains("verdict: "), "{text}");
        assert!(
            long_numbers(&text).is_empty(),
            "{:?} in:\n{text}",
            long_numbers(&text)
        );
        args.extend(["--format", "json"]);
        let report: serde_json::Value = serde_json::from_str(&stdout(&args, &path)).unwrap();
        let witnesses: Vec<&str> = text
            .lines()
            .filter_map(|l| l.trim_start().strip_prefix("witness: "))
            .collect();
        let expected: Vec<&serde_json::Value> = report["checks"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|c| c.get("witness"))
            .collect();
        assert_eq!(witnesses.len(), expected.len(), "{text}");
        for (shown, json) in witnesses.iter().zip(expected) {
            for pair in shown.split(", ") {
                let (name, value) = pair.split_once(" = ").unwrap();
                let exact = json[name].as_f64().unwrap();
                assert_eq!(value.parse::<f64>().unwrap(), exact, "{pair}");
                assert_eq!(*value, shortest(exact), "{pair}");
            }
        }
    }
}

#[test]
fn the_long_number_detector_finds_the_issues_forms() {
    assert_eq!(
        long_numbers("V ∈ [-0.000000035762786843029915, 0.9000000596046447]"),
        vec!["-0.000000035762786843029915"]
    );
    assert_eq!(
        long_numbers("x = 1.0000000000000002, τ ≤ 2.571429"),
        Vec::<String>::new()
    );
    assert_eq!(
        long_numbers("t = 123456789012345678901"),
        vec!["123456789012345678901"]
    );
}
