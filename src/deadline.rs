//! The whole run's deadline (the CLI's `--time-limit`): one per process,
//! read by every stage that does work the input can make long — solver
//! queries (`smt`), derivative passes and the abstraction's moves
//! (`dynamics`), and Monte Carlo runs (`sim`). Past it, each stops at its
//! next check and says so (an unknown, or fewer runs than asked).

use std::sync::OnceLock;
use std::time::Instant;

static RUN_DEADLINE: OnceLock<Instant> = OnceLock::new();

/// Sets the deadline of the whole run (once per process; later calls are
/// ignored).
pub fn set_run_deadline(deadline: Instant) {
    let _ = RUN_DEADLINE.set(deadline);
}

/// The deadline, if one was set.
pub fn run_deadline() -> Option<Instant> {
    RUN_DEADLINE.get().copied()
}

/// Whether the whole run's deadline has passed.
pub fn run_deadline_passed() -> bool {
    run_deadline().is_some_and(|d| Instant::now() >= d)
}
