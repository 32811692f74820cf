//! What every command does first and last: the common flags into settings,
//! the spec into a design, the output to `-o FILE` or standard output.
//! Below `commands`, `eval` and `simulate`, which all use it.

use super::output::emit_to;
use super::{CliError, Common};
use ctbt::checks::{self, Settings};
use ctbt::report::JsonError;
use ctbt::Design;
use std::path::Path;
use std::time::Duration;

/// The one place the common flags (`--timeout`, `--time-limit`, `--jobs`)
/// become settings; every command calls it before any work, whether or not
/// it ends up using them, so a bad flag is exit 2 everywhere.
pub(super) fn settings(common: &Common) -> Result<Settings, CliError> {
    if !(common.timeout.is_finite() && common.timeout > 0.0 && common.timeout <= 86_400.0) {
        return Err(CliError::Usage(format!(
            "error: --timeout {} is not a number of seconds in (0, 86400]",
            common.timeout
        )));
    }
    if !(common.time_limit.is_finite() && common.time_limit > 0.0 && common.time_limit <= 604_800.0)
    {
        return Err(CliError::Usage(format!(
            "error: --time-limit {} is not a number of seconds in (0, 604800]",
            common.time_limit
        )));
    }
    ctbt::set_run_deadline(std::time::Instant::now() + Duration::from_secs_f64(common.time_limit));
    let jobs = common
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 || jobs > 1024 {
        return Err(CliError::Usage(format!(
            "error: --jobs {jobs} must be between 1 and 1024"
        )));
    }
    let jobs = cap_jobs(jobs, common.quiet);
    Ok(Settings {
        timeout: Duration::from_secs_f64(common.timeout),
        jobs,
    })
}

/// Memory a solver thread may need (z3 contexts on hard queries).
const MEMORY_PER_JOB: u64 = 512 * 1024 * 1024;

/// `--jobs` capped by the available memory (Linux: MemAvailable), with a
/// warning unless `quiet`: one z3 context per job.
fn cap_by_memory(jobs: usize, quiet: bool) -> usize {
    let available = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
                .map(|kb| kb * 1024)
        });
    let Some(bytes) = available else { return jobs };
    let fit = usize::try_from((bytes / MEMORY_PER_JOB).max(1)).unwrap_or(usize::MAX);
    if jobs > fit {
        if !quiet {
            say!(
                "warning: --jobs {jobs} needs more memory than is available ({} MiB); using {fit}",
                bytes / (1024 * 1024)
            );
        }
        fit
    } else {
        jobs
    }
}

/// `--jobs` above the available cores is capped, with a warning unless
/// `quiet` (`-q` prints nothing but errors).
fn cap_jobs(jobs: usize, quiet: bool) -> usize {
    let jobs = cap_by_memory(jobs, quiet);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if jobs > cores {
        if !quiet {
            say!(
                "warning: --jobs {jobs} is more than the {cores} available core(s); using {cores}"
            );
        }
        cores
    } else {
        jobs
    }
}

pub(super) fn load(path: &Path) -> Result<Design, CliError> {
    let model = ctbt::spec::load(path)?;
    for w in &model.warnings {
        say!(
            "warning: {} ({}:{}:{} at {})",
            w.message,
            w.file,
            w.pos.line,
            w.pos.column,
            w.path
        );
    }
    let design = Design::new(model);
    // A cyclic claimed `prepares` order is bad input for every command.
    checks::claimed_order(&design)?;
    Ok(design)
}

/// The command's output to `-o FILE` (written atomically) or standard output.
pub(super) fn emit(common: &Common, text: &str) -> Result<(), CliError> {
    emit_to(common.output.as_deref(), common.quiet, text)
}

/// A document the report could not serialise: exit code 2 with its
/// message, never an empty document.
pub(super) fn json_error(e: JsonError) -> CliError {
    CliError::Usage(e.to_string())
}

/// The finite number `value` gives `name` in a `name=value,...` flag
/// (`--from`, `--params`).
pub(super) fn finite_value(flag: &str, name: &str, value: &str) -> Result<f64, CliError> {
    value
        .trim()
        .parse()
        .ok()
        .filter(|v: &f64| v.is_finite())
        .ok_or_else(|| {
            CliError::Usage(format!(
                "error: {flag}: `{}` is not a finite number (for `{name}`)",
                value.trim()
            ))
        })
}
