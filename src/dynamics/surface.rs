//! Surfaces, not atoms. Every comparison of the regions (and of the
//! `constraint`) is normalised to a canonical surface g(x) = 0 with an
//! orientation, and the comparison becomes a truth table over the sign of g
//! (−, 0, +). `x < T`, `x >= T`, `2*x <= 2*T`, `T > x`, `-x >= -T` and
//! `not (x > T)` all share one surface; strictness only decides which side
//! owns the surface's own points.
//!
//! Canonical form: g = lhs − rhs as a polynomial with exact rational
//! coefficients (literals are their shortest decimals, as the solver reads
//! them) over the states and opaque non-polynomial subterms (`sin(theta)`,
//! shared by hash-consing), divided by its leading coefficient. Terms that
//! do not expand (too large, or a coefficient overflows i128) keep their own
//! expression as key, with `a − b` and `b − a` still identified.
//!
//! Where normalisation cannot tell that two surfaces coincide (`sin(x)` and
//! `cos(x − π/2)`), they stay two surfaces; the abstraction is sound anyway
//! because a move is considered wherever closures meet, not only across one
//! surface at a time (see `abstraction.rs`).

use super::atoms::{comparisons, normalise, AtomKind};
use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Type, VarKind};
use rustc_hash::FxHashMap;
use std::collections::{BTreeMap, HashMap};

/// A sign of g: index 0 is g < 0, 1 is g = 0, 2 is g > 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Sign {
    Neg,
    Zero,
    Pos,
}

impl Sign {
    pub const ALL: [Sign; 3] = [Sign::Neg, Sign::Zero, Sign::Pos];

    fn index(self) -> usize {
        match self {
            Sign::Neg => 0,
            Sign::Zero => 1,
            Sign::Pos => 2,
        }
    }

    fn flip(self) -> Sign {
        match self {
            Sign::Neg => Sign::Pos,
            Sign::Zero => Sign::Zero,
            Sign::Pos => Sign::Neg,
        }
    }
}

/// One canonical surface g = 0.
#[derive(Clone, Debug)]
pub struct Surface {
    /// The oriented g (the first comparison's g, up to sign).
    pub g: ExprId,
    /// A comparison written by the user on this surface (for messages).
    pub term: ExprId,
}

/// Every comparison of some boolean terms, by surface.
#[derive(Clone, Debug, Default)]
pub struct SurfaceTable {
    pub surfaces: Vec<Surface>,
    /// Comparison term → (surface, truth for g < 0, g = 0, g > 0).
    comparisons: FxHashMap<ExprId, (usize, [bool; 3])>,
    keys: HashMap<Key, (usize, bool)>,
}

/// The identity of a surface up to positive scaling, and whether the
/// comparison's g is a negative multiple of the key's orientation.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum Key {
    Poly(Vec<(Monomial, Rat)>),
    /// `a − b` with a ≤ b (by id).
    Pair(ExprId, ExprId),
    Term(ExprId),
}

impl SurfaceTable {
    /// Adds the comparisons reachable through the boolean structure of `roots`.
    pub fn extend(&mut self, pool: &ExprPool, roots: &[ExprId]) {
        for e in comparisons(pool, roots) {
            if self.comparisons.contains_key(&e) {
                continue;
            }
            let Some(atom) = normalise(pool, e) else {
                continue;
            };
            let negated = matches!(pool.node(e), Node::Binary(Op2::Ne, ..));
            let (key, flipped) = key_of(pool, atom.g);
            let (index, surface_flipped) = match self.keys.get(&key) {
                Some(&(k, f)) => (k, f),
                None => {
                    self.surfaces.push(Surface { g: atom.g, term: e });
                    let k = self.surfaces.len() - 1;
                    self.keys.insert(key, (k, flipped));
                    (k, flipped)
                }
            };
            // The atom's own g = λ · surface g with sign(λ) = +1 when the
            // two orientations agree.
            let reversed = flipped != surface_flipped;
            let mut truth = [false; 3];
            for s in Sign::ALL {
                let own = if reversed { s.flip() } else { s };
                let holds = match atom.kind {
                    AtomKind::Strict => own == Sign::Pos,
                    AtomKind::Closed => own != Sign::Neg,
                    AtomKind::Equal => own == Sign::Zero,
                };
                truth[s.index()] = holds != negated;
            }
            self.comparisons.insert(e, (index, truth));
        }
    }

    /// The surfaces that comparisons inside `e` lie on, in first-occurrence order.
    pub fn surfaces_of(&self, pool: &ExprPool, e: ExprId) -> Vec<usize> {
        let mut out = Vec::new();
        let mut seen = rustc_hash::FxHashSet::default();
        for c in comparisons(pool, &[e]) {
            if let Some(&(k, _)) = self.comparisons.get(&c) {
                if seen.insert(k) {
                    out.push(k);
                }
            }
        }
        out
    }

    /// True if every comparison of `e` on surface `k` has the same truth
    /// at signs `a` and `b` (then, as far as s is concerned, e cannot change
    /// between those sides: an exit through s must reach its far side).
    pub fn same_truth(&self, pool: &ExprPool, e: ExprId, k: usize, a: Sign, b: Sign) -> bool {
        comparisons(pool, &[e])
            .into_iter()
            .all(|c| match self.comparisons.get(&c) {
                Some(&(surface, truth)) if surface == k => truth[a.index()] == truth[b.index()],
                _ => true,
            })
    }

    /// `e` with every comparison on a surface of `signs` replaced by its
    /// truth at that sign (one pass).
    pub fn at_signs(&self, pool: &ExprPool, e: ExprId, signs: &HashMap<usize, Sign>) -> ExprId {
        if signs.is_empty() {
            return e;
        }
        let mut with = FxHashMap::default();
        for c in comparisons(pool, &[e]) {
            if let Some(&(surface, truth)) = self.comparisons.get(&c) {
                if let Some(&s) = signs.get(&surface) {
                    let b = pool.bool(truth[s.index()]);
                    with.insert(c, b);
                }
            }
        }
        if with.is_empty() {
            return e;
        }
        super::modes::replace_terms(pool, e, &with)
    }

    /// `e` with every comparison on surface `k` replaced by its truth when
    /// g_k has sign `s`.
    pub fn at_sign(&self, pool: &ExprPool, e: ExprId, k: usize, s: Sign) -> ExprId {
        self.at_sign_with(pool, e, k, s, &mut SignMemo::default())
    }

    /// [`SurfaceTable::at_sign`] with its work kept in `memo`: the result
    /// for a subterm does not depend on the root, so formulas that share
    /// subterms (a part's formula and its substitutions) share the work,
    /// and only terms above a replaced comparison are rebuilt.
    pub fn at_sign_with(
        &self,
        pool: &ExprPool,
        e: ExprId,
        k: usize,
        s: Sign,
        memo: &mut SignMemo,
    ) -> ExprId {
        // A memo filled before the table grew (`extend`) may map a subterm
        // to too few surfaces, or keep a comparison that is now on one:
        // start it over.
        if memo.table_size != self.comparisons.len() {
            *memo = SignMemo {
                table_size: self.comparisons.len(),
                ..SignMemo::default()
            };
        }
        self.note_surfaces(pool, e, memo);
        // Only the subterms with a comparison on k change: the rest are
        // neither visited nor stored, so the work per surface is the paths
        // to its comparisons, not the whole formula (a K-child fallback's
        // formulas mention K surfaces each).
        let untouched = |memo: &SignMemo, t: ExprId| !memo.mentions(t, k);
        if untouched(memo, e) {
            return e;
        }
        // Explicit stack: region formulas can be deep.
        let mut stack = vec![(e, false)];
        while let Some((t, expanded)) = stack.pop() {
            if memo.done.contains_key(&(t, k, s)) {
                continue;
            }
            if !expanded {
                if let Some(r) = self.settled(pool, t, k, s, memo) {
                    memo.done.insert((t, k, s), r);
                    continue;
                }
                stack.push((t, true));
                for c in pool.children(t) {
                    if !untouched(memo, c) && !memo.done.contains_key(&(c, k, s)) {
                        stack.push((c, false));
                    }
                }
                continue;
            }
            let done = &memo.done;
            let r = super::modes::rebuild_mapped(pool, t, |c| {
                if untouched(memo, c) {
                    c
                } else {
                    done[&(c, k, s)]
                }
            });
            memo.done.insert((t, k, s), r);
        }
        memo.done[&(e, k, s)]
    }

    /// Records, for `e` and every subterm not seen yet, the surfaces whose
    /// comparisons occur inside it (bottom-up, explicit stack).
    fn note_surfaces(&self, pool: &ExprPool, e: ExprId, memo: &mut SignMemo) {
        let mut stack = vec![(e, false)];
        while let Some((t, expanded)) = stack.pop() {
            if memo.surfaces_inside.contains_key(&t) {
                continue;
            }
            if !expanded {
                stack.push((t, true));
                for c in pool.children(t) {
                    if !memo.surfaces_inside.contains_key(&c) {
                        stack.push((c, false));
                    }
                }
                continue;
            }
            let mut bits = SurfaceSet::default();
            if let Some(&(surface, _)) = self.comparisons.get(&t) {
                bits.insert(surface);
            }
            for c in pool.children(t) {
                bits.union_with(&memo.surfaces_inside[&c]);
            }
            memo.surfaces_inside.insert(t, bits);
        }
    }

    /// The result for `t` without looking at its children, where there is
    /// one: a comparison on surface k is its truth; a leaf, or a number
    /// with no comparison inside, stays.
    fn settled(
        &self,
        pool: &ExprPool,
        t: ExprId,
        k: usize,
        s: Sign,
        memo: &mut SignMemo,
    ) -> Option<ExprId> {
        match pool.node(t) {
            Node::Num(_) | Node::Bool(_) | Node::Var(_) => return Some(t),
            Node::Binary(op, _, _) if op.is_comparison() => {
                if let Some(&(surface, truth)) = self.comparisons.get(&t) {
                    if surface == k {
                        return Some(pool.bool(truth[s.index()]));
                    }
                }
            }
            _ => {}
        }
        let number = pool.ty(t) == Type::Number;
        (number && !memo.holds_comparison(pool, t)).then_some(t)
    }
}

/// The work of [`SurfaceTable::at_sign_with`]: results per (term, surface,
/// sign), and per numeric term whether a comparison occurs inside it (in a
/// numeric `if`).
#[derive(Default)]
pub struct SignMemo {
    done: FxHashMap<(ExprId, usize, Sign), ExprId>,
    comparisons_inside: FxHashMap<ExprId, bool>,
    /// Per term seen: the surfaces with a comparison inside it.
    surfaces_inside: FxHashMap<ExprId, SurfaceSet>,
    /// The table's number of surface comparisons the memo was filled for.
    table_size: usize,
}

/// A set of surface indices: a bitset, shared (`Rc`) between a term and
/// its parents where they have the same surfaces (most unary and many
/// binary nodes), so a chain of terms does not copy it.
#[derive(Clone, Default)]
struct SurfaceSet(std::rc::Rc<Vec<u64>>);

impl SurfaceSet {
    fn contains(&self, k: usize) -> bool {
        self.0.get(k / 64).is_some_and(|w| w >> (k % 64) & 1 == 1)
    }

    fn insert(&mut self, k: usize) {
        let words = std::rc::Rc::make_mut(&mut self.0);
        if words.len() <= k / 64 {
            words.resize(k / 64 + 1, 0);
        }
        words[k / 64] |= 1 << (k % 64);
    }

    /// Self ∪ other, sharing other's words when self is empty or a subset.
    fn union_with(&mut self, other: &SurfaceSet) {
        let subset = self
            .0
            .iter()
            .enumerate()
            .all(|(i, w)| other.0.get(i).is_some_and(|o| w & !o == 0));
        if subset {
            *self = other.clone();
            return;
        }
        let words = std::rc::Rc::make_mut(&mut self.0);
        if words.len() < other.0.len() {
            words.resize(other.0.len(), 0);
        }
        for (w, o) in words.iter_mut().zip(other.0.iter()) {
            *w |= o;
        }
    }
}

impl SignMemo {
    /// Whether a comparison on surface `k` occurs inside `t` (noted by
    /// `note_surfaces`).
    fn mentions(&self, t: ExprId, k: usize) -> bool {
        self.surfaces_inside
            .get(&t)
            .is_none_or(|set| set.contains(k))
    }

    fn holds_comparison(&mut self, pool: &ExprPool, t: ExprId) -> bool {
        *self.comparisons_inside.entry(t).or_insert_with(|| {
            pool.topological(&[t])
                .into_iter()
                .any(|u| matches!(pool.node(u), Node::Binary(op, _, _) if op.is_comparison()))
        })
    }
}

/// An exact rational n/d (d > 0, reduced).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct Rat(i128, i128);

impl Rat {
    fn new(n: i128, d: i128) -> Option<Rat> {
        if d == 0 {
            return None;
        }
        let g = gcd(n.unsigned_abs(), d.unsigned_abs()) as i128;
        let (n, d) = (n / g.max(1), d / g.max(1));
        Some(if d < 0 {
            Rat(n.checked_neg()?, -d)
        } else {
            Rat(n, d)
        })
    }
    fn add(self, o: Rat) -> Option<Rat> {
        let n = self
            .0
            .checked_mul(o.1)?
            .checked_add(o.0.checked_mul(self.1)?)?;
        Rat::new(n, self.1.checked_mul(o.1)?)
    }
    fn mul(self, o: Rat) -> Option<Rat> {
        Rat::new(self.0.checked_mul(o.0)?, self.1.checked_mul(o.1)?)
    }
    fn div(self, o: Rat) -> Option<Rat> {
        Rat::new(self.0.checked_mul(o.1)?, self.1.checked_mul(o.0)?)
    }
    /// The decimal a literal stands for (see `smt`: shortest round-trip decimal).
    fn of_literal(v: f64) -> Option<Rat> {
        if !v.is_finite() {
            return None;
        }
        let text = format!("{v:e}");
        let (mantissa, exp) = text.split_once('e')?;
        let exp: i32 = exp.parse().ok()?;
        let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
        let digits: i128 = format!("{int}{frac}").parse().ok()?;
        let scale = exp - frac.len() as i32;
        if scale.abs() > 30 {
            return None;
        }
        let p = 10i128.checked_pow(scale.unsigned_abs())?;
        if scale >= 0 {
            Rat::new(digits.checked_mul(p)?, 1)
        } else {
            Rat::new(digits, p)
        }
    }
}

fn gcd(mut a: u128, mut b: u128) -> u128 {
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a.max(1)
}

/// A product of factors (state variables or opaque subterms) with powers,
/// sorted by factor.
type Monomial = Vec<(u64, u32)>;
type Poly = BTreeMap<Monomial, Rat>;

/// Bounds on expansion, so that normalisation stays cheap on any input.
const MAX_TERMS: usize = 64;
const MAX_DEGREE: u32 = 8;

fn key_of(pool: &ExprPool, g: ExprId) -> (Key, bool) {
    if let Some(p) = polynomial(pool, g) {
        if let Some((&_, &lead)) = p.iter().next_back() {
            let normalised: Option<Vec<(Monomial, Rat)>> = p
                .iter()
                .map(|(m, c)| Some((m.clone(), c.div(lead)?)))
                .collect();
            if let Some(n) = normalised {
                return (Key::Poly(n), lead.0 < 0);
            }
        }
    }
    // a − b and b − a are one surface, with opposite orientations.
    if let Node::Binary(Op2::Sub, a, b) = *pool.node(g) {
        return if a <= b {
            (Key::Pair(a, b), false)
        } else {
            (Key::Pair(b, a), true)
        };
    }
    (Key::Term(g), false)
}

/// g as an exact polynomial, if it expands within the limits.
fn polynomial(pool: &ExprPool, g: ExprId) -> Option<Poly> {
    let mut memo: HashMap<ExprId, Poly> = HashMap::new();
    for e in pool.topological(&[g]) {
        if pool.ty(e) != Type::Number {
            return None;
        }
        let get = |x: &ExprId| memo.get(x).cloned();
        let p = match pool.node(e) {
            Node::Num(n) => constant(Rat::of_literal(n.0)?),
            Node::Var(v) => match pool.var(*v).kind {
                VarKind::Param(p) => constant(Rat::of_literal(p)?),
                _ => factor(v.index() as u64),
            },
            Node::Unary(Op1::Neg, a) => scale(&get(a)?, Rat(-1, 1))?,
            Node::Binary(Op2::Add, a, b) => add(&get(a)?, &get(b)?)?,
            Node::Binary(Op2::Sub, a, b) => add(&get(a)?, &scale(&get(b)?, Rat(-1, 1))?)?,
            Node::Binary(Op2::Mul, a, b) => mul(&get(a)?, &get(b)?)?,
            Node::Binary(Op2::Div, a, b) => {
                let d = as_constant(&get(b)?)?;
                scale(&get(a)?, Rat(1, 1).div(d)?)?
            }
            Node::Binary(Op2::Pow, a, b) => {
                let n = as_constant(&get(b)?)?;
                if n.1 != 1 || n.0 < 0 || n.0 > i128::from(MAX_DEGREE) {
                    opaque(e)
                } else {
                    let base = get(a)?;
                    let mut acc = constant(Rat(1, 1));
                    for _ in 0..n.0 {
                        acc = mul(&acc, &base)?;
                    }
                    acc
                }
            }
            _ => opaque(e),
        };
        if p.len() > MAX_TERMS
            || p.keys()
                .any(|m| m.iter().map(|f| f.1).sum::<u32>() > MAX_DEGREE)
        {
            return None;
        }
        memo.insert(e, p);
    }
    memo.remove(&g)
}

/// Opaque factors live above every variable index.
fn opaque(e: ExprId) -> Poly {
    factor((1u64 << 40) + e.index() as u64)
}

fn constant(c: Rat) -> Poly {
    let mut p = Poly::new();
    if c.0 != 0 {
        p.insert(vec![], c);
    }
    p
}

fn factor(f: u64) -> Poly {
    let mut p = Poly::new();
    p.insert(vec![(f, 1)], Rat(1, 1));
    p
}

fn as_constant(p: &Poly) -> Option<Rat> {
    match p.len() {
        0 => Some(Rat(0, 1)),
        1 => p.get(&vec![]).copied(),
        _ => None,
    }
}

fn scale(p: &Poly, c: Rat) -> Option<Poly> {
    let mut out = Poly::new();
    for (m, k) in p {
        let v = k.mul(c)?;
        if v.0 != 0 {
            out.insert(m.clone(), v);
        }
    }
    Some(out)
}

fn add(p: &Poly, q: &Poly) -> Option<Poly> {
    let mut out = p.clone();
    for (m, k) in q {
        let v = match out.get(m) {
            Some(c) => c.add(*k)?,
            None => *k,
        };
        if v.0 == 0 {
            out.remove(m);
        } else {
            out.insert(m.clone(), v);
        }
    }
    Some(out)
}

fn mul(p: &Poly, q: &Poly) -> Option<Poly> {
    let mut out = Poly::new();
    for (m1, k1) in p {
        for (m2, k2) in q {
            let m = merge(m1, m2);
            let term = constant_at(m, k1.mul(*k2)?);
            out = add(&out, &term)?;
        }
        if out.len() > MAX_TERMS {
            return None;
        }
    }
    Some(out)
}

fn constant_at(m: Monomial, c: Rat) -> Poly {
    let mut p = Poly::new();
    if c.0 != 0 {
        p.insert(m, c);
    }
    p
}

fn merge(a: &Monomial, b: &Monomial) -> Monomial {
    let mut out: BTreeMap<u64, u32> = a.iter().copied().collect();
    for &(f, k) in b {
        *out.entry(f).or_insert(0) += k;
    }
    out.into_iter().collect()
}
