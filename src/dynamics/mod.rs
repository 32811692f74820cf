//! The continuous dynamics of a design: atoms and switching surfaces,
//! controller modes, Lie derivatives, and (in `abstraction`) the finite
//! abstraction whose quotient by active leaf is the prepares graph.
//!
//! Invariant: every abstraction move that a real trajectory can make is
//! present (sound over-approximation); precision comes from higher-order
//! Lie derivatives and from specialising each field to its open modes.

pub(crate) mod abstraction;
pub(crate) mod atoms;
pub(crate) mod closure;
pub(crate) mod graph;
pub(crate) mod lie;
pub(crate) mod modes;
pub(crate) mod solve;
pub(crate) mod surface;

use crate::design::Design;
use crate::expr::ExprId;
use atoms::{region_atoms, switch_surfaces, Atom, Switch};

/// The region atoms of a design: every comparison in its leaf predicates.
pub fn design_atoms(design: &Design) -> Vec<Atom> {
    let roots: Vec<ExprId> = design.model.leaf_predicates();
    region_atoms(&design.model.pool, &roots)
}

/// The switching surfaces of leaf `k`'s closed-loop field.
pub fn field_switches(design: &Design, k: usize) -> (Vec<ExprId>, Vec<Switch>) {
    let field = design.closed_loop(k);
    let switches = switch_surfaces(&design.model.pool, &field);
    (field, switches)
}

/// True if variable `v` occurs in `e` other than as the argument of sin/cos.
pub fn occurs_outside_trig(pool: &crate::expr::ExprPool, e: ExprId, v: crate::expr::VarId) -> bool {
    use crate::expr::{Node, Op1};
    let var = pool
        .topological(&[e])
        .into_iter()
        .find(|&t| matches!(pool.node(t), Node::Var(w) if *w == v));
    let Some(var) = var else { return false };
    pool.topological(&[e]).into_iter().any(|t| {
        let uses = pool.children(t).contains(&var);
        uses && !matches!(pool.node(t), Node::Unary(Op1::Sin | Op1::Cos, _))
    }) || e == var
}
