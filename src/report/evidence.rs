//! How a report writes Monte Carlo evidence (`ctbt check --simulate N`):
//! the serialised form of [`crate::sim::evidence::Evidence`], field for
//! field (the report's compatibility promise; the simulator's types may
//! change freely).

use crate::sim::evidence as sim;
use indexmap::IndexMap;
use schemars::JsonSchema;
use serde::Serialize;

/// Exit times seen for one leaf: durations of maximal stays in Ω_i \ S_0.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct UnexpectedTransition {
    pub run: usize,
    pub t: f64,
    pub from: String,
    pub to: String,
    pub initial: IndexMap<String, f64>,
}

/// A stay in Ω_i \ S_0 longer than the τ_i the spec assumes.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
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
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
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

impl From<&sim::LeafExitTimes> for LeafExitTimes {
    fn from(e: &sim::LeafExitTimes) -> Self {
        LeafExitTimes {
            leaf: e.leaf.clone(),
            exits: e.exits,
            max_exit_time: e.max_exit_time,
            mean_exit_time: e.mean_exit_time,
            censored: e.censored,
            max_censored: e.max_censored,
        }
    }
}

impl From<&sim::UnexpectedTransition> for UnexpectedTransition {
    fn from(u: &sim::UnexpectedTransition) -> Self {
        UnexpectedTransition {
            run: u.run,
            t: u.t,
            from: u.from.clone(),
            to: u.to.clone(),
            initial: u.initial.clone(),
        }
    }
}

impl From<&sim::ContradictedAssumption> for ContradictedAssumption {
    fn from(c: &sim::ContradictedAssumption) -> Self {
        ContradictedAssumption {
            leaf: c.leaf.clone(),
            assumed_tau: c.assumed_tau,
            observed: c.observed,
            exited: c.exited,
            run: c.run,
            initial: c.initial.clone(),
        }
    }
}

impl From<&sim::ContradictedLeaf> for ContradictedLeaf {
    fn from(c: &sim::ContradictedLeaf) -> Self {
        ContradictedLeaf {
            leaf: c.leaf.clone(),
            assumed_tau: c.assumed_tau,
            runs: c.runs,
            observed: c.observed,
            exited: c.exited,
            run: c.run,
            initial: c.initial.clone(),
        }
    }
}

/// Each element converted.
fn all<'a, S: 'a, T: From<&'a S>>(items: &'a [S]) -> Vec<T> {
    items.iter().map(T::from).collect()
}

impl From<&sim::Evidence> for Evidence {
    fn from(e: &sim::Evidence) -> Self {
        Evidence {
            runs: e.runs,
            seed: e.seed,
            horizon: e.horizon,
            reached_success: e.reached_success,
            fraction_reached: e.fraction_reached,
            max_transitions: e.max_transitions,
            max_time_to_success: e.max_time_to_success,
            left_domain: e.left_domain,
            repulsive: e.repulsive,
            stopped: e.stopped,
            exit_times: all(&e.exit_times),
            transitions_checked: e.transitions_checked,
            unexpected_transition_count: e.unexpected_transition_count,
            unexpected_transitions: all(&e.unexpected_transitions),
            contradicted_assumption_count: e.contradicted_assumption_count,
            contradicted_assumptions: all(&e.contradicted_assumptions),
            contradicted_leaves: all(&e.contradicted_leaves),
        }
    }
}
