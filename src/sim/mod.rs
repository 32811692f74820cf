//! Simulation of the closed loop ẋ = f(x, u_0(x)) as a Filippov system:
//! evidence, never proof.
//!
//! A run integrates one smooth field at a time (the active leaf's, in the
//! mode its controller's switches are in) with Dormand–Prince 5(4)
//! (`rk`), samples every surface on which that field could change on the
//! dense output of each step and stops at the earliest crossing
//! (`events`), then decides what the surface does (`sliding`): the
//! flow crosses it, slides along it on the Filippov convex combination, or
//! it is repulsive. Periodic variables wrap at their box; leaving the
//! domain box ∩ constraint ends the run. [`monte_carlo`] runs many in
//! parallel from seeded uniform samples; [`evidence()`] condenses them for a
//! report. How runs are written (JSON, text, the trajectory CSV of `ctbt
//! simulate --trajectories`) is `report`'s alone (`report::simulation`).
//!
//! Invariants: the design is compiled once ([`System::new`]); evaluating a
//! field allocates nothing; a Monte Carlo result depends on the seed and
//! the run index only, never on the number of threads.
//!
//! ```
//! use ctbt::sim::{simulate, Settings, System};
//! let spec = r#"{"ctbt": 1, "name": "thermostat", "state": ["x"], "input": ["u"],
//!   "params": {"T": 20}, "dynamics": {"x": "u"}, "domain": {"x": [0, 40]},
//!   "tree": {"fallback": [{"sequence": ["too_cold", "heat"]}, "cool"]},
//!   "leaves": {"too_cold": {"condition": "x <= T"},
//!              "heat": {"control": {"u": "1"}, "success": "x >= T"},
//!              "cool": {"control": {"u": "-1"}, "success": "x <= T"}}}"#;
//! let design = ctbt::Design::new(ctbt::spec::parse_str(spec, "t.json").unwrap());
//! let sys = System::new(&design);
//! let run = simulate(&sys, &[10.0], &Settings::default());
//! assert!((run.time_to_success.unwrap() - 10.0).abs() < 1e-9);
//! assert_eq!(run.sliding.len(), 1); // on x = 20 from t = 10 to the horizon
//! ```

pub(crate) mod events;
pub(crate) mod evidence;
pub(crate) mod field;
pub(crate) mod kernel;
pub(crate) mod montecarlo;
pub(crate) mod record;
pub(crate) mod rk;
mod run;
pub(crate) mod sliding;

pub use evidence::{
    condense, evidence, ContradictedAssumption, ContradictedLeaf, Evidence, LeafExitTimes,
    UnexpectedTransition,
};
pub use field::{Discrete, Registers, System};
pub use montecarlo::{
    for_each_run, monte_carlo, sample_state, summarise, RunsEnded, SplitMix64, Summariser, Summary,
    Unexpected, MAX_SAMPLES,
};
pub use record::{Repulsion, Run, Sample, SlidingSpan, Transition, Visit};
pub use rk::Tolerances;

/// How runs are integrated.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Simulated time per run.
    pub horizon: f64,
    pub tolerances: Tolerances,
    /// Largest step; default horizon / 100 (bounds how far apart the event
    /// samples can be).
    pub max_step: Option<f64>,
    /// Dense-output samples per step at which event functions are checked.
    pub event_samples: usize,
    /// Event times are located to this times max(1, |t|).
    pub event_tolerance: f64,
    pub max_steps: usize,
    /// Bounds the work of a chattering or Zeno run.
    pub max_events: usize,
    pub record_trajectory: bool,
    /// End a run when the root first succeeds.
    pub stop_at_success: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            horizon: 30.0,
            tolerances: Tolerances::default(),
            max_step: None,
            event_samples: 4,
            event_tolerance: 1e-12,
            max_steps: 1_000_000,
            max_events: 100_000,
            record_trajectory: false,
            stop_at_success: false,
        }
    }
}

impl Settings {
    /// Rejects values no run can use (the CLI reports these as exit 2).
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |what: &str, v: f64| {
            SimError::BadSettings(format!("{what} = {v} is not a positive finite number"))
        };
        if !(self.horizon.is_finite() && self.horizon > 0.0) {
            return Err(bad("horizon", self.horizon));
        }
        for (what, v) in [
            ("rtol", self.tolerances.rtol),
            ("atol", self.tolerances.atol),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(what, v));
            }
        }
        if let Some(h) = self.max_step {
            if !(h.is_finite() && h > 0.0) {
                return Err(bad("max_step", h));
            }
        }
        Ok(())
    }
}

/// Why a simulation could not start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("state `{0}` has no domain box; sampling needs one for every state (add it under \"domain\")")]
    NoDomain(String),
    #[error("no sampled state satisfies the constraint ({0} tries); is the domain box ∩ constraint empty?")]
    EmptyDomain(usize),
    #[error("{0}")]
    BadSettings(String),
    #[error("cannot start {0} worker threads: {1}")]
    Threads(usize, String),
}

/// One run from `x0` (model state order) with fresh registers.
pub fn simulate(sys: &System, x0: &[f64], settings: &Settings) -> Run {
    let mut r = sys.registers();
    simulate_with(sys, &mut r, x0, settings)
}

pub use run::simulate_with;
