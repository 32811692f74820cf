//! Numbers for reading: bounds in the shortest decimal that still bounds.
//!
//! An upper bound (τ, t′) is printed as a decimal ≥ the number, a lower
//! bound as one ≤ it, each with at most [`SHORT_DIGITS`] significant
//! digits: the shortest round-trip form when it is that short and already
//! on the right side, else the number rounded away from the side it bounds
//! at [`SHORT_DIGITS`] digits. Comparisons are exact (on the binary value),
//! so `0.9000000596046447` as an upper bound prints `0.9000001`, and
//! `-0.000000035762786843029915` as a lower bound `-3.576279e-8`. The JSON
//! report keeps every digit; these forms are for text and HTML only.

use crate::checks::upward::decimal_ge;

/// Significant digits of a printed bound.
pub const SHORT_DIGITS: usize = 7;

/// A decimal ≥ `x` with at most [`SHORT_DIGITS`] significant digits, as
/// short as it can be; `inf`, `-inf` or `NaN` for those.
pub fn upper_short(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let (m, e) = if x > 0.0 {
        magnitude(x, true)
    } else {
        magnitude(-x, false)
    };
    let text = render((m, e));
    if x < 0.0 {
        format!("-{text}")
    } else {
        text
    }
}

/// A decimal ≤ `x` with at most [`SHORT_DIGITS`] significant digits, as
/// short as it can be; `inf`, `-inf` or `NaN` for those.
pub fn lower_short(x: f64) -> String {
    let negated = upper_short(-x);
    match negated.strip_prefix('-') {
        Some(positive) => positive.to_string(),
        None if negated == "0" || negated == "NaN" => negated,
        None => format!("-{negated}"),
    }
}

/// A positive decimal mantissa × 10^(exponent − digits + 1): the digits
/// (no trailing zeros) and the exponent of the first digit.
type Decimal = (u64, i32);

/// The decimal for `x > 0` rounded up (`up`) or down, at most
/// [`SHORT_DIGITS`] digits: the shortest round-trip form if it qualifies.
fn magnitude(x: f64, up: bool) -> Decimal {
    let holds = |d: Decimal| {
        let s = fixed(d);
        if up {
            decimal_ge(&s, x)
        } else {
            decimal_ge(&format!("-{s}"), -x)
        }
    };
    let shortest = parse_exponential(&format!("{x:e}"));
    if digit_count(shortest.0) <= SHORT_DIGITS && holds(shortest) {
        return shortest;
    }
    let (mut m, mut e) = parse_exponential(&format!("{x:.*e}", SHORT_DIGITS - 1));
    // `{:.6e}` keeps trailing zeros; work with exactly SHORT_DIGITS digits.
    while digit_count(m) < SHORT_DIGITS {
        m *= 10;
    }
    if !holds((m, e)) {
        let full = 10u64.pow(SHORT_DIGITS as u32);
        if up {
            m += 1;
            if m == full {
                (m, e) = (full / 10, e + 1);
            }
        } else {
            m -= 1;
            if m < full / 10 {
                (m, e) = (full - 1, e - 1);
            }
        }
    }
    while m % 10 == 0 {
        m /= 10;
    }
    (m, e)
}

fn digit_count(m: u64) -> usize {
    m.to_string().len()
}

/// `d.ddde±x` (as `{:e}` prints a positive f64) → digits without trailing
/// zeros and the exponent.
fn parse_exponential(s: &str) -> Decimal {
    let (mantissa, exponent) = s.split_once('e').unwrap_or((s, "0"));
    let digits: String = mantissa.chars().filter(char::is_ascii_digit).collect();
    let digits = digits.trim_end_matches('0');
    let m = if digits.is_empty() {
        0
    } else {
        digits.parse().unwrap_or(0)
    };
    (m, exponent.parse().unwrap_or(0))
}

/// The decimal in fixed notation, every digit (for exact comparison).
fn fixed((m, e): Decimal) -> String {
    let digits = m.to_string();
    let k = digits.len() as i32;
    if e < 0 {
        format!("0.{}{digits}", "0".repeat((-e - 1) as usize))
    } else if e + 1 >= k {
        format!("{digits}{}", "0".repeat((e + 1 - k) as usize))
    } else {
        let (int, frac) = digits.split_at((e + 1) as usize);
        format!("{int}.{frac}")
    }
}

/// Fixed notation from 10⁻⁵ to below 10⁷ (at most 14 characters with a
/// sign), else `d.ddde±x`.
fn render((m, e): Decimal) -> String {
    if (-5..=6).contains(&e) {
        return fixed((m, e));
    }
    let digits = m.to_string();
    let (first, rest) = digits.split_at(1);
    if rest.is_empty() {
        format!("{first}e{e}")
    } else {
        format!("{first}.{rest}e{e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_issues_interval_prints_short_and_outward() {
        assert_eq!(lower_short(-0.000000035762786843029915), "-3.576279e-8");
        assert_eq!(upper_short(0.9000000596046447), "0.9000001");
    }

    #[test]
    fn short_round_trip_forms_are_kept_when_on_the_right_side() {
        assert_eq!(upper_short(9.0), "9");
        assert_eq!(upper_short(0.5), "0.5");
        // 0.1's f64 is above 1/10: fine as a lower bound, not as an upper one.
        assert_eq!(lower_short(0.1), "0.1");
        assert_eq!(upper_short(0.1), "0.1000001");
        // 0.3's f64 is below 3/10: the other way round.
        assert_eq!(upper_short(0.3), "0.3");
        assert_eq!(lower_short(0.3), "0.2999999");
        assert_eq!(upper_short(0.0), "0");
        assert_eq!(lower_short(-0.0), "0");
        assert_eq!(upper_short(-2.5), "-2.5");
        assert_eq!(lower_short(-2.5), "-2.5");
    }

    #[test]
    fn rounding_carries_into_the_exponent() {
        assert_eq!(upper_short(9.9999999), "10");
        assert_eq!(lower_short(1.00000001), "1");
        assert_eq!(lower_short(0.99999999), "0.9999999");
        assert_eq!(upper_short(2.1972245773362196), "2.197225");
        assert_eq!(lower_short(2.1972245773362196), "2.197224");
        assert_eq!(upper_short(12345678.0), "1.234568e7");
        // 1e-300's f64 lies just above 10⁻³⁰⁰.
        assert_eq!(upper_short(1e-300), "1.000001e-300");
        assert_eq!(lower_short(1e-300), "1e-300");
        assert_eq!(upper_short(f64::INFINITY), "inf");
    }
}
