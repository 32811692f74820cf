//! Certifying a witness over the reals. A solver model, read back as f64,
//! proves nothing by itself (the lifting over-approximates, and rounding to
//! f64 can break equalities and boundary cases). A state is returned as a
//! witness only when outward-rounded interval evaluation shows that a real
//! state satisfying the formula, box and constraint exists:
//!
//! - no equality in the formula's top-level conjunction: the formula is
//!   *certainly true* on the point (three-valued interval evaluation);
//! - k ≥ 1 top-level equalities g_1 = … = g_k = 0: a small box B around the
//!   point on which the rest of the formula is certainly true, each g_e is
//!   continuous and defined, and Miranda's theorem applies — for an
//!   injective assignment of the equalities to coordinates c_e, g_e has
//!   strictly opposite signs on B's two faces x_{c_e} = lo and = hi. Then
//!   some real state in B satisfies every equality and the rest (for k = 1
//!   this is the intermediate value theorem).
//!
//! Invariant: `certify` never returns a state unless the formula is
//! satisfiable over the reals in the box ∩ constraint.

use super::interval::{enclose, literal, Iv};
use super::Problem;
use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3, Type, VarId, VarKind};
use rustc_hash::FxHashMap as HashMap;

/// How a certified witness was obtained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Certificate {
    /// The formula is certainly true at the state itself.
    Point,
    /// A real solution lies within this distance (per coordinate, relative
    /// to max(1, |x|)) of the state (Miranda / intermediate values).
    Box(f64),
    /// The solver's model, exact rationals, satisfies the formula (exact
    /// arithmetic, `exact.rs`); the state is its nearest f64.
    Exact,
}

/// Three-valued truth over a box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Tri {
    True,
    False,
    Unknown,
}

impl Tri {
    fn of(b: bool) -> Tri {
        if b {
            Tri::True
        } else {
            Tri::False
        }
    }
    fn not(self) -> Tri {
        match self {
            Tri::True => Tri::False,
            Tri::False => Tri::True,
            Tri::Unknown => Tri::Unknown,
        }
    }
}

/// The value of a numeric term over a box: `None` when it may be undefined
/// somewhere in the box.
type Value = Option<Iv>;

/// Outward-rounded evaluation of terms over a box of states.
pub(crate) struct BoxEval<'a> {
    pool: &'a ExprPool,
    states: &'a [VarId],
    /// Per state: an exact point (sin, cos) of the circle for an angle the
    /// solver represents by that point (then sin/cos of the state are exact).
    circle: Vec<Option<(f64, f64)>>,
    num: HashMap<ExprId, Value>,
    truth: HashMap<ExprId, Tri>,
}

impl<'a> BoxEval<'a> {
    /// Evaluates every term reachable from `roots` on `bx` (one interval per state).
    pub(crate) fn new(
        pool: &'a ExprPool,
        states: &'a [VarId],
        bx: &[Iv],
        roots: &[ExprId],
    ) -> Self {
        Self::with_circle(pool, states, bx, roots, vec![])
    }

    /// Like `new`, with exact circle points for some angle states.
    pub(crate) fn with_circle(
        pool: &'a ExprPool,
        states: &'a [VarId],
        bx: &[Iv],
        roots: &[ExprId],
        circle: Vec<Option<(f64, f64)>>,
    ) -> Self {
        let mut ev = BoxEval {
            pool,
            states,
            circle,
            num: HashMap::default(),
            truth: HashMap::default(),
        };
        for e in pool.topological(roots) {
            match pool.ty(e) {
                Type::Number => {
                    let v = ev.numeric(e, bx);
                    ev.num.insert(e, v);
                }
                Type::Boolean => {
                    let t = ev.boolean(e);
                    ev.truth.insert(e, t);
                }
            }
        }
        ev
    }

    fn value(&self, e: ExprId) -> Value {
        self.num.get(&e).copied().flatten()
    }

    fn tri(&self, e: ExprId) -> Tri {
        self.truth.get(&e).copied().unwrap_or(Tri::Unknown)
    }

    /// True if `e` holds at every state of the box.
    pub(crate) fn certainly(&self, e: ExprId) -> bool {
        self.tri(e) == Tri::True
    }

    /// The enclosure of numeric term `e`, if defined on the whole box.
    pub(crate) fn enclosure(&self, e: ExprId) -> Option<Iv> {
        self.value(e)
    }

    fn numeric(&self, e: ExprId, bx: &[Iv]) -> Value {
        let pool = self.pool;
        // Definedness first: every operand defined, and the partial
        // operations inside their real domain on the whole box.
        for c in pool.children(e) {
            if pool.ty(c) == Type::Number && self.value(c).is_none() {
                // An `if` needs only the branch it may take.
                if !matches!(pool.node(e), Node::Ternary(Op3::If, ..)) {
                    return None;
                }
            }
        }
        let of = |c: ExprId| self.value(c).unwrap_or(Iv::FULL);
        if let Node::Unary(op @ (Op1::Sin | Op1::Cos), a) = pool.node(e) {
            if let Node::Var(v) = pool.node(*a) {
                let i = self.states.iter().position(|s| s == v);
                if let Some(Some((sn, cs))) = i.and_then(|i| self.circle.get(i)) {
                    return Some(Iv::point(if *op == Op1::Sin { *sn } else { *cs }));
                }
            }
        }
        match pool.node(e) {
            Node::Var(v) => {
                return match pool.var(*v).kind {
                    VarKind::Param(p) => Some(literal(p)),
                    _ => self.states.iter().position(|s| s == v).map(|i| bx[i]),
                }
            }
            Node::Unary(Op1::Sqrt, a) if of(*a).lo < 0.0 => return None,
            Node::Unary(Op1::Log, a) if of(*a).lo <= 0.0 => return None,
            Node::Unary(Op1::Tan, a) => return super::interval::tan(of(*a)),
            Node::Binary(Op2::Div, _, b) if of(*b).lo <= 0.0 && of(*b).hi >= 0.0 => return None,
            Node::Binary(Op2::Pow, a, b) => {
                let n = super::interval::small_int_exponent(pool, *b);
                match n {
                    Some(n) if n >= 0 => {}
                    _ => return None,
                }
                let _ = a;
            }
            Node::Binary(Op2::Atan2, ..) => {}
            Node::Ternary(Op3::If, c, a, b) => {
                return match self.tri(*c) {
                    Tri::True => self.value(*a),
                    Tri::False => self.value(*b),
                    Tri::Unknown => Some(self.value(*a)?.hull(self.value(*b)?)),
                }
            }
            _ => {}
        }
        let iv = enclose(pool, e, &of, &|v| match pool.var(v).kind {
            VarKind::Param(p) => literal(p),
            _ => self
                .states
                .iter()
                .position(|s| *s == v)
                .map_or(Iv::FULL, |i| bx[i]),
        });
        (iv.lo <= iv.hi && !iv.lo.is_nan()).then_some(iv)
    }

    fn boolean(&self, e: ExprId) -> Tri {
        let pool = self.pool;
        match pool.node(e) {
            Node::Bool(b) => Tri::of(*b),
            Node::And(ts) => ts
                .iter()
                .fold(Tri::True, |acc, &t| match (acc, self.tri(t)) {
                    (Tri::False, _) | (_, Tri::False) => Tri::False,
                    (Tri::True, Tri::True) => Tri::True,
                    _ => Tri::Unknown,
                }),
            Node::Or(ts) => ts
                .iter()
                .fold(Tri::False, |acc, &t| match (acc, self.tri(t)) {
                    (Tri::True, _) | (_, Tri::True) => Tri::True,
                    (Tri::False, Tri::False) => Tri::False,
                    _ => Tri::Unknown,
                }),
            Node::Unary(Op1::Not, a) => self.tri(*a).not(),
            Node::Ternary(Op3::If, c, a, b) => match self.tri(*c) {
                Tri::True => self.tri(*a),
                Tri::False => self.tri(*b),
                Tri::Unknown if self.tri(*a) == self.tri(*b) => self.tri(*a),
                Tri::Unknown => Tri::Unknown,
            },
            Node::Binary(op, a, b) if op.is_comparison() => {
                let (Some(x), Some(y)) = (self.value(*a), self.value(*b)) else {
                    // Undefined somewhere: the comparison's truth is unknown
                    // (false where undefined, `!=` true there).
                    return Tri::Unknown;
                };
                compare(*op, x, y)
            }
            _ => Tri::Unknown,
        }
    }
}

/// The truth of `x op y` for every pair of values in the intervals.
fn compare(op: Op2, x: Iv, y: Iv) -> Tri {
    let lt = x.hi < y.lo;
    let gt = x.lo > y.hi;
    let le = x.hi <= y.lo;
    let ge = x.lo >= y.hi;
    let same_point = x.lo == x.hi && y.lo == y.hi && x.lo == y.lo;
    let apart = lt || gt;
    match op {
        Op2::Lt => tri2(lt, ge),
        Op2::Le => tri2(le, gt),
        Op2::Gt => tri2(gt, le),
        Op2::Ge => tri2(ge, lt),
        Op2::Eq => tri2(same_point, apart),
        Op2::Ne => tri2(apart, same_point),
        _ => Tri::Unknown,
    }
}

fn tri2(certainly: bool, certainly_not: bool) -> Tri {
    if certainly {
        Tri::True
    } else if certainly_not {
        Tri::False
    } else {
        Tri::Unknown
    }
}

/// The top-level conjuncts of `e`.
fn conjuncts(pool: &ExprPool, e: ExprId) -> Vec<ExprId> {
    match pool.node(e) {
        Node::And(ts) => ts.iter().flat_map(|&t| conjuncts(pool, t)).collect(),
        _ => vec![e],
    }
}

/// Certifies that a real state satisfying `formula` (and the problem's box
/// and constraint) exists at or near `x`; returns the state and how.
pub(crate) fn certify(
    problem: &Problem,
    formula: ExprId,
    x: &[f64],
    circle: &[Option<(f64, f64)>],
) -> Result<(Vec<f64>, Certificate), String> {
    let pool = problem.pool;
    if x.iter().any(|v| !v.is_finite()) {
        return Err("a coordinate is not finite".into());
    }
    let mut parts = conjuncts(pool, formula);
    if let Some(c) = problem.constraint {
        parts.extend(conjuncts(pool, c));
    }
    let (equalities, rest): (Vec<ExprId>, Vec<ExprId>) = parts
        .into_iter()
        .partition(|&t| matches!(pool.node(t), Node::Binary(Op2::Eq, ..)));
    let rest = {
        // A fresh conjunction is not a term of the (shared, immutable) pool,
        // so the rest is checked part by part.
        rest
    };
    if circle.iter().any(Option::is_some) && in_domain_or_wrapped(problem, x) {
        // The solver's own circle point, exactly: sin/cos of those angles
        // are the rationals (s, c) of the model.
        let all: Vec<ExprId> = equalities.iter().chain(&rest).copied().collect();
        let bx: Vec<Iv> = x.iter().map(|&v| Iv::point(v)).collect();
        let ev = BoxEval::with_circle(pool, &problem.states, &bx, &all, circle.to_vec());
        if all.iter().all(|&t| ev.certainly(t)) {
            return Ok((x.to_vec(), Certificate::Point));
        }
    }
    if let Some(state) = point_certificate(problem, &equalities, &rest, x) {
        return Ok((state, Certificate::Point));
    }
    if equalities.is_empty() || equalities.len() > problem.states.len() || equalities.len() > 3 {
        return Err(format!(
            "the condition does not hold strictly at {} when evaluated with outward rounding (a violation within rounding is not a refutation)",
            show(problem, x)
        ));
    }
    let gs: Vec<(ExprId, ExprId)> = equalities
        .iter()
        .filter_map(|&t| match pool.node(t) {
            Node::Binary(Op2::Eq, a, b) => Some((*a, *b)),
            _ => None,
        })
        .collect();
    if gs
        .iter()
        .any(|&(a, b)| discontinuous(pool, a) || discontinuous(pool, b))
    {
        return Err("an equality of the witness involves a discontinuous term".into());
    }
    for delta in [1e-12, 1e-10, 1e-8, 1e-6, 1e-4] {
        if let Some(w) = miranda(problem, &gs, &rest, x, delta) {
            return Ok((w, Certificate::Box(delta)));
        }
    }
    Err(format!(
        "no real solution could be certified near {} (the surface conditions hold there only within rounding)",
        show(problem, x)
    ))
}

/// The state (or a nudge of it) at which every part is certainly true.
fn point_certificate(
    problem: &Problem,
    equalities: &[ExprId],
    rest: &[ExprId],
    x: &[f64],
) -> Option<Vec<f64>> {
    let all: Vec<ExprId> = equalities.iter().chain(rest).copied().collect();
    let try_at = |y: &[f64]| {
        if !in_domain(problem, y) {
            return false;
        }
        let bx: Vec<Iv> = y.iter().map(|&v| Iv::point(v)).collect();
        let ev = BoxEval::new(problem.pool, &problem.states, &bx, &all);
        all.iter().all(|&t| ev.certainly(t))
    };
    if try_at(x) {
        return Some(x.to_vec());
    }
    for i in 0..x.len() {
        for v in nudges(x[i]) {
            let mut y = x.to_vec();
            y[i] = v;
            if try_at(&y) {
                return Some(y);
            }
        }
    }
    None
}

/// In the box, where angles count as inside when they sit at their box's
/// ends up to rounding (they live on the circle).
fn in_domain_or_wrapped(problem: &Problem, y: &[f64]) -> bool {
    y.iter()
        .zip(&problem.domain)
        .enumerate()
        .all(|(i, (v, dom))| {
            v.is_finite()
                && (problem.periodic.get(i) == Some(&true)
                    || dom.is_none_or(|(lo, hi)| literal(lo).hi <= *v && *v <= literal(hi).lo))
        })
}

fn in_domain(problem: &Problem, y: &[f64]) -> bool {
    y.iter().zip(&problem.domain).all(|(v, dom)| {
        v.is_finite()
            && dom.is_none_or(|(lo, hi)| {
                // Box bounds are decimals: certainly inside only within the
                // f64 neighbours' enclosure.
                literal(lo).hi <= *v && *v <= literal(hi).lo
            })
    })
}

fn nudges(v: f64) -> [f64; 8] {
    use super::num::{next_down, next_up};
    let scale = v.abs().max(f64::MIN_POSITIVE);
    [
        next_up(v),
        next_down(v),
        next_up(next_up(v)),
        next_down(next_down(v)),
        v + scale * 1e-12,
        v - scale * 1e-12,
        v + scale * 1e-9,
        v - scale * 1e-9,
    ]
}

/// Miranda's theorem on a box of half-width `delta` (relative) around `x`
/// in the coordinates assigned to the equalities.
fn miranda(
    problem: &Problem,
    gs: &[(ExprId, ExprId)],
    rest: &[ExprId],
    x: &[f64],
    delta: f64,
) -> Option<Vec<f64>> {
    let n = x.len();
    let k = gs.len();
    for coords in injections(k, n) {
        let mut bx: Vec<Iv> = x.iter().map(|&v| Iv::point(v)).collect();
        for &c in &coords {
            let w = delta * x[c].abs().max(1.0);
            let (mut lo, mut hi) = (x[c] - w, x[c] + w);
            if let Some((dlo, dhi)) = problem.domain[c] {
                lo = lo.max(literal(dlo).hi);
                hi = hi.min(literal(dhi).lo);
            }
            if !(lo < hi) {
                continue;
            }
            bx[c] = Iv { lo, hi };
        }
        if !box_in_domain(problem, &bx) {
            continue;
        }
        let ev = BoxEval::new(problem.pool, &problem.states, &bx, rest);
        if !rest.iter().all(|&t| ev.certainly(t)) {
            continue;
        }
        let faces_ok = gs.iter().zip(&coords).all(|(&(a, b), &c)| {
            let side = |at: f64| {
                let mut face = bx.clone();
                face[c] = Iv::point(at);
                let roots = [a, b];
                let ev = BoxEval::new(problem.pool, &problem.states, &face, &roots);
                let (va, vb) = (ev.enclosure(a)?, ev.enclosure(b)?);
                let d = va.add(vb.neg());
                if d.lo > 0.0 {
                    Some(1)
                } else if d.hi < 0.0 {
                    Some(-1)
                } else {
                    None
                }
            };
            // The whole box must keep g defined (continuity on B).
            let ev = BoxEval::new(problem.pool, &problem.states, &bx, &[a, b]);
            if ev.enclosure(a).is_none() || ev.enclosure(b).is_none() {
                return false;
            }
            matches!((side(bx[c].lo), side(bx[c].hi)), (Some(s), Some(t)) if s != t)
        });
        if faces_ok {
            return Some(x.to_vec());
        }
    }
    None
}

fn box_in_domain(problem: &Problem, bx: &[Iv]) -> bool {
    bx.iter().zip(&problem.domain).all(|(iv, dom)| {
        iv.lo.is_finite()
            && iv.hi.is_finite()
            && dom.is_none_or(|(lo, hi)| literal(lo).hi <= iv.lo && iv.hi <= literal(hi).lo)
    })
}

/// Every injective map from k equalities to n coordinates (k ≤ 3).
fn injections(k: usize, n: usize) -> Vec<Vec<usize>> {
    let mut out = vec![vec![]];
    for _ in 0..k {
        out = out
            .into_iter()
            .flat_map(|p: Vec<usize>| {
                (0..n)
                    .filter(|c| !p.contains(c))
                    .map(|c| {
                        let mut q = p.clone();
                        q.push(c);
                        q
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
    }
    out
}

/// True if a numeric term can jump (sgn, numeric if).
fn discontinuous(pool: &ExprPool, e: ExprId) -> bool {
    pool.topological(&[e])
        .into_iter()
        .any(|t| match pool.node(t) {
            Node::Unary(Op1::Sgn, _) => true,
            Node::Ternary(Op3::If, ..) => pool.ty(t) == Type::Number,
            _ => false,
        })
}

fn show(problem: &Problem, x: &[f64]) -> String {
    let parts: Vec<String> = problem
        .states
        .iter()
        .zip(x)
        .take(8)
        .map(|(v, &value)| {
            format!(
                "{} = {}",
                problem.pool.var(*v).name,
                crate::expr::decimal::shortest(value)
            )
        })
        .collect();
    format!("({})", parts.join(", "))
}

/// True if, on the box of relative half-width `delta` around `centre`
/// (inside the domain box), every formula and the problem's constraint are
/// certainly true, and the numeric term `straddle` takes both strict signs
/// at two states of the box. Used to certify that a trajectory really
/// crosses a surface there (see `dynamics::abstraction`).
pub(crate) fn certain_on_box(
    problem: &Problem,
    centre: &[f64],
    delta: f64,
    formulas: &[ExprId],
    straddle: ExprId,
) -> bool {
    if centre.iter().any(|v| !v.is_finite()) {
        return false;
    }
    let bx: Vec<Iv> = centre
        .iter()
        .map(|&v| {
            let w = delta * v.abs().max(1.0);
            Iv {
                lo: v - w,
                hi: v + w,
            }
        })
        .collect();
    if !box_in_domain(problem, &bx) {
        return false;
    }
    let mut roots: Vec<ExprId> = formulas.to_vec();
    roots.extend(problem.constraint);
    let ev = BoxEval::new(problem.pool, &problem.states, &bx, &roots);
    if !roots.iter().all(|&t| ev.certainly(t)) {
        return false;
    }
    let whole = BoxEval::new(problem.pool, &problem.states, &bx, &[straddle]);
    if whole.enclosure(straddle).is_none() || discontinuous(problem.pool, straddle) {
        return false;
    }
    // Opposite strict signs at two corners-or-axis points of the box.
    let mut seen = (false, false);
    let n = centre.len();
    let mut probes: Vec<Vec<f64>> = Vec::new();
    for c in 0..n {
        for side in [-1.0, 1.0] {
            let mut p = centre.to_vec();
            p[c] = if side < 0.0 { bx[c].lo } else { bx[c].hi };
            probes.push(p);
        }
    }
    for p in probes {
        let pt: Vec<Iv> = p.iter().map(|&v| Iv::point(v)).collect();
        let ev = BoxEval::new(problem.pool, &problem.states, &pt, &[straddle]);
        match ev.enclosure(straddle) {
            Some(iv) if iv.lo > 0.0 => seen.0 = true,
            Some(iv) if iv.hi < 0.0 => seen.1 = true,
            _ => {}
        }
    }
    seen.0 && seen.1
}

/// True if every formula and the constraint certainly hold on the box.
pub(crate) fn certain_over(problem: &Problem, bx: &[(f64, f64)], formulas: &[ExprId]) -> bool {
    let bx: Vec<Iv> = bx.iter().map(|&(lo, hi)| Iv { lo, hi }).collect();
    if bx.len() != problem.states.len()
        || bx.iter().any(|iv| !(iv.lo <= iv.hi))
        || !box_in_domain(problem, &bx)
    {
        return false;
    }
    let mut roots: Vec<ExprId> = formulas.to_vec();
    roots.extend(problem.constraint);
    let ev = BoxEval::new(problem.pool, &problem.states, &bx, &roots);
    roots.iter().all(|&t| ev.certainly(t))
}
