//! Running the abstraction's solver queries: in parallel, with surface
//! queries retried on a thin band when their exact witness is not
//! representable in f64.

use crate::expr::{ExprId, ExprPool, Op2};
use crate::smt::{self, SatOutcome};
use crate::spec::Model;
use std::time::{Duration, Instant};

/// The width of the band |g| ≤ η used to find f64 witnesses near a surface.
pub const BAND: f64 = 1e-9;

#[derive(Clone, Copy, Debug)]
pub struct SolverSettings {
    pub timeout: Duration,
    pub jobs: usize,
}

/// One question: is `exact` satisfiable? `band` is a weaker formula
/// (a superset of states) used only to find a witness.
#[derive(Clone, Copy, Debug)]
pub struct Query {
    pub exact: ExprId,
    pub band: Option<ExprId>,
}

/// A solver answer, ready for soundness reasoning.
#[derive(Clone, Debug, PartialEq)]
pub enum Answer {
    /// Proved unsatisfiable.
    No,
    /// Satisfied by this state (validated in f64; within [`BAND`] of a
    /// surface for band retries).
    Yes(Vec<f64>),
    /// Not decided, with the reason.
    Maybe(String),
}

impl Answer {
    pub fn possible(&self) -> bool {
        !matches!(self, Answer::No)
    }
}

/// An answer with its cost.
#[derive(Clone, Debug)]
pub struct Solved {
    pub answer: Answer,
    pub millis: u64,
    pub calls: usize,
}

/// `g = 0 ∧ rest` and its band version `|g| ≤ η ∧ rest`.
pub fn surface_query(pool: &mut ExprPool, g: ExprId, rest: &[ExprId]) -> Query {
    let zero = pool.num(0.0);
    let on = pool.binary(Op2::Eq, g, zero);
    let exact = pool.and(std::iter::once(on).chain(rest.iter().copied()));
    let (lo, hi) = (pool.num(-BAND), pool.num(BAND));
    let above = pool.binary(Op2::Ge, g, lo);
    let below = pool.binary(Op2::Le, g, hi);
    let band = pool.and([above, below].into_iter().chain(rest.iter().copied()));
    Query {
        exact,
        band: Some(band),
    }
}

pub struct Solver<'a> {
    problem: smt::Problem<'a>,
    limits: smt::Limits,
    jobs: usize,
}

impl<'a> Solver<'a> {
    pub fn new(model: &'a Model, settings: SolverSettings) -> Solver<'a> {
        let problem = smt::Problem {
            pool: &model.pool,
            states: model.states.clone(),
            domain: model.domain.clone(),
            periodic: model.periodic.clone(),
            constraint: model.constraint,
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
        let start = Instant::now();
        let mut calls = 1;
        let answer = match smt::check_sat(&self.problem, q.exact, &self.limits) {
            SatOutcome::Unsat => Answer::No,
            SatOutcome::Sat(w) => Answer::Yes(w.state),
            SatOutcome::Unknown(why) => match q.band {
                // Only a witness that f64 cannot represent is worth a band
                // retry; a timeout would just time out again.
                Some(_) if !why.contains("spurious") => Answer::Maybe(why),
                None => Answer::Maybe(why),
                Some(band) => {
                    calls += 1;
                    match smt::check_sat(&self.problem, band, &self.limits) {
                        SatOutcome::Unsat => Answer::No,
                        SatOutcome::Sat(w) => Answer::Yes(w.state),
                        SatOutcome::Unknown(_) => Answer::Maybe(why),
                    }
                }
            },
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
            calls,
        }
    }

    /// Decides every query, on `jobs` threads.
    pub fn ask_all(&self, queries: &[Query]) -> Vec<Solved> {
        parallel_map(self.jobs, queries, |q| self.ask(*q))
    }
}

/// Maps `f` over `items` on a pool of `jobs` threads. Pools are kept for the
/// life of the process: a fresh thread pays z3's per-thread start-up (tens of
/// milliseconds), which dominated small checks when every call built a pool.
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
