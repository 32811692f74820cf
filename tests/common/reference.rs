//! The semantics of every operation of the expression language, stated
//! directly (the reference every f64 evaluator must match bit for bit),
//! independently of `ctbt::expr::scalar`.
#![allow(dead_code)]

use ctbt::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3};
use std::collections::HashMap;

pub fn truth(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// sgn(0) = 0; keeps the zero's sign and NaN.
pub fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x
    }
}

pub fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

/// Integer exponents up to 64 by `powi`, everything else by `powf`.
pub fn pow(a: f64, b: f64) -> f64 {
    if b.fract() == 0.0 && b.abs() <= 64.0 {
        a.powi(b as i32)
    } else {
        a.powf(b)
    }
}

pub fn apply1(op: Op1, a: f64) -> f64 {
    match op {
        Op1::Neg => -a,
        Op1::Not => truth(a == 0.0),
        Op1::Sin => a.sin(),
        Op1::Cos => a.cos(),
        Op1::Tan => a.tan(),
        Op1::Exp => a.exp(),
        Op1::Log => a.ln(),
        Op1::Sqrt => a.sqrt(),
        Op1::Abs => a.abs(),
        Op1::Sgn => sgn(a),
    }
}

pub fn apply2(op: Op2, a: f64, b: f64) -> f64 {
    match op {
        Op2::Add => a + b,
        Op2::Sub => a - b,
        Op2::Mul => a * b,
        Op2::Div => a / b,
        Op2::Pow => pow(a, b),
        Op2::Min => a.min(b),
        Op2::Max => a.max(b),
        Op2::Atan2 => a.atan2(b),
        Op2::Sat => clamp(a, -b, b),
        Op2::Lt => truth(a < b),
        Op2::Le => truth(a <= b),
        Op2::Gt => truth(a > b),
        Op2::Ge => truth(a >= b),
        Op2::Eq => truth(a == b),
        Op2::Ne => truth(a != b),
    }
}

/// The value of `e` by the reference semantics ([`reference_all`] at one
/// root).
pub fn reference(pool: &ExprPool, e: ExprId, vars: &[f64]) -> f64 {
    reference_all(pool, &[e], vars)[0]
}

/// Equal bit for bit, or both NaN.
pub fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a.to_bits() == b.to_bits()
}

/// [`reference`] at every root with a memo over the DAG (children before
/// parents), so shared subterms cost once.
pub fn reference_all(pool: &ExprPool, roots: &[ExprId], vars: &[f64]) -> Vec<f64> {
    let mut val: HashMap<ExprId, f64> = HashMap::new();
    for t in pool.topological(roots) {
        let r = |c: &ExprId| val[c];
        let v = match pool.node(t) {
            Node::Num(n) => n.0,
            Node::Bool(b) => truth(*b),
            Node::Var(v) => vars[v.index()],
            Node::Unary(op, a) => apply1(*op, r(a)),
            Node::Binary(op, a, b) => apply2(*op, r(a), r(b)),
            Node::Ternary(Op3::Clamp, x, lo, hi) => clamp(r(x), r(lo), r(hi)),
            Node::Ternary(Op3::If, c, a, b) => {
                if r(c) != 0.0 {
                    r(a)
                } else {
                    r(b)
                }
            }
            Node::And(ts) => truth(ts.iter().all(|t| r(t) != 0.0)),
            Node::Or(ts) => truth(ts.iter().any(|t| r(t) != 0.0)),
        };
        val.insert(t, v);
    }
    roots.iter().map(|r| val[r]).collect()
}
