//! Time limits. A watchdog thread waits for the check to finish or for the
//! budget to run out, whichever is first, and then interrupts the z3
//! context; the check returns unknown (a timeout). The budget is the z3
//! thread's CPU time (Linux: `pthread_getcpuclockid`), so load on a shared
//! machine does not turn decided queries into timeouts; a wall-clock cap of
//! `WALL_FACTOR` × the budget still bounds every query.
//!
//! Why not z3's `timeout` parameter: in z3 4.8.12 its timer (scoped_timer,
//! also behind tactics' `try_for`) can deadlock when it fires. So no z3
//! timer is ever armed (this is also why the solver is built from the
//! timer-free `qfnra-nlsat` tactic, not the default QF_NRA strategy).
//!
//! An interrupt leaves the context cancelled for good (z3 increments a
//! sticky cancel counter), so every query runs in a fresh context and no
//! interrupt can leak into the next query.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::{Duration, Instant};

use z3::{ContextHandle, Model, SatResult, Solver};

pub(crate) enum Checked {
    Sat(Model),
    Unsat,
    /// The deadline passed (the watchdog interrupted z3, or it had passed
    /// before the check started).
    Timeout,
    Unknown(String),
}

/// Runs `solver.check()`, interrupted at `deadline` (None: no limit).
/// `limit` is only used to word the timeout reason.
pub(crate) fn check(solver: &Solver, deadline: Option<Instant>, limit: Duration) -> Checked {
    let _ = limit; // the caller words the reason (smt::Unknown::Timeout)
    if deadline.is_some_and(|d| Instant::now() >= d) {
        return Checked::Timeout;
    }
    let ctx = solver.get_context();
    let handle = ctx.handle();
    let fired = AtomicBool::new(false);
    let (done, wait) = mpsc::channel::<()>();
    let result = std::thread::scope(|scope| {
        let (handle, fired) = (&handle, &fired);
        let clock = ThreadClock::current();
        scope.spawn(move || watch(handle, deadline, wait, fired, clock));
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

fn watch(
    handle: &ContextHandle,
    deadline: Option<Instant>,
    wait: mpsc::Receiver<()>,
    fired: &AtomicBool,
    clock: Option<ThreadClock>,
) {
    let Some(d) = deadline else {
        let _ = wait.recv();
        return;
    };
    let budget = d.saturating_duration_since(Instant::now());
    let timed_out = match clock {
        // The budget is the solver thread's CPU time, so that load on a
        // shared machine does not turn a decided query into a timeout; a
        // wall-clock cap of WALL_FACTOR × budget still bounds the query.
        Some(clock) => {
            let start_cpu = clock.now();
            let hard = Instant::now() + budget * WALL_FACTOR;
            loop {
                let step = POLL.min(hard.saturating_duration_since(Instant::now()));
                match wait.recv_timeout(step) {
                    Err(RecvTimeoutError::Timeout) => {}
                    _ => break false,
                }
                let used = clock.now().saturating_sub(start_cpu);
                if used >= budget || Instant::now() >= hard {
                    break true;
                }
            }
        }
        None => matches!(wait.recv_timeout(budget), Err(RecvTimeoutError::Timeout)),
    };
    if timed_out {
        fired.store(true, Ordering::SeqCst);
        handle.interrupt();
    }
}

/// How often the watchdog reads the solver thread's CPU clock.
const POLL: Duration = Duration::from_millis(10);
/// The wall-clock cap, as a multiple of the CPU budget.
const WALL_FACTOR: u32 = 4;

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
fn timeout_reason(limit: Duration) -> String {
    format!("timeout after {} s", limit.as_secs_f64())
}

#[cfg(test)]
mod tests {
    use super::*;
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
            match check(&solver, Some(Instant::now() + limit), limit) {
                Checked::Sat(_) => "sat".to_string(),
                Checked::Unsat => "unsat".to_string(),
                Checked::Timeout => timeout_reason(limit),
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

    #[test]
    fn reason_names_the_limit() {
        assert_eq!(timeout_reason(Duration::from_secs(3)), "timeout after 3 s");
        assert_eq!(
            timeout_reason(Duration::from_millis(1500)),
            "timeout after 1.5 s"
        );
    }
}
