//! Monte Carlo evidence for a report: how often and how fast runs reach
//! S_0, the exit times observed per leaf, and the two cross-checks that
//! must fail loudly — transitions the prepares graph rules out, and exit
//! times longer than an assumed τ. Evidence is never a proof.
//!
//! Plain data: `report::evidence` decides how a report writes it.

use super::montecarlo::{for_each_run, Summariser};
use super::record::Run;
use super::{Settings, SimError, System};
use crate::design::Design;
use indexmap::IndexMap;
use std::collections::HashSet;
use std::ops::ControlFlow;

/// At most this many witnesses of each kind are listed (the counts are
/// always complete).
pub const MAX_LISTED: usize = 100;

/// Exit times seen for one leaf: durations of maximal stays in Ω_i \ S_0.
#[derive(Clone, Debug, PartialEq)]
pub struct LeafExitTimes {
    pub leaf: String,
    /// Stays that ended by leaving Ω_i \ S_0.
    pub exits: usize,
    pub max_exit_time: Option<f64>,
    pub mean_exit_time: Option<f64>,
    /// Stays cut off by the end of a run (a lower bound on the exit time).
    pub censored: usize,
    pub max_censored: Option<f64>,
}

/// A transition the derived prepares graph says cannot happen.
#[derive(Clone, Debug, PartialEq)]
pub struct UnexpectedTransition {
    pub run: usize,
    pub t: f64,
    pub from: String,
    pub to: String,
    pub initial: IndexMap<String, f64>,
}

/// A stay in Ω_i \ S_0 longer than the τ_i the spec assumes.
#[derive(Clone, Debug, PartialEq)]
pub struct ContradictedAssumption {
    pub leaf: String,
    pub assumed_tau: f64,
    pub observed: f64,
    /// False when the run ended still inside (the stay is even longer).
    pub exited: bool,
    pub run: usize,
    pub initial: IndexMap<String, f64>,
}

/// Per leaf whose assumed τ some run exceeded: how many runs did, and the
/// longest such stay (the witness a refutation cites).
#[derive(Clone, Debug, PartialEq)]
pub struct ContradictedLeaf {
    pub leaf: String,
    pub assumed_tau: f64,
    /// Runs with a stay in Ω_i \ S_0 longer than τ.
    pub runs: usize,
    /// The longest stay observed, in run `run` from `initial`.
    pub observed: f64,
    /// False when that run ended still inside.
    pub exited: bool,
    pub run: usize,
    pub initial: IndexMap<String, f64>,
}

/// What a Monte Carlo sample of the design shows.
#[derive(Clone, Debug, PartialEq)]
pub struct Evidence {
    /// Runs made: fewer than asked only when the run's time limit passed.
    pub runs: usize,
    /// Runs asked for.
    pub asked: usize,
    pub seed: u64,
    pub horizon: f64,
    pub reached_success: usize,
    pub fraction_reached: f64,
    pub max_transitions: usize,
    pub max_time_to_success: Option<f64>,
    pub left_domain: usize,
    /// Runs that met a repulsive surface point.
    pub repulsive: usize,
    /// Runs stopped by a step or event limit.
    pub stopped: usize,
    pub exit_times: Vec<LeafExitTimes>,
    /// Whether a prepares graph was given to check transitions against.
    pub transitions_checked: bool,
    pub unexpected_transition_count: usize,
    pub unexpected_transitions: Vec<UnexpectedTransition>,
    pub contradicted_assumption_count: usize,
    pub contradicted_assumptions: Vec<ContradictedAssumption>,
    /// One entry per contradicted leaf, complete (extension): the runs
    /// that contradict it and its longest stay.
    pub contradicted_leaves: Vec<ContradictedLeaf>,
}

/// Runs `samples` simulations (seeded, on `jobs` threads) and condenses
/// them as they come: memory does not grow with `samples`.
/// `allowed_transitions` are the (from, to) leaf pairs of the derived
/// prepares graph; `assumed_tau[k]` the τ assumed for leaf k, if any.
pub fn evidence(
    design: &Design,
    samples: usize,
    seed: u64,
    horizon: f64,
    jobs: usize,
    allowed_transitions: Option<&HashSet<(usize, usize)>>,
    assumed_tau: &[Option<f64>],
) -> Result<Evidence, SimError> {
    let sys = System::new(design);
    let settings = Settings {
        horizon,
        ..Settings::default()
    };
    let mut condenser = Condenser::new(&sys, allowed_transitions, assumed_tau);
    for_each_run(&sys, &settings, samples, seed, jobs, None, |i, run| {
        condenser.add(i, &run);
        ControlFlow::Continue(())
    })?;
    Ok(condenser.finish(seed, horizon, samples))
}

/// [`evidence`] from runs already made.
pub fn condense(
    sys: &System,
    runs: &[Run],
    seed: u64,
    horizon: f64,
    allowed: Option<&HashSet<(usize, usize)>>,
    assumed_tau: &[Option<f64>],
) -> Evidence {
    let mut condenser = Condenser::new(sys, allowed, assumed_tau);
    for (i, run) in runs.iter().enumerate() {
        condenser.add(i, run);
    }
    condenser.finish(seed, horizon, runs.len())
}

/// Exit-time statistics of one leaf, accumulated run by run.
#[derive(Clone, Debug, Default)]
struct ExitTally {
    exits: usize,
    max_exit: Option<f64>,
    /// Sum of the exited stays, in run then visit order.
    total_exit: f64,
    censored: usize,
    max_censored: Option<f64>,
}

fn max_of(m: Option<f64>, d: f64) -> Option<f64> {
    Some(m.map_or(d, |m| m.max(d)))
}

impl ExitTally {
    fn add(&mut self, v: &super::Visit) {
        let d = v.duration();
        if v.exited {
            self.exits += 1;
            self.max_exit = max_of(self.max_exit, d);
            self.total_exit += d;
        } else {
            self.censored += 1;
            self.max_censored = max_of(self.max_censored, d);
        }
    }

    fn report(&self, name: &str) -> LeafExitTimes {
        LeafExitTimes {
            leaf: name.to_string(),
            exits: self.exits,
            max_exit_time: self.max_exit,
            mean_exit_time: (self.exits > 0).then(|| self.total_exit / self.exits as f64),
            censored: self.censored,
            max_censored: self.max_censored,
        }
    }
}

/// [`Evidence`] built one run at a time, in index order, keeping only the
/// counts, the per-leaf tallies and the first [`MAX_LISTED`] witnesses.
pub struct Condenser<'a> {
    sys: &'a System,
    assumed_tau: &'a [Option<f64>],
    summary: Summariser<'a>,
    /// Initial states of the listed unexpected transitions.
    unexpected_initial: Vec<IndexMap<String, f64>>,
    exit_times: Vec<ExitTally>,
    contradicted_count: usize,
    contradicted: Vec<ContradictedAssumption>,
    per_leaf: Vec<Option<ContradictedLeaf>>,
}

impl<'a> Condenser<'a> {
    pub fn new(
        sys: &'a System,
        allowed: Option<&'a HashSet<(usize, usize)>>,
        assumed_tau: &'a [Option<f64>],
    ) -> Condenser<'a> {
        let leaves = sys.leaf_names().len();
        Condenser {
            sys,
            assumed_tau,
            summary: Summariser::new(allowed),
            unexpected_initial: Vec::new(),
            exit_times: vec![ExitTally::default(); leaves],
            contradicted_count: 0,
            contradicted: Vec::new(),
            per_leaf: vec![None; leaves],
        }
    }

    /// Adds run `index` (runs must come in index order).
    pub fn add(&mut self, index: usize, run: &Run) {
        self.summary.add(index, run);
        let listed = self
            .summary
            .summary()
            .unexpected_transitions
            .len()
            .min(MAX_LISTED);
        while self.unexpected_initial.len() < listed {
            self.unexpected_initial.push(initial_of(self.sys, run));
        }
        for v in &run.visits {
            if let Some(tally) = self.exit_times.get_mut(v.leaf) {
                tally.add(v);
            }
        }
        self.contradictions(index, run);
    }

    /// One witness per (run, leaf): that run's longest stay above τ; and
    /// per leaf the number of such runs and the longest stay of all.
    fn contradictions(&mut self, i: usize, run: &Run) {
        let leaves = self.sys.leaf_names().len();
        for (k, tau) in self.assumed_tau.iter().enumerate().take(leaves) {
            let Some(tau) = *tau else { continue };
            let worst = run
                .visits
                .iter()
                .filter(|v| v.leaf == k && v.duration() > tau)
                .max_by(|a, b| a.duration().total_cmp(&b.duration()));
            let Some(v) = worst else { continue };
            self.contradicted_count += 1;
            let name = &self.sys.leaf_names()[k];
            let entry = self.per_leaf[k].get_or_insert_with(|| ContradictedLeaf {
                leaf: name.clone(),
                assumed_tau: tau,
                runs: 0,
                observed: f64::NEG_INFINITY,
                exited: v.exited,
                run: i,
                initial: IndexMap::new(),
            });
            entry.runs += 1;
            if v.duration() > entry.observed {
                entry.observed = v.duration();
                entry.exited = v.exited;
                entry.run = i;
                entry.initial = initial_of(self.sys, run);
            }
            if self.contradicted.len() < MAX_LISTED {
                self.contradicted.push(ContradictedAssumption {
                    leaf: name.clone(),
                    assumed_tau: tau,
                    observed: v.duration(),
                    exited: v.exited,
                    run: i,
                    initial: initial_of(self.sys, run),
                });
            }
        }
    }

    pub fn finish(self, seed: u64, horizon: f64, asked: usize) -> Evidence {
        let names = self.sys.leaf_names();
        let summary = self.summary.finish();
        let unexpected = summary
            .unexpected_transitions
            .iter()
            .zip(self.unexpected_initial)
            .map(|(u, initial)| UnexpectedTransition {
                run: u.run,
                t: u.t,
                from: names[u.from].clone(),
                to: names[u.to].clone(),
                initial,
            })
            .collect();
        let runs = summary.runs;
        Evidence {
            runs,
            asked,
            seed,
            horizon,
            reached_success: summary.reached_success,
            fraction_reached: if runs == 0 {
                0.0
            } else {
                summary.reached_success as f64 / runs as f64
            },
            max_transitions: summary.max_transitions,
            max_time_to_success: summary.max_time_to_success,
            left_domain: summary.left_domain,
            repulsive: summary.repulsive,
            stopped: summary.stopped,
            exit_times: self
                .exit_times
                .iter()
                .zip(names)
                .map(|(t, name)| t.report(name))
                .collect(),
            transitions_checked: summary.checked,
            unexpected_transition_count: summary.unexpected_transitions.len(),
            unexpected_transitions: unexpected,
            contradicted_assumption_count: self.contradicted_count,
            contradicted_assumptions: self.contradicted,
            contradicted_leaves: self.per_leaf.into_iter().flatten().collect(),
        }
    }
}

fn initial_of(sys: &System, run: &Run) -> IndexMap<String, f64> {
    sys.state_names()
        .iter()
        .cloned()
        .zip(run.initial.iter().copied())
        .collect()
}
