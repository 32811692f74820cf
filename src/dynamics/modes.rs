//! Modes of a piecewise-smooth term: one sign per switching surface. In an
//! open mode the term equals a smooth term, obtained by replacing every
//! non-smooth node by its branch; its Lie derivatives are then meaningful
//! on the closure of the mode, including the surfaces themselves.

use super::atoms::{region_atoms, AtomKind, Switch};
use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3};
use rustc_hash::FxHashMap as HashMap;

/// A side (+1 or −1) of every surface of a switch list.
pub type Mode = Vec<i8>;

/// Replaces every non-smooth node of `roots` by its branch in `mode`.
/// Surfaces not in `switches` leave their node as it is.
pub fn specialise(
    pool: &ExprPool,
    roots: &[ExprId],
    switches: &[Switch],
    mode: &[i8],
) -> Vec<ExprId> {
    let sign_of = |pool: &ExprPool, a: ExprId, b: Option<ExprId>| -> Option<i8> {
        let g = match b {
            Some(b) => pool.binary(Op2::Sub, a, b),
            None => a,
        };
        switches.iter().position(|s| s.g == g).map(|k| mode[k])
    };
    let mut map: HashMap<ExprId, ExprId> = HashMap::default();
    for t in pool.topological(roots) {
        let m = |x: &ExprId| map[x];
        let node = pool.node(t).clone();
        let new = match node {
            Node::Unary(Op1::Sgn, a) => match sign_of(pool, a, None) {
                Some(s) => pool.num(f64::from(s)),
                None => pool.unary(Op1::Sgn, m(&a)),
            },
            Node::Unary(Op1::Abs, a) => match sign_of(pool, a, None) {
                Some(s) if s > 0 => m(&a),
                Some(_) => pool.unary(Op1::Neg, m(&a)),
                None => pool.unary(Op1::Abs, m(&a)),
            },
            Node::Binary(op @ (Op2::Min | Op2::Max), a, b) => match sign_of(pool, a, Some(b)) {
                // a − b < 0: min is a, max is b.
                Some(s) if (s < 0) == (op == Op2::Min) => m(&a),
                Some(_) => m(&b),
                None => pool.binary(op, m(&a), m(&b)),
            },
            Node::Binary(Op2::Sat, x, lim) => {
                let neg = pool.unary(Op1::Neg, lim);
                match (sign_of(pool, x, Some(lim)), sign_of(pool, x, Some(neg))) {
                    (Some(1), _) => m(&lim),
                    (_, Some(-1)) => pool.unary(Op1::Neg, m(&lim)),
                    (Some(_), Some(_)) => m(&x),
                    _ => pool.binary(Op2::Sat, m(&x), m(&lim)),
                }
            }
            Node::Ternary(Op3::Clamp, x, lo, hi) => {
                match (sign_of(pool, x, Some(lo)), sign_of(pool, x, Some(hi))) {
                    (Some(-1), _) => m(&lo),
                    (_, Some(1)) => m(&hi),
                    (Some(_), Some(_)) => m(&x),
                    _ => pool.ternary(Op3::Clamp, m(&x), m(&lo), m(&hi)),
                }
            }
            Node::Ternary(Op3::If, c, a, b) if pool.ty(t) == crate::expr::Type::Number => {
                match condition_value(pool, c, switches, mode) {
                    Some(true) => m(&a),
                    Some(false) => m(&b),
                    None => pool.ternary(Op3::If, m(&c), m(&a), m(&b)),
                }
            }
            _ => rebuild(pool, &node, &map).unwrap_or(t),
        };
        map.insert(t, new);
    }
    roots.iter().map(|r| map[r]).collect()
}

/// The truth of an `if` condition in an open mode, when every one of its
/// comparisons is a known surface.
fn condition_value(pool: &ExprPool, c: ExprId, switches: &[Switch], mode: &[i8]) -> Option<bool> {
    let atoms = region_atoms(pool, &[c]);
    let mut known = HashMap::default();
    for a in &atoms {
        let k = switches.iter().position(|s| s.g == a.g)?;
        let truth = match a.kind {
            AtomKind::Strict | AtomKind::Closed => mode[k] > 0,
            AtomKind::Equal => false,
        };
        known.insert(a.term, pool.bool(truth));
    }
    let replaced = replace_terms(pool, c, &known);
    pool.as_bool(replaced)
}

/// Rebuilds `e` with some subterms replaced.
pub fn replace_terms(pool: &ExprPool, e: ExprId, with: &HashMap<ExprId, ExprId>) -> ExprId {
    let mut map: HashMap<ExprId, ExprId> = HashMap::default();
    for t in pool.topological(&[e]) {
        let new = match with.get(&t) {
            Some(&r) => r,
            // Most of a large formula is untouched by a few replacements:
            // those terms stay as they are, not re-interned.
            None => rebuild_mapped(pool, t, |c| map[&c]),
        };
        map.insert(t, new);
    }
    map[&e]
}

/// `t` with each child c replaced by `map(c)`; `t` itself when no child
/// changes (no re-interning).
pub fn rebuild_mapped(pool: &ExprPool, t: ExprId, map: impl Fn(ExprId) -> ExprId) -> ExprId {
    let node = pool.node(t);
    let same = |x: &ExprId| map(*x) == *x;
    let unchanged = match node {
        Node::Num(_) | Node::Bool(_) | Node::Var(_) => true,
        Node::Unary(_, a) => same(a),
        Node::Binary(_, a, b) => same(a) && same(b),
        Node::Ternary(_, a, b, c) => same(a) && same(b) && same(c),
        Node::And(ts) | Node::Or(ts) => ts.iter().all(same),
    };
    if unchanged {
        return t;
    }
    let m = |x: &ExprId| map(*x);
    match node {
        Node::Num(_) | Node::Bool(_) | Node::Var(_) => t,
        Node::Unary(op, a) => pool.unary(*op, m(a)),
        Node::Binary(op, a, b) => pool.binary(*op, m(a), m(b)),
        Node::Ternary(op, a, b, c) => pool.ternary(*op, m(a), m(b), m(c)),
        Node::And(ts) => pool.and(ts.iter().map(m).collect::<Vec<_>>()),
        Node::Or(ts) => pool.or(ts.iter().map(m).collect::<Vec<_>>()),
    }
}

/// `node` with its children mapped; `None` for leaves of the DAG.
fn rebuild(pool: &ExprPool, node: &Node, map: &HashMap<ExprId, ExprId>) -> Option<ExprId> {
    let m = |x: &ExprId| map[x];
    Some(match node {
        Node::Num(_) | Node::Bool(_) | Node::Var(_) => return None,
        Node::Unary(op, a) => pool.unary(*op, m(a)),
        Node::Binary(op, a, b) => pool.binary(*op, m(a), m(b)),
        Node::Ternary(op, a, b, c) => pool.ternary(*op, m(a), m(b), m(c)),
        Node::And(ts) => {
            let ts: Vec<_> = ts.iter().map(m).collect();
            pool.and(ts)
        }
        Node::Or(ts) => {
            let ts: Vec<_> = ts.iter().map(m).collect();
            pool.or(ts)
        }
    })
}

/// The closure of an open mode: spec(g_k) ≥ 0 or ≤ 0 for every surface,
/// with each surface itself specialised to the mode.
pub fn mode_closure(pool: &ExprPool, switches: &[Switch], mode: &[i8]) -> ExprId {
    mode_sides(pool, switches, mode, false)
}

/// The open mode itself: spec(g_k) > 0 or < 0 for every surface (where the
/// smooth field is the leaf's actual field).
pub fn mode_open(pool: &ExprPool, switches: &[Switch], mode: &[i8]) -> ExprId {
    mode_sides(pool, switches, mode, true)
}

/// Every specialised surface on the mode's side, strictly or not.
fn mode_sides(pool: &ExprPool, switches: &[Switch], mode: &[i8], strict: bool) -> ExprId {
    let gs: Vec<ExprId> = switches.iter().map(|s| s.g).collect();
    let spec = specialise(pool, &gs, switches, mode);
    let zero = pool.num(0.0);
    let sides: Vec<ExprId> = spec
        .iter()
        .zip(mode)
        .map(|(&g, &s)| {
            let op = match (s > 0, strict) {
                (true, false) => Op2::Ge,
                (true, true) => Op2::Gt,
                (false, false) => Op2::Le,
                (false, true) => Op2::Lt,
            };
            pool.binary(op, g, zero)
        })
        .collect();
    pool.and(sides)
}

/// Every sign vector over `n` surfaces (callers prune unrealisable ones).
pub fn all_modes(n: usize) -> Vec<Mode> {
    (0..1u32 << n)
        .map(|bits| {
            (0..n)
                .map(|k| if bits >> k & 1 == 1 { 1 } else { -1 })
                .collect()
        })
        .collect()
}
