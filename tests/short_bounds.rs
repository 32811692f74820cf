//! Bounds printed for reading (`report::numbers`): short, and on the
//! safe side of the number they bound, exactly.

use ctbt::internals::checks::decimal_ge;
use ctbt::internals::report::{lower_short, upper_short, SHORT_DIGITS};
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
