//! Time limits. Every query runs on a solver thread of its own (a small
//! pool of long-lived threads, so z3's per-thread start-up is paid once);
//! the calling thread waits for its answer, and two clocks bound it:
//!
//! - a watchdog next to the check interrupts the z3 context when the
//!   query's budget is spent. The budget is the solver thread's CPU time
//!   (Linux: `pthread_getcpuclockid`), so load on a shared machine does not
//!   turn decided queries into timeouts; a wall-clock cap of
//!   `WALL_FACTOR` × the budget, and the run's deadline (`--time-limit`),
//!   interrupt it regardless;
//! - z3 4.8.12 does not always honour an interrupt promptly (nlsat on many
//!   lifted trigonometric terms kept working for 25–40 s after it), so the
//!   caller stops waiting `GRACE` after the interrupt (or after the wall
//!   cap), answers a timeout and abandons the solver thread. It finishes
//!   on its own later and its answer is dropped: an abandoned query's
//!   result is never used. At most `max_abandoned()` (the cores) abandoned
//!   threads may still be running; past that, new queries wait for one to
//!   finish, and are unknown if none does within their own limit, so CPU
//!   is never oversubscribed without bound.
//!
//! The solver thread must own what it reads, since it may outlive the
//! caller's data: the query's terms are copied into a pool of its own
//! (linear in the query, like the translation that follows).
//!
//! At process exit, abandoned threads may still be inside z3; `exit()`
//! would run libz3's static destructors under them, so once a thread has
//! been abandoned an exit handler ends the process with `_exit` (after
//! Rust has flushed its standard streams; output files are complete and
//! renamed by then).
//!
//! Why not z3's `timeout` parameter: in z3 4.8.12 its timer (scoped_timer,
//! also behind tactics' `try_for`) can deadlock when it fires. So no z3
//! timer is ever armed (this is also why the solver is built from the
//! timer-free `qfnra-nlsat` tactic, not the default QF_NRA strategy).
//!
//! An interrupt leaves the context cancelled for good (z3 increments a
//! sticky cancel counter), so every query runs in a fresh context and no
//! interrupt can leak into the next query.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, Once};
use std::time::{Duration, Instant};

use z3::{Model, SatResult, Solver};

use super::{Problem, SatOutcome, Unknown};
use crate::expr::{ExprId, ExprPool, Node, VarId};

pub(crate) enum Checked {
    Sat(Model),
    Unsat,
    /// The budget was spent (the watchdog interrupted z3, or it had run out
    /// before the check started).
    Timeout,
    Unknown(String),
}

/// When a query must stop.
#[derive(Clone)]
pub(crate) struct Bounds {
    /// The query's limit (`--timeout`), for the wording of reasons.
    pub limit: Duration,
    /// Start + limit: each check may use the CPU time remaining until then.
    soft: Option<Instant>,
    /// z3 is interrupted at this wall-clock instant whatever its CPU use:
    /// start + `WALL_FACTOR` × limit, or the run's deadline if earlier.
    hard: Option<Instant>,
    /// The query's meeting point with its caller.
    slot: Arc<Slot>,
}

impl Bounds {
    /// The bounds of a query started at `start`, cut at the run's deadline.
    pub fn new(start: Instant, limit: Duration, run: Option<Instant>) -> Bounds {
        let cap = limit
            .checked_mul(WALL_FACTOR)
            .and_then(|c| start.checked_add(c));
        let hard = match (cap, run) {
            (Some(c), Some(r)) => Some(c.min(r)),
            (c, r) => c.or(r),
        };
        Bounds {
            limit,
            soft: start.checked_add(limit),
            hard,
            slot: Arc::default(),
        }
    }

    fn spent(&self, now: Instant) -> bool {
        self.soft.is_some_and(|d| now >= d) || self.hard.is_some_and(|d| now >= d)
    }
}

/// Where a solver thread leaves its answer, and the caller learns that z3
/// was interrupted.
#[derive(Default)]
struct Slot {
    state: Mutex<SlotState>,
    changed: Condvar,
}

#[derive(Default)]
struct SlotState {
    interrupted: Option<Instant>,
    answer: Option<(SatOutcome, u32)>,
    /// The caller gave up: the answer, when it comes, is dropped.
    abandoned: bool,
}

impl Slot {
    fn interrupted(&self) {
        lock(&self.state).interrupted = Some(Instant::now());
        self.changed.notify_all();
    }

    /// Called by the solver thread when its query is done.
    fn finish(&self, answer: (SatOutcome, u32)) {
        let mut state = lock(&self.state);
        if state.abandoned {
            drop(state);
            ABANDONED.release();
        } else {
            state.answer = Some(answer);
            self.changed.notify_all();
        }
    }

    /// The answer, or None once `GRACE` has passed after the interrupt or
    /// after `hard` (the thread is then abandoned).
    fn wait(&self, hard: Option<Instant>) -> Option<(SatOutcome, u32)> {
        let mut state = lock(&self.state);
        loop {
            if let Some(answer) = state.answer.take() {
                return Some(answer);
            }
            let give_up = [state.interrupted, hard].into_iter().flatten().min();
            let now = Instant::now();
            state = match give_up.map(|t| t + GRACE) {
                Some(t) if now >= t => {
                    state.abandoned = true;
                    ABANDONED.add();
                    return None;
                }
                Some(t) => match self.changed.wait_timeout(state, t - now) {
                    Ok((s, _)) => s,
                    Err(poisoned) => poisoned.into_inner().0,
                },
                None => self
                    .changed
                    .wait(state)
                    .unwrap_or_else(|poisoned| poisoned.into_inner()),
            };
        }
    }
}

/// How long the caller still waits after z3 was interrupted (z3 normally
/// stops within milliseconds).
const GRACE: Duration = Duration::from_millis(250);

/// What a query on a solver thread came to.
pub(crate) enum Ran {
    /// The answer and the number of z3 checks.
    Answer(SatOutcome, u32),
    /// z3 did not stop within `GRACE` of its interrupt; the thread was
    /// abandoned and its answer will be dropped.
    Abandoned,
    /// `running` abandoned threads (the limit, `cap`) were still running
    /// until the query's limit, so it was not started.
    Busy { running: usize, cap: usize },
    /// No solver thread could be started.
    NoThread(String),
}

/// Solves one query (lifting, z3 checks, certification) within `bounds`.
pub(crate) type Solve = fn(&Problem, ExprId, &Bounds, &mut u32) -> SatOutcome;

/// Runs `solve` on a solver thread and returns within `GRACE` of the
/// interrupt or of the wall-clock cap, whatever z3 does.
pub(crate) fn run_bounded(problem: &Problem, formula: ExprId, bounds: Bounds, solve: Solve) -> Ran {
    let until = [bounds.soft, bounds.hard].into_iter().flatten().min();
    if let Err(running) = ABANDONED.wait_for_room(until) {
        let cap = max_abandoned();
        return Ran::Busy { running, cap };
    }
    let query = OwnedQuery::copy(problem, formula);
    let slot = bounds.slot.clone();
    let hard = bounds.hard;
    let job = Box::new(move || {
        let answer = catch_unwind(AssertUnwindSafe(|| {
            let mut checks = 0;
            let outcome = solve(&query.problem(), query.formula, &bounds, &mut checks);
            (outcome, checks)
        }));
        let answer = answer.unwrap_or_else(|_| {
            let why = "the solver thread panicked (a bug: please report it)";
            (SatOutcome::Unknown(Unknown::Solver(why.into())), 1)
        });
        bounds.slot.finish(answer);
    });
    if let Err(why) = dispatch(job) {
        return Ran::NoThread(format!("could not start a solver thread: {why}"));
    }
    match slot.wait(hard) {
        Some((outcome, checks)) => Ran::Answer(outcome, checks),
        None => Ran::Abandoned,
    }
}

/// The query's terms in a pool of their own, so that a solver thread can
/// outlive the caller's pool.
struct OwnedQuery {
    pool: ExprPool,
    formula: ExprId,
    constraint: Option<ExprId>,
    states: Vec<VarId>,
    domain: Vec<Option<(f64, f64)>>,
    periodic: Vec<bool>,
}

impl OwnedQuery {
    /// Copies the terms under `formula` and the constraint. Variables keep
    /// their ids (all are added, in order), and the pool's constructors
    /// rebuild each already-normalised term as it was.
    fn copy(problem: &Problem, formula: ExprId) -> OwnedQuery {
        let src = problem.pool;
        let mut pool = ExprPool::new();
        for v in src.vars() {
            pool.add_var(&v.name, v.kind);
        }
        let mut roots = vec![formula];
        roots.extend(problem.constraint);
        let mut map: rustc_hash::FxHashMap<ExprId, ExprId> = Default::default();
        for t in src.topological(&roots) {
            let m = |x: &ExprId| map[x];
            let new = match src.node(t) {
                Node::Num(n) => pool.num(n.0),
                Node::Bool(b) => pool.bool(*b),
                Node::Var(v) => pool.var_ref(*v),
                Node::Unary(op, a) => pool.unary(*op, m(a)),
                Node::Binary(op, a, b) => pool.binary(*op, m(a), m(b)),
                Node::Ternary(op, a, b, c) => pool.ternary(*op, m(a), m(b), m(c)),
                Node::And(ts) => pool.and(ts.iter().map(m).collect::<Vec<_>>()),
                Node::Or(ts) => pool.or(ts.iter().map(m).collect::<Vec<_>>()),
            };
            map.insert(t, new);
        }
        OwnedQuery {
            formula: map[&formula],
            constraint: problem.constraint.map(|c| map[&c]),
            pool,
            states: problem.states.clone(),
            domain: problem.domain.clone(),
            periodic: problem.periodic.clone(),
        }
    }

    fn problem(&self) -> Problem<'_> {
        Problem {
            pool: &self.pool,
            states: self.states.clone(),
            domain: self.domain.clone(),
            periodic: self.periodic.clone(),
            constraint: self.constraint,
        }
    }
}

type Job = Box<dyn FnOnce() + Send>;

/// Idle solver threads, each waiting on its channel.
static IDLE: Mutex<Vec<mpsc::Sender<Job>>> = Mutex::new(Vec::new());

/// Solver threads get the main thread's stack size (z3 recurses on terms).
const SOLVER_STACK: usize = 8 << 20;

/// Hands `job` to an idle solver thread, or starts one. Threads are kept
/// (z3's per-thread start-up costs tens of milliseconds); there are never
/// more than the callers waiting plus the abandoned ones.
fn dispatch(job: Job) -> std::io::Result<()> {
    let mut job = job;
    loop {
        let idle = lock(&IDLE).pop();
        let Some(tx) = idle else { break };
        match tx.send(job) {
            Ok(()) => return Ok(()),
            // That thread is gone; try the next.
            Err(mpsc::SendError(back)) => job = back,
        }
    }
    let (tx, rx) = mpsc::channel::<Job>();
    std::thread::Builder::new()
        .name("ctbt-solver".into())
        .stack_size(SOLVER_STACK)
        .spawn(move || {
            job();
            serve(tx, rx)
        })
        .map(drop)
}

fn serve(me: mpsc::Sender<Job>, jobs: mpsc::Receiver<Job>) {
    loop {
        lock(&IDLE).push(me.clone());
        match jobs.recv() {
            Ok(job) => job(),
            Err(_) => return,
        }
    }
}

/// Most abandoned solver threads that may still be running: the cores.
pub(crate) fn max_abandoned() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The number of abandoned solver threads still running.
struct Abandoned {
    running: Mutex<usize>,
    freed: Condvar,
}

static ABANDONED: Abandoned = Abandoned {
    running: Mutex::new(0),
    freed: Condvar::new(),
};

impl Abandoned {
    fn add(&self) {
        *lock(&self.running) += 1;
        exit_guard();
    }

    fn release(&self) {
        let mut n = lock(&self.running);
        *n = n.saturating_sub(1);
        self.freed.notify_all();
    }

    fn count(&self) -> usize {
        *lock(&self.running)
    }

    /// Waits until fewer than `max_abandoned()` are running, at most until
    /// `until`; Err(running) if that did not happen.
    fn wait_for_room(&self, until: Option<Instant>) -> Result<(), usize> {
        let cap = max_abandoned();
        let mut n = lock(&self.running);
        while *n >= cap {
            let now = Instant::now();
            n = match until {
                Some(t) if now >= t => return Err(*n),
                Some(t) => match self.freed.wait_timeout(n, t - now) {
                    Ok((g, _)) => g,
                    Err(poisoned) => poisoned.into_inner().0,
                },
                None => self
                    .freed
                    .wait(n)
                    .unwrap_or_else(|poisoned| poisoned.into_inner()),
            };
        }
        Ok(())
    }
}

/// Once a solver thread has been abandoned, makes the process end with
/// `_exit` if one is still running at exit: `exit()` would run libz3's
/// static destructors under it. Rust flushes its standard streams before
/// calling `exit()`, so nothing written is lost.
fn exit_guard() {
    static ONCE: Once = Once::new();
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    ONCE.call_once(|| {
        extern "C" {
            // glibc: like atexit, but the handler is given the exit status.
            fn on_exit(
                f: extern "C" fn(libc::c_int, *mut libc::c_void),
                arg: *mut libc::c_void,
            ) -> libc::c_int;
        }
        extern "C" fn exit_now(status: libc::c_int, _: *mut libc::c_void) {
            if ABANDONED.count() > 0 {
                // SAFETY: _exit ends the process at once; nothing runs after.
                unsafe { libc::_exit(status) }
            }
        }
        // SAFETY: `exit_now` is a valid handler for the life of the process.
        unsafe {
            on_exit(exit_now, std::ptr::null_mut());
        }
    });
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    ONCE.call_once(|| {});
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Runs `solver.check()`, interrupted when `bounds` are spent.
pub(crate) fn check(solver: &Solver, bounds: &Bounds) -> Checked {
    if bounds.spent(Instant::now()) {
        return Checked::Timeout;
    }
    let ctx = solver.get_context();
    let handle = ctx.handle();
    let fired = AtomicBool::new(false);
    let (done, wait) = mpsc::channel::<()>();
    let result = std::thread::scope(|scope| {
        let (handle, fired) = (&handle, &fired);
        let clock = ThreadClock::current();
        scope.spawn(move || {
            if watch(bounds, wait, clock) {
                fired.store(true, Ordering::SeqCst);
                handle.interrupt();
                bounds.slot.interrupted();
            }
        });
        let r = solver.check();
        // Dropping the sender wakes the watchdog, also if check() unwinds.
        drop(done);
        r
    });
    match result {
        SatResult::Sat => solver.get_model().map_or_else(
            || Checked::Unknown("z3 reported sat but gave no model".into()),
            Checked::Sat,
        ),
        SatResult::Unsat => Checked::Unsat,
        SatResult::Unknown if fired.load(Ordering::SeqCst) => Checked::Timeout,
        SatResult::Unknown => {
            let why = solver.get_reason_unknown().unwrap_or_default();
            Checked::Unknown(format!(
                "z3 returned unknown ({})",
                if why.is_empty() {
                    "no reason given"
                } else {
                    &why
                }
            ))
        }
    }
}

/// Waits for the check to finish (false) or the bounds to be spent (true).
/// The budget is the solver thread's CPU time, so that load on a shared
/// machine does not turn a decided query into a timeout (wall time where
/// there is no thread clock); `bounds.hard` caps the wall time.
fn watch(bounds: &Bounds, wait: mpsc::Receiver<()>, clock: Option<ThreadClock>) -> bool {
    let start = Instant::now();
    let Some(budget) = bounds.soft.map(|d| d.saturating_duration_since(start)) else {
        return match bounds.hard {
            Some(h) => matches!(
                wait.recv_timeout(h.saturating_duration_since(start)),
                Err(RecvTimeoutError::Timeout)
            ),
            None => {
                let _ = wait.recv();
                false
            }
        };
    };
    let start_cpu = clock.map(ThreadClock::now);
    loop {
        let now = Instant::now();
        let step = match bounds.hard {
            Some(h) => POLL.min(h.saturating_duration_since(now)),
            None => POLL,
        };
        if !matches!(wait.recv_timeout(step), Err(RecvTimeoutError::Timeout)) {
            return false;
        }
        let used = match (clock, start_cpu) {
            (Some(c), Some(s)) => c.now().saturating_sub(s),
            _ => start.elapsed(),
        };
        if used >= budget || bounds.hard.is_some_and(|h| Instant::now() >= h) {
            return true;
        }
    }
}

/// How often the watchdog reads the solver thread's CPU clock.
const POLL: Duration = Duration::from_millis(10);
/// The wall-clock cap, as a multiple of the CPU budget.
const WALL_FACTOR: u32 = 2;

/// The CPU clock of one thread (Linux: `pthread_getcpuclockid`).
#[derive(Clone, Copy)]
struct ThreadClock {
    #[cfg(target_os = "linux")]
    id: libc::clockid_t,
}

impl ThreadClock {
    /// The calling thread's CPU clock, where the platform has one.
    fn current() -> Option<ThreadClock> {
        #[cfg(target_os = "linux")]
        {
            let mut id: libc::clockid_t = 0;
            // SAFETY: pthread_self() is the calling thread, alive for the
            // whole call; `id` is a valid out-pointer.
            let rc = unsafe { libc::pthread_getcpuclockid(libc::pthread_self(), &mut id) };
            (rc == 0).then_some(ThreadClock { id })
        }
        #[cfg(not(target_os = "linux"))]
        {
            None
        }
    }

    fn now(self) -> Duration {
        #[cfg(target_os = "linux")]
        {
            let mut ts = libc::timespec {
                tv_sec: 0,
                tv_nsec: 0,
            };
            // SAFETY: `ts` is a valid out-pointer; the clock id came from
            // pthread_getcpuclockid of a thread that outlives the watchdog
            // (the scope joins the watchdog before the check returns).
            let rc = unsafe { libc::clock_gettime(self.id, &mut ts) };
            if rc != 0 {
                return Duration::MAX;
            }
            Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32)
        }
        #[cfg(not(target_os = "linux"))]
        {
            Duration::MAX
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::{Op2, VarKind};
    use z3::ast::Int;
    use z3::{Config, Tactic};

    /// Regression: a hard nonlinear integer query (a³ + b³ + c³ = 42 has
    /// only 17-digit solutions) must come back as a timeout promptly.
    #[test]
    fn sum_of_three_cubes_times_out_promptly() {
        let limit = Duration::from_secs(1);
        let start = Instant::now();
        let outcome = z3::with_z3_config(&Config::new(), || {
            let [a, b, c] = ["a", "b", "c"].map(Int::new_const);
            let cube = |v: &Int| Int::mul(&[v, v, v]);
            let solver = Tactic::new("smt").solver();
            solver.assert(Int::add(&[cube(&a), cube(&b), cube(&c)]).eq(Int::from_i64(42)));
            match check(&solver, &Bounds::new(Instant::now(), limit, None)) {
                Checked::Sat(_) => "sat".to_string(),
                Checked::Unsat => "unsat".to_string(),
                Checked::Timeout => Unknown::Timeout(limit).to_string(),
                Checked::Unknown(why) => why,
            }
        });
        let elapsed = start.elapsed();
        assert!(outcome.contains("timeout"), "{outcome}");
        assert!(elapsed < Duration::from_secs(5), "took {elapsed:?}");
        assert!(
            elapsed >= Duration::from_millis(900),
            "stopped early: {elapsed:?}"
        );
    }

    /// x > 1 over x in [0, 2], for the fake solvers below.
    fn query() -> (ExprPool, ExprId) {
        let mut pool = ExprPool::new();
        let x = pool.add_var("x", VarKind::State);
        let (xe, one) = (pool.var_ref(x), pool.num(1.0));
        let f = pool.binary(Op2::Gt, xe, one);
        (pool, f)
    }

    fn problem(pool: &ExprPool) -> Problem<'_> {
        let x = VarId(0);
        Problem {
            pool,
            states: vec![x],
            domain: vec![Some((0.0, 2.0))],
            periodic: vec![false],
            constraint: None,
        }
    }

    /// A solver that ignores every interrupt for 1.5 s (as z3 did on many
    /// trigonometric terms), then claims unsat. Short, because while it
    /// runs abandoned it holds one of the (core-many) abandoned slots that
    /// other tests' queries would wait for (at most their 10 s limit).
    fn stubborn(_: &Problem, _: ExprId, _: &Bounds, checks: &mut u32) -> SatOutcome {
        *checks += 1;
        std::thread::sleep(Duration::from_millis(1500));
        SatOutcome::Unsat
    }

    #[test]
    fn a_query_that_ignores_its_limit_is_abandoned_and_its_answer_dropped() {
        let (pool, f) = query();
        let limit = Duration::from_millis(200);
        let start = Instant::now();
        let ran = run_bounded(
            &problem(&pool),
            f,
            Bounds::new(start, limit, None),
            stubborn,
        );
        let took = start.elapsed();
        assert!(matches!(ran, Ran::Abandoned), "the late answer was used");
        // Wall cap 2 × 0.2 s, then the grace of 0.25 s.
        assert!(took >= limit * WALL_FACTOR, "gave up early: {took:?}");
        assert!(took < Duration::from_millis(1500), "took {took:?}");
    }

    #[test]
    fn the_run_deadline_cuts_a_running_query() {
        let (pool, f) = query();
        let start = Instant::now();
        let run = Some(start + Duration::from_millis(300));
        let bounds = Bounds::new(start, Duration::from_secs(60), run);
        let ran = run_bounded(&problem(&pool), f, bounds, stubborn);
        assert!(matches!(ran, Ran::Abandoned | Ran::Busy { .. }));
        assert!(start.elapsed() < Duration::from_millis(1400));
    }

    /// The real solver through the solver thread: the copy of the terms
    /// keeps the query (x > 1 on [0, 2] is satisfiable, x > 2 is not).
    #[test]
    fn answers_come_back_from_the_solver_thread() {
        let (pool, f) = query();
        let (x, two) = (pool.var_ref(VarId(0)), pool.num(2.0));
        let g = pool.binary(Op2::Gt, x, two);
        let limits = super::super::Limits {
            timeout: Duration::from_secs(20),
        };
        let p = problem(&pool);
        let (sat, _) = super::super::check_sat_with_stats(&p, f, &limits);
        assert!(matches!(sat, SatOutcome::Sat(_)), "{sat:?}");
        let (unsat, _) = super::super::check_sat_with_stats(&p, g, &limits);
        assert_eq!(unsat, SatOutcome::Unsat);
    }

    #[test]
    fn the_copy_has_the_same_terms() {
        let (pool, f) = query();
        let x = pool.var_ref(VarId(0));
        let s = pool.unary(crate::expr::Op1::Sin, x);
        let half = pool.num(0.5);
        let lt = pool.binary(Op2::Lt, s, half);
        let both = pool.and([f, lt]);
        let copy = OwnedQuery::copy(&problem(&pool), both);
        assert_eq!(copy.pool.len(), pool.topological(&[both]).len());
        assert_eq!(
            copy.pool.display(copy.formula).to_string(),
            pool.display(both).to_string()
        );
    }

    /// With as many abandoned threads running as cores, a new query waits
    /// for one to finish, and gives up at its own limit.
    #[test]
    fn the_cap_on_abandoned_threads_makes_queries_wait() {
        let cap = max_abandoned();
        let full = Abandoned {
            running: Mutex::new(cap),
            freed: Condvar::new(),
        };
        let start = Instant::now();
        let until = start + Duration::from_millis(200);
        assert_eq!(full.wait_for_room(Some(until)), Err(cap));
        assert!(start.elapsed() >= Duration::from_millis(200));
        std::thread::scope(|scope| {
            scope.spawn(|| {
                std::thread::sleep(Duration::from_millis(100));
                full.release();
            });
            let later = Instant::now() + Duration::from_secs(20);
            assert_eq!(full.wait_for_room(Some(later)), Ok(()));
        });
        assert_eq!(full.count(), cap - 1);
    }

    #[test]
    fn reason_names_the_limit() {
        assert_eq!(
            Unknown::Timeout(Duration::from_secs(3)).to_string(),
            format!("timeout after 3 s (raise {})", crate::knob::Knob::Timeout)
        );
        assert_eq!(
            Unknown::Timeout(Duration::from_millis(1500)).to_string(),
            format!("timeout after 1.5 s (raise {})", crate::knob::Knob::Timeout)
        );
    }
}
