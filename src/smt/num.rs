//! Numbers crossing the f64 / z3 boundary: exact rationals of f64 values,
//! outward rounding for bounds, and model values read back as f64.

use z3::ast::{Ast, Real};

/// Relative error we allow a libm function (exp, ln, sin, cos, powi) before
/// a bound derived from it could be wrong. glibc documents < 1 ulp for these
/// (≈ 1.1e-16 relative); powi over ≤ 64 factors stays below 64 ulp. 1e-12 is
/// a wide margin, and bounds are rounded outward by it.
pub(crate) const LIBM_REL: f64 = 1e-12;

/// Absolute error we allow `f64::sin`/`f64::cos` (values in [−1, 1]).
pub(crate) const TRIG_ABS: f64 = 1e-14;

/// The exact value of a finite f64 as a z3 rational (None for NaN/±inf).
///
/// Used for computed bounds (already rounded outward by their callers);
/// literals use [`decimal_literal`] instead.
pub(crate) fn exact(v: f64) -> Option<Real> {
    if !v.is_finite() {
        return None;
    }
    if v == 0.0 {
        return Some(Real::from_rational(0, 1));
    }
    let (mant, exp) = decompose(v.abs());
    let (num, den) = if exp >= 0 {
        (times_pow2(mant, exp as u32), "1".to_string())
    } else {
        (mant.to_string(), times_pow2(1, exp.unsigned_abs()))
    };
    // A numeral, not (- numeral): model values and `as_rational` need numerals.
    let sign = if v < 0.0 { "-" } else { "" };
    Real::from_rational_str(&format!("{sign}{num}"), &den)
}

/// The shortest decimal that rounds to a finite f64, as an exact z3
/// rational: `0.9` is 9/10. This is how literals, parameters and box
/// bounds are read (what the user wrote), while computed bounds use
/// [`exact`] (their binary value, rounded outward by the caller).
pub(crate) fn decimal_literal(v: f64) -> Option<Real> {
    let (num, den) = decimal_parts(v)?;
    Real::from_rational_str(&num, &den)
}

/// Numerator and denominator digit strings of the shortest decimal of `v`.
pub(crate) fn decimal_parts(v: f64) -> Option<(String, String)> {
    if !v.is_finite() {
        return None;
    }
    // `{:e}` is the shortest round-trip form: `-1.25e-3`.
    let text = format!("{v:e}");
    let (mantissa, exp) = text.split_once('e')?;
    let exp: i32 = exp.parse().ok()?;
    let (sign, mantissa) = match mantissa.strip_prefix('-') {
        Some(m) => ("-", m),
        None => ("", mantissa),
    };
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let digits = format!("{int}{frac}");
    let scale = exp - frac.len() as i32;
    let digits = digits.trim_start_matches('0');
    if digits.is_empty() {
        return Some(("0".into(), "1".into()));
    }
    let zeros = |n: i32| "0".repeat(n.unsigned_abs() as usize);
    Some(if scale >= 0 {
        (format!("{sign}{digits}{}", zeros(scale)), "1".into())
    } else {
        (format!("{sign}{digits}"), format!("1{}", zeros(scale)))
    })
}

/// A small integer as a z3 rational (exact; `from_rational` takes C ints).
pub(crate) fn int(n: i32) -> Real {
    Real::from_rational(i64::from(n), 1)
}

/// v = mant · 2^exp with mant odd (v finite, > 0).
fn decompose(v: f64) -> (u64, i32) {
    let bits = v.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let frac = bits & ((1u64 << 52) - 1);
    let (mut mant, mut exp) = if biased == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), biased - 1075)
    };
    let tz = mant.trailing_zeros();
    mant >>= tz;
    exp += tz as i32;
    (mant, exp)
}

/// Decimal digits of m · 2^k (k ≤ 1100 here), via base-1e9 limbs.
fn times_pow2(m: u64, k: u32) -> String {
    const BASE: u64 = 1_000_000_000;
    let mut limbs: Vec<u64> = vec![m % BASE, (m / BASE) % BASE, m / BASE / BASE];
    let mut left = k;
    while left > 0 {
        // 2^29 · 1e9 < 2^64, so a limb times the step plus carry cannot overflow.
        let step = left.min(29);
        left -= step;
        let mut carry = 0u64;
        for l in limbs.iter_mut() {
            let x = (*l << step) + carry;
            *l = x % BASE;
            carry = x / BASE;
        }
        while carry > 0 {
            limbs.push(carry % BASE);
            carry /= BASE;
        }
    }
    while limbs.len() > 1 && limbs.last() == Some(&0) {
        limbs.pop();
    }
    let mut s = limbs.last().map_or_else(String::new, |l| l.to_string());
    for l in limbs.iter().rev().skip(1) {
        s.push_str(&format!("{l:09}"));
    }
    s
}

/// The next f64 above x (x itself for +inf and NaN). Own version: the
/// crate's MSRV predates `f64::next_up`.
pub(crate) fn next_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        return x;
    }
    if x == 0.0 {
        return f64::from_bits(1);
    }
    let b = x.to_bits();
    f64::from_bits(if x > 0.0 { b + 1 } else { b - 1 })
}

pub(crate) fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

/// A value ≤ the true result of a libm call that returned `v`.
pub(crate) fn lib_down(v: f64) -> f64 {
    next_down(v - v.abs() * LIBM_REL)
}

/// A value ≥ the true result of a libm call that returned `v`.
pub(crate) fn lib_up(v: f64) -> f64 {
    next_up(v + v.abs() * LIBM_REL)
}

/// Decimal places requested from z3 for model values: enough that tiny
/// values keep their significant digits.
const DECIMALS: usize = 80;

/// A model value (rational or algebraic numeral) as the nearest f64.
/// z3 prints a truncated decimal expansion with a fixed number of decimal
/// places; Rust's parser rounds that correctly. Tiny values would lose
/// their digits, so they are scaled up by 2^1000 in z3 first.
pub(crate) fn to_f64(r: &Real) -> Option<f64> {
    if let Some((n, d)) = r.as_rational() {
        // Both parts exactly representable: one correctly rounded division.
        if n.unsigned_abs() < (1u64 << 53) && d > 0 && (d as u64) < (1u64 << 53) {
            return Some(n as f64 / d as f64);
        }
    }
    let v = decimal(r)?;
    if v.abs() >= 1e-60 {
        return Some(v);
    }
    let scale = exact(2f64.powi(1000))?;
    let big = decimal(&Real::mul(&[r, &scale]).simplify())?;
    // Two exact halvings of the exponent (2^-1000 alone is subnormal-safe
    // too, but the product may not be).
    Some(big * 2f64.powi(-500) * 2f64.powi(-500))
}

fn decimal(r: &Real) -> Option<f64> {
    let text = r.approx(DECIMALS);
    text.trim()
        .trim_end_matches('?')
        .parse::<f64>()
        .ok()
        .filter(|v| !v.is_nan())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn powers_of_two_in_decimal() {
        assert_eq!(times_pow2(1, 0), "1");
        assert_eq!(times_pow2(3, 10), "3072");
        assert_eq!(times_pow2(1, 64), "18446744073709551616");
        assert_eq!(times_pow2(u64::MAX, 1), "36893488147419103230");
    }

    #[test]
    fn decomposition_is_exact() {
        for v in [1.0, 0.1, 3.5, 1e300, 1e-300] {
            let (m, e) = decompose(v);
            assert_eq!(m % 2, 1);
            assert_eq!((m as f64) * 2f64.powi(e / 2) * 2f64.powi(e - e / 2), v);
        }
    }

    #[test]
    fn exact_literals_round_trip_through_z3() {
        for v in [0.0, 1.0, -2.5, 0.1, 1e-300, 1e300, 5e-324, -f64::MAX] {
            let r = exact(v).expect("finite");
            assert_eq!(to_f64(&r), Some(v), "{v}");
        }
        assert!(exact(f64::NAN).is_none());
        assert!(exact(f64::INFINITY).is_none());
    }

    #[test]
    fn literals_are_their_shortest_decimals() {
        let parts = |v| decimal_parts(v).expect("finite");
        assert_eq!(parts(0.9), ("9".into(), "10".into()));
        assert_eq!(parts(-1.25e-3), ("-125".into(), "100000".into()));
        assert_eq!(parts(20.0), ("20".into(), "1".into()));
        assert_eq!(parts(0.0), ("0".into(), "1".into()));
        assert_eq!(parts(1e300).0.len(), 301);
        assert!(decimal_parts(f64::NAN).is_none());
        let r = decimal_literal(0.9).expect("finite");
        assert_eq!(r.as_rational(), Some((9, 10)));
    }

    #[test]
    fn outward_rounding_brackets() {
        for v in [0.0, 1.0, -1.0, 1e-310, 2.0f64.exp()] {
            assert!(lib_down(v) < v && v < lib_up(v));
            assert!(next_down(v) < v && v < next_up(v));
        }
    }
}
