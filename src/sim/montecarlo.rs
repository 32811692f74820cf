//! Monte Carlo: runs from uniform samples of the domain box ∩ constraint,
//! in parallel, reproducible.
//!
//! Each run draws its initial state from its own generator, seeded by
//! (seed, run index) alone, so a result never depends on how runs were
//! spread over threads. The generator is SplitMix64 (Steele, Lea & Flood
//! 2014), written here: ten lines, stable across crate versions (a `rand`
//! upgrade cannot silently change which states a seed names), and good
//! enough to place initial states.

use super::field::{Registers, System};
use super::record::Run;
use super::{simulate_with, Settings, SimError};
use rayon::prelude::*;
use std::collections::HashSet;
use std::ops::ControlFlow;

/// Rejection sampling gives up after this many draws for one run.
pub const MAX_TRIES: usize = 100_000;

/// SplitMix64: a 64-bit state advanced by a Weyl sequence, then mixed.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl SplitMix64 {
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    /// The generator of run `run` under `seed`.
    pub fn for_run(seed: u64, run: u64) -> SplitMix64 {
        SplitMix64(mix(seed ^ mix(run.wrapping_mul(GOLDEN).wrapping_add(1))))
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(GOLDEN);
        mix(self.0)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// Every state's box, or the first state without one.
pub fn boxes(sys: &System) -> Result<Vec<(f64, f64)>, SimError> {
    sys.domain
        .iter()
        .zip(sys.state_names())
        .map(|(b, name)| b.ok_or_else(|| SimError::NoDomain(name.clone())))
        .collect()
}

/// The initial state of run `run`: uniform on the box, rejected until the
/// constraint holds.
pub fn sample_state(
    sys: &System,
    r: &mut Registers,
    boxes: &[(f64, f64)],
    seed: u64,
    run: u64,
) -> Result<Vec<f64>, SimError> {
    let mut rng = SplitMix64::for_run(seed, run);
    let mut x = vec![0.0; boxes.len()];
    for _ in 0..MAX_TRIES {
        for (xi, &(lo, hi)) in x.iter_mut().zip(boxes) {
            *xi = lo + rng.next_f64() * (hi - lo);
        }
        if sys.tree_state(r, &x).in_constraint {
            return Ok(x);
        }
    }
    Err(SimError::EmptyDomain(MAX_TRIES))
}

/// Most runs one Monte Carlo call makes (`simulate --samples`, `check
/// --simulate`). Memory does not grow with the number of runs (they are
/// streamed); the limit bounds the time (docs/limits.md).
pub const MAX_SAMPLES: usize = 1_000_000_000;

/// Runs made together before they are handed on, per thread: enough to
/// keep every thread busy between hand-overs, few enough that the runs in
/// flight stay a bounded amount of memory whatever `--samples` is. With
/// recorded trajectories (every step of a run) fewer are kept.
const CHUNK_PER_THREAD: usize = 64;
const CHUNK_PER_THREAD_RECORDING: usize = 2;

/// How a batch of runs ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunsEnded {
    /// Every run asked for was made, or `each` stopped them.
    Finished,
    /// The whole run's deadline (`crate::deadline`) passed: only the first
    /// this many runs were made (whole chunks, in index order).
    TimeLimit(usize),
}

/// `samples` runs on `jobs` threads, handed to `each` one at a time in
/// index order (so what `each` sees never depends on `jobs`); `each` may
/// stop the runs with `Break`. `progress` is called after each run. Only a
/// chunk of runs is held at a time, and no chunk starts after the run's
/// deadline.
pub fn for_each_run(
    sys: &System,
    settings: &Settings,
    samples: usize,
    seed: u64,
    jobs: usize,
    progress: Option<&(dyn Fn() + Sync)>,
    mut each: impl FnMut(usize, Run) -> ControlFlow<()>,
) -> Result<RunsEnded, SimError> {
    settings.validate()?;
    let boxes = boxes(sys)?;
    let jobs = jobs.max(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| SimError::Threads(jobs, e.to_string()))?;
    let per_thread = if settings.record_trajectory {
        CHUNK_PER_THREAD_RECORDING
    } else {
        CHUNK_PER_THREAD
    };
    let chunk = per_thread * jobs;
    let mut start = 0;
    while start < samples {
        if crate::deadline::run_deadline_passed() {
            return Ok(RunsEnded::TimeLimit(start));
        }
        let end = samples.min(start + chunk);
        let runs: Vec<Run> = pool.install(|| {
            (start..end)
                .into_par_iter()
                .map_init(
                    || sys.registers(),
                    |r, i| {
                        let x0 = sample_state(sys, r, &boxes, seed, i as u64)?;
                        let run = simulate_with(sys, r, &x0, settings);
                        if let Some(p) = progress {
                            p();
                        }
                        Ok(run)
                    },
                )
                .collect::<Result<_, SimError>>()
        })?;
        for (i, run) in (start..end).zip(runs) {
            if each(i, run).is_break() {
                return Ok(RunsEnded::Finished);
            }
        }
        start = end;
    }
    Ok(RunsEnded::Finished)
}

/// `samples` runs on `jobs` threads, all kept, in index order (for tests
/// and small samples; [`for_each_run`] streams).
pub fn monte_carlo(
    sys: &System,
    settings: &Settings,
    samples: usize,
    seed: u64,
    jobs: usize,
    progress: Option<&(dyn Fn() + Sync)>,
) -> Result<Vec<Run>, SimError> {
    let mut runs = Vec::with_capacity(samples.min(CHUNK_PER_THREAD * jobs.max(1)));
    for_each_run(sys, settings, samples, seed, jobs, progress, |_, run| {
        runs.push(run);
        ControlFlow::Continue(())
    })?;
    Ok(runs)
}

/// An observed change of active leaf that the prepares graph rules out.
#[derive(Clone, Debug, PartialEq)]
pub struct Unexpected {
    pub run: usize,
    pub t: f64,
    pub from: usize,
    pub to: usize,
}

/// What a set of runs shows together.
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub runs: usize,
    pub reached_success: usize,
    pub max_transitions: usize,
    pub max_time_to_success: Option<f64>,
    pub left_domain: usize,
    /// Runs that stopped early (step or event limit, step underflow).
    pub stopped: usize,
    /// Runs that met a repulsive surface point.
    pub repulsive: usize,
    pub unexpected_transitions: Vec<Unexpected>,
    /// Whether `unexpected_transitions` was checked (a graph was given).
    pub checked: bool,
}

/// Summarises `runs`; with `allowed` (leaf pairs (from, to) of the derived
/// prepares graph), lists every observed transition outside it.
pub fn summarise(runs: &[Run], allowed: Option<&HashSet<(usize, usize)>>) -> Summary {
    let mut s = Summariser::new(allowed);
    for (i, run) in runs.iter().enumerate() {
        s.add(i, run);
    }
    s.finish()
}

/// A [`Summary`] built one run at a time, in index order.
pub struct Summariser<'a> {
    allowed: Option<&'a HashSet<(usize, usize)>>,
    summary: Summary,
}

impl<'a> Summariser<'a> {
    pub fn new(allowed: Option<&'a HashSet<(usize, usize)>>) -> Summariser<'a> {
        Summariser {
            allowed,
            summary: Summary {
                runs: 0,
                reached_success: 0,
                max_transitions: 0,
                max_time_to_success: None,
                left_domain: 0,
                stopped: 0,
                repulsive: 0,
                unexpected_transitions: Vec::new(),
                checked: allowed.is_some(),
            },
        }
    }

    /// Adds run `index` (runs must come in index order).
    pub fn add(&mut self, index: usize, run: &Run) {
        let s = &mut self.summary;
        if let Some(allowed) = self.allowed {
            for tr in &run.transitions {
                if !allowed.contains(&(tr.from, tr.to)) {
                    s.unexpected_transitions.push(Unexpected {
                        run: index,
                        t: tr.t,
                        from: tr.from,
                        to: tr.to,
                    });
                }
            }
        }
        if let Some(t) = run.time_to_success {
            s.max_time_to_success = Some(s.max_time_to_success.map_or(t, |m| m.max(t)));
        }
        s.runs += 1;
        s.reached_success += usize::from(run.reached_success);
        s.max_transitions = s.max_transitions.max(run.transitions.len());
        s.left_domain += usize::from(run.left_domain);
        s.stopped += usize::from(run.stopped.is_some());
        s.repulsive += usize::from(!run.repulsive.is_empty());
    }

    /// The summary so far.
    pub fn summary(&self) -> &Summary {
        &self.summary
    }

    pub fn finish(self) -> Summary {
        self.summary
    }
}
