//! Lifting of the non-polynomial functions other than trig: each becomes a
//! fresh variable y with facts that the true value satisfies, pushed onto
//! the caller's list (`asserted`): the rules know nothing of the
//! translator that calls them.
//!
//! Soundness rule for every fact here: for *any* real values of the
//! arguments, the true function value (where defined) satisfies the facts
//! that are asserted unguarded; facts that use an argument's enclosure are
//! guarded by that argument's definedness (where it is undefined its z3
//! value is arbitrary and may lie outside the enclosure). So every real
//! state maps to a model, and Unsat proves.

use z3::ast::{Bool, Real};

use super::interval::Iv;
use super::num::{self, lib_down, lib_up, next_up};
use super::term::{and_defs, guard_implies, NumT};

fn zero() -> Real {
    num::int(0)
}

fn one() -> Real {
    num::int(1)
}

/// sqrt e = r with r ≥ 0 and (e ≥ 0 → r² = e); defined where e ≥ 0.
pub(crate) fn sqrt(asserted: &mut Vec<Bool>, e: &NumT) -> NumT {
    let r = Real::fresh_const("sqrt");
    let nonneg = e.v.ge(zero());
    asserted.push(r.ge(zero()));
    asserted.push(nonneg.implies(Real::mul(&[&r, &r]).eq(&e.v)));
    NumT {
        v: r,
        def: and_defs(&[&e.def, &Some(nonneg)]),
    }
}

/// e / d. By a literal or parameter: exact rational division (undefined by
/// 0). Otherwise a fresh q with (d ≠ 0 → q·d = e), defined where d ≠ 0.
pub(crate) fn divide(asserted: &mut Vec<Bool>, e: &NumT, d: &NumT, d_const: Option<f64>) -> NumT {
    match d_const {
        Some(k) if k != 0.0 && k.is_finite() => NumT {
            v: e.v.div(&d.v),
            def: e.def.clone(),
        },
        _ => quotient(asserted, e, d),
    }
}

pub(crate) fn quotient(asserted: &mut Vec<Bool>, e: &NumT, d: &NumT) -> NumT {
    let q = Real::fresh_const("div");
    let nonzero = d.v.eq(zero()).not();
    asserted.push(nonzero.implies(Real::mul(&[&q, &d.v]).eq(&e.v)));
    NumT {
        v: q,
        def: and_defs(&[&e.def, &d.def, &Some(nonzero)]),
    }
}

/// Exponents up to this size are expanded into exact products.
const MAX_EXPANDED_EXPONENT: f64 = 64.0;

/// x^p. Integer literal p with |p| ≤ 64: exact product (negative p through
/// the division rule). Other constant p: a fresh y with sign and
/// monotonicity facts (so x^1000000000 never becomes a huge product).
/// Non-constant p: a fresh value with fresh definedness (no facts).
pub(crate) fn power(
    asserted: &mut Vec<Bool>,
    x: &NumT,
    p: &NumT,
    p_const: Option<f64>,
) -> Result<NumT, String> {
    let Some(k) = p_const.filter(|k| k.is_finite()) else {
        return Ok(opaque(x, p));
    };
    if k.fract() == 0.0 && k.abs() <= MAX_EXPANDED_EXPONENT {
        let n = k as i32;
        let prod = NumT {
            v: product(&x.v, n.unsigned_abs()),
            def: x.def.clone(),
        };
        if n >= 0 {
            return Ok(prod);
        }
        return Ok(quotient(
            asserted,
            &NumT {
                v: one(),
                def: None,
            },
            &prod,
        ));
    }
    const_power(asserted, x, k)
}

/// base^n by repeated squaring (n = 0 gives 1).
fn product(base: &Real, n: u32) -> Real {
    let mut acc: Option<Real> = None;
    let mut sq = base.clone();
    let mut k = n;
    while k > 0 {
        if k & 1 == 1 {
            acc = Some(match acc {
                None => sq.clone(),
                Some(a) => Real::mul(&[&a, &sq]),
            });
        }
        k >>= 1;
        if k > 0 {
            sq = Real::mul(&[&sq, &sq]);
        }
    }
    acc.unwrap_or_else(one)
}

fn opaque(x: &NumT, p: &NumT) -> NumT {
    let d = Bool::fresh_const("pow_defined");
    NumT {
        v: Real::fresh_const("pow"),
        def: and_defs(&[&x.def, &p.def, &Some(d)]),
    }
}

/// x^k for a constant k outside the expanded range. With b = |x| (integer
/// k; for odd k the sign of y follows x) or b = x ≥ 0 (fractional k), the
/// facts about z = b^k: positivity, b = 0 and b = 1 values, which side of 1
/// z lies on, and the tangent at b = 1 (Bernoulli: above for k ≥ 1 or
/// k < 0, below for 0 < k < 1).
fn const_power(asserted: &mut Vec<Bool>, x: &NumT, k: f64) -> Result<NumT, String> {
    let y = Real::fresh_const("pow");
    let kr = num::exact(k).ok_or("non-finite exponent")?;
    let integer = k.fract() == 0.0;
    let odd = integer && (k / 2.0).fract() != 0.0;
    let nonneg = x.v.ge(zero());
    let (b, z, pre) = if integer {
        let b = nonneg.ite(&x.v, &x.v.unary_minus());
        let z = if odd {
            nonneg.ite(&y, &y.unary_minus())
        } else {
            y.clone()
        };
        (b, z, Bool::from_bool(true))
    } else {
        (x.v.clone(), y.clone(), nonneg.clone())
    };
    let tangent = Real::add(&[&one(), &Real::mul(&[&kr, &Real::sub(&[&b, &one()])])]);
    let mut facts = vec![
        b.gt(zero()).implies(z.gt(zero())),
        b.eq(one()).implies(z.eq(one())),
    ];
    if k > 0.0 {
        facts.push(b.eq(zero()).implies(z.eq(zero())));
        facts.push(b.le(one()).implies(z.le(one())));
        facts.push(b.ge(one()).implies(z.ge(one())));
        facts.push(if k >= 1.0 {
            z.ge(&tangent)
        } else {
            z.le(&tangent)
        });
    } else {
        facts.push(Bool::and(&[b.gt(zero()), b.le(one())]).implies(z.ge(one())));
        facts.push(b.ge(one()).implies(z.le(one())));
        facts.push(b.gt(zero()).implies(z.ge(&tangent)));
    }
    for f in facts {
        asserted.push(pre.implies(&f));
    }
    let domain = match (integer, k > 0.0) {
        (true, true) => None,
        (true, false) => Some(x.v.eq(zero()).not()),
        (false, true) => Some(nonneg),
        (false, false) => Some(x.v.gt(zero())),
    };
    Ok(NumT {
        v: y,
        def: and_defs(&[&x.def, &domain]),
    })
}

/// exp a = y: y > 0, y ≥ 1 + a, y ≥ e^m·(1 + a − m) (tangents; below the
/// convex exp everywhere), and on a's enclosure [lo, hi]:
/// e^lo ≤ y ≤ e^hi and y below the chord (convexity), outward-rounded.
pub(crate) fn exp(asserted: &mut Vec<Bool>, a: &NumT, iv: Iv) -> Result<NumT, String> {
    let y = Real::fresh_const("exp");
    asserted.push(y.gt(zero()));
    asserted.push(y.ge(Real::add(&[&one(), &a.v])));
    if iv.is_bounded() {
        let m = iv.lo / 2.0 + iv.hi / 2.0;
        // Lowered e^m keeps the tangent below exp where 1 + a − m ≥ 0; where
        // it is negative the right side is negative and y > 0 anyway.
        if let (Some(em), Some(mr)) = (num::exact(lib_down(m.exp()).max(0.0)), num::exact(m)) {
            let rhs = Real::mul(&[&em, &Real::add(&[&one(), &Real::sub(&[&a.v, &mr])])]);
            asserted.push(y.ge(&rhs));
        }
    }
    let mut bounded = Vec::new();
    let (e_lo, e_hi) = (lib_up(iv.lo.exp()), lib_up(iv.hi.exp()));
    if let Some(l) = num::exact(lib_down(iv.lo.exp())).filter(|_| iv.lo.is_finite()) {
        bounded.push(y.ge(&l));
    }
    if let Some(h) = num::exact(e_hi) {
        bounded.push(y.le(&h));
    }
    bounded.extend(chord(&y, &a.v, iv, e_lo, e_hi, true));
    if !bounded.is_empty() {
        asserted.push(guard_implies(&a.def, Bool::and(&bounded)));
    }
    Ok(NumT {
        v: y,
        def: a.def.clone(),
    })
}

/// The chord of a convex (`above` = false: concave) function through
/// (lo, f_lo) and (hi, f_hi): y·(hi − lo) ≤ f_lo·(hi − a) + f_hi·(a − lo)
/// (≥ for concave). Sound with outward-rounded endpoint values because the
/// weights (hi − a), (a − lo) are ≥ 0 on the enclosure.
fn chord(y: &Real, a: &Real, iv: Iv, f_lo: f64, f_hi: f64, convex: bool) -> Option<Bool> {
    if !(iv.is_bounded() && iv.lo < iv.hi) {
        return None;
    }
    let (lo, hi, fl, fh) = (
        num::exact(iv.lo)?,
        num::exact(iv.hi)?,
        num::exact(f_lo)?,
        num::exact(f_hi)?,
    );
    let lhs = Real::mul(&[y, &Real::sub(&[&hi, &lo])]);
    let rhs = Real::add(&[
        &Real::mul(&[&fl, &Real::sub(&[&hi, a])]),
        &Real::mul(&[&fh, &Real::sub(&[a, &lo])]),
    ]);
    Some(if convex { lhs.le(&rhs) } else { lhs.ge(&rhs) })
}

/// log a = y, defined where a > 0: y ≤ a − 1 and y ≤ log m + (a − m)/m
/// (tangents; above the concave log), and on a's enclosure with lo > 0:
/// log lo ≤ y ≤ log hi and y above the chord.
pub(crate) fn log(asserted: &mut Vec<Bool>, a: &NumT, iv: Iv) -> Result<NumT, String> {
    let y = Real::fresh_const("log");
    let positive = a.v.gt(zero());
    asserted.push(y.le(Real::sub(&[&a.v, &one()])));
    if iv.is_bounded() && iv.lo > 0.0 {
        let m = iv.lo / 2.0 + iv.hi / 2.0;
        if let (Some(lm), Some(mr)) = (num::exact(lib_up(m.ln())), num::exact(m)) {
            let rhs = Real::add(&[&lm, &Real::sub(&[&a.v, &mr]).div(&mr)]);
            asserted.push(positive.implies(y.le(&rhs)));
        }
    }
    let def = and_defs(&[&a.def, &Some(positive)]);
    let mut bounded = Vec::new();
    if iv.lo > 0.0 {
        if let Some(l) = num::exact(lib_down(iv.lo.ln())) {
            bounded.push(y.ge(&l));
        }
        bounded.extend(chord(
            &y,
            &a.v,
            iv,
            lib_down(iv.lo.ln()),
            lib_down(iv.hi.ln()),
            false,
        ));
    }
    if iv.hi > 0.0 {
        if let Some(h) = num::exact(lib_up(iv.hi.ln())) {
            bounded.push(y.le(&h));
        }
    }
    if !bounded.is_empty() {
        asserted.push(guard_implies(&def, Bool::and(&bounded)));
    }
    Ok(NumT { v: y, def })
}

/// atan2(y, x) = t ∈ [−π, π] (outward), with the sign of t following y and
/// |t| < π/2 when x > 0, |t| > π/2 when x < 0 and y ≠ 0. At y = 0, x < 0
/// both ±π are allowed (f64 gives −π for y = −0.0).
pub(crate) fn atan2(asserted: &mut Vec<Bool>, y: &NumT, x: &NumT) -> Result<NumT, String> {
    let t = Real::fresh_const("atan2");
    let pi = std::f64::consts::PI;
    let exact = |v: f64| num::exact(v).ok_or("internal: π is not finite");
    let (pi_up, half_up, half_down) = (
        exact(next_up(pi))?,
        exact(next_up(pi / 2.0))?,
        exact(lib_down(pi / 2.0))?,
    );
    let (z, neg) = (zero(), |r: &Real| r.unary_minus());
    let facts = [
        t.le(&pi_up),
        t.ge(neg(&pi_up)),
        y.v.gt(&z).implies(t.gt(&z)),
        y.v.lt(&z).implies(t.lt(&z)),
        x.v.gt(&z)
            .implies(Bool::and(&[t.lt(&half_up), t.gt(neg(&half_up))])),
        Bool::and(&[x.v.lt(&z), y.v.gt(&z)]).implies(t.gt(&half_down)),
        Bool::and(&[x.v.lt(&z), y.v.lt(&z)]).implies(t.lt(neg(&half_down))),
        Bool::and(&[x.v.gt(&z), y.v.eq(&z)]).implies(t.eq(&z)),
    ];
    asserted.extend(facts);
    Ok(NumT {
        v: t,
        def: and_defs(&[&y.def, &x.def]),
    })
}
