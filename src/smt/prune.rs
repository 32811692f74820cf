//! Cheap before expensive: interval constraint propagation (HC4-revise, as
//! interval solvers such as dReal and ibex do) over the domain box. Most of
//! the analysis's low-dimensional queries are decided here without z3:
//! an empty contracted box proves the query unsatisfiable, and the centre
//! of a non-empty one is a candidate witness for `certify`.
//!
//! Invariant: contraction never removes a state that satisfies the formula
//! over the reals — every interval operation rounds outward, literals are
//! enclosed by their f64 neighbours, and operations without a sound inverse
//! simply do not narrow.

use super::interval::{enclose, literal, Iv};
use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Type, VarId, VarKind};
use rustc_hash::FxHashMap as HashMap;

/// Rounds of propagation over the whole formula.
const ROUNDS: usize = 6;

/// The box of `states` contracted by `formula`; `None` if it is empty (no
/// state of the box satisfies the formula).
pub(crate) fn contract(
    pool: &ExprPool,
    states: &[VarId],
    start: Vec<Iv>,
    formula: ExprId,
) -> Option<Vec<Iv>> {
    let mut c = Contractor {
        pool,
        states,
        memo: HashMap::default(),
    };
    let mut bx = start;
    for _ in 0..ROUNDS {
        let before = bx.clone();
        bx = c.boolean(bx, formula, true)?;
        if !shrank(&before, &bx) {
            break;
        }
    }
    Some(bx)
}

fn shrank(a: &[Iv], b: &[Iv]) -> bool {
    a.iter().zip(b).any(|(x, y)| {
        let w = (x.hi - x.lo).abs();
        let gain = (y.lo - x.lo) + (x.hi - y.hi);
        gain > 1e-9 * w.max(1e-300) || (x.hi - x.lo).is_infinite() && (y.hi - y.lo).is_finite()
    })
}

/// Most memoised contractions kept per `contract` call.
const MEMO_LIMIT: usize = 1 << 16;

/// One contraction's state. Region formulas are DAGs whose subterms are
/// shared many times over (a status formula of a subtree appears in every
/// later sibling's region); the memo makes each (subterm, polarity, box)
/// cost once instead of once per path to it.
struct Contractor<'a> {
    pool: &'a ExprPool,
    states: &'a [VarId],
    memo: HashMap<MemoKey, Option<Vec<Iv>>>,
}

thread_local! {
    /// Per comparison: its numeric subterms, children first, kept across
    /// contractions on this thread for one pool lineage (a tape depends
    /// only on the term, and terms never change). Building them afresh
    /// per call was most of a small contraction's cost.
    static TAPES: std::cell::RefCell<(u64, HashMap<ExprId, std::rc::Rc<Tape>>)> =
        std::cell::RefCell::new((0, HashMap::default()));
}

/// Most tapes kept per thread before the cache starts over.
const TAPE_LIMIT: usize = 1 << 17;

/// The tape of comparison `cmp` = a ⋈ b.
fn tape_of(pool: &ExprPool, cmp: ExprId, a: ExprId, b: ExprId) -> std::rc::Rc<Tape> {
    TAPES.with(|cache| {
        let mut cache = cache.borrow_mut();
        let (lineage, tapes) = &mut *cache;
        if *lineage != pool.lineage() || tapes.len() >= TAPE_LIMIT {
            *lineage = pool.lineage();
            tapes.clear();
        }
        tapes
            .entry(cmp)
            .or_insert_with(|| Tape::new(pool, a, b).into())
            .clone()
    })
}

/// A memoised contraction: the subterm, its polarity and the box (as bits).
type MemoKey = (ExprId, bool, Box<[u64]>);

/// A comparison's numeric subterms, children first, with each term's
/// position (so revising it fills a vector instead of a hash map).
struct Tape {
    order: Vec<ExprId>,
    position: HashMap<ExprId, usize>,
}

impl Tape {
    fn new(pool: &ExprPool, a: ExprId, b: ExprId) -> Tape {
        let order = pool.topological(&[a, b]);
        let position = order.iter().enumerate().map(|(i, &e)| (e, i)).collect();
        Tape { order, position }
    }
}

fn box_key(bx: &[Iv]) -> Box<[u64]> {
    bx.iter()
        .flat_map(|iv| [iv.lo.to_bits(), iv.hi.to_bits()])
        .collect()
}

impl Contractor<'_> {
    /// Contracts by `e` (when `positive`) or by `not e`.
    fn boolean(&mut self, bx: Vec<Iv>, e: ExprId, positive: bool) -> Option<Vec<Iv>> {
        let pool = self.pool;
        match pool.node(e) {
            Node::Bool(b) => (*b == positive).then_some(bx),
            Node::Unary(Op1::Not, a) => self.boolean(bx, *a, !positive),
            Node::Binary(op, a, b) if op.is_comparison() => {
                let op = if positive { *op } else { op.negated() };
                self.revise(bx, e, op, *a, *b)
            }
            Node::And(_) | Node::Or(_) => {
                let key = (e, positive, box_key(&bx));
                if let Some(r) = self.memo.get(&key) {
                    return r.clone();
                }
                let r = self.junction(bx, e, positive);
                if self.memo.len() < MEMO_LIMIT {
                    self.memo.insert(key, r.clone());
                }
                r
            }
            _ => Some(bx),
        }
    }

    fn junction(&mut self, bx: Vec<Iv>, e: ExprId, positive: bool) -> Option<Vec<Iv>> {
        let (ts, conjunctive) = match self.pool.node(e) {
            Node::And(ts) => (ts, positive),
            Node::Or(ts) => (ts, !positive),
            _ => return Some(bx),
        };
        if conjunctive {
            return ts.iter().try_fold(bx, |b, &t| self.boolean(b, t, positive));
        }
        let mut hull: Option<Vec<Iv>> = None;
        for &t in ts.iter() {
            if let Some(b) = self.boolean(bx.clone(), t, positive) {
                hull = Some(match hull {
                    None => b,
                    Some(h) => h.iter().zip(&b).map(|(x, y)| x.hull(*y)).collect(),
                });
            }
        }
        hull
    }

    fn revise(
        &mut self,
        bx: Vec<Iv>,
        cmp: ExprId,
        op: Op2,
        a: ExprId,
        b: ExprId,
    ) -> Option<Vec<Iv>> {
        let pool = self.pool;
        let tape = tape_of(pool, cmp, a, b);
        let revision = Revision {
            pool,
            states: self.states,
            tape: &tape,
        };
        revision.revise(bx, op, a, b)
    }
}

fn meet(a: Iv, b: Iv) -> Option<Iv> {
    let (lo, hi) = (a.lo.max(b.lo), a.hi.min(b.hi));
    (lo <= hi).then_some(Iv { lo, hi })
}

/// What a comparison `a op b` leaves of its two sides' enclosures.
enum Sides {
    /// No pair of values satisfies it.
    Empty,
    /// An operator this contractor does not narrow by.
    Unchanged,
    Narrowed(Iv, Iv),
}

/// The sides' enclosures `ia`, `ib` narrowed by `a op b`.
fn sides(op: Op2, ia: Iv, ib: Iv) -> Sides {
    let pair =
        match op {
            Op2::Le | Op2::Lt => meet(ia, Iv::new(f64::NEG_INFINITY, ib.hi))
                .zip(meet(ib, Iv::new(ia.lo, f64::INFINITY))),
            Op2::Ge | Op2::Gt => meet(ia, Iv::new(ib.lo, f64::INFINITY))
                .zip(meet(ib, Iv::new(f64::NEG_INFINITY, ia.hi))),
            Op2::Eq => meet(ia, ib).zip(meet(ib, ia)),
            _ => return Sides::Unchanged,
        };
    let Some((na, nb)) = pair else {
        return Sides::Empty;
    };
    // Strict comparisons of two equal points are false.
    if matches!(op, Op2::Lt | Op2::Gt) && na.lo == na.hi && nb.lo == nb.hi && na.lo == nb.lo {
        return Sides::Empty;
    }
    Sides::Narrowed(na, nb)
}

/// One HC4-revise of a comparison over its tape.
struct Revision<'a> {
    pool: &'a ExprPool,
    states: &'a [VarId],
    tape: &'a Tape,
}

impl Revision<'_> {
    fn at(&self, e: ExprId) -> usize {
        self.tape.position[&e]
    }

    /// HC4-revise of `a op b`: forward enclosures, then narrowing back
    /// down to the variables.
    fn revise(&self, mut bx: Vec<Iv>, op: Op2, a: ExprId, b: ExprId) -> Option<Vec<Iv>> {
        if op == Op2::Ne {
            return Some(bx);
        }
        if self
            .tape
            .order
            .iter()
            .any(|&e| self.pool.ty(e) != Type::Number)
        {
            return Some(bx);
        }
        let mut iv = self.forward(&bx);
        let (na, nb) = match sides(op, iv[self.at(a)], iv[self.at(b)]) {
            Sides::Empty => return None,
            Sides::Unchanged => return Some(bx),
            Sides::Narrowed(na, nb) => (na, nb),
        };
        narrow(&mut iv, self.at(a), na)?;
        narrow(&mut iv, self.at(b), nb)?;
        for (k, &e) in self.tape.order.iter().enumerate().rev() {
            let z = iv[k];
            self.backward(&mut iv, &mut bx, e, z)?;
        }
        Some(bx)
    }

    /// The enclosure of every term of the tape over the box, children
    /// first.
    fn forward(&self, bx: &[Iv]) -> Vec<Iv> {
        let (pool, states, tape) = (self.pool, self.states, self.tape);
        let var_iv = |v: VarId| match pool.var(v).kind {
            VarKind::Param(p) => literal(p),
            _ => states
                .iter()
                .position(|s| *s == v)
                .map_or(Iv::FULL, |i| bx[i]),
        };
        let mut iv: Vec<Iv> = Vec::with_capacity(tape.order.len());
        for &e in &tape.order {
            let of = |c: ExprId| tape.position.get(&c).map_or(Iv::FULL, |&i| iv[i]);
            let v = enclose(pool, e, &of, &var_iv);
            iv.push(v);
        }
        iv
    }

    /// Narrows the operands of term `e` (a state: its box side) to what
    /// its enclosure `z` allows; `None` when one becomes empty.
    fn backward(&self, iv: &mut [Iv], bx: &mut [Iv], e: ExprId, z: Iv) -> Option<()> {
        match *self.pool.node(e) {
            Node::Var(v) => {
                if let Some(i) = self.states.iter().position(|s| *s == v) {
                    bx[i] = meet(bx[i], z)?;
                }
            }
            Node::Unary(Op1::Neg, x) => narrow(iv, self.at(x), z.neg())?,
            Node::Binary(Op2::Add, x, y) => {
                let (px, py) = (self.at(x), self.at(y));
                let (vx, vy) = (iv[px], iv[py]);
                narrow(iv, px, z.add(vy.neg()))?;
                narrow(iv, py, z.add(vx.neg()))?;
            }
            Node::Binary(Op2::Sub, x, y) => {
                let (px, py) = (self.at(x), self.at(y));
                let (vx, vy) = (iv[px], iv[py]);
                narrow(iv, px, z.add(vy))?;
                narrow(iv, py, vx.add(z.neg()))?;
            }
            Node::Binary(Op2::Mul, x, y) => {
                let (px, py) = (self.at(x), self.at(y));
                let (vx, vy) = (iv[px], iv[py]);
                if let Some(q) = quotient(z, vy) {
                    narrow(iv, px, q)?;
                }
                if let Some(q) = quotient(z, vx) {
                    narrow(iv, py, q)?;
                }
            }
            Node::Binary(Op2::Div, x, y) => {
                // x = z·y wherever the quotient is defined.
                let vy = iv[self.at(y)];
                if vy.lo > 0.0 || vy.hi < 0.0 {
                    narrow(iv, self.at(x), z.mul(vy))?;
                }
            }
            _ => {}
        }
        Some(())
    }
}

/// z / y as an enclosure of every x with x·y ∈ z, when y excludes 0.
fn quotient(z: Iv, y: Iv) -> Option<Iv> {
    (y.lo > 0.0 || y.hi < 0.0).then(|| z.mul(y.recip()))
}

fn narrow(iv: &mut [Iv], at: usize, with: Iv) -> Option<()> {
    iv[at] = meet(iv[at], with)?;
    Some(())
}

/// The box of the problem's states (box bounds enclosed as literals).
pub(crate) fn start_box(domain: &[Option<(f64, f64)>]) -> Vec<Iv> {
    domain
        .iter()
        .map(|d| d.map_or(Iv::FULL, |(lo, hi)| literal(lo).hull(literal(hi))))
        .collect()
}

/// A candidate witness: the centre of a bounded box (None if unbounded).
pub(crate) fn centre(bx: &[Iv]) -> Option<Vec<f64>> {
    bx.iter()
        .map(|iv| {
            if iv.is_bounded() {
                Some(iv.lo + 0.5 * (iv.hi - iv.lo))
            } else if iv.lo.is_finite() {
                Some(iv.lo)
            } else if iv.hi.is_finite() {
                Some(iv.hi)
            } else {
                Some(0.0)
            }
        })
        .collect()
}
