//! Monte Carlo evidence for a report: how often and how fast runs reach
//! S_0, the exit times observed per leaf, and the two cross-checks that
//! must fail loudly — transitions the prepares graph rules out, and exit
//! times longer than an assumed τ. Evidence is never a proof.

use super::montecarlo::{monte_carlo, summarise};
use super::record::Run;
use super::{Settings, SimError, System};
use crate::design::Design;
use indexmap::IndexMap;
use serde::Serialize;
use std::collections::HashSet;

/// At most this many witnesses of each kind are listed (the counts are
/// always complete).
pub const MAX_LISTED: usize = 100;

/// Exit times seen for one leaf: durations of maximal stays in Ω_i \ S_0.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct UnexpectedTransition {
    pub run: usize,
    pub t: f64,
    pub from: String,
    pub to: String,
    pub initial: IndexMap<String, f64>,
}

/// A stay in Ω_i \ S_0 longer than the τ_i the spec assumes.
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, schemars::JsonSchema)]
pub struct Evidence {
    pub runs: usize,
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
/// them. `allowed_transitions` are the (from, to) leaf pairs of the derived
/// prepares graph; `assumed_tau[k]` the τ assumed for leaf k, if any.
pub fn evidence(
    design: &mut Design,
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
    let runs = monte_carlo(&sys, &settings, samples, seed, jobs, None)?;
    Ok(condense(
        &sys,
        &runs,
        seed,
        horizon,
        allowed_transitions,
        assumed_tau,
    ))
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
    let summary = summarise(runs, allowed);
    let names = sys.leaf_names();
    let initial = |i: usize| -> IndexMap<String, f64> {
        sys.state_names()
            .iter()
            .cloned()
            .zip(runs[i].initial.iter().copied())
            .collect()
    };
    let unexpected = summary
        .unexpected_transitions
        .iter()
        .take(MAX_LISTED)
        .map(|u| UnexpectedTransition {
            run: u.run,
            t: u.t,
            from: names[u.from].clone(),
            to: names[u.to].clone(),
            initial: initial(u.run),
        })
        .collect();
    let (contradicted_count, contradicted, contradicted_leaves) =
        contradictions(sys, runs, assumed_tau, &initial);
    Evidence {
        runs: runs.len(),
        seed,
        horizon,
        reached_success: summary.reached_success,
        fraction_reached: if runs.is_empty() {
            0.0
        } else {
            summary.reached_success as f64 / runs.len() as f64
        },
        max_transitions: summary.max_transitions,
        max_time_to_success: summary.max_time_to_success,
        left_domain: summary.left_domain,
        repulsive: summary.repulsive,
        stopped: summary.stopped,
        exit_times: (0..names.len())
            .map(|k| exit_times(runs, k, &names[k]))
            .collect(),
        transitions_checked: summary.checked,
        unexpected_transition_count: summary.unexpected_transitions.len(),
        unexpected_transitions: unexpected,
        contradicted_assumption_count: contradicted_count,
        contradicted_assumptions: contradicted,
        contradicted_leaves,
    }
}

fn exit_times(runs: &[Run], leaf: usize, name: &str) -> LeafExitTimes {
    let visits = runs
        .iter()
        .flat_map(|r| r.visits.iter())
        .filter(|v| v.leaf == leaf);
    let (done, cut): (Vec<_>, Vec<_>) = visits.partition(|v| v.exited);
    let max = |vs: &[&super::Visit]| {
        vs.iter()
            .map(|v| v.duration())
            .fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.max(d))))
    };
    let mean = (!done.is_empty())
        .then(|| done.iter().map(|v| v.duration()).sum::<f64>() / done.len() as f64);
    LeafExitTimes {
        leaf: name.to_string(),
        exits: done.len(),
        max_exit_time: max(&done),
        mean_exit_time: mean,
        censored: cut.len(),
        max_censored: max(&cut),
    }
}

/// One witness per (run, leaf): that run's longest stay above τ; and per
/// leaf the number of such runs and the longest stay of all.
fn contradictions(
    sys: &System,
    runs: &[Run],
    assumed_tau: &[Option<f64>],
    initial: &dyn Fn(usize) -> IndexMap<String, f64>,
) -> (usize, Vec<ContradictedAssumption>, Vec<ContradictedLeaf>) {
    let mut count = 0;
    let mut out = Vec::new();
    let mut per_leaf: Vec<Option<ContradictedLeaf>> = vec![None; sys.leaf_names().len()];
    for (i, run) in runs.iter().enumerate() {
        for (k, tau) in assumed_tau.iter().enumerate().take(sys.leaf_names().len()) {
            let Some(tau) = *tau else { continue };
            let worst = run
                .visits
                .iter()
                .filter(|v| v.leaf == k && v.duration() > tau)
                .max_by(|a, b| a.duration().total_cmp(&b.duration()));
            let Some(v) = worst else { continue };
            count += 1;
            let entry = per_leaf[k].get_or_insert_with(|| ContradictedLeaf {
                leaf: sys.leaf_names()[k].clone(),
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
                entry.initial = initial(i);
            }
            if out.len() < MAX_LISTED {
                out.push(ContradictedAssumption {
                    leaf: sys.leaf_names()[k].clone(),
                    assumed_tau: tau,
                    observed: v.duration(),
                    exited: v.exited,
                    run: i,
                    initial: initial(i),
                });
            }
        }
    }
    (count, out, per_leaf.into_iter().flatten().collect())
}
