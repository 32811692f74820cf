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
    /// The leaf i.
    pub leaf: String,
    /// Stays that ended by leaving Ω_i \ S_0.
    pub exits: usize,
    /// The longest of those stays, in seconds (null without exits).
    pub max_exit_time: Option<f64>,
    /// Their mean, in seconds (null without exits).
    pub mean_exit_time: Option<f64>,
    /// Stays cut off by the end of a run (a lower bound on the exit time).
    pub censored: usize,
    /// The longest censored stay, in seconds (null without any).
    pub max_censored: Option<f64>,
}

/// A transition the derived prepares graph says cannot happen.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct UnexpectedTransition {
    /// The run's index (0-based; the same seed gives the same runs).
    pub run: usize,
    /// The simulated time of the switch, in seconds.
    pub t: f64,
    /// The leaf active before the switch.
    pub from: String,
    /// The leaf active after it.
    pub to: String,
    /// The run's start state, by state variable.
    pub initial: IndexMap<String, f64>,
}

/// A stay in Ω_i \ S_0 longer than the τ_i the spec assumes.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct ContradictedAssumption {
    /// The leaf whose assumed τ was exceeded.
    pub leaf: String,
    /// The τ the spec assumes, in seconds.
    pub assumed_tau: f64,
    /// How long the stay in Ω_i \ S_0 lasted, in seconds.
    pub observed: f64,
    /// False when the run ended still inside (the stay is even longer).
    pub exited: bool,
    /// The run's index.
    pub run: usize,
    /// The run's start state, by state variable.
    pub initial: IndexMap<String, f64>,
}

/// Per leaf whose assumed τ some run exceeded: how many runs did, and the
/// longest such stay (the witness a refutation cites).
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct ContradictedLeaf {
    /// The leaf whose assumed τ some run exceeded.
    pub leaf: String,
    /// The τ the spec assumes, in seconds.
    pub assumed_tau: f64,
    /// Runs with a stay in Ω_i \ S_0 longer than τ.
    pub runs: usize,
    /// The longest stay observed, in run `run` from `initial`.
    pub observed: f64,
    /// False when that run ended still inside.
    pub exited: bool,
    /// The run of the longest stay.
    pub run: usize,
    /// Its start state, by state variable.
    pub initial: IndexMap<String, f64>,
}

/// What a Monte Carlo sample of the design shows.
#[derive(Clone, Debug, PartialEq, Serialize, JsonSchema)]
pub struct Evidence {
    /// How many runs were made (`--simulate N`).
    pub runs: usize,
    /// Present only when the run's time limit (`--time-limit`) ended the
    /// sample early: the runs asked for, of which only the first `runs`
    /// were made.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub runs_asked: Option<usize>,
    /// The seed of the start states (`--seed`).
    pub seed: u64,
    /// The simulated time per run, in seconds (`--horizon`).
    pub horizon: f64,
    /// Runs that reached S_0, the root's success region.
    pub reached_success: usize,
    /// `reached_success / runs`.
    pub fraction_reached: f64,
    /// The most switches of active leaf seen in one run.
    pub max_transitions: usize,
    /// The longest time to S_0 seen, in seconds (null if no run reached it).
    pub max_time_to_success: Option<f64>,
    /// Runs that left the analysed space.
    pub left_domain: usize,
    /// Runs that met a repulsive surface point.
    pub repulsive: usize,
    /// Runs stopped by a step or event limit.
    pub stopped: usize,
    /// Per leaf: the stays seen in Ω_i \ S_0.
    pub exit_times: Vec<LeafExitTimes>,
    /// Whether a prepares graph was given to check transitions against.
    pub transitions_checked: bool,
    /// Switches of active leaf the derived prepares graph excludes: must be
    /// 0 (anything else is a bug in ctbt, and the gate fails).
    pub unexpected_transition_count: usize,
    /// Those switches (at most 100 listed; the count is complete).
    pub unexpected_transitions: Vec<UnexpectedTransition>,
    /// Stays longer than an assumed τ.
    pub contradicted_assumption_count: usize,
    /// Those stays (at most 100 listed; the count is complete).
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
            runs_asked: (e.asked > e.runs).then_some(e.asked),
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
