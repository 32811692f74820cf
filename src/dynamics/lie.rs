//! Lie derivatives L_X g = ∇g · X (and their iterates), by symbolic
//! differentiation.
//!
//! Each derivative may stop (too large, or the run's deadline passed:
//! [`DerivativeStop`]); then so does the whole Lie derivative, and the
//! caller must treat what it was for as unknown, never as 0.

use crate::expr::{DerivativeStop, ExprId, ExprPool, Op2, VarId};

/// ∂g/∂x under the run's deadline (`--time-limit`).
fn derivative(pool: &ExprPool, g: ExprId, x: VarId) -> Result<ExprId, DerivativeStop> {
    pool.try_derivative(g, x, &crate::deadline::run_deadline_passed)
}

/// L_X g for the field `field` over `states` (same order).
pub fn lie(
    pool: &ExprPool,
    g: ExprId,
    field: &[ExprId],
    states: &[VarId],
) -> Result<ExprId, DerivativeStop> {
    let mut terms = Vec::new();
    for (&x, &f) in states.iter().zip(field) {
        let d = derivative(pool, g, x)?;
        if pool.as_num(d) == Some(0.0) || pool.as_num(f) == Some(0.0) {
            continue;
        }
        terms.push(if pool.as_num(d) == Some(1.0) {
            f
        } else {
            pool.binary(Op2::Mul, d, f)
        });
    }
    Ok(match terms.split_first() {
        None => pool.num(0.0),
        Some((&first, rest)) => rest
            .iter()
            .fold(first, |acc, &t| pool.binary(Op2::Add, acc, t)),
    })
}

/// [L_X g, L_X² g, …] up to `order`; stops early once a derivative is 0.
pub fn lie_series(
    pool: &ExprPool,
    g: ExprId,
    field: &[ExprId],
    states: &[VarId],
    order: usize,
) -> Result<Vec<ExprId>, DerivativeStop> {
    let mut out = Vec::with_capacity(order);
    let mut current = g;
    for _ in 0..order {
        current = lie(pool, current, field, states)?;
        out.push(current);
        if pool.as_num(current) == Some(0.0) {
            break;
        }
    }
    Ok(out)
}

/// The gradient ∇g over `states`.
pub fn gradient(
    pool: &ExprPool,
    g: ExprId,
    states: &[VarId],
) -> Result<Vec<ExprId>, DerivativeStop> {
    states.iter().map(|&x| derivative(pool, g, x)).collect()
}
