//! Lie derivatives L_X g = ∇g · X (and their iterates), by symbolic
//! differentiation.

use crate::expr::{ExprId, ExprPool, Op2, VarId};

/// L_X g for the field `field` over `states` (same order).
pub fn lie(pool: &ExprPool, g: ExprId, field: &[ExprId], states: &[VarId]) -> ExprId {
    let mut terms = Vec::new();
    for (&x, &f) in states.iter().zip(field) {
        let d = pool.derivative(g, x);
        if pool.as_num(d) == Some(0.0) || pool.as_num(f) == Some(0.0) {
            continue;
        }
        terms.push(if pool.as_num(d) == Some(1.0) {
            f
        } else {
            pool.binary(Op2::Mul, d, f)
        });
    }
    match terms.split_first() {
        None => pool.num(0.0),
        Some((&first, rest)) => rest
            .iter()
            .fold(first, |acc, &t| pool.binary(Op2::Add, acc, t)),
    }
}

/// [L_X g, L_X² g, …] up to `order`; stops early once a derivative is 0.
pub fn lie_series(
    pool: &ExprPool,
    g: ExprId,
    field: &[ExprId],
    states: &[VarId],
    order: usize,
) -> Vec<ExprId> {
    let mut out = Vec::with_capacity(order);
    let mut current = g;
    for _ in 0..order {
        current = lie(pool, current, field, states);
        out.push(current);
        if pool.as_num(current) == Some(0.0) {
            break;
        }
    }
    out
}

/// The gradient ∇g over `states`.
pub fn gradient(pool: &ExprPool, g: ExprId, states: &[VarId]) -> Vec<ExprId> {
    states.iter().map(|&x| pool.derivative(g, x)).collect()
}
