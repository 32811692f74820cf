//! Exact decision of affine queries that live on a line or a point, with
//! no solver: most questions of the abstraction ask whether something
//! happens *on a surface* (g = 0 ∧ …), and in a plane with linear
//! predicates and constant fields the surface is a line on which every
//! other condition is a sign of an affine function of one parameter.
//!
//! # Why the answer is exact
//! The query's top-level equalities are solved over ℚ (Gaussian
//! elimination): every state satisfying the query lies on their solution
//! set L, and when L is a line x0 + t·d or a point (or, with one state,
//! the whole axis) the rest is one-dimensional. Every comparison of the
//! formula, the constraint and the box is h(x) ⋈ 0 with h affine (the
//! language's +, −, scaling, division by a non-zero literal; anything else
//! and this module does not apply), so along L it is s·t + v ⋈ 0: its
//! truth is constant on each open interval between consecutive roots
//! t = −v/s and at each root. The formula's truth at a state depends only
//! on those truths (its other nodes are ∧, ∨, ¬ and literals), so the set
//! of t where it holds is a union of these cells, and one sample per cell
//! (each root, a point between consecutive roots, one beyond each end)
//! decides it: no true sample is a proof of unsatisfiability. A true
//! sample is re-evaluated by the one exact evaluator (`exact.rs`) before
//! it counts as a witness (`Certificate::Exact`); were the two to
//! disagree, the query goes on to the solver.
//!
//! The signs at the samples need no arithmetic: the samples are ordered,
//! so an atom's sign at sample k is its slope's sign times the side of
//! its root k lies on.

use num_rational::{BigRational, Ratio};
use num_traits::{CheckedAdd, CheckedDiv, CheckedMul, CheckedSub, One, Signed, ToPrimitive, Zero};
use rustc_hash::FxHashMap as HashMap;

use super::exact;
use super::{Certificate, Problem, SatOutcome, Witness};
use crate::expr::{ExprId, Node, Op1, Op2, VarKind};

/// Largest query (distinct subterms) swept; larger ones go to the solver.
/// The sweep runs outside the watchdog, and its worst case grows with the
/// square of the size (every root passed flipping every gate above it: a
/// 28 000-node chain of exclusive ors takes about 0.3 s in release).
const MAX_NODES: usize = 20_000;

/// Most states swept: the affine forms and the elimination grow with the
/// number of states, and a line or a point in many dimensions is rare
/// (400 states took 2.6 s before the sweep found it did not apply).
const MAX_STATES: usize = 8;

/// Exact rationals of machine size: the coefficients are short decimals,
/// and every operation is checked — an overflow hands the query on to the
/// solver (`None` all the way up), it never wraps.
type Q = Ratio<i128>;

/// Values kept well inside i128, so that the unchecked negations, floors
/// and ceilings below cannot overflow either.
fn fit(q: Q) -> Option<Q> {
    const LIMIT: i128 = 1 << 100;
    (q.numer().unsigned_abs() < LIMIT as u128 && q.denom().unsigned_abs() < LIMIT as u128)
        .then_some(q)
}

fn add(a: &Q, b: &Q) -> Option<Q> {
    a.checked_add(b).and_then(fit)
}

fn sub(a: &Q, b: &Q) -> Option<Q> {
    a.checked_sub(b).and_then(fit)
}

fn mul(a: &Q, b: &Q) -> Option<Q> {
    a.checked_mul(b).and_then(fit)
}

fn div(a: &Q, b: &Q) -> Option<Q> {
    a.checked_div(b).and_then(fit)
}

/// A literal as the decimal it stands for (as `exact.rs` and z3 read it).
fn literal(v: f64) -> Option<Q> {
    let r = exact::decimal(v)?;
    fit(Q::new(r.numer().to_i128()?, r.denom().to_i128()?))
}

fn big(q: &Q) -> BigRational {
    BigRational::new((*q.numer()).into(), (*q.denom()).into())
}

/// An affine form c + Σ a_i x_i over the problem's states.
#[derive(Clone, Debug, PartialEq)]
struct Affine {
    coef: Vec<Q>,
    constant: Q,
}

impl Affine {
    fn constant(n: usize, c: Q) -> Affine {
        Affine {
            coef: vec![Q::zero(); n],
            constant: c,
        }
    }

    fn is_constant(&self) -> bool {
        self.coef.iter().all(Zero::is_zero)
    }

    fn scale(&self, k: &Q) -> Option<Affine> {
        Some(Affine {
            coef: self.coef.iter().map(|a| mul(a, k)).collect::<Option<_>>()?,
            constant: mul(&self.constant, k)?,
        })
    }

    /// self + k·other.
    fn plus(&self, other: &Affine, k: &Q) -> Option<Affine> {
        let term = |a: &Q, b: &Q| add(a, &mul(b, k)?);
        Some(Affine {
            coef: self
                .coef
                .iter()
                .zip(&other.coef)
                .map(|(a, b)| term(a, b))
                .collect::<Option<_>>()?,
            constant: term(&self.constant, &other.constant)?,
        })
    }

    /// (slope, value at t = 0) along x0 + t·d.
    fn along(&self, x0: &[Q], d: &[Q]) -> Option<(Q, Q)> {
        let dot = |v: &[Q]| {
            self.coef
                .iter()
                .zip(v)
                .try_fold(Q::zero(), |acc, (a, b)| add(&acc, &mul(a, b)?))
        };
        Some((dot(d)?, add(&dot(x0)?, &self.constant)?))
    }
}

/// A node of the boolean skeleton, evaluated once per sample.
#[derive(Clone, Debug)]
enum Gate {
    Const(bool),
    /// A comparison h ⋈ 0 (index into `atoms`).
    Atom(usize),
    Not(usize),
    And(Vec<usize>),
    Or(Vec<usize>),
}

/// A comparison h ⋈ 0 with h affine.
#[derive(Clone, Debug)]
struct Atom {
    op: Op2,
    h: Affine,
}

/// The query's boolean skeleton over affine comparisons.
struct Skeleton {
    gates: Vec<Gate>,
    /// Gate index of each root (formula, then the constraint).
    roots: Vec<usize>,
    atoms: Vec<Atom>,
}

/// The set the top-level equalities leave.
enum Carrier {
    /// No state satisfies them.
    Empty,
    /// x0 + t·d, t ∈ ℝ (d = 0: the single point x0).
    Line { x0: Vec<Q>, d: Vec<Q> },
}

/// A comparison along the line: slope·t + value ⋈ 0.
type LineAtom = (Op2, Q, Q);

/// Whether to sweep before interval propagation: on a line in the plane
/// (a top-level equality, two or more states) intervals can neither show
/// a thin set empty nor certify a point of it, and the sweep decides at
/// once; elsewhere intervals are cheaper and decide most queries (a
/// one-state chain's queries take a third of the sweep's time).
pub(crate) fn first(problem: &Problem, formula: ExprId) -> bool {
    let pool = problem.pool;
    let is_equality = |e: &ExprId| matches!(pool.node(*e), Node::Binary(Op2::Eq, ..));
    problem.states.len() >= 2
        && match pool.node(formula) {
            Node::And(ts) => ts.iter().any(is_equality),
            _ => is_equality(&formula),
        }
}

/// Decides `formula` over box ∩ constraint exactly, if it is affine and
/// its equalities leave at most a line; `None` otherwise (or if the
/// evaluator does not confirm a sample).
pub(crate) fn decide(problem: &Problem, formula: ExprId) -> Option<SatOutcome> {
    if problem.states.len() > MAX_STATES {
        return None;
    }
    let skeleton = skeleton(problem, formula)?;
    let (x0, d) = match carrier(problem, &skeleton)? {
        Carrier::Empty => return Some(SatOutcome::Unsat),
        Carrier::Line { x0, d } => (x0, d),
    };
    let mut atoms: Vec<LineAtom> = skeleton
        .atoms
        .iter()
        .map(|a| a.h.along(&x0, &d).map(|(s, v)| (a.op, s, v)))
        .collect::<Option<_>>()?;
    let first_box = atoms.len();
    atoms.extend(box_atoms(problem, &x0, &d)?);
    let (roots, signs) = AtomSigns::new(&atoms)?;
    let by_root = signs.by_root(roots.len(), first_box);
    let in_box = |k: usize| (first_box..atoms.len()).all(|a| signs.holds(a, k, atoms[a].0));
    let mut eval = Evaluation::new(&skeleton, &signs, &atoms);
    let mut true_at_root = None;
    for k in 0..=2 * roots.len() {
        if k > 0 {
            // Passing root j: its atoms go to 0 (k odd), then to their slope's side.
            for &a in &by_root[(k - 1) / 2] {
                eval.set_atom(a, signs.holds(a, k, atoms[a].0));
            }
        }
        if !in_box(k) || !eval.roots_hold() {
            continue;
        }
        // A witness inside an open cell is robust (a box around it
        // certifies); a root only where nothing else holds.
        if k % 2 == 0 {
            return confirm(problem, formula, &x0, &d, &sample_value(&roots, k)?);
        }
        true_at_root.get_or_insert(k);
    }
    match true_at_root {
        Some(k) => confirm(problem, formula, &x0, &d, &sample_value(&roots, k)?),
        None => Some(SatOutcome::Unsat),
    }
}

/// The state x0 + t·d as a witness, if the one exact evaluator agrees
/// (see the module docs); `None` hands the query on.
fn confirm(problem: &Problem, formula: ExprId, x0: &[Q], d: &[Q], t: &Q) -> Option<SatOutcome> {
    let point: Vec<BigRational> = x0
        .iter()
        .zip(d)
        .map(|(x, dx)| add(x, &mul(dx, t)?).map(|v| big(&v)))
        .collect::<Option<_>>()?;
    if !exact::holds_at(problem, &[formula], &point) {
        return None;
    }
    let state = exact::to_f64s(&point)?;
    Some(SatOutcome::Sat(Witness {
        state,
        certificate: Certificate::Exact,
    }))
}

/// The boolean skeleton of formula and constraint, if every comparison is
/// between affine terms and every other node is a connective or literal.
fn skeleton(problem: &Problem, formula: ExprId) -> Option<Skeleton> {
    let pool = problem.pool;
    let mut roots = vec![formula];
    roots.extend(problem.constraint);
    let order = pool.topological(&roots);
    if order.len() > MAX_NODES {
        return None;
    }
    FORMS.with(|memo| {
        let mut memo = memo.borrow_mut();
        memo.reset_for(problem);
        let n = problem.states.len();
        let mut gate_of: HashMap<ExprId, usize> = HashMap::default();
        let mut gates = Vec::new();
        let mut atoms = Vec::new();
        let gates_of = |ts: &[ExprId], gate_of: &HashMap<ExprId, usize>| -> Option<Vec<usize>> {
            ts.iter().map(|t| gate_of.get(t).copied()).collect()
        };
        for e in order {
            let gate = match pool.node(e) {
                Node::Bool(b) => Gate::Const(*b),
                Node::Unary(Op1::Not, a) => Gate::Not(*gate_of.get(a)?),
                Node::And(ts) => Gate::And(gates_of(ts, &gate_of)?),
                Node::Or(ts) => Gate::Or(gates_of(ts, &gate_of)?),
                Node::Binary(op, a, b) if is_comparison(*op) => {
                    let h = memo.difference(e, *a, *b)?;
                    atoms.push(Atom { op: *op, h });
                    Gate::Atom(atoms.len() - 1)
                }
                _ => {
                    memo.form(problem, n, e)?;
                    continue;
                }
            };
            gates.push(gate);
            gate_of.insert(e, gates.len() - 1);
        }
        let roots = gates_of(&roots, &gate_of)?;
        Some(Skeleton {
            gates,
            roots,
            atoms,
        })
    })
}

thread_local! {
    /// Affine forms already computed on this thread (see [`Forms`]).
    static FORMS: std::cell::RefCell<Forms> = std::cell::RefCell::new(Forms::default());
}

/// The affine forms of numeric terms and of comparisons' sides, kept
/// across queries: a term's form depends only on the term (pool lineage
/// and id: terms never change) and the order of the states, and the
/// abstraction's queries share most of their atoms (rebuilding the exact
/// forms of every query was a third of a 100-leaf design's run).
#[derive(Default)]
struct Forms {
    lineage: u64,
    states: Vec<crate::expr::VarId>,
    /// Numeric term → its form (`None`: not affine).
    numeric: HashMap<ExprId, Option<Affine>>,
    /// Comparison a ⋈ b → a − b (`None`: not affine).
    differences: HashMap<ExprId, Option<Affine>>,
}

impl Forms {
    fn reset_for(&mut self, problem: &Problem) {
        if self.lineage != problem.pool.lineage() || self.states != problem.states {
            *self = Forms {
                lineage: problem.pool.lineage(),
                states: problem.states.clone(),
                ..Forms::default()
            };
        }
    }

    /// The form of numeric term `e`, whose operands come before it in
    /// topological order (so theirs are known).
    fn form(&mut self, problem: &Problem, n: usize, e: ExprId) -> Option<()> {
        if let Some(known) = self.numeric.get(&e) {
            return known.as_ref().map(|_| ());
        }
        let form = affine_of(problem, n, e, &self.numeric);
        let found = form.is_some();
        self.numeric.insert(e, form);
        found.then_some(())
    }

    /// a − b for the comparison `e` = a ⋈ b.
    fn difference(&mut self, e: ExprId, a: ExprId, b: ExprId) -> Option<Affine> {
        if let Some(known) = self.differences.get(&e) {
            return known.clone();
        }
        let (fa, fb) = (
            self.numeric.get(&a)?.as_ref()?,
            self.numeric.get(&b)?.as_ref()?,
        );
        let h = fa.plus(fb, &-Q::one());
        self.differences.insert(e, h.clone());
        h
    }
}

fn is_comparison(op: Op2) -> bool {
    matches!(
        op,
        Op2::Lt | Op2::Le | Op2::Gt | Op2::Ge | Op2::Eq | Op2::Ne
    )
}

/// The affine form of a numeric node whose operands have theirs.
fn affine_of(
    problem: &Problem,
    n: usize,
    e: ExprId,
    known: &HashMap<ExprId, Option<Affine>>,
) -> Option<Affine> {
    let pool = problem.pool;
    let get = |t: &ExprId| known.get(t).and_then(Option::as_ref);
    match pool.node(e) {
        Node::Num(v) => Some(Affine::constant(n, literal(v.0)?)),
        Node::Var(v) => match problem.states.iter().position(|s| s == v) {
            Some(i) => {
                let mut a = Affine::constant(n, Q::zero());
                a.coef[i] = Q::one();
                Some(a)
            }
            None => match pool.vars().get(v.index())?.kind {
                VarKind::Param(p) => Some(Affine::constant(n, literal(p)?)),
                _ => None,
            },
        },
        Node::Unary(Op1::Neg, a) => get(a)?.scale(&-Q::one()),
        Node::Binary(Op2::Add, a, b) => get(a)?.plus(get(b)?, &Q::one()),
        Node::Binary(Op2::Sub, a, b) => get(a)?.plus(get(b)?, &-Q::one()),
        Node::Binary(Op2::Mul, a, b) => {
            let (a, b) = (get(a)?, get(b)?);
            match (a.is_constant(), b.is_constant()) {
                (true, _) => b.scale(&a.constant),
                (_, true) => a.scale(&b.constant),
                _ => None,
            }
        }
        Node::Binary(Op2::Div, a, b) => {
            let b = get(b)?;
            if !b.is_constant() || b.constant.is_zero() {
                return None;
            }
            get(a)?.scale(&div(&Q::one(), &b.constant)?)
        }
        _ => None,
    }
}

/// Solves the formula's top-level equalities; `None` when more than a
/// line is left (two or more free directions).
fn carrier(problem: &Problem, skeleton: &Skeleton) -> Option<Carrier> {
    let n = problem.states.len();
    let mut rows: Vec<Vec<Q>> = top_level_equalities(skeleton)
        .into_iter()
        .map(|h| {
            let mut row = h.coef.clone();
            row.push(-h.constant);
            row
        })
        .collect();
    let pivots = eliminate(&mut rows, n)?;
    if rows
        .iter()
        .any(|r| r[..n].iter().all(Zero::is_zero) && !r[n].is_zero())
    {
        return Some(Carrier::Empty);
    }
    let free: Vec<usize> = (0..n)
        .filter(|c| !pivots.iter().any(|(_, pc)| pc == c))
        .collect();
    if free.len() > 1 {
        return None;
    }
    // In reduced form each pivot variable is its row's right-hand side
    // minus the free variable's multiple: x0 at free = 0, d per unit of it.
    let mut x0 = vec![Q::zero(); n];
    let mut d = vec![Q::zero(); n];
    if let Some(&f) = free.first() {
        d[f] = Q::one();
    }
    for &(r, c) in &pivots {
        x0[c] = rows[r][n];
        if let Some(&f) = free.first() {
            d[c] = -rows[r][f];
        }
    }
    Some(Carrier::Line { x0, d })
}

/// The affine h of every `h = 0` conjunct at the top of the formula.
fn top_level_equalities(skeleton: &Skeleton) -> Vec<&Affine> {
    let mut stack = vec![skeleton.roots[0]];
    let mut found = Vec::new();
    while let Some(g) = stack.pop() {
        match &skeleton.gates[g] {
            Gate::And(ts) => stack.extend(ts.iter().copied()),
            Gate::Atom(a) if skeleton.atoms[*a].op == Op2::Eq => found.push(&skeleton.atoms[*a].h),
            _ => {}
        }
    }
    found
}

/// Reduced row echelon form in place (every pivot 1, its column zero in
/// the other rows); the (row, column) of each pivot.
fn eliminate(rows: &mut [Vec<Q>], n: usize) -> Option<Vec<(usize, usize)>> {
    let mut pivots = Vec::new();
    let mut r = 0;
    for c in 0..n {
        let Some(p) = (r..rows.len()).find(|&i| !rows[i][c].is_zero()) else {
            continue;
        };
        rows.swap(r, p);
        let lead = rows[r][c];
        for v in &mut rows[r] {
            *v = div(v, &lead)?;
        }
        let pivot_row = rows[r].clone();
        for (i, row) in rows.iter_mut().enumerate() {
            if i != r && !row[c].is_zero() {
                let k = row[c];
                for (v, p) in row.iter_mut().zip(&pivot_row) {
                    *v = sub(v, &mul(&k, p)?)?;
                }
            }
        }
        pivots.push((r, c));
        r += 1;
    }
    Some(pivots)
}

/// The box lo ≤ x_i ≤ hi along the line, as atoms.
fn box_atoms(problem: &Problem, x0: &[Q], d: &[Q]) -> Option<Vec<LineAtom>> {
    let mut atoms = Vec::new();
    for (i, dom) in problem.domain.iter().enumerate() {
        let Some((lo, hi)) = dom else { continue };
        let (lo, hi) = (literal(*lo)?, literal(*hi)?);
        atoms.push((Op2::Ge, d[i], sub(&x0[i], &lo)?));
        atoms.push((Op2::Le, d[i], sub(&x0[i], &hi)?));
    }
    Some(atoms)
}

// Sample k ∈ 0..=2m (m roots): even k are the open intervals (0: below
// the first root, 2m: above the last), odd k = 2j + 1 is root j.

/// The parameter of sample k: a root, or a simple point of an interval.
fn sample_value(roots: &[Q], k: usize) -> Option<Q> {
    let m = roots.len();
    if m == 0 {
        return Some(Q::zero());
    }
    if k % 2 == 1 {
        return Some(roots[k / 2]);
    }
    let j = k / 2;
    if j == 0 {
        return Some(sub(&roots[0], &Q::one())?.floor());
    }
    if j == m {
        return Some(add(&roots[m - 1], &Q::one())?.ceil());
    }
    simple_between(&roots[j - 1], &roots[j])
}

/// A point strictly between a < b with a small denominator: an integer if
/// one fits, else the midpoint.
fn simple_between(a: &Q, b: &Q) -> Option<Q> {
    let above = add(&a.floor(), &Q::one())?;
    if above < *b {
        return Some(above);
    }
    // a/2 + b/2 cannot overflow where a + b could.
    let half = Q::new(1, 2);
    add(&mul(a, &half)?, &mul(b, &half)?)
}

/// Per atom: its slope's sign and its root's position among the samples.
struct AtomSigns {
    kind: Vec<SignKind>,
}

enum SignKind {
    Constant(i8),
    /// Slope sign, position of the root among the samples (2·rank + 1).
    Crossing(i8, usize),
}

fn sign(v: &Q) -> i8 {
    if v.is_positive() {
        1
    } else if v.is_negative() {
        -1
    } else {
        0
    }
}

/// The order of two rationals, from their f64 quotients where those are
/// far enough apart to tell (each is within 3 ulps of the true value, so a
/// relative gap past 1e-12 cannot be rounding), exactly otherwise: the
/// same order as `Ord`, without its 128-bit divisions on most pairs.
fn exact_order(x: &Q, y: &Q) -> std::cmp::Ordering {
    let approx = |q: &Q| *q.numer() as f64 / *q.denom() as f64;
    let (fx, fy) = (approx(x), approx(y));
    if (fx - fy).abs() > 1e-12 * (fx.abs() + fy.abs()) {
        return fx.total_cmp(&fy);
    }
    x.cmp(y)
}

impl AtomSigns {
    /// The distinct roots t = −v/s of the non-constant atoms, ascending,
    /// and each atom's sign pattern over the samples.
    fn new(atoms: &[LineAtom]) -> Option<(Vec<Q>, AtomSigns)> {
        let mut roots: Vec<(Q, usize)> = Vec::new();
        let mut kind: Vec<SignKind> = Vec::with_capacity(atoms.len());
        for (a, (_, s, v)) in atoms.iter().enumerate() {
            if s.is_zero() {
                kind.push(SignKind::Constant(sign(v)));
            } else {
                roots.push((-div(v, s)?, a));
                kind.push(SignKind::Crossing(sign(s), 0));
            }
        }
        roots.sort_by(|(x, a), (y, b)| exact_order(x, y).then(a.cmp(b)));
        let mut distinct: Vec<Q> = Vec::new();
        for (root, a) in roots {
            let same = distinct
                .last()
                .is_some_and(|d| exact_order(d, &root).is_eq());
            if !same {
                distinct.push(root);
            }
            if let SignKind::Crossing(_, at) = &mut kind[a] {
                *at = 2 * (distinct.len() - 1) + 1;
            }
        }
        Some((distinct, AtomSigns { kind }))
    }

    /// The skeleton atoms (those below `first_box`) of each root, by rank.
    fn by_root(&self, roots: usize, first_box: usize) -> Vec<Vec<usize>> {
        let mut by_root = vec![Vec::new(); roots];
        for (a, kind) in self.kind[..first_box].iter().enumerate() {
            if let SignKind::Crossing(_, at) = kind {
                by_root[(at - 1) / 2].push(a);
            }
        }
        by_root
    }

    /// The sign of atom a's h at sample k.
    fn sign(&self, a: usize, k: usize) -> i8 {
        match self.kind[a] {
            SignKind::Constant(s) => s,
            SignKind::Crossing(slope, at) => match k.cmp(&at) {
                std::cmp::Ordering::Less => -slope,
                std::cmp::Ordering::Equal => 0,
                std::cmp::Ordering::Greater => slope,
            },
        }
    }

    fn holds(&self, a: usize, k: usize, op: Op2) -> bool {
        let s = self.sign(a, k);
        match op {
            Op2::Lt => s < 0,
            Op2::Le => s <= 0,
            Op2::Gt => s > 0,
            Op2::Ge => s >= 0,
            Op2::Eq => s == 0,
            _ => s != 0,
        }
    }
}

/// The skeleton's truth at the current sample, kept up to date as the
/// sweep passes roots: only the atoms of the root passed change, and a gate
/// is revisited only when one of its inputs flips (∧ and ∨ count their
/// true inputs), so a sweep costs about one evaluation, not one per sample.
struct Evaluation<'a> {
    skeleton: &'a Skeleton,
    /// Per gate: the gates it is an input of (once per occurrence).
    parents: Vec<Vec<usize>>,
    truth: Vec<bool>,
    /// Per ∧/∨ gate: how many of its inputs are true.
    true_inputs: Vec<usize>,
    /// Per atom: its gate.
    gate_of_atom: Vec<usize>,
    pending: Vec<usize>,
}

impl<'a> Evaluation<'a> {
    /// The truth at sample 0.
    fn new(skeleton: &'a Skeleton, signs: &AtomSigns, atoms: &[LineAtom]) -> Evaluation<'a> {
        let n = skeleton.gates.len();
        let mut parents = vec![Vec::new(); n];
        let mut gate_of_atom = vec![0; skeleton.atoms.len()];
        let mut truth = vec![false; n];
        let mut true_inputs = vec![0; n];
        for (i, g) in skeleton.gates.iter().enumerate() {
            let inputs: &[usize] = match g {
                Gate::Not(t) => std::slice::from_ref(t),
                Gate::And(ts) | Gate::Or(ts) => ts,
                Gate::Atom(a) => {
                    gate_of_atom[*a] = i;
                    &[]
                }
                Gate::Const(_) => &[],
            };
            for &t in inputs {
                parents[t].push(i);
            }
            true_inputs[i] = inputs.iter().filter(|&&t| truth[t]).count();
            truth[i] = match g {
                Gate::Const(b) => *b,
                Gate::Atom(a) => signs.holds(*a, 0, atoms[*a].0),
                _ => Self::value(g, &truth, true_inputs[i]),
            };
        }
        Evaluation {
            skeleton,
            parents,
            truth,
            true_inputs,
            gate_of_atom,
            pending: Vec::new(),
        }
    }

    /// A gate's value from its inputs.
    fn value(g: &Gate, truth: &[bool], true_inputs: usize) -> bool {
        match g {
            Gate::Not(t) => !truth[*t],
            Gate::And(ts) => true_inputs == ts.len(),
            Gate::Or(_) => true_inputs > 0,
            Gate::Const(b) => *b,
            Gate::Atom(_) => unreachable!("atoms are set, not computed"),
        }
    }

    fn set_atom(&mut self, a: usize, value: bool) {
        let g = self.gate_of_atom[a];
        if self.truth[g] != value {
            self.flip(g);
        }
        while let Some(g) = self.pending.pop() {
            let gate = &self.skeleton.gates[g];
            if Self::value(gate, &self.truth, self.true_inputs[g]) != self.truth[g] {
                self.flip(g);
            }
        }
    }

    /// Flips gate g and tells its parents.
    fn flip(&mut self, g: usize) {
        self.truth[g] = !self.truth[g];
        for &p in &self.parents[g] {
            if self.truth[g] {
                self.true_inputs[p] += 1;
            } else {
                self.true_inputs[p] -= 1;
            }
            self.pending.push(p);
        }
    }

    fn roots_hold(&self) -> bool {
        self.skeleton.roots.iter().all(|&r| self.truth[r])
    }
}

#[cfg(test)]
mod tests {
    use super::{exact_order, Q};

    /// The f64 shortcut orders exactly as `Ord` does, on pairs far apart,
    /// one ulp-scale step apart, equal in different spellings and huge.
    #[test]
    fn the_shortcut_order_is_the_exact_order() {
        let big = 1i128 << 99;
        let pairs = [
            (Q::new(1, 3), Q::new(2, 3)),
            (Q::new(big, big - 1), Q::new(big + 1, big)),
            (Q::new(big - 1, big), Q::new(big - 2, big - 1)),
            (Q::new(-7, 10), Q::new(-7, 10)),
            (Q::new(2, 4), Q::new(1, 2)),
            (Q::new(0, 1), Q::new(-1, big)),
            (Q::new(1, big), Q::new(1, big - 1)),
            (Q::new(-big, 3), Q::new(big, 3)),
        ];
        for (x, y) in pairs {
            assert_eq!(exact_order(&x, &y), x.cmp(&y), "{x} vs {y}");
            assert_eq!(exact_order(&y, &x), y.cmp(&x), "{y} vs {x}");
        }
    }
}
