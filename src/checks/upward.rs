//! Upper bounds in floating point: τ and t′ are claims "the real exit time
//! is at most this", so every f64 operation that computes them is followed
//! by a step to the next float up (outward rounding), and every printed
//! bound is a decimal at least as large as the float (never truncated;
//! messages print them short through `expr::decimal`).
//!
//! Invariant: for finite, non-negative inputs each `upper_*` result is ≥ the
//! exact real result of the operation on those inputs. A NaN input gives
//! NaN (never a number), an infinite result stays infinite; callers treat
//! both as unknown (see [`finite`]).

pub use crate::expr::decimal::decimal_ge;

/// The least f64 greater than `x` (`f64::next_up`, which needs Rust 1.86;
/// the crate's MSRV is 1.85). NaN and +∞ are returned unchanged.
pub fn next_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        return x;
    }
    if x == 0.0 {
        return f64::from_bits(1);
    }
    let bits = x.to_bits();
    f64::from_bits(if x > 0.0 { bits + 1 } else { bits - 1 })
}

/// a + b, rounded upward: the nearest sum, stepped up only when it lies
/// below the exact one (the TwoSum error term, exact in round-to-nearest).
pub fn upper_add(a: f64, b: f64) -> f64 {
    let s = a + b;
    if !s.is_finite() {
        return s;
    }
    let bb = s - a;
    let err = (a - (s - bb)) + (b - bb);
    if err > 0.0 {
        next_up(s)
    } else {
        s
    }
}

/// a − b, rounded upward.
pub fn upper_sub(a: f64, b: f64) -> f64 {
    upper_add(a, -b)
}

/// a / b, rounded upward: the nearest quotient q, stepped up when the exact
/// residual a − q·b (one fused multiply-add) shows q is below a / b.
pub fn upper_div(a: f64, b: f64) -> f64 {
    let q = a / b;
    if !q.is_finite() || b == 0.0 {
        return q;
    }
    let residual = (-q).mul_add(b, a);
    if (b > 0.0 && residual > 0.0) || (b < 0.0 && residual < 0.0) {
        next_up(q)
    } else {
        q
    }
}

/// ln x, rounded upward. `f64::ln` is not guaranteed correctly rounded
/// (libm is within 1 ulp), so two steps up.
pub fn upper_ln(x: f64) -> f64 {
    next_up(next_up(x.ln()))
}

/// τ of a progress certificate, (V_hi − V_lo)/c, rounded upward.
pub fn progress_tau(lo: f64, hi: f64, rate: f64) -> f64 {
    upper_div(upper_sub(hi, lo), rate)
}

/// τ of a decay certificate, ln(V_hi/V_lo)/λ, rounded upward.
pub fn decay_tau(lo: f64, hi: f64, rate: f64) -> f64 {
    upper_div(upper_ln(upper_div(hi, lo)), rate)
}

/// Whether `x` equals, as a real number, the shortest decimal that reads
/// back as it (the decimal ctbt takes a literal or bound to be): true for
/// 9 or 0.5, false for 0.3, whose f64 lies just below 3/10.
pub fn is_its_decimal(x: f64) -> bool {
    if !x.is_finite() {
        return false;
    }
    // `{:e}` is the shortest round-trip form; `{:.800e}` the exact binary
    // value (an f64 has at most 767 significant decimal digits).
    let mantissa = |t: String| -> (String, String) {
        let (m, e) = t.split_once('e').unwrap_or((&t, "0"));
        let m = m.replace('.', "");
        (m.trim_end_matches('0').to_string(), e.to_string())
    };
    mantissa(format!("{x:e}")) == mantissa(format!("{x:.800e}"))
}

/// The least f64 below `x` (NaN and −∞ unchanged).
pub fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

/// `Some(x)` for a finite x: a bound that is NaN or infinite is unknown.
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The float to write for the upper bound `x` so that its shortest
/// round-trip decimal (what `{}` and the JSON report print) is ≥ x: `x` itself
/// when that decimal already is, else the next float up, whose shortest
/// decimal lies above the midpoint between the two and so above x.
pub fn printable_upper(x: f64) -> f64 {
    if !x.is_finite() || decimal_ge(&format!("{x}"), x) {
        x
    } else {
        next_up(x)
    }
}

/// A short upper bound for pictures and labels: `x` rounded up to `sig`
/// significant digits (at least one), in fixed notation (`2.572` for
/// 2.5714…, `9.000` for 9). Non-finite values print as `unknown`.
pub fn upper_decimal_digits(x: f64, sig: usize) -> String {
    if !x.is_finite() {
        return "unknown".into();
    }
    let magnitude = if x == 0.0 {
        0
    } else {
        x.abs().log10().floor() as i64
    };
    let decimals = (sig.max(1) as i64 - 1 - magnitude).clamp(0, 1100) as usize;
    let s = format!("{x:.decimals$}");
    if decimal_ge(&s, x) {
        s
    } else {
        step_up(&s)
    }
}

/// The fixed-point decimal one unit in its last place above `s`.
fn step_up(s: &str) -> String {
    if let Some(m) = s.strip_prefix('-') {
        // −m + unit = −(m − unit).
        let down = step_down(m);
        let zero = down.chars().all(|c| c == '0' || c == '.');
        return if zero { down } else { format!("-{down}") };
    }
    let mut digits: Vec<u8> = s.bytes().collect();
    let mut i = digits.len();
    loop {
        if i == 0 {
            digits.insert(0, b'1');
            break;
        }
        i -= 1;
        match digits[i] {
            b'.' => continue,
            b'9' => digits[i] = b'0',
            d => {
                digits[i] = d + 1;
                break;
            }
        }
    }
    String::from_utf8(digits).unwrap_or_default()
}

/// The fixed-point decimal one unit in its last place below `s` (s > 0).
fn step_down(s: &str) -> String {
    let mut digits: Vec<u8> = s.bytes().collect();
    let mut i = digits.len();
    while i > 0 {
        i -= 1;
        match digits[i] {
            b'.' => continue,
            b'0' => digits[i] = b'9',
            d => {
                digits[i] = d - 1;
                break;
            }
        }
    }
    String::from_utf8(digits).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimals_that_are_their_f64() {
        for x in [9.0, 0.5, 0.25, -3.0, 0.0, 1e22, 0.375] {
            assert!(is_its_decimal(x), "{x}");
        }
        for x in [0.1, 0.3, 0.35, 0.9000000596046447, 1e23, 2.0f64.sqrt()] {
            assert!(!is_its_decimal(x), "{x}");
        }
        assert!(!is_its_decimal(f64::NAN));
        assert_eq!(next_down(1.0), 0.9999999999999999);
    }

    #[test]
    fn next_up_steps_one_float() {
        assert_eq!(next_up(1.0), 1.0 + f64::EPSILON);
        assert_eq!(next_up(0.0), 5e-324);
        assert_eq!(next_up(-5e-324), -0.0);
        assert!(next_up(-1.0) > -1.0);
        assert_eq!(next_up(f64::INFINITY), f64::INFINITY);
        assert_eq!(next_up(f64::MAX), f64::INFINITY);
        assert!(next_up(f64::NAN).is_nan());
    }

    #[test]
    fn bounds_are_above_the_nearest_result() {
        assert!(upper_div(1.0, 3.0) >= 1.0 / 3.0);
        // 1/3 rounds down to nearest, so it steps; 9/1 is exact.
        assert_eq!(upper_div(1.0, 3.0), next_up(1.0 / 3.0));
        assert_eq!(upper_div(9.0, 1.0), 9.0);
        // 1/5 rounds up to nearest already: no step.
        assert_eq!(upper_div(1.0, 5.0), 0.2);
        assert_eq!(upper_add(0.0, 2.5), 2.5);
        // 0.1 + 0.2 rounds up to 0.30000000000000004 already.
        assert_eq!(upper_add(0.1, 0.2), 0.1 + 0.2);
        assert_eq!(upper_add(1.0, 1e-20), next_up(1.0));
        assert_eq!(upper_sub(1.0, 1e-20), 1.0);
        assert!(progress_tau(0.0, 8.0, 5e-324).is_infinite());
        assert!(decay_tau(1.0, 9.0, 1.0) > 9f64.ln());
        assert!(decay_tau(1.0, f64::NAN, 1.0).is_nan());
        assert_eq!(finite(f64::INFINITY), None);
        assert_eq!(finite(f64::NAN), None);
    }

    #[test]
    fn printed_bounds_are_never_below_the_value() {
        // 0.1 prints as "0.1", which is below the float 0.1000…055.
        assert!(!decimal_ge("0.1", 0.1));
        let upper_decimal = |x: f64| format!("{}", printable_upper(x));
        assert!(upper_decimal(0.1).parse::<f64>().unwrap() > 0.1);
        assert_eq!(upper_decimal(9.0), "9");
        assert_eq!(upper_decimal(0.5), "0.5");
        assert!(printable_upper(f64::INFINITY).is_infinite());
        assert_eq!(upper_decimal_digits(2.5714285714, 4), "2.572");
        assert_eq!(upper_decimal_digits(9.0, 4), "9.000");
        assert_eq!(upper_decimal_digits(9.99999, 3), "10.00");
        assert_eq!(upper_decimal_digits(0.1, 2), "0.11");
        assert_eq!(upper_decimal_digits(-2.5714285714, 4), "-2.571");
        assert_eq!(upper_decimal_digits(1234.5, 2), "1235");
        for x in [
            1.0 / 3.0,
            2.0 / 3.0,
            12.571428571428571,
            9f64.ln(),
            1e-300,
            1e300,
        ] {
            let s = upper_decimal(x);
            assert!(decimal_ge(&s, x), "{s} < {x}");
            let back: f64 = s.parse().unwrap();
            assert!(back == x || back == next_up(x), "{s} for {x}");
        }
    }
}
