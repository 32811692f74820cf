//! Atoms: the comparisons g ⋈ 0 from which regions are built, and the
//! switching surfaces inside controllers (sgn, abs, min, max, sat, clamp,
//! if). Both are surfaces g = 0 where the closed loop can change.

use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3, Type};

/// Which side of g = 0 a comparison's true side is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum AtomKind {
    /// g > 0.
    Strict,
    /// g ≥ 0.
    Closed,
    /// g = 0.
    Equal,
}

/// A comparison normalised to `g ⋈ 0` with its true side g > 0, g ≥ 0 or g = 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Atom {
    pub g: ExprId,
    pub kind: AtomKind,
    /// The comparison term this atom came from (first occurrence).
    pub term: ExprId,
}

/// Normalises a comparison term; `None` for anything else.
pub fn normalise(pool: &ExprPool, term: ExprId) -> Option<Atom> {
    let Node::Binary(op, a, b) = *pool.node(term) else {
        return None;
    };
    let (lhs, rhs, kind) = match op {
        Op2::Gt => (a, b, AtomKind::Strict),
        Op2::Ge => (a, b, AtomKind::Closed),
        Op2::Lt => (b, a, AtomKind::Strict),
        Op2::Le => (b, a, AtomKind::Closed),
        Op2::Eq | Op2::Ne => (a, b, AtomKind::Equal),
        _ => return None,
    };
    let (lhs, rhs) = without_sqrt(pool, lhs, rhs);
    let g = if pool.as_num(rhs) == Some(0.0) {
        lhs
    } else {
        pool.binary(Op2::Sub, lhs, rhs)
    };
    Some(Atom { g, kind, term })
}

/// sqrt(e) ⋈ c is e ⋈ c² when e ≥ 0 everywhere and c ≥ 0 is a constant:
/// the same set, with a polynomial surface whose Lie derivatives the
/// solver handles far better (δ of the pendulum, eq. 20).
fn without_sqrt(pool: &ExprPool, lhs: ExprId, rhs: ExprId) -> (ExprId, ExprId) {
    let square = |pool: &ExprPool, c: ExprId| pool.binary(Op2::Mul, c, c);
    match (pool.node(lhs).clone(), pool.node(rhs).clone()) {
        (Node::Unary(Op1::Sqrt, e), _)
            if nonnegative(pool, e) && constant_nonnegative(pool, rhs) =>
        {
            (e, square(pool, rhs))
        }
        (_, Node::Unary(Op1::Sqrt, e))
            if nonnegative(pool, e) && constant_nonnegative(pool, lhs) =>
        {
            (square(pool, lhs), e)
        }
        _ => (lhs, rhs),
    }
}

/// A literal or parameter that is ≥ 0.
fn constant_nonnegative(pool: &ExprPool, e: ExprId) -> bool {
    match pool.node(e) {
        Node::Num(n) => n.0 >= 0.0,
        Node::Var(v) => matches!(pool.var(*v).kind, crate::expr::VarKind::Param(p) if p >= 0.0),
        _ => false,
    }
}

/// A syntactic proof that `e` ≥ 0 wherever it is defined: sums and
/// products of squares, even powers, abs, sqrt, exp and non-negative constants.
pub fn nonnegative(pool: &ExprPool, e: ExprId) -> bool {
    match pool.node(e) {
        Node::Num(_) | Node::Var(_) => constant_nonnegative(pool, e),
        Node::Unary(Op1::Abs | Op1::Sqrt | Op1::Exp, _) => true,
        Node::Binary(Op2::Pow, _, n) => pool
            .as_num(*n)
            .is_some_and(|n| n.fract() == 0.0 && n % 2.0 == 0.0),
        Node::Binary(Op2::Mul, a, b) => {
            (a == b) || (nonnegative(pool, *a) && nonnegative(pool, *b))
        }
        Node::Binary(Op2::Add | Op2::Max, a, b) => nonnegative(pool, *a) && nonnegative(pool, *b),
        _ => false,
    }
}

/// The distinct atoms of boolean terms, in first-occurrence order. `!=`
/// gives its `==` atom. Comparisons that only select a branch inside a
/// numeric term (`if` conditions) are not region atoms; see
/// [`switch_surfaces`].
pub fn region_atoms(pool: &ExprPool, roots: &[ExprId]) -> Vec<Atom> {
    AtomTable::new(pool, roots).atoms
}

/// A surface where a numeric term switches branch: the term is smooth on
/// each side of every one of its surfaces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Switch {
    /// The surface is g = 0; the two sides are g > 0 and g < 0.
    pub g: ExprId,
    /// The non-smooth subterm it comes from.
    pub node: ExprId,
}

/// The switching surfaces of numeric terms (controllers, closed-loop
/// fields), children before parents, deduplicated by surface.
pub fn switch_surfaces(pool: &ExprPool, roots: &[ExprId]) -> Vec<Switch> {
    let mut out: Vec<Switch> = Vec::new();
    for e in pool.topological(roots) {
        let mut push = |pool: &ExprPool, a: ExprId, b: Option<ExprId>| {
            let g = match b {
                Some(b) => pool.binary(Op2::Sub, a, b),
                None => a,
            };
            if pool.as_num(g).is_none() && !out.iter().any(|s| s.g == g) {
                out.push(Switch { g, node: e });
            }
        };
        match pool.node(e).clone() {
            Node::Unary(Op1::Sgn | Op1::Abs, a) => push(pool, a, None),
            Node::Binary(Op2::Min | Op2::Max, a, b) => push(pool, a, Some(b)),
            Node::Binary(Op2::Sat, x, m) => {
                push(pool, x, Some(m));
                let neg = pool.unary(Op1::Neg, m);
                push(pool, x, Some(neg));
            }
            Node::Ternary(Op3::Clamp, x, lo, hi) => {
                push(pool, x, Some(lo));
                push(pool, x, Some(hi));
            }
            Node::Ternary(Op3::If, c, _, _) if pool.ty(e) == crate::expr::Type::Number => {
                for atom in region_atoms(pool, &[c]) {
                    push(pool, atom.g, None);
                }
            }
            _ => {}
        }
    }
    out
}

/// Region atoms with a map from every comparison term of `roots` to its
/// atom and whether the term is the atom's negation (`!=`).
#[derive(Clone, Debug)]
pub struct AtomTable {
    pub atoms: Vec<Atom>,
    terms: std::collections::HashMap<ExprId, (usize, bool)>,
}

impl AtomTable {
    pub fn new(pool: &ExprPool, roots: &[ExprId]) -> AtomTable {
        let mut table = AtomTable {
            atoms: Vec::new(),
            terms: Default::default(),
        };
        table.extend(pool, roots);
        table
    }

    /// Adds the atoms of more boolean terms.
    pub fn extend(&mut self, pool: &ExprPool, roots: &[ExprId]) {
        for e in comparisons(pool, roots) {
            let Some(atom) = normalise(pool, e) else {
                continue;
            };
            let negated = matches!(pool.node(e), Node::Binary(Op2::Ne, ..));
            let k = match self
                .atoms
                .iter()
                .position(|o| o.g == atom.g && o.kind == atom.kind)
            {
                Some(k) => k,
                None => {
                    self.atoms.push(atom);
                    self.atoms.len() - 1
                }
            };
            self.terms.insert(e, (k, negated));
        }
    }
}

/// Comparison terms reachable through the boolean structure of `roots`.
pub fn comparisons(pool: &ExprPool, roots: &[ExprId]) -> Vec<ExprId> {
    let mut stack: Vec<ExprId> = roots.to_vec();
    let mut seen = rustc_hash::FxHashSet::default();
    let mut out = Vec::new();
    while let Some(e) = stack.pop() {
        if !seen.insert(e) {
            continue;
        }
        match pool.node(e) {
            Node::And(ts) | Node::Or(ts) => stack.extend(ts.iter().rev()),
            Node::Unary(Op1::Not, a) => stack.push(*a),
            Node::Ternary(Op3::If, c, a, b) if pool.ty(e) == Type::Boolean => {
                stack.extend([*b, *a, *c])
            }
            Node::Binary(op, _, _) if op.is_comparison() => out.push(e),
            _ => {}
        }
    }
    out
}
