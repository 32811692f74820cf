//! Expressions: a hash-consed DAG of numeric and boolean terms over named
//! variables (state, input, parameter).
//!
//! Invariants:
//! - Structurally equal terms have the same [`ExprId`] (hash-consing), so
//!   region formulas of composite nodes share their children's terms and a
//!   deep tree never re-expands a subformula.
//! - Every term has one [`Type`]; the constructors never build an ill-typed
//!   term because the parser type-checks before it constructs.
//! - Constructors fold only what is exact (boolean absorption, double
//!   negation, arithmetic on two literals), so printing a built term shows
//!   what the user wrote, up to those rewrites. The identities with a
//!   literal 0 or 1 (`ExprPool::identity`: x·0 = 0, x + 0 = x, ...) are
//!   exact over the reals, the SMT semantics; in f64 they differ only for
//!   infinities, NaN and the sign of zero (`0·log(-1)` evaluates to 0).
//! - The pool is append-only: interning takes `&self` and never changes
//!   what an existing id means, so analysis shares one pool (`&Design`)
//!   and nothing copies it; only adding variables takes `&mut self`.
//!
//! Nothing here knows JSON, the tree or z3.

mod compile;
pub(crate) mod decimal;
mod diff;
mod parse;
mod print;
pub(crate) mod scalar;

use rustc_hash::FxHashMap as HashMap;
use std::sync::{Mutex, MutexGuard, OnceLock, PoisonError};

pub use compile::Program;
pub(crate) use compile::{Binding, Operation};
pub use diff::{DerivativeStop, DEADLINE_STRIDE, MAX_DERIVATIVE_TERMS};
pub use parse::{
    parse, parse_strict, parse_typed, parse_value, suggest, ParseError, ParsedValue, Resolve,
    Resolved, MAX_NESTING,
};

/// True if `name` is a function of the expression language.
pub fn is_function(name: &str) -> bool {
    parse::FUNCTIONS.iter().any(|(f, _)| *f == name)
}

/// A term in an [`ExprPool`].
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct ExprId(u32);

impl ExprId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A variable of the pool's symbol table.
#[derive(Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Debug)]
pub struct VarId(pub u32);

impl VarId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// What a variable stands for.
#[derive(Clone, Copy, PartialEq, Debug)]
pub enum VarKind {
    /// A component of the state x ∈ ℝⁿ.
    State,
    /// A component of the control input u ∈ ℝᵐ (only inside controls and dynamics).
    Input,
    /// A named constant with its value.
    Param(f64),
    /// A boolean placeholder for a region (the regions stage uses one per
    /// leaf status, R_i, S_i, F_i); substituted away before evaluation in
    /// the state space or translation to SMT.
    Flag,
}

#[derive(Clone, Debug)]
pub struct VarInfo {
    pub name: String,
    pub kind: VarKind,
}

/// A literal, hashed by its bit pattern (so `0.0` and `-0.0` are distinct).
#[derive(Clone, Copy, Debug)]
pub struct Num(pub f64);

impl PartialEq for Num {
    fn eq(&self, other: &Self) -> bool {
        self.0.to_bits() == other.0.to_bits()
    }
}
impl Eq for Num {}
impl std::hash::Hash for Num {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        self.0.to_bits().hash(state)
    }
}

/// One-argument operators and functions.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub enum Op1 {
    Neg,
    Not,
    Sin,
    Cos,
    Tan,
    Exp,
    Log,
    Sqrt,
    Abs,
    Sgn,
}

/// Two-argument operators and functions.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub enum Op2 {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Min,
    Max,
    Atan2,
    /// sat(x, m) = clamp(x, −m, m).
    Sat,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

impl Op2 {
    /// The comparison that holds exactly where this one fails (over values
    /// where both are defined); other operators are returned unchanged.
    pub fn negated(self) -> Op2 {
        match self {
            Op2::Lt => Op2::Ge,
            Op2::Le => Op2::Gt,
            Op2::Gt => Op2::Le,
            Op2::Ge => Op2::Lt,
            Op2::Eq => Op2::Ne,
            Op2::Ne => Op2::Eq,
            other => other,
        }
    }

    /// The order comparison with its operands swapped (`c < e` is `e > c`).
    pub fn flipped(self) -> Option<Op2> {
        match self {
            Op2::Lt => Some(Op2::Gt),
            Op2::Le => Some(Op2::Ge),
            Op2::Gt => Some(Op2::Lt),
            Op2::Ge => Some(Op2::Le),
            _ => None,
        }
    }

    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            Op2::Lt | Op2::Le | Op2::Gt | Op2::Ge | Op2::Eq | Op2::Ne
        )
    }
}

/// Three-argument forms.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
pub enum Op3 {
    /// clamp(x, lo, hi).
    Clamp,
    /// if(c, a, b).
    If,
}

#[derive(Clone, PartialEq, Eq, Hash, Debug)]
pub enum Node {
    Num(Num),
    Bool(bool),
    Var(VarId),
    Unary(Op1, ExprId),
    Binary(Op2, ExprId, ExprId),
    Ternary(Op3, ExprId, ExprId, ExprId),
    /// Conjunction of at least two terms. (Shared, not boxed: the node is
    /// kept twice, in the term list and as its hash-consing key, and a
    /// junction can have thousands of terms.)
    And(std::sync::Arc<[ExprId]>),
    /// Disjunction of at least two terms.
    Or(std::sync::Arc<[ExprId]>),
}

/// A one-sided bound of a term by a literal (see `ExprPool::bound`).
struct Bound {
    term: ExprId,
    /// `e ≥ c` or `e > c` (else `e ≤ c` or `e < c`).
    lower: bool,
    negated: bool,
    strict: bool,
    value: f64,
}

impl Bound {
    /// This comparison implies `other` (same term and side): literals
    /// compare as the decimals they are read as, since shortest decimals
    /// are ordered like their f64 values.
    fn dominates(&self, other: &Bound) -> bool {
        if self.value == other.value {
            return self.strict || !other.strict;
        }
        (self.value > other.value) == self.lower
    }
}

/// The sort of a term.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum Type {
    Number,
    Boolean,
}

impl std::fmt::Display for Type {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Type::Number => "a number",
            Type::Boolean => "a boolean",
        })
    }
}

/// Junctions with more terms than this are kept whole as a term of an
/// enclosing junction of the same kind instead of being spliced into it.
/// A fallback of K leaves builds its running prefixes as and(prefix, pass):
/// spliced, the i-th prefix stores i terms and the K prefixes K²/2 (40 000
/// leaves ran out of memory); kept whole past this size, they share blocks
/// and store O(K · FLATTEN_LIMIT). Bound subsumption sees only within a
/// block, which only leaves formulas larger, never different.
const FLATTEN_LIMIT: usize = 64;

/// One term and its sort, stored together so `node` and `ty` read one entry.
#[derive(Clone, Debug)]
struct Entry {
    node: Node,
    ty: Type,
}

/// The arena that owns every term and the symbol table.
///
/// Building and analysing are separated by what they may change: the
/// symbol table only grows while the model is built ([`ExprPool::add_var`]
/// takes `&mut self`), while terms are interned through `&self`, since
/// adding a term never changes what an existing [`ExprId`] means (the pool
/// is append-only, like rustc's type interner). So every analysis reads
/// the design through a shared reference and still builds the
/// conjunctions, substitutions and derivatives it asks about.
///
/// The pool is `Sync`: the solver's worker threads read it through one
/// shared reference. Ids are handed out in the order terms are first
/// interned, so a stage whose output must not depend on scheduling builds
/// its terms on one thread (today every parallel stage only reads).
#[derive(Debug)]
pub struct ExprPool {
    /// Append-only with stable addresses, so `node` returns a reference
    /// that stays valid while other terms are interned.
    terms: boxcar::Vec<Entry>,
    /// The hash-consing map. Terms are pushed to `terms` only while this
    /// lock is held, so ids are consecutive and every id is in the map.
    interned: Mutex<HashMap<Node, ExprId>>,
    /// `false`, `true` and `0`, the terms the constructors ask for most,
    /// once interned: their hits then take no lock.
    literals: [OnceLock<ExprId>; 3],
    /// ∂e/∂v already taken (or found too large): a pure function of terms
    /// that never change, and on a large term each one interns as many
    /// nodes again (the Lie derivatives of one surface are asked for at
    /// every exit across it).
    derivatives: Mutex<HashMap<(ExprId, VarId), Result<ExprId, DerivativeStop>>>,
    vars: Vec<VarInfo>,
    /// Unique per pool and per clone (see [`ExprPool::lineage`]).
    lineage: u64,
    /// Terms of all junctions interned so far: their memory, which a wide
    /// junction rewritten once per surface makes quadratic.
    junction_terms: std::sync::atomic::AtomicU64,
}

/// Most junction terms the pool holds before the abstraction stops
/// building moves (`ExprPool::junction_terms`): 2²⁹ term ids, 2 GiB. A
/// flat fallback of K condition children rewrites a K-term junction per
/// surface, about 4K² terms in all: 8 000 children take 2.7·10⁸ (1.7 GB
/// for the whole check), about 11 000 reach the limit.
pub const MAX_JUNCTION_TERMS: u64 = 1 << 29;

/// A fresh lineage number for every pool and clone.
fn next_lineage() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

impl Default for ExprPool {
    fn default() -> Self {
        ExprPool {
            terms: boxcar::Vec::new(),
            interned: Mutex::new(HashMap::default()),
            literals: Default::default(),
            derivatives: Mutex::new(HashMap::default()),
            vars: Vec::new(),
            lineage: next_lineage(),
            junction_terms: Default::default(),
        }
    }
}

impl Clone for ExprPool {
    /// A clone means what the original means today, but each may grow
    /// differently afterwards, so it gets its own lineage.
    fn clone(&self) -> Self {
        // Under the lock, so the copied map names exactly the copied terms.
        let interned = self.interned_map();
        ExprPool {
            terms: self.terms.clone(),
            interned: Mutex::new(interned.clone()),
            literals: self.literals.clone(),
            derivatives: Mutex::new(
                self.derivatives
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .clone(),
            ),
            vars: self.vars.clone(),
            lineage: next_lineage(),
            junction_terms: std::sync::atomic::AtomicU64::new(self.junction_terms()),
        }
    }
}

impl ExprPool {
    pub fn new() -> Self {
        Self::default()
    }

    /// Identifies this pool among all pools of the process: a term id means
    /// the same term for as long as the pool lives, since terms are never
    /// changed or removed (only added, and adding leaves every existing id
    /// as it was), and no other pool or clone shares the number. Caches
    /// keyed by (lineage, term) are therefore sound.
    pub fn lineage(&self) -> u64 {
        self.lineage
    }

    /// Terms of all junctions interned so far (see [`MAX_JUNCTION_TERMS`]).
    pub fn junction_terms(&self) -> u64 {
        self.junction_terms
            .load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Adds a variable to the symbol table. Names are not checked for
    /// uniqueness here; the spec layer owns the namespace.
    pub fn add_var(&mut self, name: &str, kind: VarKind) -> VarId {
        self.vars.push(VarInfo {
            name: name.to_string(),
            kind,
        });
        VarId(self.vars.len() as u32 - 1)
    }

    pub fn vars(&self) -> &[VarInfo] {
        &self.vars
    }

    pub fn var(&self, v: VarId) -> &VarInfo {
        &self.vars[v.index()]
    }

    pub fn node(&self, e: ExprId) -> &Node {
        &self.terms[e.index()].node
    }

    pub fn ty(&self, e: ExprId) -> Type {
        self.terms[e.index()].ty
    }

    /// Number of distinct terms (the DAG size).
    pub fn len(&self) -> usize {
        self.terms.count()
    }

    pub fn is_empty(&self) -> bool {
        self.terms.is_empty()
    }

    /// The hash-consing map, locked. A panic while it was held (only an
    /// allocation failure can cause one) leaves it consistent: a term is
    /// pushed before it is entered, so at worst a term is stored twice.
    fn interned_map(&self) -> MutexGuard<'_, HashMap<Node, ExprId>> {
        self.interned.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn intern(&self, node: Node, ty: Type) -> ExprId {
        let mut interned = self.interned_map();
        if let Some(&id) = interned.get(&node) {
            return id;
        }
        if let Node::And(ts) | Node::Or(ts) = &node {
            self.junction_terms
                .fetch_add(ts.len() as u64, std::sync::atomic::Ordering::Relaxed);
        }
        let index = self.terms.push(Entry {
            node: node.clone(),
            ty,
        });
        let id = ExprId(index as u32);
        interned.insert(node, id);
        id
    }

    pub fn num(&self, v: f64) -> ExprId {
        if v.to_bits() == 0 {
            return *self.literals[2].get_or_init(|| self.intern(Node::Num(Num(v)), Type::Number));
        }
        self.intern(Node::Num(Num(v)), Type::Number)
    }

    pub fn bool(&self, b: bool) -> ExprId {
        *self.literals[b as usize].get_or_init(|| self.intern(Node::Bool(b), Type::Boolean))
    }

    pub fn var_ref(&self, v: VarId) -> ExprId {
        let ty = if self.var(v).kind == VarKind::Flag {
            Type::Boolean
        } else {
            Type::Number
        };
        self.intern(Node::Var(v), ty)
    }

    pub fn as_num(&self, e: ExprId) -> Option<f64> {
        match self.node(e) {
            Node::Num(n) => Some(n.0),
            _ => None,
        }
    }

    pub fn as_bool(&self, e: ExprId) -> Option<bool> {
        match self.node(e) {
            Node::Bool(b) => Some(*b),
            _ => None,
        }
    }

    pub fn unary(&self, op: Op1, a: ExprId) -> ExprId {
        match (op, self.node(a)) {
            (Op1::Not, Node::Bool(b)) => return self.bool(!*b),
            (Op1::Not, Node::Unary(Op1::Not, inner)) => return *inner,
            (Op1::Neg, Node::Num(n)) => return self.num(-n.0),
            (Op1::Neg, Node::Unary(Op1::Neg, inner)) => return *inner,
            _ => {}
        }
        let ty = if op == Op1::Not {
            Type::Boolean
        } else {
            Type::Number
        };
        self.intern(Node::Unary(op, a), ty)
    }

    pub fn binary(&self, op: Op2, a: ExprId, b: ExprId) -> ExprId {
        if let (Some(x), Some(y)) = (self.as_num(a), self.as_num(b)) {
            if let Some(v) = fold_binary(op, x, y) {
                return v.into_expr(self);
            }
        }
        if let Some(e) = self.identity(op, a, b) {
            return e;
        }
        let ty = if op.is_comparison() {
            Type::Boolean
        } else {
            Type::Number
        };
        self.intern(Node::Binary(op, a, b), ty)
    }

    /// Real-arithmetic identities with a literal 0 or 1 (x·0 = 0, x·1 = x,
    /// x + 0 = x, x − 0 = x, x/1 = x, x^1 = x). They keep closed-loop fields
    /// and Lie derivatives small, and make a conserved quantity's derivative
    /// literally 0.
    fn identity(&self, op: Op2, a: ExprId, b: ExprId) -> Option<ExprId> {
        let (x, y) = (self.as_num(a), self.as_num(b));
        match op {
            Op2::Mul if x == Some(0.0) || y == Some(0.0) => Some(self.num(0.0)),
            Op2::Mul if x == Some(1.0) => Some(b),
            Op2::Mul | Op2::Div | Op2::Pow if y == Some(1.0) => Some(a),
            Op2::Add if x == Some(0.0) => Some(b),
            Op2::Add | Op2::Sub if y == Some(0.0) => Some(a),
            _ => None,
        }
    }

    pub fn ternary(&self, op: Op3, a: ExprId, b: ExprId, c: ExprId) -> ExprId {
        if op == Op3::If {
            match self.as_bool(a) {
                Some(true) => return b,
                Some(false) => return c,
                None if b == c => return b,
                None => {}
            }
        }
        let ty = if op == Op3::If {
            self.ty(b)
        } else {
            Type::Number
        };
        self.intern(Node::Ternary(op, a, b, c), ty)
    }

    pub fn not(&self, a: ExprId) -> ExprId {
        self.unary(Op1::Not, a)
    }

    /// Conjunction; flattens nested conjunctions and absorbs `true`/`false`.
    pub fn and(&self, terms: impl IntoIterator<Item = ExprId>) -> ExprId {
        self.junction(terms, true)
    }

    /// Disjunction; flattens nested disjunctions and absorbs `true`/`false`.
    pub fn or(&self, terms: impl IntoIterator<Item = ExprId>) -> ExprId {
        self.junction(terms, false)
    }

    fn junction(&self, terms: impl IntoIterator<Item = ExprId>, is_and: bool) -> ExprId {
        let unit = is_and; // true for and, false for or
        let mut out: Vec<ExprId> = Vec::new();
        for t in terms {
            match self.node(t) {
                Node::Bool(b) if *b == unit => {}
                Node::Bool(_) => return self.bool(!unit),
                Node::And(ts) if is_and && ts.len() <= FLATTEN_LIMIT => {
                    out.extend(ts.iter().copied())
                }
                Node::Or(ts) if !is_and && ts.len() <= FLATTEN_LIMIT => {
                    out.extend(ts.iter().copied())
                }
                _ => out.push(t),
            }
        }
        let mut seen = rustc_hash::FxHashSet::default();
        out.retain(|t| seen.insert(*t));
        if out.len() > 1 {
            self.subsume_bounds(&mut out, is_and);
        }
        match out.len() {
            0 => self.bool(unit),
            1 => out[0],
            _ => {
                let node = if is_and {
                    Node::And(out.into())
                } else {
                    Node::Or(out.into())
                };
                self.intern(node, Type::Boolean)
            }
        }
    }

    /// Keeps, among the terms of a junction that bound the same term by
    /// literals from the same side (`e ≥ 1 ∧ e ≥ 2`), only the one that
    /// decides the junction (`e ≥ 2`; in a disjunction `e ≥ 1`). Exact over
    /// the reals and in f64 (a NaN fails every bound alike); negated
    /// bounds are grouped apart, since `¬(e ≥ c)` holds at a NaN where
    /// `e < c` does not. Without this the i-th leaf of a K-sequence would
    /// carry all i earlier thresholds into every query about it.
    fn subsume_bounds(&self, out: &mut Vec<ExprId>, is_and: bool) {
        let mut first: rustc_hash::FxHashMap<(ExprId, bool, bool), usize> = Default::default();
        let mut keep = vec![true; out.len()];
        for k in 0..out.len() {
            let Some(b) = self.bound(out[k]) else {
                continue;
            };
            let key = (b.term, b.lower, b.negated);
            let Some(&j) = first.get(&key) else {
                first.insert(key, k);
                continue;
            };
            let a = self.bound(out[j]).expect("a bound");
            // The conjunction keeps the tighter bound (of the inner
            // comparisons when negated: ¬A ∧ ¬B = ¬(A ∨ B)).
            let tighter = is_and != b.negated;
            if b.dominates(&a) == tighter {
                out[j] = out[k];
            }
            keep[k] = false;
        }
        let mut k = keep.iter();
        out.retain(|_| *k.next().unwrap_or(&true));
    }

    /// `e ⋈ c` (or `c ⋈ e`, or its negation) with a literal c and ⋈ an
    /// order comparison.
    fn bound(&self, t: ExprId) -> Option<Bound> {
        let (negated, inner) = match self.node(t) {
            Node::Unary(Op1::Not, a) => (true, *a),
            _ => (false, t),
        };
        let Node::Binary(op, a, b) = *self.node(inner) else {
            return None;
        };
        let (term, op, value) = match (self.as_num(a), self.as_num(b)) {
            (None, Some(c)) => (a, op, c),
            (Some(c), None) => (b, op.flipped()?, c),
            _ => return None,
        };
        if !value.is_finite() {
            return None;
        }
        let (lower, strict) = match op {
            Op2::Ge => (true, false),
            Op2::Gt => (true, true),
            Op2::Le => (false, false),
            Op2::Lt => (false, true),
            _ => return None,
        };
        Some(Bound {
            term,
            lower,
            negated,
            strict,
            value,
        })
    }

    /// The children of a term, in order.
    pub fn children(&self, e: ExprId) -> Vec<ExprId> {
        match self.node(e) {
            Node::Num(_) | Node::Bool(_) | Node::Var(_) => vec![],
            Node::Unary(_, a) => vec![*a],
            Node::Binary(_, a, b) => vec![*a, *b],
            Node::Ternary(_, a, b, c) => vec![*a, *b, *c],
            Node::And(ts) | Node::Or(ts) => ts.to_vec(),
        }
    }

    /// The terms reachable from `roots`, children before parents.
    pub fn topological(&self, roots: &[ExprId]) -> Vec<ExprId> {
        // A per-thread stamp array instead of a fresh `vec![false; len]`:
        // the pool can be large while a query's term is small, and zeroing
        // the whole pool per call made many small queries quadratic.
        thread_local! {
            static STAMPS: std::cell::RefCell<(Vec<u32>, u32)> =
                const { std::cell::RefCell::new((Vec::new(), 0)) };
        }
        STAMPS.with(|cell| {
            let mut guard = cell.borrow_mut();
            let (stamps, generation) = &mut *guard;
            if stamps.len() < self.len() {
                stamps.resize(self.len(), 0);
            }
            *generation = generation.wrapping_add(1);
            if *generation == 0 {
                stamps.iter_mut().for_each(|s| *s = 0);
                *generation = 1;
            }
            let mark = *generation;
            let mut order = Vec::new();
            // Explicit stack: terms can be deep (long sums from large trees).
            let mut stack: Vec<(ExprId, bool)> = roots.iter().rev().map(|&r| (r, false)).collect();
            while let Some((e, expanded)) = stack.pop() {
                if expanded {
                    order.push(e);
                    continue;
                }
                if stamps[e.index()] == mark {
                    continue;
                }
                stamps[e.index()] = mark;
                stack.push((e, true));
                let mut push = |c: ExprId| {
                    if stamps[c.index()] != mark {
                        stack.push((c, false));
                    }
                };
                match self.node(e) {
                    Node::Num(_) | Node::Bool(_) | Node::Var(_) => {}
                    Node::Unary(_, a) => push(*a),
                    Node::Binary(_, a, b) => {
                        push(*b);
                        push(*a);
                    }
                    Node::Ternary(_, a, b, c) => {
                        push(*c);
                        push(*b);
                        push(*a);
                    }
                    Node::And(ts) | Node::Or(ts) => ts.iter().rev().for_each(|&t| push(t)),
                }
            }
            order
        })
    }

    /// Rebuilds `e` bottom-up, replacing each variable by `subst(var)` where
    /// it returns a term. Sharing is preserved.
    pub fn substitute(&self, e: ExprId, subst: &dyn Fn(VarId) -> Option<ExprId>) -> ExprId {
        self.substitute_all(&[e], subst)[0]
    }

    /// [`ExprPool::substitute`] for several terms in one pass.
    pub fn substitute_all(
        &self,
        roots: &[ExprId],
        subst: &dyn Fn(VarId) -> Option<ExprId>,
    ) -> Vec<ExprId> {
        let order = self.topological(roots);
        let mut map: HashMap<ExprId, ExprId> = HashMap::default();
        for t in order {
            let m = |x: &ExprId| map[x];
            let new = match *self.node(t) {
                Node::Var(v) => subst(v).unwrap_or(t),
                Node::Num(_) | Node::Bool(_) => t,
                Node::Unary(op, a) => self.unary(op, m(&a)),
                Node::Binary(op, a, b) => self.binary(op, m(&a), m(&b)),
                Node::Ternary(op, a, b, c) => self.ternary(op, m(&a), m(&b), m(&c)),
                Node::And(ref ts) => {
                    let ts: Vec<_> = ts.iter().map(m).collect();
                    self.and(ts)
                }
                Node::Or(ref ts) => {
                    let ts: Vec<_> = ts.iter().map(m).collect();
                    self.or(ts)
                }
            };
            map.insert(t, new);
        }
        roots.iter().map(|r| map[r]).collect()
    }

    /// The variables a term mentions, sorted.
    pub fn free_vars(&self, e: ExprId) -> Vec<VarId> {
        let mut vs: Vec<VarId> = self
            .topological(&[e])
            .into_iter()
            .filter_map(|t| match self.node(t) {
                Node::Var(v) => Some(*v),
                _ => None,
            })
            .collect();
        vs.sort();
        vs.dedup();
        vs
    }

    /// Symbolic partial derivative ∂e/∂v (see `diff.rs` for the rules at
    /// non-smooth points), with no deadline. For terms known to be small
    /// (tests, examples): it panics past [`MAX_DERIVATIVE_TERMS`]; the
    /// analysis uses [`ExprPool::try_derivative`].
    pub fn derivative(&self, e: ExprId, v: VarId) -> ExprId {
        self.try_derivative(e, v, &|| false)
            .unwrap_or_else(|stop| panic!("derivative not taken: {stop}"))
    }

    /// ∂e/∂v, or why it was not taken: the pass needed more than
    /// [`MAX_DERIVATIVE_TERMS`] terms, or `deadline_passed()` returned
    /// true at one of its looks (every [`diff::DEADLINE_STRIDE`] subterms).
    /// Memoised per (e, v), a too-large stop included (it does not depend on
    /// the pool's history); a deadline stop is not, since it says nothing
    /// about the term.
    pub fn try_derivative(
        &self,
        e: ExprId,
        v: VarId,
        deadline_passed: &dyn Fn() -> bool,
    ) -> Result<ExprId, DerivativeStop> {
        let known = |pool: &ExprPool| {
            pool.derivatives
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .get(&(e, v))
                .copied()
        };
        if let Some(d) = known(self) {
            return d;
        }
        // Not under the lock: differentiating interns terms.
        let d = diff::derivative(self, e, v, deadline_passed);
        if d != Err(DerivativeStop::RunDeadline) {
            self.derivatives
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .insert((e, v), d);
        }
        d
    }

    /// Prints `e` in the spec's expression syntax; `parse` reads it back to
    /// the same term.
    pub fn display(&self, e: ExprId) -> String {
        print::to_string(self, e)
    }

    /// For messages: as [`ExprPool::display`], with each subterm that
    /// `name` names (by an identifier) printed as that name, and `x - -4`
    /// as `x + 4` (equal over the reals, not always the same term).
    pub fn display_named<'a>(&self, e: ExprId, name: &dyn Fn(ExprId) -> Option<&'a str>) -> String {
        print::to_string_named(self, e, name)
    }
}

/// The value of folding a literal operation, when it is exact and finite.
enum Folded {
    Num(f64),
    Bool(bool),
}

impl Folded {
    fn into_expr(self, pool: &ExprPool) -> ExprId {
        match self {
            Folded::Num(v) => pool.num(v),
            Folded::Bool(b) => pool.bool(b),
        }
    }
}

fn fold_binary(op: Op2, x: f64, y: f64) -> Option<Folded> {
    // The value is the one meaning of `op` (`scalar`); what is folded is
    // decided here: comparisons always, sums and products only when exact
    // in f64 (integers whose result stays below 2^53). Division, powers and
    // the rest are kept symbolic: folding them in f64 would round, and the
    // SMT layer reads literals as exact rationals.
    let v = scalar::apply_binary(op, x, y);
    match op {
        Op2::Lt | Op2::Le | Op2::Gt | Op2::Ge | Op2::Eq | Op2::Ne => {
            Some(Folded::Bool(scalar::holds(v)))
        }
        Op2::Add | Op2::Sub | Op2::Mul => {
            let exact = x.fract() == 0.0 && y.fract() == 0.0 && v.abs() < 9_007_199_254_740_992.0;
            exact.then_some(Folded::Num(v))
        }
        _ => None,
    }
}
