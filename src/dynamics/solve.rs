//! The one query runner of the analysis: every solver question of every
//! check goes through [`Solver::ask`], in parallel, and comes back as one
//! typed [`Answer`].
//!
//! Invariant: `Answer::Yes` carries a state certified over the reals by the
//! smt layer (never an f64-only or band witness); `Answer::No` is an unsat
//! proof; everything else is `Answer::Maybe` with a typed [`Reason`].

use crate::expr::{ExprId, ExprPool, Op2};
use crate::smt::{self, SatOutcome};
pub use crate::smt::{Certificate, Witness};
use crate::spec::Model;
use std::time::{Duration, Instant};

/// Limits of the solver: the analysis's settings (`checks::Settings`).
#[derive(Clone, Copy, Debug)]
pub struct SolverSettings {
    /// Per solver query.
    pub timeout: Duration,
    /// Solver threads (one z3 context per query).
    pub jobs: usize,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            timeout: Duration::from_secs(10),
            jobs: 1,
        }
    }
}

/// One question: is `exact` satisfiable in the analysed space?
#[derive(Clone, Copy, Debug)]
pub struct Query {
    pub exact: ExprId,
}

impl From<ExprId> for Query {
    fn from(exact: ExprId) -> Query {
        Query { exact }
    }
}

/// Why an answer is open.
#[derive(Clone, Debug, PartialEq)]
pub enum Reason {
    /// The solver did not decide (timeout, incomplete theory, no certified witness).
    Query(smt::Unknown),
    /// Only a tangency (higher-order or truncated Lie derivatives) allows
    /// the move, near this state: possible, not certain.
    Tangency(Vec<f64>),
    /// Sliding or several fields may act here; the move is kept, uncertain.
    Uncertain(String),
}

impl std::fmt::Display for Reason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Reason::Query(u) => write!(f, "{u}"),
            Reason::Tangency(w) => write!(
                f,
                "only a tangency (higher-order or truncated Lie derivatives) allows the crossing near {}",
                crate::expr::decimal::tuple(w)
            ),
            Reason::Uncertain(why) => f.write_str(why),
        }
    }
}

/// A solver answer, ready for soundness reasoning.
#[derive(Clone, Debug, PartialEq)]
pub enum Answer {
    /// Proved unsatisfiable.
    No,
    /// Satisfied over the reals at (or within a certified box around) this
    /// state; the witness says which (its provenance).
    Yes(Witness),
    /// Not decided, with the reason.
    Maybe(Reason),
}

impl Answer {
    pub fn possible(&self) -> bool {
        !matches!(self, Answer::No)
    }

    pub fn is_timeout(&self) -> bool {
        matches!(self, Answer::Maybe(Reason::Query(smt::Unknown::Timeout(_))))
    }
}

/// An answer with its cost.
#[derive(Clone, Debug)]
pub struct Solved {
    pub answer: Answer,
    pub millis: u64,
    /// Solver queries run for it (0 when answered from the cache).
    pub calls: usize,
    /// z3 checks behind the answer: 0 when interval propagation (or exact
    /// arithmetic) decided it alone — what a check names as its engine.
    pub z3_checks: u32,
    /// Decided exactly by the line sweep (no z3 check, no intervals).
    pub swept: bool,
}

/// `g = 0 ∧ rest`.
pub fn surface_query(pool: &ExprPool, g: ExprId, rest: &[ExprId]) -> Query {
    let zero = pool.num(0.0);
    let on = pool.binary(Op2::Eq, g, zero);
    Query {
        exact: pool.and(std::iter::once(on).chain(rest.iter().copied())),
    }
}

pub struct Solver<'a> {
    problem: smt::Problem<'a>,
    limits: smt::Limits,
    jobs: usize,
}

impl<'a> Solver<'a> {
    /// Queries over the analysed space: the box ∩ the model's constraint.
    pub fn new(model: &'a Model, settings: SolverSettings) -> Solver<'a> {
        Solver::over(model, settings, model.constraint)
    }

    /// Queries over the box ∩ `constraint` (e.g. the closure of the
    /// model's constraint, for moves on its boundary; `None`: the box).
    pub fn over(
        model: &'a Model,
        settings: SolverSettings,
        constraint: Option<ExprId>,
    ) -> Solver<'a> {
        let problem = smt::Problem {
            pool: &model.pool,
            states: model.states.clone(),
            domain: model.domain.clone(),
            periodic: model.periodic.clone(),
            constraint,
        };
        Solver {
            problem,
            limits: smt::Limits {
                timeout: settings.timeout,
            },
            jobs: settings.jobs.max(1),
        }
    }

    pub fn ask(&self, q: Query) -> Solved {
        let key = self.cache_key(q.exact);
        if let Some(hit) = cache::get(&key) {
            return hit;
        }
        let solved = self.decide(q);
        cache::put(key, &solved);
        solved
    }

    /// What an answer depends on: the term (by pool lineage and id), the
    /// space it is asked over, and nothing else (timeouts are not cached).
    fn cache_key(&self, exact: ExprId) -> cache::Key {
        let p = &self.problem;
        let mut space: Vec<u64> = p.states.iter().map(|v| v.index() as u64).collect();
        for d in &p.domain {
            match d {
                Some((lo, hi)) => space.extend([1, lo.to_bits(), hi.to_bits()]),
                None => space.push(0),
            }
        }
        space.extend(p.periodic.iter().map(|&b| b as u64));
        cache::Key {
            lineage: p.pool.lineage(),
            exact,
            constraint: p.constraint,
            space,
        }
    }

    fn decide(&self, q: Query) -> Solved {
        let start = Instant::now();
        let mut z3_checks = 0;
        let mut swept = false;
        let answer = match self.problem.pool.as_bool(q.exact) {
            // Literal answers need no solver.
            Some(false) => Answer::No,
            _ => {
                let (outcome, stats) =
                    smt::check_sat_with_stats(&self.problem, q.exact, &self.limits);
                z3_checks = stats.checks;
                swept = stats.swept;
                match outcome {
                    SatOutcome::Unsat => Answer::No,
                    SatOutcome::Sat(w) => Answer::Yes(w),
                    SatOutcome::Unknown(why) => Answer::Maybe(Reason::Query(why)),
                }
            }
        };
        if std::env::var_os("CTBT_TRACE").is_some() {
            eprintln!(
                "[{} ms] {:?} <- {}",
                start.elapsed().as_millis(),
                answer,
                self.problem.pool.display(q.exact)
            );
        }
        Solved {
            answer,
            millis: start.elapsed().as_millis() as u64,
            calls: 1,
            z3_checks,
            swept,
        }
    }

    /// True if every formula certainly holds on the box of relative
    /// half-width `delta` around `centre` and `straddle` changes sign there
    /// (outward-rounded intervals; see `smt::certain_on_box`).
    pub fn certain_on_box(
        &self,
        centre: &[f64],
        delta: f64,
        formulas: &[ExprId],
        straddle: ExprId,
    ) -> bool {
        smt::certain_on_box(&self.problem, centre, delta, formulas, straddle)
    }

    /// True if every formula (and the constraint) certainly holds on the box.
    pub fn certain_over(&self, bx: &[(f64, f64)], formulas: &[ExprId]) -> bool {
        smt::certain_over(&self.problem, bx, formulas)
    }

    /// A box enclosing every state of the space that satisfies `formula`
    /// (`None`: there is none). Cheap: interval propagation only.
    pub fn enclosing_box(&self, formula: ExprId) -> Option<Vec<(f64, f64)>> {
        smt::enclosing_box(&self.problem, formula)
    }

    /// Whether numeric term `e` may vanish on the box (outward-rounded).
    pub fn may_vanish(&self, bx: &[(f64, f64)], e: ExprId) -> bool {
        let (lo, hi) = smt::enclose_over(&self.problem, bx, e);
        !(lo > 0.0 || hi < 0.0)
    }

    /// Whether `formula` may hold somewhere on the box (interval
    /// propagation; `false` is a proof that it holds nowhere there).
    pub fn may_hold_on(&self, bx: &[(f64, f64)], formula: ExprId) -> bool {
        smt::may_hold_on(&self.problem, bx, formula)
    }

    /// The sign numeric term `e` keeps on the whole box, if it keeps one
    /// strictly (outward-rounded).
    pub fn sign_on(&self, bx: &[(f64, f64)], e: ExprId) -> Option<super::surface::Sign> {
        let (lo, hi) = smt::enclose_over(&self.problem, bx, e);
        if lo > 0.0 {
            Some(super::surface::Sign::Pos)
        } else if hi < 0.0 {
            Some(super::surface::Sign::Neg)
        } else {
            None
        }
    }

    /// Decides every query, on `jobs` threads. A query asked twice in one
    /// batch is decided once: run in parallel, both copies would miss the
    /// cache, and the report's query count would depend on scheduling.
    pub fn ask_all(&self, queries: &[Query]) -> Vec<Solved> {
        let mut first: rustc_hash::FxHashMap<ExprId, usize> = Default::default();
        let mut unique = Vec::new();
        let slot: Vec<usize> = queries
            .iter()
            .map(|q| {
                *first.entry(q.exact).or_insert_with(|| {
                    unique.push(*q);
                    unique.len() - 1
                })
            })
            .collect();
        let solved = parallel_map(self.jobs, &unique, |q| self.ask(*q));
        let mut told = vec![false; solved.len()];
        slot.into_iter()
            .map(|k| {
                let mut s = solved[k].clone();
                if std::mem::replace(&mut told[k], true) {
                    // The copy costs what a cache hit costs.
                    s.millis = 0;
                    s.calls = 0;
                }
                s
            })
            .collect()
    }
}

/// Maps `f` over `items` on a pool of `jobs` threads (kept for the life of
/// the process). z3 itself runs on the solver threads of `smt`; these
/// threads do the interval work and wait for z3's answers.
pub fn parallel_map<T: Sync, R: Send>(
    jobs: usize,
    items: &[T],
    f: impl Fn(&T) -> R + Sync + Send,
) -> Vec<R> {
    use rayon::prelude::*;
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let jobs = jobs.max(1);
    if items.len() <= 1 {
        return items.iter().map(f).collect();
    }
    let pool = {
        let mut pools = POOLS
            .get_or_init(Default::default)
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        match pools.get(&jobs) {
            Some(p) => Some(p.clone()),
            None => rayon::ThreadPoolBuilder::new()
                .num_threads(jobs)
                .build()
                .ok()
                .map(|p| pools.entry(jobs).or_insert(Arc::new(p)).clone()),
        }
    };
    match pool {
        Some(pool) => pool.install(|| items.par_iter().map(&f).collect()),
        None => items.iter().map(f).collect(),
    }
}

/// Answers already decided in this process. Region formulas are
/// hash-consed, and the checks of one design ask the same question many
/// times (a move's target region in several checks, the same closure for
/// each neighbour): a random 30-leaf tree asked 3 122 of its 7 720
/// queries twice. Only decided answers and deterministic open ones are
/// kept: a timeout or an interrupted solver may go another way next time.
mod cache {
    use super::{Answer, Reason, Solved};
    use crate::expr::ExprId;
    use crate::smt::Unknown;
    use rustc_hash::FxHashMap;
    use std::sync::{Mutex, OnceLock};

    /// Entries kept before the cache starts over (each is small).
    const LIMIT: usize = 1 << 18;

    #[derive(Clone, PartialEq, Eq, Hash)]
    pub(super) struct Key {
        pub lineage: u64,
        pub exact: ExprId,
        pub constraint: Option<ExprId>,
        pub space: Vec<u64>,
    }

    /// The answer with the z3 checks that decided it (so a cached answer
    /// names the same engine as the original).
    type Entry = Solved;

    fn map() -> &'static Mutex<FxHashMap<Key, Entry>> {
        static MAP: OnceLock<Mutex<FxHashMap<Key, Entry>>> = OnceLock::new();
        MAP.get_or_init(Default::default)
    }

    /// A cached answer costs no time and no solver call.
    pub(super) fn get(key: &Key) -> Option<Solved> {
        let map = map().lock().unwrap_or_else(|p| p.into_inner());
        map.get(key).map(|entry| Solved {
            millis: 0,
            calls: 0,
            ..entry.clone()
        })
    }

    pub(super) fn put(key: Key, solved: &Solved) {
        let deterministic = matches!(
            solved.answer,
            Answer::No | Answer::Yes(_) | Answer::Maybe(Reason::Query(Unknown::NotCertified(_)))
        );
        if !deterministic {
            return;
        }
        let mut map = map().lock().unwrap_or_else(|p| p.into_inner());
        if map.len() >= LIMIT {
            map.clear();
        }
        map.insert(key, solved.clone());
    }
}
