//! The SMT layer: decides "is there a state in the domain satisfying this
//! formula?" with z3, and is the only module that knows z3.
//!
//! # Verdicts
//! [`check_sat`] answers [`SatOutcome::Unsat`] (a proof: no state in
//! domain ∩ constraint satisfies the formula — from z3, or from an empty
//! box of the interval propagation in `prune.rs`), [`SatOutcome::Sat`] with
//! a witness certified over the reals on the original formula, box and
//! constraint (`certify.rs`), or [`SatOutcome::Unknown`] with a typed reason.
//!
//! # Semantics
//! Formulas are read over the reals, with literals, parameters and box
//! bounds as the shortest decimal that rounds to their f64 (`0.9` is 9/10:
//! what the user wrote). Partial operations (sqrt of
//! a negative, log of a non-positive, division by zero, tan where cos = 0,
//! fractional powers of negatives) are *undefined* there, and a comparison
//! with an undefined operand is false — as IEEE comparisons with NaN are
//! (`a != b` is `not (a == b)`, so it is true). Over such states no claim
//! beyond this convention is made; f64 quirks there (`min(NaN, 1) = 1`,
//! `log(0) = -inf`) are not modelled, and a witness relying on them does
//! not validate.
//!
//! # Lifting (everything before z3 is polynomial)
//! Every rule is a sound over-approximation: each real state satisfying the
//! original formula maps to a model of the lifted one, so Unsat proves. A
//! Sat model is mapped back and certified (outward-rounded intervals at the
//! point or on a Miranda box); if that fails the enclosures are refined (at
//! most twice) and the query retried, and if no witness can be certified the
//! answer is `Unknown::NotCertified`.
//! - sin a, cos a → a point (c_a, s_a), c² + s² = 1, one per distinct
//!   argument term. A state θ occurring only as trig argument is dropped:
//!   its box becomes an outward-rounded arc on the circle (exact up to a
//!   ~1e-14 margin; none for boxes of width ≥ 2π), and the witness is
//!   θ = atan2(s, c) wrapped into the box. Otherwise the pair is linked to a
//!   by the arc of a's interval enclosure and, on refinement, degree-3
//!   Taylor polynomials with Lagrange remainder on pieces of that enclosure
//!   (half-width 1/2, then 1/16; see `lift.rs`).
//! - tan a → s_a / c_a through the division rule (undefined where c_a = 0).
//! - sqrt e → r ≥ 0 with (e ≥ 0 → r² = e), defined where e ≥ 0.
//! - e / d → exact rational division when d is a literal or parameter;
//!   else q with (d ≠ 0 → q·d = e), defined where d ≠ 0.
//! - x^n, integer literal |n| ≤ 64 → exact product (negative n: 1/x^|n|);
//!   other constant exponents → a fresh y with sign, b = 0 / b = 1,
//!   side-of-1 and Bernoulli-tangent facts; variable exponents → a fresh
//!   value with unknown definedness. Never a huge product.
//! - exp a → y > 0, y ≥ 1 + a, tangent at the enclosure midpoint, and on
//!   a's enclosure [lo, hi]: e^lo ≤ y ≤ e^hi and the chord bound.
//! - log a → y ≤ a − 1, tangent at the midpoint, and for lo > 0
//!   log lo ≤ y ≤ log hi and the chord bound; defined where a > 0.
//! - atan2(y, x) → t ∈ [−π, π] with sign and quadrant facts.
//! - abs, min, max, sgn, sat(x, m) = clamp(x, −m, m),
//!   clamp(x, lo, hi) = min(max(x, lo), hi), if → if-then-else.
//! - Comparisons and and/or/not map directly.
//!
//! Exact (the lifted formula has the same real solutions): polynomials,
//! the piecewise functions, sqrt, division, small integer powers, and
//! trig of dropped angles (up to the arc margin). Over-approximate (Unsat
//! proves, Sat may be spurious): trig of anything else, exp, log, atan2,
//! other powers. Even an exact Sat can fail f64 validation when the real
//! solution has no f64 representative (x² = 0.5): that is Unknown too.
//!
//! z3 runs the `qfnra-nlsat` tactic (nlsat, complete for polynomial real
//! arithmetic), or for linear queries its SMT core first, with its SIGINT
//! handler disabled.
//!
//! All constants derived from libm (bounds of exp, log, sin, cos) are
//! rounded outward by a margin far above glibc's documented < 1 ulp error
//! (`LIBM_REL` and `TRIG_ABS` in `num.rs`).
//!
//! # Time limits and threads
//! Each query runs in its own z3 context on a pooled solver thread, with
//! its own copy of the query's terms, so queries are independent. A
//! watchdog interrupts z3 at the query's CPU budget, at twice that in wall
//! time, or at the run deadline; a query whose z3 ignores the interrupt is
//! abandoned 0.25 s later and its answer dropped (see `watchdog.rs`).
//! z3's own timeout is never used.

mod certify;
mod exact;
mod funcs;
mod interval;
mod lift;
mod num;
mod prune;
mod sweep;
mod term;
mod translate;
mod watchdog;
mod witness;

use crate::knob::Knob;
use std::time::{Duration, Instant};

use z3::{Config, Params, Tactic};

use crate::expr::{ExprId, ExprPool, Type, VarKind};
use watchdog::{Bounds, Checked, Ran};

/// The analysed state space and query limits.
pub struct Problem<'a> {
    pub pool: &'a ExprPool,
    /// The state variables, in order (VarKind::State). Witness vectors follow this order.
    pub states: Vec<crate::expr::VarId>,
    /// Per state: the domain box [lo, hi] (finite, lo <= hi), or None if unbounded.
    pub domain: Vec<Option<(f64, f64)>>,
    /// Per state: true if the variable is an angle (periodic over its box).
    /// Informational here: the box is encoded as given, and every state that
    /// occurs only inside sin/cos/tan is handled as an angle regardless.
    pub periodic: Vec<bool>,
    /// Optional extra boolean constraint over the states (the spec's `constraint`).
    pub constraint: Option<ExprId>,
}

/// Per-query limits.
#[derive(Clone, Copy, Debug)]
pub struct Limits {
    /// CPU-time budget for the whole query (all z3 checks together); the
    /// wall-clock cap is twice this.
    pub timeout: Duration,
}

/// The answer to "is the formula satisfiable in domain ∩ constraint?".
#[derive(Clone, Debug, PartialEq)]
pub enum SatOutcome {
    /// No state in domain ∩ constraint satisfies the formula (a proof).
    Unsat,
    /// A state at or next to which the ORIGINAL formula, box and
    /// constraint are certified satisfiable over the reals.
    Sat(Witness),
    /// With the reason.
    Unknown(Unknown),
}

/// A certified state, one value per [`Problem::states`] entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Witness {
    pub state: Vec<f64>,
    /// How the state was certified (at the point, or a real solution
    /// within a small box around it).
    pub certificate: Certificate,
}

pub use certify::Certificate;

/// Why a query was not decided: data, not text, so that callers can act on
/// it (retry with more time, refine) without reading messages.
#[derive(Clone, Debug, PartialEq)]
pub enum Unknown {
    /// The per-query time limit was reached.
    Timeout(Duration),
    /// z3 gave up (incomplete theory) or the query could not be encoded.
    Solver(String),
    /// The whole run's time limit had passed.
    RunLimit,
    /// A model was found but no real witness could be certified from it
    /// (spurious after refinement, or a violation within rounding).
    NotCertified(String),
}

impl std::fmt::Display for Unknown {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Unknown::Timeout(limit) => {
                write!(
                    f,
                    "timeout after {} s (raise {})",
                    fmt_secs(*limit),
                    Knob::Timeout
                )
            }
            Unknown::Solver(why) => f.write_str(why),
            Unknown::RunLimit => {
                write!(
                    f,
                    "the run's time limit had passed (raise {})",
                    Knob::TimeLimit
                )
            }
            Unknown::NotCertified(why) => write!(f, "no certified witness: {why}"),
        }
    }
}

fn fmt_secs(d: Duration) -> String {
    let s = d.as_secs_f64();
    if s.fract() == 0.0 {
        format!("{s:.0}")
    } else {
        format!("{s}")
    }
}

/// What one query cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QueryStats {
    /// Wall-clock time of the whole query, in milliseconds.
    pub millis: u64,
    /// Number of z3 checks (more than 1 when spurious witnesses led to
    /// refinement).
    pub checks: u32,
    /// Decided by the exact line sweep (`sweep.rs`), with no z3 check.
    pub swept: bool,
}

/// Queries started in this process (all threads), for progress display.
static QUERIES_STARTED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// How many queries this process has started so far.
pub fn queries_started() -> usize {
    QUERIES_STARTED.load(std::sync::atomic::Ordering::Relaxed)
}

/// The decision procedure's name, for reports.
pub fn engine_name() -> &'static str {
    "z3"
}

// Past the whole run's deadline (`crate::deadline`), every query is
// unknown at once.
use crate::deadline::{run_deadline, run_deadline_passed};

/// Decides whether some state in domain ∩ constraint satisfies `formula`
/// (a boolean term over states and parameters).
pub fn check_sat(problem: &Problem, formula: ExprId, limits: &Limits) -> SatOutcome {
    check_sat_with_stats(problem, formula, limits).0
}

/// [`check_sat`], also reporting time and number of z3 checks.
pub fn check_sat_with_stats(
    problem: &Problem,
    formula: ExprId,
    limits: &Limits,
) -> (SatOutcome, QueryStats) {
    decide(problem, formula, limits, Sweep::First)
}

/// [`check_sat`] without the exact line sweep: intervals, then z3 (for
/// differential tests of the sweep).
pub fn check_sat_by_solver(problem: &Problem, formula: ExprId, limits: &Limits) -> SatOutcome {
    decide(problem, formula, limits, Sweep::Skip).0
}

/// The exact line sweep alone (`sweep.rs`): `None` where it does not apply.
pub fn decide_by_sweep(problem: &Problem, formula: ExprId) -> Option<SatOutcome> {
    validate_problem(problem, formula).ok()?;
    sweep::decide(problem, formula)
}

/// Whether a query tries the exact sweep before intervals and z3.
#[derive(Clone, Copy, PartialEq)]
enum Sweep {
    First,
    Skip,
}

fn decide(
    problem: &Problem,
    formula: ExprId,
    limits: &Limits,
    sweep: Sweep,
) -> (SatOutcome, QueryStats) {
    let start = Instant::now();
    QUERIES_STARTED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let mut checks = 0;
    let mut swept = None;
    let run_over = run_deadline_passed();
    let outcome = match validate_problem(problem, formula) {
        _ if run_over => SatOutcome::Unknown(Unknown::RunLimit),
        Err(why) => SatOutcome::Unknown(Unknown::Solver(format!("invalid query: {why}"))),
        // The size limit comes first: interval propagation and the
        // certification of its centre run outside the watchdog, so on a
        // huge query they must not run at all (a 200 000-term chain took
        // 6 s per query past `--timeout` and `--time-limit`).
        Ok(()) if problem.pool.topological(&[formula]).len() > MAX_NODES => {
            SatOutcome::Unknown(Unknown::Solver(format!(
                "the query has more than {MAX_NODES} distinct subterms; simplify the design"
            )))
        }
        Ok(()) => match {
            let swept_first = sweep == Sweep::First && sweep::first(problem, formula);
            let mut by_sweep = || {
                (sweep == Sweep::First)
                    .then(|| sweep::decide(problem, formula))
                    .flatten()
                    .inspect(|_| swept = Some(()))
            };
            if swept_first {
                by_sweep().or_else(|| cheap(problem, formula))
            } else {
                cheap(problem, formula).or_else(by_sweep)
            }
        } {
            Some(outcome) => outcome,
            None if degree(problem, formula) > MAX_DEGREE => {
                SatOutcome::Unknown(Unknown::Solver(format!(
                    "the query's polynomial degree exceeds {MAX_DEGREE} (z3 cannot be interrupted reliably on such terms); simplify the expression"
                )))
            }
            None => {
                let run = run_deadline();
                let bounds = Bounds::new(start, limits.timeout, run);
                match watchdog::run_bounded(problem, formula, bounds, solve_query) {
                    Ran::Answer(outcome, n) => {
                        checks = n;
                        outcome
                    }
                    Ran::Abandoned => {
                        checks = 1;
                        SatOutcome::Unknown(timed_out(limits.timeout))
                    }
                    Ran::Busy { running, cap } => SatOutcome::Unknown(Unknown::Solver(format!(
                        "not started within its time limit: {running} solver threads that outlived their limit are still running (at most {cap}, one per core); shorten transcendental conditions or lower {}", Knob::Jobs
                    ))),
                    Ran::NoThread(why) => SatOutcome::Unknown(Unknown::Solver(why)),
                }
            }
        },
    };
    let millis = u64::try_from(start.elapsed().as_millis()).unwrap_or(u64::MAX);
    let swept = swept.is_some();
    (
        outcome,
        QueryStats {
            millis,
            checks,
            swept,
        },
    )
}

/// True if on the box of relative half-width `delta` around `centre` every
/// formula (and the constraint) certainly holds and `straddle` takes both
/// strict signs (outward-rounded interval evaluation).
pub fn certain_on_box(
    problem: &Problem,
    centre: &[f64],
    delta: f64,
    formulas: &[ExprId],
    straddle: ExprId,
) -> bool {
    certify::certain_on_box(problem, centre, delta, formulas, straddle)
}

/// True if every formula (and the constraint) certainly holds on every
/// state of the box (which must lie inside the domain box).
pub fn certain_over(problem: &Problem, bx: &[(f64, f64)], formulas: &[ExprId]) -> bool {
    certify::certain_over(problem, bx, formulas)
}

/// An outward-rounded box containing every state of the box ∩ constraint
/// that satisfies `formula` (interval propagation; not tight). `None`
/// proves that no state does.
pub fn enclosing_box(problem: &Problem, formula: ExprId) -> Option<Vec<(f64, f64)>> {
    let mut bx = prune::start_box(&problem.domain);
    let mut roots = vec![formula];
    roots.extend(problem.constraint);
    for r in roots {
        bx = prune::contract(problem.pool, &problem.states, bx, r)?;
    }
    Some(bx.iter().map(|iv| (iv.lo, iv.hi)).collect())
}

/// Whether interval propagation leaves some point of `bx` where `formula`
/// may hold (`false` proves that no state of the box satisfies it).
pub fn may_hold_on(problem: &Problem, bx: &[(f64, f64)], formula: ExprId) -> bool {
    let bx: Vec<interval::Iv> = bx
        .iter()
        .map(|&(lo, hi)| interval::Iv::new(lo, hi))
        .collect();
    prune::contract(problem.pool, &problem.states, bx, formula).is_some()
}

/// An outward-rounded enclosure of the numeric term `e` over a box.
pub fn enclose_over(problem: &Problem, bx: &[(f64, f64)], e: ExprId) -> (f64, f64) {
    let bx: Vec<interval::Iv> = bx
        .iter()
        .map(|&(lo, hi)| interval::Iv::new(lo, hi))
        .collect();
    let ev = certify::BoxEval::new(problem.pool, &problem.states, &bx, &[e]);
    ev.enclosure(e)
        .map_or((f64::NEG_INFINITY, f64::INFINITY), |iv| (iv.lo, iv.hi))
}

/// A value below `x` whose shortest decimal is also below `x` (for bounds
/// written back as literals).
pub fn below(x: f64) -> f64 {
    num::next_down(num::next_down(x))
}

/// A value above `x` whose shortest decimal is also above `x`.
pub fn above(x: f64) -> f64 {
    num::next_up(num::next_up(x))
}

/// Most distinct subterms a query may have before z3.
pub const MAX_NODES: usize = 200_000;

/// Largest polynomial degree (after lifting) a query may have before z3:
/// nlsat's polynomial arithmetic on higher degrees can ignore interrupts
/// for minutes, breaking the time limit.
pub const MAX_DEGREE: u64 = 128;

/// An upper bound on the polynomial degree of a term after lifting
/// (transcendental and partial functions count as fresh variables).
fn degree(problem: &Problem, formula: ExprId) -> u64 {
    use crate::expr::{Node, Op2};
    let pool = problem.pool;
    let mut deg: rustc_hash::FxHashMap<ExprId, u64> = Default::default();
    for e in pool.topological(&[formula]) {
        let d = |x: &ExprId| deg.get(x).copied().unwrap_or(1);
        let v = match pool.node(e) {
            Node::Num(_) | Node::Bool(_) => 0,
            Node::Var(v) => match pool.var(*v).kind {
                VarKind::Param(_) => 0,
                _ => 1,
            },
            Node::Binary(Op2::Mul, a, b) => d(a).saturating_add(d(b)),
            Node::Binary(Op2::Pow, a, b) => match interval::small_int_exponent(pool, *b) {
                Some(n) => d(a).saturating_mul(u64::from(n.unsigned_abs())),
                None => 1,
            },
            Node::Binary(Op2::Div, a, b) => d(a).max(d(b)),
            Node::Unary(crate::expr::Op1::Neg, a) => d(a),
            Node::Binary(Op2::Add | Op2::Sub, a, b) => d(a).max(d(b)),
            _ => pool.children(e).iter().map(d).max().unwrap_or(0).max(1),
        };
        deg.insert(e, v);
    }
    deg.get(&formula).copied().unwrap_or(0)
}

/// Decides a query without z3 when intervals can: an empty contracted box
/// is a proof of unsat; a certified centre of the box is a witness.
fn cheap(problem: &Problem, formula: ExprId) -> Option<SatOutcome> {
    let mut roots = vec![formula];
    roots.extend(problem.constraint);
    let mut bx = prune::start_box(&problem.domain);
    for r in roots {
        bx = match prune::contract(problem.pool, &problem.states, bx, r) {
            None => return Some(SatOutcome::Unsat),
            Some(b) => b,
        };
    }
    let centre = prune::centre(&bx)?;
    certify::certify(problem, formula, &centre, &[])
        .ok()
        .map(|(state, certificate)| SatOutcome::Sat(Witness { state, certificate }))
}

/// One fresh context's worth of work: lift, check, validate, refine once.
/// Which z3 procedure decides a query. Neither arms a z3 timer (see
/// `watchdog.rs`).
#[derive(Clone, Copy)]
enum Engine {
    /// The SMT core: complete for linear real arithmetic.
    Smt,
    /// nlsat: complete for polynomial real arithmetic.
    Nlsat,
}

/// The z3 part of a query, on its solver thread (`watchdog::run_bounded`).
/// Linear queries go to z3's SMT core (simplex and a CDCL search, fast on
/// the boolean structure of region formulas), where nlsat takes seconds on
/// the same disjunctions; the SMT core's unknown (lifted side conditions
/// can be nonlinear) falls back to nlsat. Each engine gets a fresh context
/// (an interrupt cancels a context for good).
fn solve_query(
    problem: &Problem,
    formula: ExprId,
    bounds: &Bounds,
    checks: &mut u32,
) -> SatOutcome {
    let linear = degree(problem, formula) <= 1;
    let first = if linear { Engine::Smt } else { Engine::Nlsat };
    let outcome = z3::with_z3_config(&Config::new(), || {
        solve(problem, formula, first, bounds, checks)
    });
    match outcome {
        SatOutcome::Unknown(Unknown::Solver(_)) if linear => {
            z3::with_z3_config(&Config::new(), || {
                solve(problem, formula, Engine::Nlsat, bounds, checks)
            })
        }
        other => other,
    }
}

/// The reason for a query stopped by a limit: the run's, if it has passed.
fn timed_out(limit: Duration) -> Unknown {
    match run_deadline() {
        Some(run) if Instant::now() >= run => Unknown::RunLimit,
        _ => Unknown::Timeout(limit),
    }
}

fn solve(
    problem: &Problem,
    formula: ExprId,
    engine: Engine,
    bounds: &Bounds,
    checks: &mut u32,
) -> SatOutcome {
    let lifted = match translate::lift(problem, formula) {
        Ok(l) => l,
        Err(why) => return SatOutcome::Unknown(Unknown::Solver(why)),
    };
    let solver = match engine {
        Engine::Smt => Tactic::new("smt").solver(),
        Engine::Nlsat => Tactic::new("qfnra-nlsat").solver(),
    };
    // z3 would otherwise install a process-wide SIGINT handler for each
    // check (racy across threads, and it swallows the user's Ctrl-C).
    let mut params = Params::new();
    params.set_bool("ctrl_c", false);
    solver.set_params(&params);
    for a in &lifted.assertions {
        solver.assert(a);
    }
    let mut levels = lifted.refinements.iter();
    loop {
        *checks += 1;
        let model = match watchdog::check(&solver, bounds) {
            Checked::Unsat => return SatOutcome::Unsat,
            Checked::Timeout => return SatOutcome::Unknown(timed_out(bounds.limit)),
            Checked::Unknown(why) => return SatOutcome::Unknown(Unknown::Solver(why)),
            Checked::Sat(m) => m,
        };
        let circle = witness::exact_circle(&model, &lifted.states);
        let spurious = match witness::read(&model, &lifted.states, &problem.domain) {
            Ok(x) => match certify::certify(problem, formula, &x, &circle) {
                Ok((state, certificate)) => return SatOutcome::Sat(Witness { state, certificate }),
                Err(why) => why,
            },
            Err(why) => why.to_string(),
        };
        // On a surface, rounding to f64 loses the model; its exact
        // rationals may still satisfy the original formula.
        if let Some(state) = witness::read_exact(&model, &lifted.states)
            .filter(|p| exact::holds_at(problem, &[formula], p))
            .and_then(|p| exact::to_f64s(&p))
        {
            let certificate = Certificate::Exact;
            return SatOutcome::Sat(Witness { state, certificate });
        }
        // Refinement facts are sound, so a later Unsat still proves.
        let Some(level) = levels.next() else {
            return SatOutcome::Unknown(Unknown::NotCertified(spurious));
        };
        for r in level {
            solver.assert(r);
        }
    }
}

fn validate_problem(p: &Problem, formula: ExprId) -> Result<(), String> {
    let n = p.states.len();
    if p.domain.len() != n || p.periodic.len() != n {
        return Err(format!(
            "{n} states but {} domain entries and {} periodic flags",
            p.domain.len(),
            p.periodic.len()
        ));
    }
    for (name, e) in
        std::iter::once(("formula", formula)).chain(p.constraint.map(|c| ("constraint", c)))
    {
        if e.index() >= p.pool.len() {
            return Err(format!("the {name} is not a term of this pool"));
        }
        if p.pool.ty(e) != Type::Boolean {
            return Err(format!(
                "the {name} `{}` is a number, not a condition",
                p.pool.display(e)
            ));
        }
    }
    let mut seen = rustc_hash::FxHashSet::default();
    for (v, dom) in p.states.iter().zip(&p.domain) {
        let info = p
            .pool
            .vars()
            .get(v.index())
            .ok_or("a state is not a variable of this pool")?;
        if info.kind != VarKind::State || !seen.insert(*v) {
            return Err(format!(
                "`{}` is listed as a state twice or is not a state variable",
                info.name
            ));
        }
        if let Some((lo, hi)) = *dom {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(format!(
                    "the box of `{}` is [{lo}, {hi}]; it must be finite with lo <= hi",
                    info.name
                ));
            }
        }
    }
    Ok(())
}
