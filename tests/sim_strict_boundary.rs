//! Regression: a run that crosses into a strict (open) success set at an
//! event. The located event state lies exactly on the surface (y = 5 for
//! `y < 5`), where the strict predicate is false; the status that counts is
//! that of the side the flow enters. Before the fix the run reported "did
//! not reach success" although it ends at y = 4, deep inside.

use ctbt::sim::{simulate, Run, Settings, System};

/// ẏ = u, u = c − y: the flow settles at y = c.
fn run_from(y0: f64, equilibrium: f64) -> Run {
    let spec = format!(
        r#"{{"ctbt": 1, "name": "strict", "state": ["y"], "input": ["u"],
            "dynamics": {{"y": "u"}}, "domain": {{"y": [0, 10]}},
            "tree": "go",
            "leaves": {{"go": {{"control": {{"u": "{equilibrium} - y"}}, "success": "y < 5"}}}}}}"#
    );
    let model = ctbt::spec::parse_str(&spec, "strict.json").expect("test spec is valid");
    let sys = System::new(&ctbt::Design::new(model));
    simulate(&sys, &[y0], &Settings::default())
}

#[test]
fn crossing_into_a_strict_success_set_at_an_event_is_success() {
    // y(t) = 4 + 4 e^{−t} crosses y = 5 at t = ln 4.
    let run = run_from(8.0, 4.0);
    assert!(run.events >= 1, "the crossing is an event: {run:?}");
    assert!(
        run.reached_success,
        "y < 5 holds just after the crossing (the run ends at y = {:?})",
        run.final_state
    );
    let t = run.time_to_success.expect("a time to success");
    assert!((t - 4f64.ln()).abs() < 1e-6, "success at t = ln 4, got {t}");
}

#[test]
fn starting_on_the_boundary_of_a_strict_success_set_and_entering_it_is_success() {
    let run = run_from(5.0, 4.0);
    assert!(run.reached_success, "{run:?}");
    assert_eq!(run.time_to_success, Some(0.0));
}

#[test]
fn resting_on_the_boundary_of_a_strict_success_set_is_not_success() {
    // An equilibrium at y = 5 exactly: the state never enters y < 5.
    let run = run_from(5.0, 5.0);
    assert!(!run.reached_success, "{run:?}");
    // Approaching it from above never gets there either.
    let run = run_from(8.0, 5.0);
    assert!(!run.reached_success, "{run:?}");
}
