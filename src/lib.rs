//! ctbt verifies continuous-time behavior trees (Sprague & Ögren, IEEE
//! Control Systems Letters 2022) with proofs or counterexample states.
//!
//! The stages, in data-flow order: [`spec`] reads and validates a design,
//! the [`Tree`] numbers it and computes the pathways, [`Regions`] are the
//! operating-region formulas, [`checks`] decides the proof obligations (with
//! the SMT layer and [`eval`]), and [`report`] presents the verdicts.
//!
//! ```
//! use ctbt::{analyse, Design, Settings, Verdict};
//!
//! let spec = r#"{"ctbt": 1, "name": "thermostat", "state": ["x"], "input": ["u"],
//!   "params": {"T": 20}, "dynamics": {"x": "u"}, "domain": {"x": [0, 40]},
//!   "tree": {"fallback": [{"sequence": ["too_cold", "heat"]}, "cool"]},
//!   "leaves": {"too_cold": {"condition": "x <= T"},
//!              "heat": {"control": {"u": "1"}, "success": "x >= T"},
//!              "cool": {"control": {"u": "-1"}, "success": "x <= T"}}}"#;
//! let design = Design::new(ctbt::spec::parse_str(spec, "thermostat.json").unwrap());
//! let analysis = analyse(&design, &Settings::default());
//! let p: Vec<&str> = analysis.active_leaves.iter().map(|&k| design.model.leaves[k].name.as_str()).collect();
//! assert_eq!(p, ["heat", "cool"]);
//! let verdict = |name: &str| analysis.checks.iter().find(|c| c.name == name).unwrap().verdict;
//! // Unique Filippov solutions: the two fields slide attractively at x = T ...
//! assert_eq!(verdict("theorem3.surface"), Verdict::Proved);
//! // ... and cool certainly crosses into heat's surface x = T, leaving
//! // Λ_cool (H1 refuted with a certified witness); heat → cool stands for
//! // the sliding, so the cycle leaves acyclicity unknown, never proved.
//! assert_eq!(verdict("theorem4.invariance"), Verdict::Proved); // heat's
//! let cool = analysis.checks.iter()
//!     .find(|c| c.name == "theorem4.invariance" && c.subject == ["cool"]).unwrap();
//! assert_eq!(cool.verdict, Verdict::Refuted);
//! assert_eq!(verdict("theorem4.acyclic"), Verdict::Unknown);
//! ```

// The public API: a few namespaces, each curating its own items in its
// mod.rs, and the names a library user needs most re-exported below. The
// internal stages are crate-private; tests/api_invariants.rs lists every
// `pub mod` with the reason it is public.

// Proof obligations and verdicts: [`analyse`] and its variants.
pub mod checks;
// Pointwise evaluation of states: statuses, active leaf, fields.
pub mod eval;
// The expression language: every term of a [`Model`] lives in its pool.
pub mod expr;
// BehaviorTree.CPP XML to a spec.
pub mod import;
// Phase portraits and timelines as SVG (and PNG).
pub mod plot;
// The report (a compatibility promise): JSON, text, SARIF, HTML, graphs, rows, schemas.
pub mod report;
// The Filippov simulator and Monte Carlo evidence (its own `Settings`).
pub mod sim;
// Reading a spec ([`load`], [`parse_str`], diagnostics) and the states `ctbt eval` reads.
pub mod spec;

mod deadline;
mod design;
mod dynamics;
mod knob;
mod regions;
mod smt;
mod tree;

pub use checks::{
    analyse, analyse_checked, apply_evidence, Analysis, Check, CheckKind, Settings, Severity,
    Verdict,
};
pub use deadline::set_run_deadline;
pub use design::Design;
pub use dynamics::abstraction::{Abstraction, Target};
pub use dynamics::graph::Prepares;
pub use dynamics::solve::SolverSettings;
pub use regions::Regions;
pub use report::Report;
pub use smt::queries_started;
pub use spec::{load, parse_str, Model, SpecError};
pub use tree::{Status, Tree};

/// Internal stages re-exported for this crate's own integration tests,
/// benches and examples, which test the simulator's kernel and integrator,
/// the SMT layer and the abstraction directly. Not API: hidden from the
/// docs, no compatibility promise.
#[doc(hidden)]
pub mod internals {
    /// Decimal comparison of the bounds' upward rounding.
    pub mod checks {
        pub use crate::checks::upward::{decimal_ge, is_its_decimal};
    }
    /// Numbers for reading: bounds short and rounded outward, points in
    /// their shortest round-trip form.
    pub mod decimal {
        pub use crate::expr::decimal::{lower_short, shortest, upper_short, SHORT_DIGITS};
    }
    /// Atoms, modes and surfaces of the abstraction.
    pub mod dynamics {
        pub use crate::dynamics::abstraction::state_vars;
        pub use crate::dynamics::field_switches;
        pub use crate::dynamics::modes::{all_modes, specialise};
        pub use crate::dynamics::surface::{Sign, SignMemo, SurfaceTable};
    }
    /// The flags that messages name.
    pub mod knob {
        pub use crate::knob::Knob;
    }
    /// The f64 meaning of every operation.
    pub mod scalar {
        pub use crate::expr::scalar::*;
    }
    /// The simulator's kernel and integrator.
    pub mod sim {
        pub use crate::sim::kernel::Kernel;
        pub use crate::sim::rk::{integrate, Dopri5};
    }
    /// The z3 layer.
    pub mod smt {
        pub use crate::smt::{
            check_sat, check_sat_by_solver, check_sat_with_stats, decide_by_sweep, engine_name,
            Certificate, Limits, Problem, SatOutcome,
        };
    }
}
