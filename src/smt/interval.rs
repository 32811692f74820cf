//! Sound interval enclosures of numeric terms over the domain box, used to
//! bound the fresh variables of lifted functions (exp, log, trig arcs).
//!
//! Invariant: for every state in the box where a term is defined over the
//! reals, its value lies in the term's interval. Endpoints may be infinite
//! (no bound); every rounding goes outward, so the enclosure never shrinks
//! below the exact one.

use super::num::{lib_down, lib_up, next_down, next_up};
use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3, VarKind};

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Iv {
    pub lo: f64,
    pub hi: f64,
}

impl Iv {
    pub const FULL: Iv = Iv {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    pub fn point(v: f64) -> Iv {
        Iv::new(v, v)
    }

    /// NaN endpoints (from ∞ − ∞ and the like) widen to no bound.
    pub fn new(lo: f64, hi: f64) -> Iv {
        Iv {
            lo: if lo.is_nan() { f64::NEG_INFINITY } else { lo },
            hi: if hi.is_nan() { f64::INFINITY } else { hi },
        }
    }

    pub fn is_bounded(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }

    pub(crate) fn hull(self, o: Iv) -> Iv {
        Iv::new(self.lo.min(o.lo), self.hi.max(o.hi))
    }

    pub(crate) fn neg(self) -> Iv {
        Iv::new(-self.hi, -self.lo)
    }

    pub(crate) fn add(self, o: Iv) -> Iv {
        Iv::new(sum_down(self.lo, o.lo), sum_up(self.hi, o.hi))
    }

    pub(crate) fn mul(self, o: Iv) -> Iv {
        let ps = [
            prod(self.lo, o.lo),
            prod(self.lo, o.hi),
            prod(self.hi, o.lo),
            prod(self.hi, o.hi),
        ];
        // Each product rounded outward unless it is exact (its fma residual
        // is zero), so exact arithmetic keeps exact points.
        let lo = ps
            .iter()
            .map(|&(p, e)| if e == 0.0 { p } else { next_down(p) })
            .fold(f64::INFINITY, f64::min);
        let hi = ps
            .iter()
            .map(|&(p, e)| if e == 0.0 { p } else { next_up(p) })
            .fold(f64::NEG_INFINITY, f64::max);
        Iv::new(lo, hi)
    }

    pub(crate) fn recip(self) -> Iv {
        if self.lo > 0.0 || self.hi < 0.0 {
            Iv::new(next_down(1.0 / self.hi), next_up(1.0 / self.lo))
        } else {
            Iv::FULL
        }
    }

    fn max(self, o: Iv) -> Iv {
        Iv::new(self.lo.max(o.lo), self.hi.max(o.hi))
    }

    fn min(self, o: Iv) -> Iv {
        Iv::new(self.lo.min(o.lo), self.hi.min(o.hi))
    }

    fn abs(self) -> Iv {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            self.neg()
        } else {
            Iv::new(0.0, (-self.lo).max(self.hi))
        }
    }
}

/// A product of endpoints where 0 · ∞ is 0 (the 0 is an attained value and
/// the ∞ only means "unbounded"), with its rounding residual a·b − p
/// (exact by fma; 0 when the product is exact, NaN/∞ treated as inexact).
fn prod(a: f64, b: f64) -> (f64, f64) {
    if a == 0.0 || b == 0.0 {
        return (0.0, 0.0);
    }
    let p = a * b;
    // Near the subnormal range the fma residual itself can round to 0.
    if !p.is_finite() || p.abs() < 1e-290 {
        return (p, f64::NAN);
    }
    let e = a.mul_add(b, -p);
    (p, if e.is_finite() { e } else { f64::NAN })
}

/// The residual of a + b (Knuth's two-sum): 0 iff the sum is exact.
fn sum_residual(a: f64, b: f64, s: f64) -> f64 {
    let bb = s - a;
    (a - (s - bb)) + (b - bb)
}

fn sum_down(a: f64, b: f64) -> f64 {
    let s = a + b;
    if s.is_finite() && sum_residual(a, b, s) == 0.0 {
        s
    } else {
        next_down(s)
    }
}

fn sum_up(a: f64, b: f64) -> f64 {
    let s = a + b;
    if s.is_finite() && sum_residual(a, b, s) == 0.0 {
        s
    } else {
        next_up(s)
    }
}

/// The enclosure of a literal or parameter: formulas read literals as the
/// shortest decimal that rounds to their f64 (`0.9` is 9/10), so only
/// integers are exact points; every other literal gets its two f64
/// neighbours (the decimal lies within half an ulp of the f64).
pub(crate) fn literal(v: f64) -> Iv {
    if v.fract() == 0.0 && v.abs() <= 9_007_199_254_740_992.0 {
        Iv::point(v)
    } else {
        Iv::new(next_down(v), next_up(v))
    }
}

/// a + π/2, rounded outward (cos a = sin(a + π/2)).
fn quarter_turn(a: Iv) -> Iv {
    let q = std::f64::consts::FRAC_PI_2;
    Iv::new(next_down(next_down(a.lo + q)), next_up(next_up(a.hi + q)))
}

/// sin over an interval: the endpoint values, widened by the libm margin,
/// and ±1 wherever the interval may contain a crest (π/2 + 2kπ) or a
/// trough. Containment is decided with a margin, so doubt widens.
fn sin(a: Iv) -> Iv {
    use std::f64::consts::{FRAC_PI_2, TAU};
    if !a.is_bounded() || a.hi - a.lo >= TAU || a.lo.abs() > 1e15 || a.hi.abs() > 1e15 {
        return Iv::new(-1.0, 1.0);
    }
    let margin = super::num::TRIG_ABS;
    let (s_lo, s_hi) = (a.lo.sin(), a.hi.sin());
    let mut lo = (s_lo.min(s_hi) - margin).max(-1.0);
    let mut hi = (s_lo.max(s_hi) + margin).min(1.0);
    // Does [lo, hi] (padded) contain c + 2kπ for some integer k?
    let contains = |c: f64| {
        let pad = 1e-9 * (1.0 + a.lo.abs().max(a.hi.abs()));
        let k = ((a.lo - pad - c) / TAU).ceil();
        c + k * TAU <= a.hi + pad
    };
    if contains(FRAC_PI_2) {
        hi = 1.0;
    }
    if contains(-FRAC_PI_2) {
        lo = -1.0;
    }
    Iv::new(lo, hi)
}

/// √x rounded down (exact when the f64 root squares back to x exactly).
fn sqrt_down(x: f64) -> f64 {
    let r = x.sqrt();
    if r.mul_add(r, -x) == 0.0 && (r == 0.0 || r * r >= 1e-290) {
        r
    } else {
        next_down(r).max(0.0)
    }
}

/// √x rounded up.
fn sqrt_up(x: f64) -> f64 {
    let r = x.sqrt();
    if r.mul_add(r, -x) == 0.0 && (r == 0.0 || r * r >= 1e-290) {
        r
    } else {
        next_up(r)
    }
}

/// tan a = sin a / cos a where cos keeps one sign on the interval.
pub(crate) fn tan(a: Iv) -> Option<Iv> {
    let c = sin(quarter_turn(a));
    (c.lo > 0.0 || c.hi < 0.0).then(|| sin(a).mul(c.recip()))
}

/// sgn is monotone, so the endpoints' signs bound it (NaN never reaches here:
/// `Iv::new` replaced it by an infinite end).
fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// x^n for an integer 0 ≤ n ≤ 64: repeated outward-rounded products (exact
/// while the products are), over |x| for even n so the result is ≥ 0.
pub(crate) fn powi(x: Iv, n: i32) -> Iv {
    if n == 0 {
        return Iv::point(1.0);
    }
    let base = if n % 2 == 0 { x.abs() } else { x };
    let mut acc = base;
    for _ in 1..n {
        acc = acc.mul(base);
    }
    if n % 2 == 0 {
        Iv::new(acc.lo.max(0.0), acc.hi)
    } else {
        acc
    }
}

/// The enclosure of term `e` from its children's enclosures (`of`) and the
/// variables' boxes (`var`). Boolean terms get FULL (never used).
pub(crate) fn enclose(
    pool: &ExprPool,
    e: ExprId,
    of: &dyn Fn(ExprId) -> Iv,
    var: &dyn Fn(crate::expr::VarId) -> Iv,
) -> Iv {
    match pool.node(e) {
        Node::Num(n) => literal(n.0),
        Node::Var(v) => var(*v),
        Node::Unary(op, a) => unary(*op, of(*a)),
        Node::Binary(op, a, b) => binary(pool, *op, of(*a), of(*b), *b),
        Node::Ternary(Op3::Clamp, x, lo, hi) => of(*x).max(of(*lo)).min(of(*hi)),
        Node::Ternary(Op3::If, _, a, b) => of(*a).hull(of(*b)),
        Node::Bool(_) | Node::And(_) | Node::Or(_) => Iv::FULL,
    }
}

fn unary(op: Op1, a: Iv) -> Iv {
    match op {
        Op1::Neg => a.neg(),
        Op1::Abs => a.abs(),
        Op1::Sgn => Iv::new(sgn(a.lo), sgn(a.hi)),
        Op1::Sin => sin(a),
        Op1::Cos => sin(quarter_turn(a)),
        Op1::Exp => Iv::new(lib_down(a.lo.exp()).max(0.0), lib_up(a.hi.exp())),
        Op1::Log if a.hi > 0.0 => {
            let lo = if a.lo > 0.0 {
                lib_down(a.lo.ln())
            } else {
                f64::NEG_INFINITY
            };
            Iv::new(lo, lib_up(a.hi.ln()))
        }
        Op1::Sqrt if a.hi >= 0.0 => Iv::new(sqrt_down(a.lo.max(0.0)), sqrt_up(a.hi)),
        Op1::Tan | Op1::Log | Op1::Sqrt | Op1::Not => Iv::FULL,
    }
}

fn binary(pool: &ExprPool, op: Op2, a: Iv, b: Iv, b_term: ExprId) -> Iv {
    match op {
        Op2::Add => a.add(b),
        Op2::Sub => a.add(b.neg()),
        Op2::Mul => a.mul(b),
        Op2::Div => a.mul(b.recip()),
        Op2::Pow => match small_int_exponent(pool, b_term) {
            Some(n) if n >= 0 => powi(a, n),
            _ => Iv::FULL,
        },
        Op2::Min => a.min(b),
        Op2::Max => a.max(b),
        Op2::Sat => a.max(b.neg()).min(b),
        Op2::Atan2 => Iv::new(
            -next_up(std::f64::consts::PI),
            next_up(std::f64::consts::PI),
        ),
        Op2::Lt | Op2::Le | Op2::Gt | Op2::Ge | Op2::Eq | Op2::Ne => Iv::FULL,
    }
}

/// The value of a literal or parameter term.
pub(crate) fn constant(pool: &ExprPool, e: ExprId) -> Option<f64> {
    match pool.node(e) {
        Node::Num(n) => Some(n.0),
        Node::Var(v) => match pool.var(*v).kind {
            VarKind::Param(p) => Some(p),
            _ => None,
        },
        _ => None,
    }
}

/// The exponent of `x^n` when it is a literal or parameter integer with
/// |n| ≤ 64 (the range expanded by exact multiplication).
pub(crate) fn small_int_exponent(pool: &ExprPool, e: ExprId) -> Option<i32> {
    let v = constant(pool, e)?;
    (v.fract() == 0.0 && v.abs() <= 64.0).then_some(v as i32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_with_infinite_ends_keep_zero() {
        let z = Iv::new(0.0, 1.0).mul(Iv::new(0.0, f64::INFINITY));
        assert!(z.lo <= 0.0 && z.hi == f64::INFINITY);
        assert!(!z.lo.is_nan());
    }

    #[test]
    fn even_powers_are_nonnegative() {
        let p = powi(Iv::new(-2.0, 1.0), 2);
        assert_eq!(p.lo, 0.0);
        assert!(p.hi >= 4.0);
        let q = powi(Iv::new(-2.0, 1.0), 3);
        assert!(q.lo <= -8.0 && q.hi >= 1.0);
    }

    #[test]
    fn reciprocal_straddling_zero_is_unbounded() {
        assert_eq!(Iv::new(-1.0, 1.0).recip(), Iv::FULL);
        let r = Iv::new(2.0, 4.0).recip();
        assert!(r.lo <= 0.25 && r.hi >= 0.5);
    }
}
