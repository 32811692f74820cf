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

/// `samples` runs on `jobs` threads; `progress` is called after each run.
/// Runs are returned in index order.
pub fn monte_carlo(
    sys: &System,
    settings: &Settings,
    samples: usize,
    seed: u64,
    jobs: usize,
    progress: Option<&(dyn Fn() + Sync)>,
) -> Result<Vec<Run>, SimError> {
    settings.validate()?;
    let boxes = boxes(sys)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| SimError::Threads(jobs, e.to_string()))?;
    pool.install(|| {
        (0..samples)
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
            .collect()
    })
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
    let mut unexpected = Vec::new();
    if let Some(allowed) = allowed {
        for (i, run) in runs.iter().enumerate() {
            for tr in &run.transitions {
                if !allowed.contains(&(tr.from, tr.to)) {
                    unexpected.push(Unexpected {
                        run: i,
                        t: tr.t,
                        from: tr.from,
                        to: tr.to,
                    });
                }
            }
        }
    }
    let max_time = runs
        .iter()
        .filter_map(|r| r.time_to_success)
        .fold(None, |m: Option<f64>, t| Some(m.map_or(t, |m| m.max(t))));
    Summary {
        runs: runs.len(),
        reached_success: runs.iter().filter(|r| r.reached_success).count(),
        max_transitions: runs.iter().map(|r| r.transitions.len()).max().unwrap_or(0),
        max_time_to_success: max_time,
        left_domain: runs.iter().filter(|r| r.left_domain).count(),
        stopped: runs.iter().filter(|r| r.stopped.is_some()).count(),
        repulsive: runs.iter().filter(|r| !r.repulsive.is_empty()).count(),
        unexpected_transitions: unexpected,
        checked: allowed.is_some(),
    }
}
