//! Over-approximating the closure of a set given by a boolean term: push
//! negations down to the comparisons, then make strict comparisons
//! non-strict. For continuous g, cl{g > 0} ⊆ {g ≥ 0}, so the result
//! contains the closure. Comparisons of discontinuous terms (sgn, numeric
//! `if`) become `true`, which is still a superset.

use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3, Type};

/// A term whose set contains the closure of `e`'s set.
pub fn closure(pool: &ExprPool, e: ExprId) -> ExprId {
    relax(pool, e, true)
}

/// `positive`: relax `e` itself; otherwise relax `not e`.
fn relax(pool: &ExprPool, e: ExprId, positive: bool) -> ExprId {
    match pool.node(e).clone() {
        Node::Bool(b) => pool.bool(b == positive),
        Node::Unary(Op1::Not, a) => relax(pool, a, !positive),
        Node::And(ts) | Node::Or(ts) => {
            let is_and = matches!(pool.node(e), Node::And(_)) == positive;
            let parts: Vec<ExprId> = ts.iter().map(|&t| relax(pool, t, positive)).collect();
            if is_and {
                pool.and(parts)
            } else {
                pool.or(parts)
            }
        }
        Node::Ternary(Op3::If, c, a, b) if pool.ty(e) == Type::Boolean => {
            // if(c, a, b) = (c ∧ a) ∨ (¬c ∧ b); its negation (c ∧ ¬a) ∨ (¬c ∧ ¬b).
            let (rc, rnc) = (relax(pool, c, true), relax(pool, c, false));
            let (ra, rb) = (relax(pool, a, positive), relax(pool, b, positive));
            let first = pool.and([rc, ra]);
            let second = pool.and([rnc, rb]);
            pool.or([first, second])
        }
        Node::Binary(op, a, b) if op.is_comparison() => {
            if discontinuous(pool, a) || discontinuous(pool, b) {
                return pool.bool(true);
            }
            let op = if positive { op } else { op.negated() };
            match op {
                Op2::Lt => pool.binary(Op2::Le, a, b),
                Op2::Gt => pool.binary(Op2::Ge, a, b),
                Op2::Ne => pool.bool(true),
                other => pool.binary(other, a, b),
            }
        }
        // Anything else boolean (a flag) is left as is when positive.
        _ if positive => e,
        _ => pool.not(e),
    }
}

/// True if a numeric term can jump (sgn, numeric if); the other
/// non-smooth functions (abs, min, max, sat, clamp) are continuous.
pub fn discontinuous(pool: &ExprPool, e: ExprId) -> bool {
    pool.topological(&[e])
        .into_iter()
        .any(|t| match pool.node(t) {
            Node::Unary(Op1::Sgn, _) => true,
            Node::Ternary(Op3::If, ..) => pool.ty(t) == Type::Number,
            _ => false,
        })
}
