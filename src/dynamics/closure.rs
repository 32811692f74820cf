//! Over-approximating the closure of a set given by a boolean term: push
//! negations down to the comparisons, then make strict comparisons
//! non-strict. For continuous g, cl{g > 0} ⊆ {g ≥ 0}, so the result
//! contains the closure. Comparisons of discontinuous terms (sgn, numeric
//! `if`) become `true`, which is still a superset.

use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3, Type};
use rustc_hash::FxHashMap;

/// A term whose set contains the closure of `e`'s set.
pub fn closure(pool: &ExprPool, e: ExprId) -> ExprId {
    Closures::default().closure(pool, e)
}

/// Closures that share their work: a subterm's relaxation does not depend
/// on the root, so the closures of a formula and of its substitutions
/// (which share most subterms) relax each shared subterm once.
#[derive(Default)]
pub struct Closures {
    done: FxHashMap<(ExprId, bool), ExprId>,
    /// Per numeric term: whether it can jump (`discontinuous`).
    jumps: FxHashMap<ExprId, bool>,
}

impl Closures {
    /// As [`closure`], with the work kept.
    pub fn closure(&mut self, pool: &ExprPool, e: ExprId) -> ExprId {
        Relax { pool, memo: self }.relax(e, true)
    }
}

/// One closure's work, each shared subterm relaxed once per polarity
/// (region formulas are DAGs with much sharing: a tree walk repeats it).
struct Relax<'a> {
    pool: &'a ExprPool,
    memo: &'a mut Closures,
}

impl Relax<'_> {
    fn relax(&mut self, e: ExprId, positive: bool) -> ExprId {
        if let Some(&r) = self.memo.done.get(&(e, positive)) {
            return r;
        }
        let r = relax(self, e, positive);
        self.memo.done.insert((e, positive), r);
        r
    }

    fn discontinuous(&mut self, e: ExprId) -> bool {
        let pool = self.pool;
        *self
            .memo
            .jumps
            .entry(e)
            .or_insert_with(|| discontinuous(pool, e))
    }
}

/// `positive`: relax `e` itself; otherwise relax `not e`.
fn relax(r: &mut Relax, e: ExprId, positive: bool) -> ExprId {
    let pool = r.pool;
    match pool.node(e).clone() {
        Node::Bool(b) => pool.bool(b == positive),
        Node::Unary(Op1::Not, a) => r.relax(a, !positive),
        Node::And(ts) | Node::Or(ts) => {
            let is_and = matches!(pool.node(e), Node::And(_)) == positive;
            let parts: Vec<ExprId> = ts.iter().map(|&t| r.relax(t, positive)).collect();
            // Untouched junctions stay as they are (no re-interning).
            if positive && parts[..] == ts[..] {
                return e;
            }
            if is_and {
                pool.and(parts)
            } else {
                pool.or(parts)
            }
        }
        Node::Ternary(Op3::If, c, a, b) if pool.ty(e) == Type::Boolean => {
            // if(c, a, b) = (c ∧ a) ∨ (¬c ∧ b); its negation (c ∧ ¬a) ∨ (¬c ∧ ¬b).
            let (rc, rnc) = (r.relax(c, true), r.relax(c, false));
            let (ra, rb) = (r.relax(a, positive), r.relax(b, positive));
            let first = pool.and([rc, ra]);
            let second = pool.and([rnc, rb]);
            pool.or([first, second])
        }
        Node::Binary(op, a, b) if op.is_comparison() => {
            if r.discontinuous(a) || r.discontinuous(b) {
                return pool.bool(true);
            }
            if positive && matches!(op, Op2::Le | Op2::Ge | Op2::Eq) {
                return e;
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
