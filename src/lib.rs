//! ctbt verifies continuous-time behavior trees (Sprague & Ögren, IEEE
//! Control Systems Letters 2022) with proofs or counterexample states.
//!
//! The stages, in data-flow order: [`spec`] reads and validates a design,
//! [`tree`] numbers it and computes the pathways, [`regions`] builds the
//! operating-region formulas, [`checks`] decides the proof obligations (with
//! [`smt`] and [`eval`]), and [`report`] presents the verdicts.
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
//! let mut design = Design::new(ctbt::spec::parse_str(spec, "thermostat.json").unwrap());
//! let analysis = analyse(&mut design, &Settings::default());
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

pub mod checks;
pub mod design;
pub mod dynamics;
pub mod eval;
pub mod expr;
pub mod import;
pub mod plot;
pub mod regions;
pub mod report;
pub mod sim;
pub mod smt;
pub mod spec;
pub mod tree;

pub use checks::{analyse, Analysis, Check, Settings, Severity, Verdict};
pub use design::Design;
pub use report::Report;
pub use spec::{load, Model, SpecError};
