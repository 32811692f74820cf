//! What must hold before an analysis means anything, and what evidence
//! overrides after it.
//!
//! - A claimed `prepares` order must be a partial order: a cycle in it is
//!   bad input (a diagnostic at `prepares[i]`, exit code 2 in the CLI).
//! - The analysed space, domain box ∩ `constraint`, must be non-empty, and
//!   so must P: over an empty space every obligation is vacuously true, so
//!   a "proved" would state nothing. One solver query decides it before the
//!   analysis (unsat ⇒ a diagnostic at `constraint`, or at `domain` when
//!   there is no constraint); an unknown answer lets the analysis run (its
//!   checks then say what they could not decide).
//! - Simulation that contradicts an assumed exit time refutes it
//!   ([`apply_evidence`]): evidence wins over assumptions.

use super::{
    recompute_bounds, solve_all, theorem4, Analysis, CheckKind, Engine, Settings, Verdict,
};
use crate::design::Design;
use crate::sim::evidence::Evidence;
use crate::spec::source::index_path;
use crate::spec::{Diagnostic, SpecError};

/// The claimed order is acyclic and the analysed space is non-empty.
pub fn preflight(design: &Design, settings: &Settings) -> Result<(), SpecError> {
    claimed_order(design)?;
    analysed_space(design, settings)
}

/// [`preflight`], [`super::analyse`], and an empty P refused as bad input.
pub fn analyse_checked(design: &Design, settings: &Settings) -> Result<Analysis, SpecError> {
    preflight(design, settings)?;
    let analysis = super::analyse(design, settings);
    if analysis.active_leaves.is_empty() {
        return Err(empty_space(
            design,
            "no leaf has a non-empty operating region (P is empty)",
        ));
    }
    Ok(analysis)
}

fn diagnostic(design: &Design, path: &str, message: String, help: Option<String>) -> SpecError {
    SpecError {
        diagnostics: vec![Diagnostic {
            file: design.model.file.clone(),
            pos: design.model.source.nearest(path),
            path: path.to_string(),
            message,
            help,
            snippet: None,
        }],
    }
}

/// A cyclic claimed `prepares` order is refused, naming a pair on the cycle.
/// (Part of [`preflight`]; the CLI also calls it when loading any spec.)
pub fn claimed_order(design: &Design) -> Result<(), SpecError> {
    let Some(cycle) = theorem4::claimed_cycle(&design.model) else {
        return Ok(());
    };
    let m = &design.model;
    let index = m
        .prepares
        .iter()
        .position(|&(a, b)| a == cycle[0] && b == cycle[1])
        .unwrap_or(0);
    let names: Vec<&str> = cycle.iter().map(|&k| m.leaves[k].name.as_str()).collect();
    Err(diagnostic(
        design,
        &index_path("prepares", index),
        format!(
            "the claimed `prepares` order is cyclic: {}; an order ≤_f must be a partial order",
            names.join(" → ")
        ),
        Some("remove a pair of the cycle (each pair is [before, after])".into()),
    ))
}

fn empty_space(design: &Design, why: &str) -> SpecError {
    let (path, help) = if design.model.constraint.is_some() {
        (
            "constraint",
            "the `constraint` has no state inside the `domain` box: check its bounds against the box",
        )
    } else {
        ("domain", "give every `domain` interval lo ≤ hi")
    };
    diagnostic(
        design,
        path,
        format!("the analysed space (domain box ∩ constraint) is empty: {why}; every proof over it would be vacuous"),
        Some(help.into()),
    )
}

/// One solver query: is domain box ∩ constraint non-empty?
fn analysed_space(design: &Design, settings: &Settings) -> Result<(), SpecError> {
    let everything = design.model.pool.bool(true);
    let answer = solve_all(design, &[everything], settings);
    match answer.first().map(|a| &a.answer) {
        Some(crate::dynamics::solve::Answer::No) => {
            Err(empty_space(design, "no state satisfies it"))
        }
        _ => Ok(()),
    }
}

/// Applies Monte Carlo evidence to an analysis: an assumed exit time that a
/// simulated run exceeded becomes an *unknown* `theorem4.exit_time` (engine
/// `simulation`, the run's initial state as witness, the observed stay in
/// the detail), its τ unknown, and N and t′ are recomputed (so t′ is
/// unknown). Not refuted: a simulated run is evidence, not a state
/// certified over the reals (an event located just on a strict boundary
/// can misjudge a status), and the gate fails on the unknown anyway.
pub fn apply_evidence(design: &Design, analysis: &mut Analysis, evidence: &Evidence) {
    let names = design.model.state_names();
    let mut changed = false;
    for c in &evidence.contradicted_leaves {
        let Some(leaf) = design.model.leaves.iter().position(|l| l.name == c.leaf) else {
            continue;
        };
        let Some(check) = analysis.checks.iter_mut().find(|k| {
            k.name == CheckKind::Theorem4ExitTime
                && k.verdict == Verdict::Assumed
                && k.subject.first() == Some(&c.leaf)
        }) else {
            continue;
        };
        let witness: Vec<f64> = names
            .iter()
            .map(|n| c.initial.get(&n.to_string()).copied().unwrap_or(f64::NAN))
            .collect();
        let still = if c.exited {
            ""
        } else {
            " and was still there when the run ended"
        };
        check.verdict = Verdict::Unknown;
        check.engine = Engine::Simulation;
        check.detail = format!(
            "τ = {} assumed by the spec, but the simulated run {} from {} stayed {} in Ω_{} \\ S_0{still} (simulation evidence: {} of {} runs exceeded τ, seed {}); the assumption is not trusted — give a certificate, or a larger τ",
            crate::expr::decimal::shortest(c.assumed_tau),
            c.run,
            super::format_state(design, &witness),
            crate::expr::decimal::lower_short(c.observed),
            c.leaf,
            c.runs,
            evidence.runs,
            evidence.seed,
        );
        check.witness = Some(witness);
        // A simulated start state: evidence, certified by nothing.
        check.provenance = None;
        if let Some(t) = analysis.tau.get_mut(leaf) {
            *t = (None, Verdict::Unknown);
        }
        changed = true;
    }
    if changed {
        recompute_bounds(analysis);
    }
}
