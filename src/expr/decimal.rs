//! Decimals for reading: an exact comparison of a decimal with an f64,
//! bounds printed short on their safe side, and points printed in their
//! shortest round-trip form. Every message that shows a number goes
//! through here, from `checks`, `sim` and `report` alike (so it sits in the
//! lowest stage: it knows nothing but f64 and decimal text).
//!
//! An upper bound (τ, t′, the top of V's range) is printed as a decimal ≥
//! the number, a lower bound as one ≤ it, each with at most
//! [`SHORT_DIGITS`] significant digits: the shortest round-trip form when
//! it is that short and already on the right side, else the number rounded
//! away from the side it bounds at [`SHORT_DIGITS`] digits. Comparisons are
//! exact (on the binary value), so `0.9000000596046447` as an upper bound
//! prints `0.9000001`, and `-0.000000035762786843029915` as a lower bound
//! `-3.576279e-8`. A point (a witness coordinate) bounds nothing: it prints
//! in the shortest form that reads back to the same f64. The JSON report
//! keeps every digit; these forms are for messages, text and HTML.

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

/// An upper bound that is a literal of a query (ctbt's solver reads the
/// f64 `x` as its shortest decimal, so the fact proved is "≤ that
/// decimal"): that decimal when it is short, else an [`upper_short`] form
/// above both it and `x` (`0.1` stays `0.1`, not `0.1000001`).
pub fn upper_of_literal(x: f64) -> String {
    let exact = shortest(x);
    if !x.is_finite() || digit_count(parse_exponential(&format!("{:e}", x.abs())).0) <= SHORT_DIGITS
    {
        return exact;
    }
    // The decimal lies within half an ulp of x: one float up covers it.
    upper_short(step_float(x, true))
}

/// A lower bound that is a literal of a query: see [`upper_of_literal`].
pub fn lower_of_literal(x: f64) -> String {
    let exact = shortest(x);
    if !x.is_finite() || digit_count(parse_exponential(&format!("{:e}", x.abs())).0) <= SHORT_DIGITS
    {
        return exact;
    }
    lower_short(step_float(x, false))
}

/// The neighbouring float of a finite `x`, up or down.
fn step_float(x: f64, up: bool) -> f64 {
    if x == 0.0 {
        let tiny = f64::from_bits(1);
        return if up { tiny } else { -tiny };
    }
    let bits = x.to_bits();
    let away_from_zero = (x > 0.0) == up;
    f64::from_bits(if away_from_zero { bits + 1 } else { bits - 1 })
}

/// The shortest decimal that reads back as `x`, for a point (a witness
/// coordinate, a time): `1.0000000000000002`, `0.5`, `-3.5762786843029915e-8`
/// (fixed notation from 10⁻⁵ to below 10⁷, as bounds). `inf`, `-inf`, `NaN`.
pub fn shortest(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let text = render(parse_exponential(&format!("{:e}", x.abs())));
    if x < 0.0 {
        format!("-{text}")
    } else {
        text
    }
}

/// `name = value, …` for a point, each coordinate [`shortest`].
pub fn point<'a>(coordinates: impl IntoIterator<Item = (&'a str, f64)>) -> String {
    coordinates
        .into_iter()
        .map(|(name, x)| format!("{name} = {}", shortest(x)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `(1, 0.5)` for a point whose coordinates have no names at hand (in
/// the order of the state variables), each [`shortest`].
pub fn tuple(coordinates: &[f64]) -> String {
    let parts: Vec<String> = coordinates.iter().map(|&x| shortest(x)).collect();
    format!("({})", parts.join(", "))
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

/// Exactly: is the decimal `s` (as `{}` prints an f64: no exponent) ≥ x?
pub fn decimal_ge(s: &str, x: f64) -> bool {
    // `{:.1100}` prints the exact binary value (Rust's float formatting is
    // exact at any precision; 1074 fraction digits suffice for any f64).
    let exact = format!("{x:.1100}");
    match (s.starts_with('-'), exact.starts_with('-')) {
        (false, true) => true,
        (true, false) => false,
        (false, false) => cmp_magnitude(s, &exact) != std::cmp::Ordering::Less,
        (true, true) => cmp_magnitude(&s[1..], &exact[1..]) != std::cmp::Ordering::Greater,
    }
}

/// Compares two unsigned fixed-point decimals `123.45`.
fn cmp_magnitude(a: &str, b: &str) -> std::cmp::Ordering {
    let split = |s: &str| {
        let (i, f) = s.split_once('.').unwrap_or((s, ""));
        let i = i.trim_start_matches('0').to_string();
        let f = f.trim_end_matches('0').to_string();
        (i, f)
    };
    let (ai, af) = split(a);
    let (bi, bf) = split(b);
    ai.len()
        .cmp(&bi.len())
        .then_with(|| ai.cmp(&bi))
        .then_with(|| {
            let n = af.len().max(bf.len());
            let pad = |f: &str| format!("{f:0<n$}");
            pad(&af).cmp(&pad(&bf))
        })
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

    #[test]
    fn points_print_their_shortest_round_trip_form() {
        assert_eq!(shortest(1.0000000000000002), "1.0000000000000002");
        assert_eq!(
            shortest(-0.000000035762786843029915),
            "-3.5762786843029915e-8"
        );
        assert_eq!(shortest(0.5), "0.5");
        assert_eq!(shortest(-0.0), "0");
        assert_eq!(shortest(3e10), "3e10");
        assert_eq!(shortest(f64::NEG_INFINITY), "-inf");
        for x in [
            0.1,
            1e-300,
            -2.5e-7,
            123456.78,
            9.87654321e12,
            f64::MAX,
            5e-324,
        ] {
            assert_eq!(shortest(x).parse::<f64>().unwrap(), x, "{x}");
        }
        assert_eq!(point([("x", 1.0), ("y", 0.1)]), "x = 1, y = 0.1");
        assert_eq!(tuple(&[1.0, -2.5e-9]), "(1, -2.5e-9)");
    }

    #[test]
    fn literal_bounds_print_the_decimal_they_stand_for() {
        // The decimals 0.01 and 0.1, which the solver proved, not their f64s.
        assert_eq!(lower_of_literal(0.01), "0.01");
        assert_eq!(upper_of_literal(0.1), "0.1");
        assert_eq!(upper_of_literal(-2.5), "-2.5");
        // A long literal (from bisection) rounds outward past it.
        let lo = -5.96046446643683e-8;
        assert_eq!(lower_of_literal(lo), "-5.960465e-8");
        assert_eq!(upper_of_literal(0.9000000596046447), "0.9000001");
        assert!(decimal_ge(
            &fixed(parse_exponential("9.000001e-1")),
            0.9000000596046447
        ));
        assert_eq!(step_float(1.0, false), 0.9999999999999999);
        assert_eq!(step_float(-1.0, true), -0.9999999999999999);
        assert_eq!(step_float(0.0, false), -5e-324);
    }

    #[test]
    fn decimals_compare_exactly() {
        assert!(!decimal_ge("0.1", 0.1));
        assert!(decimal_ge("0.3", 0.3));
        // 0.3's f64 lies below 3/10, so -0.3's above -3/10.
        assert!(!decimal_ge("-0.3", -0.3));
        assert!(decimal_ge("9", 9.0) && decimal_ge("-9", -9.0));
        assert!(decimal_ge("1", -1.0) && !decimal_ge("-1", 1.0));
    }
}
