//! Lifting sin/cos/tan: each distinct argument term a gets a point
//! (c_a, s_a) on the unit circle, c_a² + s_a² = 1.
//!
//! Exactness: if a state θ occurs only as a trig argument, θ itself is
//! dropped and its box [lo, hi] (width < 2π) becomes the arc
//! {c·cos m + s·sin m ≥ cos w}, m = midpoint, w = half-width, which on the
//! circle is exactly the set of angles in [m − w, m + w]. The coefficients
//! are the f64 values of cos m, sin m and the right-hand side is lowered by
//! a margin covering libm's error, so the arc is slightly *looser* than the
//! box (sound). Then the lifted formula is equivalent to the original one
//! up to that margin.
//!
//! Otherwise (θ also outside trig, or a compound argument) the pair is
//! linked to a only through sound facts: the arc of a's enclosure, and on
//! refinement Taylor polynomials with a remainder bound. That is an
//! over-approximation: Unsat proves, Sat must be validated.

use std::collections::HashSet;

use z3::ast::{Bool, Real};

use super::interval::Iv;
use super::num::{self, lib_up, next_down, next_up, TRIG_ABS};
use super::term::{guard_implies, NumT};
use crate::expr::{ExprId, ExprPool, Node, Op1, VarId};

/// States whose every occurrence in `order` is the direct argument of sin,
/// cos or tan (and that occur at all).
pub(crate) fn trig_only_states(
    pool: &ExprPool,
    order: &[ExprId],
    states: &[VarId],
) -> HashSet<VarId> {
    let state_set: HashSet<VarId> = states.iter().copied().collect();
    let mut in_trig = HashSet::new();
    let mut elsewhere = HashSet::new();
    for &e in order {
        let trig = matches!(pool.node(e), Node::Unary(Op1::Sin | Op1::Cos | Op1::Tan, _));
        for c in pool.children(e) {
            if let Node::Var(v) = pool.node(c) {
                if trig {
                    in_trig.insert(*v);
                } else {
                    elsewhere.insert(*v);
                }
            }
        }
    }
    in_trig.retain(|v| state_set.contains(v) && !elsewhere.contains(v));
    in_trig
}

fn circle(s: &Real, c: &Real) -> Bool {
    Real::add(&[&Real::mul(&[s, s]), &Real::mul(&[c, c])]).eq(num::int(1))
}

/// The circle point standing for a dropped angle with box `iv`.
pub(crate) fn circle_point(facts: &mut Vec<Bool>, name: &str, iv: Iv) -> (Real, Real) {
    let s = Real::fresh_const(&format!("sin_{name}"));
    let c = Real::fresh_const(&format!("cos_{name}"));
    facts.push(circle(&s, &c));
    facts.extend(arc(&s, &c, iv));
    (s, c)
}

/// The pair for a compound (or kept) argument `x` with enclosure `iv`.
pub(crate) fn trig_pair(
    asserted: &mut Vec<Bool>,
    refinements: &mut [Vec<Bool>],
    x: &NumT,
    iv: Iv,
) -> (Real, Real) {
    let s = Real::fresh_const("sin");
    let c = Real::fresh_const("cos");
    asserted.push(circle(&s, &c));
    if let Some(a) = arc(&s, &c, iv) {
        asserted.push(guard_implies(&x.def, a));
    }
    // Refinement levels: Taylor enclosures on pieces of a's enclosure with
    // half-width ≤ 1/2 (or the global one at 0), then ≤ 1/16.
    let coarse =
        piecewise(&s, &c, &x.v, iv, 0.5, 16).unwrap_or_else(|| taylor_at_zero(&s, &c, &x.v));
    let fine = piecewise(&s, &c, &x.v, iv, 1.0 / 16.0, 64).unwrap_or_default();
    for (level, facts) in [coarse, fine].into_iter().enumerate() {
        if !facts.is_empty() {
            refinements[level].push(guard_implies(&x.def, Bool::and(&facts)));
        }
    }
    (s, c)
}

/// Widest half-width for which an arc constraint is emitted; beyond it the
/// arc is (nearly) the whole circle, and w ≥ π would make it wrong.
const MAX_ARC_HALF_WIDTH: f64 = std::f64::consts::PI - 1e-5;

/// Midpoint m and a half-width w with [lo, hi] ⊆ [m − w, m + w].
fn centered(iv: Iv) -> Option<(f64, f64)> {
    if !iv.is_bounded() {
        return None;
    }
    let m = iv.lo / 2.0 + iv.hi / 2.0;
    let w = next_up(next_up((iv.hi - m).max(m - iv.lo)));
    w.is_finite().then_some((m, w))
}

/// c·C + s·S ≥ K with C, S the f64 cos m, sin m and K = cos w lowered by
/// the error bound: |C − cos m|, |S − sin m| ≤ TRIG_ABS perturb the left
/// side by ≤ √2·TRIG_ABS on the circle, and cos w itself by TRIG_ABS.
fn arc(s: &Real, c: &Real, iv: Iv) -> Option<Bool> {
    let (m, w) = centered(iv)?;
    if w >= MAX_ARC_HALF_WIDTH {
        return None;
    }
    let k = next_down(w.cos() - 3.0 * TRIG_ABS);
    let lhs = Real::add(&[
        &Real::mul(&[c, &num::exact(m.cos())?]),
        &Real::mul(&[s, &num::exact(m.sin())?]),
    ]);
    Some(lhs.ge(&num::exact(k)?))
}

/// Half-widths up to which the degree-3 Taylor enclosure is worth adding
/// (remainder w⁴/24 ≤ 0.042).
const MAX_TAYLOR_HALF_WIDTH: f64 = 1.0;

/// Splits a bounded enclosure into n ≤ `max_pieces` equal pieces of
/// half-width ≤ `max_w` and asserts, per piece, "a in the piece → the
/// centered Taylor enclosure". The pieces cover [lo, hi] (neighbours share
/// the same computed boundary), so whichever piece holds a is a true fact.
fn piecewise(
    s: &Real,
    c: &Real,
    a: &Real,
    iv: Iv,
    max_w: f64,
    max_pieces: usize,
) -> Option<Vec<Bool>> {
    if !iv.is_bounded() {
        return None;
    }
    let n = ((iv.hi - iv.lo) / (2.0 * max_w)).ceil().max(1.0);
    if n.is_nan() || n > max_pieces as f64 {
        return None;
    }
    let n = n as usize;
    let bound = |k: usize| {
        if k == n {
            iv.hi
        } else {
            iv.lo + (iv.hi - iv.lo) * (k as f64 / n as f64)
        }
    };
    let mut facts = Vec::new();
    for k in 0..n {
        let (lo, hi) = (bound(k), bound(k + 1));
        let (m, w) = centered(Iv::new(lo, hi))?;
        let inside = Bool::and(&[a.ge(&num::exact(lo)?), a.le(&num::exact(hi)?)]);
        let enclosure = taylor_at(s, c, a, m, w);
        if enclosure.is_empty() {
            return None;
        }
        facts.push(inside.implies(Bool::and(&enclosure)));
    }
    Some(facts)
}

/// |sin(m+d) − P_s(d)| ≤ B and |cos(m+d) − P_c(d)| ≤ B for |d| ≤ w, with
/// P the degree-3 Taylor polynomials at m, B = w⁴/24 (Lagrange remainder)
/// plus the coefficients' libm error TRIG_ABS·Σ wᵏ/k!, doubled.
fn taylor_at(s: &Real, c: &Real, a: &Real, m: f64, w: f64) -> Vec<Bool> {
    if w > MAX_TAYLOR_HALF_WIDTH {
        return Vec::new();
    }
    let (Some(sm), Some(cm), Some(mr)) = (num::exact(m.sin()), num::exact(m.cos()), num::exact(m))
    else {
        return Vec::new();
    };
    let d = Real::sub(&[a, &mr]);
    let d2 = Real::mul(&[&d, &d]);
    let d3 = Real::mul(&[&d2, &d]);
    let half = Real::from_rational(1, 2);
    let sixth = Real::from_rational(1, 6);
    // P_s = S + C d − S/2 d² − C/6 d³ ; P_c = C − S d − C/2 d² + S/6 d³
    let ps = Real::add(&[&sm, &Real::mul(&[&cm, &d])])
        - Real::mul(&[&half, &sm, &d2])
        - Real::mul(&[&sixth, &cm, &d3]);
    let pc = Real::sub(&[&cm, &Real::mul(&[&sm, &d])]) - Real::mul(&[&half, &cm, &d2])
        + Real::mul(&[&sixth, &sm, &d3]);
    let coeff_err = 2.0 * TRIG_ABS * (1.0 + w + w * w / 2.0 + w * w * w / 6.0);
    let Some(b) = num::exact(next_up(lib_up(w.powi(4) / 24.0) + coeff_err)) else {
        return Vec::new();
    };
    within(s, &ps, &b)
        .into_iter()
        .chain(within(c, &pc, &b))
        .collect()
}

fn within(v: &Real, center: &Real, radius: &Real) -> [Bool; 2] {
    [
        v.le(Real::add(&[center, radius])),
        v.ge(Real::sub(&[center, radius])),
    ]
}

/// Enclosures valid for every real a (alternating series with decreasing
/// terms): 1 − a²/2 ≤ cos a ≤ 1 − a²/2 + a⁴/24, and for a ≥ 0
/// a − a³/6 ≤ sin a ≤ a (mirrored for a ≤ 0).
fn taylor_at_zero(s: &Real, c: &Real, a: &Real) -> Vec<Bool> {
    let a2 = Real::mul(&[a, a]);
    let a3 = Real::mul(&[&a2, a]);
    let a4 = Real::mul(&[&a2, &a2]);
    let one = num::int(1);
    let low_c = Real::sub(&[&one, &Real::mul(&[&Real::from_rational(1, 2), &a2])]);
    let high_c = Real::add(&[&low_c, &Real::mul(&[&Real::from_rational(1, 24), &a4])]);
    let cubic = Real::sub(&[a, &Real::mul(&[&Real::from_rational(1, 6), &a3])]);
    let zero = num::int(0);
    let pos = Bool::and(&[s.le(a), s.ge(&cubic)]);
    let neg = Bool::and(&[s.ge(a), s.le(&cubic)]);
    vec![
        c.ge(&low_c),
        c.le(&high_c),
        a.ge(&zero).implies(&pos),
        a.le(&zero).implies(&neg),
    ]
}
