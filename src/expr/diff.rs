//! Symbolic differentiation ∂e/∂v, bottom-up over the DAG.
//!
//! Non-smooth functions get their derivative almost everywhere, chosen by
//! the same branch the function itself takes: d|a| = sgn(a)·da, d sgn = 0,
//! d min(a, b) = if(a <= b, da, db), clamp/sat by their active branch. The
//! points where the branch changes are switching surfaces that the
//! analysis treats separately.
//!
//! One pass is linear in the DAG of e (at most ~10 terms built per subterm
//! visited), but iterated Lie derivatives and long define chains feed it
//! terms the input controls, so a pass counts its work as it goes and
//! stops past [`MAX_DERIVATIVE_TERMS`], and asks every
//! [`DEADLINE_STRIDE`] subterms whether the run's deadline has passed.

use super::{ExprId, ExprPool, Node, Op1, Op2, Op3};
use crate::knob::Knob;
use std::cell::Cell;
use std::collections::HashMap;

/// Most work one derivative pass ∂e/∂v may do: subterms of e visited plus
/// terms built for the result. Past it the derivative is not taken
/// ([`DerivativeStop::TooLarge`]). A query of more than
/// `smt::MAX_NODES` (200 000) distinct subterms is refused anyway, and a
/// pass this large builds such a term, so the limit only cuts work whose
/// result could not be decided: there is no flag to raise it.
pub const MAX_DERIVATIVE_TERMS: usize = 1_000_000;

/// How many subterms a pass visits between two looks at the deadline (one
/// clock read; a stride takes well under a millisecond).
pub const DEADLINE_STRIDE: usize = 4096;

/// Why a derivative was not taken. Never a value of the derivative: the
/// query, check or move it was for is unknown (or kept possible).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DerivativeStop {
    /// The pass needed more than [`MAX_DERIVATIVE_TERMS`] terms.
    TooLarge,
    /// The run's deadline (`--time-limit`) passed during the pass.
    RunDeadline,
}

impl std::fmt::Display for DerivativeStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DerivativeStop::TooLarge => write!(
                f,
                "a symbolic derivative needs more than {MAX_DERIVATIVE_TERMS} terms (the derivative size limit, docs/limits.md); it cannot be raised: simplify the design (shorter surfaces, certificates and dynamics, fewer nested defines)"
            ),
            DerivativeStop::RunDeadline => write!(
                f,
                "the run's time limit ({}) passed while a derivative was being taken; raise {0}",
                Knob::TimeLimit
            ),
        }
    }
}

impl std::error::Error for DerivativeStop {}

/// The pool as the rules see it: every term they build is counted.
struct Pass<'a> {
    pool: &'a ExprPool,
    built: Cell<usize>,
}

impl Pass<'_> {
    fn count(&self) {
        self.built.set(self.built.get() + 1);
    }
    fn num(&self, v: f64) -> ExprId {
        self.pool.num(v)
    }
    fn as_num(&self, e: ExprId) -> Option<f64> {
        self.pool.as_num(e)
    }
    fn unary(&self, op: Op1, a: ExprId) -> ExprId {
        self.count();
        self.pool.unary(op, a)
    }
    fn binary(&self, op: Op2, a: ExprId, b: ExprId) -> ExprId {
        self.count();
        self.pool.binary(op, a, b)
    }
    fn ternary(&self, op: Op3, a: ExprId, b: ExprId, c: ExprId) -> ExprId {
        self.count();
        self.pool.ternary(op, a, b, c)
    }
    fn or<const N: usize>(&self, terms: [ExprId; N]) -> ExprId {
        self.count();
        self.pool.or(terms)
    }
}

/// ∂e/∂v, or why it was not taken: more than [`MAX_DERIVATIVE_TERMS`]
/// terms, or `deadline_passed()` at one of its looks (the first before any
/// work). The count is of calls, not of new terms, so it does not depend on
/// what the pool already holds.
pub(super) fn derivative(
    pool: &ExprPool,
    e: ExprId,
    v: super::VarId,
    deadline_passed: &dyn Fn() -> bool,
) -> Result<ExprId, DerivativeStop> {
    let p = &Pass {
        pool,
        built: Cell::new(0),
    };
    let zero = pool.num(0.0);
    let mut d: HashMap<ExprId, ExprId> = HashMap::new();
    for (visited, t) in pool.topological(&[e]).into_iter().enumerate() {
        if visited % DEADLINE_STRIDE == 0 && deadline_passed() {
            return Err(DerivativeStop::RunDeadline);
        }
        if visited + p.built.get() > MAX_DERIVATIVE_TERMS {
            return Err(DerivativeStop::TooLarge);
        }
        let dt = |c: &ExprId| d.get(c).copied().unwrap_or(zero);
        let node = pool.node(t).clone();
        let result = match node {
            Node::Num(_) | Node::Bool(_) => zero,
            Node::Var(w) => pool.num(if w == v { 1.0 } else { 0.0 }),
            // Conditions are not differentiated; their terms only matter as
            // branch selectors.
            Node::And(_) | Node::Or(_) | Node::Unary(Op1::Not, _) => zero,
            Node::Binary(op, _, _) if op.is_comparison() => zero,
            Node::Unary(op, a) => unary(p, op, a, dt(&a)),
            Node::Binary(op, a, b) => binary(p, op, a, b, dt(&a), dt(&b)),
            Node::Ternary(Op3::If, c, a, b) => p.ternary(Op3::If, c, dt(&a), dt(&b)),
            Node::Ternary(Op3::Clamp, x, lo, hi) => clamp(p, x, lo, hi, dt(&x), dt(&lo), dt(&hi)),
        };
        d.insert(t, result);
    }
    Ok(d[&e])
}

fn add(p: &Pass<'_>, a: ExprId, b: ExprId) -> ExprId {
    match (p.as_num(a), p.as_num(b)) {
        (Some(x), _) if x == 0.0 => b,
        (_, Some(y)) if y == 0.0 => a,
        _ => p.binary(Op2::Add, a, b),
    }
}

fn sub(p: &Pass<'_>, a: ExprId, b: ExprId) -> ExprId {
    match (p.as_num(a), p.as_num(b)) {
        (_, Some(y)) if y == 0.0 => a,
        (Some(x), _) if x == 0.0 => p.unary(Op1::Neg, b),
        _ => p.binary(Op2::Sub, a, b),
    }
}

fn mul(p: &Pass<'_>, a: ExprId, b: ExprId) -> ExprId {
    match (p.as_num(a), p.as_num(b)) {
        (Some(x), _) | (_, Some(x)) if x == 0.0 => p.num(0.0),
        (Some(x), _) if x == 1.0 => b,
        (_, Some(y)) if y == 1.0 => a,
        (Some(x), _) if x == -1.0 => p.unary(Op1::Neg, b),
        (_, Some(y)) if y == -1.0 => p.unary(Op1::Neg, a),
        _ => p.binary(Op2::Mul, a, b),
    }
}

fn div(p: &Pass<'_>, a: ExprId, b: ExprId) -> ExprId {
    match p.as_num(a) {
        Some(x) if x == 0.0 => a,
        _ => p.binary(Op2::Div, a, b),
    }
}

fn is_zero(p: &Pass<'_>, e: ExprId) -> bool {
    p.as_num(e) == Some(0.0)
}

fn unary(p: &Pass<'_>, op: Op1, a: ExprId, da: ExprId) -> ExprId {
    if is_zero(p, da) {
        return da;
    }
    let factor = match op {
        Op1::Neg => return p.unary(Op1::Neg, da),
        Op1::Not | Op1::Sgn => return p.num(0.0),
        Op1::Sin => p.unary(Op1::Cos, a),
        Op1::Cos => {
            let s = p.unary(Op1::Sin, a);
            p.unary(Op1::Neg, s)
        }
        Op1::Tan => {
            let c = p.unary(Op1::Cos, a);
            let two = p.num(2.0);
            let c2 = p.binary(Op2::Pow, c, two);
            let one = p.num(1.0);
            p.binary(Op2::Div, one, c2)
        }
        Op1::Exp => p.unary(Op1::Exp, a),
        Op1::Log => return div(p, da, a),
        Op1::Sqrt => {
            let two = p.num(2.0);
            let r = p.unary(Op1::Sqrt, a);
            let denom = p.binary(Op2::Mul, two, r);
            return div(p, da, denom);
        }
        Op1::Abs => p.unary(Op1::Sgn, a),
    };
    mul(p, factor, da)
}

fn binary(p: &Pass<'_>, op: Op2, a: ExprId, b: ExprId, da: ExprId, db: ExprId) -> ExprId {
    match op {
        Op2::Add => add(p, da, db),
        Op2::Sub => sub(p, da, db),
        Op2::Mul => {
            let l = mul(p, da, b);
            let r = mul(p, a, db);
            add(p, l, r)
        }
        Op2::Div => {
            // (da·b − a·db) / b²
            let l = mul(p, da, b);
            let r = mul(p, a, db);
            let num = sub(p, l, r);
            let two = p.num(2.0);
            let b2 = p.binary(Op2::Pow, b, two);
            div(p, num, b2)
        }
        Op2::Pow => pow(p, a, b, da, db),
        Op2::Min | Op2::Max => {
            let cmp = if op == Op2::Min { Op2::Le } else { Op2::Ge };
            let c = p.binary(cmp, a, b);
            p.ternary(Op3::If, c, da, db)
        }
        Op2::Atan2 => {
            // atan2(y, x): (x·dy − y·dx) / (x² + y²)
            let l = mul(p, b, da);
            let r = mul(p, a, db);
            let num = sub(p, l, r);
            let two = p.num(2.0);
            let x2 = p.binary(Op2::Pow, b, two);
            let y2 = p.binary(Op2::Pow, a, two);
            let den = p.binary(Op2::Add, x2, y2);
            div(p, num, den)
        }
        Op2::Sat => {
            let lo = p.unary(Op1::Neg, b);
            let dlo = p.unary(Op1::Neg, db);
            clamp(p, a, lo, b, da, dlo, db)
        }
        _ => p.num(0.0),
    }
}

fn pow(p: &Pass<'_>, a: ExprId, b: ExprId, da: ExprId, db: ExprId) -> ExprId {
    if is_zero(p, db) {
        // b constant in v: b·a^(b−1)·da
        if is_zero(p, da) || p.as_num(b) == Some(0.0) {
            return p.num(0.0);
        }
        let one = p.num(1.0);
        let b1 = p.binary(Op2::Sub, b, one);
        let power = if p.as_num(b1) == Some(1.0) {
            a
        } else {
            p.binary(Op2::Pow, a, b1)
        };
        let scaled = mul(p, b, power);
        return mul(p, scaled, da);
    }
    // a^b · (db·log a + b·da/a)
    let whole = p.binary(Op2::Pow, a, b);
    let log_a = p.unary(Op1::Log, a);
    let l = mul(p, db, log_a);
    let bda = mul(p, b, da);
    let r = div(p, bda, a);
    let inner = add(p, l, r);
    mul(p, whole, inner)
}

/// d clamp(x, lo, hi) by the branch min(max(x, lo), hi) takes: with lo > hi
/// the value is hi whatever x is, so that case joins the `x > hi` branch
/// (for literal bounds `lo > hi` folds away).
fn clamp(
    p: &Pass<'_>,
    x: ExprId,
    lo: ExprId,
    hi: ExprId,
    dx: ExprId,
    dlo: ExprId,
    dhi: ExprId,
) -> ExprId {
    let below = p.binary(Op2::Lt, x, lo);
    let above = p.binary(Op2::Gt, x, hi);
    let empty = p.binary(Op2::Gt, lo, hi);
    let at_hi = p.or([above, empty]);
    let inner = p.ternary(Op3::If, below, dlo, dx);
    p.ternary(Op3::If, at_hi, dhi, inner)
}
