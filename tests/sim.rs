//! The simulation layer: integrator accuracy, event location, Filippov
//! sliding, periodic wrap and domain exit, Monte Carlo reproducibility,
//! the CLI, and Monte Carlo against the derived prepares graph.

mod common;
use common::*;

use ctbt::eval::{Point, PointEvaluator};
use ctbt::internals::sim::{integrate, Dopri5};
use ctbt::sim::Tolerances;
use ctbt::sim::{monte_carlo, simulate, summarise, Run, Settings, System};
use std::collections::HashSet;

fn design_of(text: &str) -> ctbt::Design {
    ctbt::Design::new(ctbt::spec::parse_str(text, "test.json").expect("test spec is valid"))
}

fn system_of(text: &str) -> System {
    System::new(&design_of(text))
}

fn shipped(name: &str) -> ctbt::Design {
    ctbt::Design::new(ctbt::spec::load(&spec(name)).expect("shipped spec loads"))
}

fn leaf(sys: &System, name: &str) -> usize {
    sys.leaf_names()
        .iter()
        .position(|n| n == name)
        .expect("leaf exists")
}

/// A one-leaf spec: states, dynamics (u unused), domain.
fn autonomous(states: &[(&str, &str, f64, f64)], extra: &str) -> String {
    let names: Vec<String> = states.iter().map(|s| format!("\"{}\"", s.0)).collect();
    let dynamics: Vec<String> = states
        .iter()
        .map(|s| format!("\"{}\": \"{}\"", s.0, s.1))
        .collect();
    let domain: Vec<String> = states
        .iter()
        .map(|s| format!("\"{}\": [{}, {}]", s.0, s.2, s.3))
        .collect();
    format!(
        r#"{{"ctbt": 1, "name": "t", "state": [{}], "input": ["u"], "dynamics": {{{}}}, "domain": {{{}}}, {extra}
           "tree": "only", "leaves": {{"only": {{"control": {{"u": "0"}}, "success": "false"}}}}}}"#,
        names.join(", "),
        dynamics.join(", "),
        domain.join(", ")
    )
}

// ---------------------------------------------------------------- accuracy

#[test]
fn dopri5_matches_exponential_decay() {
    let tol = Tolerances {
        rtol: 1e-10,
        atol: 1e-12,
    };
    let y = integrate(
        &mut |_, y: &[f64], dy: &mut [f64]| dy[0] = -y[0],
        0.0,
        &[1.0],
        5.0,
        tol,
    )
    .unwrap();
    assert!((y[0] - (-5.0f64).exp()).abs() < 1e-10, "y(5) = {}", y[0]);
}

#[test]
fn dopri5_harmonic_oscillator_and_dense_output() {
    let tol = Tolerances {
        rtol: 1e-10,
        atol: 1e-12,
    };
    let mut f = |_: f64, y: &[f64], dy: &mut [f64]| {
        dy[0] = y[1];
        dy[1] = -y[0];
    };
    let mut rk = Dopri5::new(2, tol);
    rk.restart(0.0, &[1.0, 0.0]);
    let t_end = 20.0 * std::f64::consts::PI;
    let mut worst_dense: f64 = 0.0;
    let mut out = [0.0; 2];
    while rk.t() < t_end {
        let step = rk.step(&mut f, t_end).unwrap();
        for k in 1..8 {
            let t = step.t0 + (step.t1 - step.t0) * k as f64 / 8.0;
            rk.dense_at(t, &mut out);
            worst_dense = worst_dense
                .max((out[0] - t.cos()).abs())
                .max((out[1] + t.sin()).abs());
        }
    }
    let y = rk.y();
    assert!(
        (y[0] - 1.0).abs() < 1e-8 && y[1].abs() < 1e-8,
        "after 10 periods: {y:?}"
    );
    // The 4th-order interpolant is less accurate than the steps themselves
    // but far below the tolerance that matters for event location.
    assert!(worst_dense < 1e-7, "dense output error {worst_dense}");
    assert!(rk.accepted < 2000, "{} steps", rk.accepted);
}

#[test]
fn dopri5_error_scales_with_tolerance() {
    let err = |rtol: f64| {
        let tol = Tolerances {
            rtol,
            atol: rtol * 1e-2,
        };
        let y = integrate(
            &mut |_, y: &[f64], dy: &mut [f64]| dy[0] = y[0] * (1.0 - y[0]),
            0.0,
            &[0.1],
            10.0,
            tol,
        )
        .unwrap();
        let exact = 1.0 / (1.0 + 9.0 * (-10.0f64).exp());
        (y[0] - exact).abs()
    };
    let (coarse, fine) = (err(1e-4), err(1e-9));
    assert!(
        fine < 1e-8 && fine < coarse / 100.0,
        "coarse {coarse}, fine {fine}"
    );
}

#[test]
fn simulator_follows_a_linear_spec() {
    let sys = system_of(&autonomous(
        &[("p", "v", -10.0, 10.0), ("v", "-p", -10.0, 10.0)],
        "",
    ));
    let run = simulate(
        &sys,
        &[1.0, 0.0],
        &Settings {
            horizon: 7.0,
            ..Settings::default()
        },
    );
    let (p, v) = (run.final_state[0], run.final_state[1]);
    assert!(
        (p - 7f64.cos()).abs() < 1e-7 && (v + 7f64.sin()).abs() < 1e-7,
        "{p} {v}"
    );
    assert_eq!(run.t_end, 7.0);
    assert!(!run.left_domain && run.stopped.is_none());
}

// ------------------------------------------------------------------ events

/// ẋ = rate·x or 1, leaf `outside` where `cond` holds, `inside` elsewhere.
fn two_leaf(dynamics: &str, cond: &str, lo: f64, hi: f64) -> String {
    format!(
        r#"{{"ctbt": 1, "name": "t", "state": ["x"], "input": ["u"], "dynamics": {{"x": "{dynamics}"}},
            "domain": {{"x": [{lo}, {hi}]}},
            "tree": {{"fallback": [{{"sequence": ["c", "outside"]}}, "inside"]}},
            "leaves": {{"c": {{"condition": "{cond}"}},
                       "outside": {{"control": {{"u": "1"}}, "success": "false"}},
                       "inside": {{"control": {{"u": "1"}}, "success": "false"}}}}}}"#
    )
}

#[test]
fn crossing_between_steps_is_located() {
    // ẋ = −x from 1 crosses x = 0.5 at t = ln 2.
    let sys = system_of(&two_leaf("-x", "x > 0.5", -1.0, 2.0));
    let run = simulate(
        &sys,
        &[1.0],
        &Settings {
            horizon: 3.0,
            ..Settings::default()
        },
    );
    assert_eq!(run.transitions.len(), 1, "{:?}", run.transitions);
    let tr = &run.transitions[0];
    assert_eq!(
        (tr.from, tr.to),
        (leaf(&sys, "outside"), leaf(&sys, "inside"))
    );
    assert!((tr.t - 2f64.ln()).abs() < 1e-9, "t = {}", tr.t);
    assert!((run.final_state[0] - (-3.0f64).exp()).abs() < 1e-8);
}

#[test]
fn double_crossing_inside_one_long_step_is_found() {
    // ẋ = 1 is integrated exactly, so steps grow to the 10-unit cap; the
    // band 5.30 < x < 5.31 is entered and left within a single step.
    let sys = system_of(&two_leaf("u", "(x - 5.3)*(x - 5.31) >= 0", 0.0, 100.0));
    let settings = Settings {
        horizon: 30.0,
        max_step: Some(10.0),
        event_samples: 4,
        record_trajectory: true,
        ..Settings::default()
    };
    let run = simulate(&sys, &[1.0], &settings);
    // The step in which both crossings were found began more than a unit
    // before the band (the trajectory records step ends and events).
    let before = run
        .trajectory
        .iter()
        .filter(|s| s.t < 4.3 - 1e-9)
        .map(|s| s.t)
        .fold(0.0, f64::max);
    assert!(
        before < 3.3,
        "last step end before the band at t = {before}"
    );
    let times: Vec<f64> = run.transitions.iter().map(|t| t.t).collect();
    assert_eq!(times.len(), 2, "{:?}", run.transitions);
    assert!(
        (times[0] - 4.30).abs() < 1e-9 && (times[1] - 4.31).abs() < 1e-9,
        "{times:?}"
    );
    assert!(
        run.steps < 12,
        "the band was not inside one long step ({} steps)",
        run.steps
    );
}

#[test]
fn fast_oscillating_surface_is_not_skipped() {
    // sin(40 y) > 0.999 holds on windows of width ≈ 0.0022 every 0.157;
    // each is entered and left — 2 transitions per window. Steps are the
    // default horizon/100 = 0.02 (ẏ = 1 is integrated exactly), samples
    // 0.005 apart: every window hides between two samples and is found by
    // the search of the dip. (A period shorter than the sample spacing
    // would alias; `max_step` bounds that.)
    let spec = r#"{"ctbt": 1, "name": "t", "state": ["y"], "input": ["u"], "dynamics": {"y": "1"},
        "domain": {"y": [-10, 10]},
        "tree": {"fallback": [{"sequence": ["c", "peak"]}, "rest"]},
        "leaves": {"c": {"condition": "sin(40*y) > 0.999"},
                   "peak": {"control": {"u": "0"}, "success": "false"},
                   "rest": {"control": {"u": "0"}, "success": "false"}}}"#;
    let sys = system_of(spec);
    let run = simulate(
        &sys,
        &[0.0],
        &Settings {
            horizon: 2.0,
            ..Settings::default()
        },
    );
    assert!(
        run.steps < 160,
        "{} steps: windows were stepped through, not found in steps",
        run.steps
    );
    // Peaks of sin(40y) at y = (π/2 + 2πk)/40: k = 0..12 lie in [0, 2].
    let windows = (0..)
        .take_while(|k| {
            (std::f64::consts::FRAC_PI_2 + 2.0 * std::f64::consts::PI * *k as f64) / 40.0 < 2.0
        })
        .count();
    assert_eq!(
        run.transitions.len(),
        2 * windows,
        "{} transitions for {windows} windows",
        run.transitions.len()
    );
    for pair in run.transitions.chunks(2) {
        let width = pair[1].t - pair[0].t;
        let expect = 2.0 * (0.999f64).acos() / 40.0;
        assert!(
            (width - expect).abs() < 1e-9,
            "window width {width} vs {expect}"
        );
    }
}

// ----------------------------------------------------------------- sliding

#[test]
fn thermostat_slides_at_the_setpoint_without_chattering() {
    let design = shipped("thermostat.json");
    let sys = System::new(&design);
    let run = simulate(&sys, &[10.0], &Settings::default());
    let t_arrive = run.time_to_success.expect("reaches S_0 at x = T");
    assert!((t_arrive - 10.0).abs() < 1e-9, "arrives at {t_arrive}");
    assert_eq!(run.sliding.len(), 1, "{:?}", run.sliding);
    let slide = &run.sliding[0];
    assert!(
        (slide.t_start - 10.0).abs() < 1e-9 && slide.t_end == 30.0,
        "{slide:?}"
    );
    assert_eq!(slide.leaves, vec![leaf(&sys, "heat"), leaf(&sys, "cool")]);
    assert!((run.final_state[0] - 20.0).abs() < 1e-12);
    assert!(run.steps < 1000, "{} steps: chattering", run.steps);
    assert!(run.transitions.is_empty(), "{:?}", run.transitions);
    // From above: cool until x = T, then the tree picks heat on the surface.
    let down = simulate(&sys, &[30.0], &Settings::default());
    assert_eq!(down.transitions.len(), 1);
    assert!((down.transitions[0].t - 10.0).abs() < 1e-9);
    assert_eq!(down.sliding.len(), 1);
}

const SLIDE_2D: &str = r#"{"ctbt": 1, "name": "slide", "state": ["x", "y"], "input": ["u"],
    "dynamics": {"x": "u + 0.5*sin(y)", "y": "1"},
    "domain": {"x": [-10, 10], "y": [-100, 100]},
    "tree": {"fallback": [{"sequence": ["positive", "push_down"]}, "push_up"]},
    "leaves": {"positive": {"condition": "x > 0"},
               "push_down": {"control": {"u": "-1"}, "success": "false"},
               "push_up": {"control": {"u": "1"}, "success": "false"}}}"#;

/// The t solving x₀ − t + 0.5(cos y₀ − cos(y₀ + t)) = 0, by bisection.
fn arrival(x0: f64, y0: f64) -> f64 {
    let f = |t: f64| x0 - t + 0.5 * (y0.cos() - (y0 + t).cos());
    let (mut a, mut b) = (0.0, 4.0 * x0 + 2.0);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if f(m) > 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

fn assert_slides_on_x_zero(spec: &str, x0: f64, y0: f64) -> Run {
    let sys = system_of(spec);
    let settings = Settings {
        horizon: 20.0,
        record_trajectory: true,
        ..Settings::default()
    };
    let run = simulate(&sys, &[x0, y0], &settings);
    let t_hit = arrival(x0, y0);
    assert_eq!(run.sliding.len(), 1, "{:?}", run.sliding);
    assert!(
        (run.sliding[0].t_start - t_hit).abs() < 1e-7,
        "slides from {} , expected {t_hit}",
        run.sliding[0].t_start
    );
    assert_eq!(run.sliding[0].t_end, 20.0);
    for s in run.trajectory.iter().filter(|s| s.t > t_hit + 1e-6) {
        assert!(s.state[0].abs() < 1e-9, "x = {} at t = {}", s.state[0], s.t);
    }
    assert!(
        (run.final_state[1] - (y0 + 20.0)).abs() < 1e-9,
        "y advances at rate 1"
    );
    assert!(run.steps < 500, "{} steps", run.steps);
    run
}

#[test]
fn sliding_on_a_tree_surface_matches_the_known_solution() {
    let run = assert_slides_on_x_zero(SLIDE_2D, 1.0, 0.3);
    assert!(run.transitions.len() <= 1, "{:?}", run.transitions);
}

#[test]
fn sliding_on_a_controller_switch_matches_the_known_solution() {
    // The same system with the switch inside one controller: u = −sgn(x).
    let spec = r#"{"ctbt": 1, "name": "slide", "state": ["x", "y"], "input": ["u"],
        "dynamics": {"x": "u + 0.5*sin(y)", "y": "1"},
        "domain": {"x": [-10, 10], "y": [-100, 100]},
        "tree": "smc", "leaves": {"smc": {"control": {"u": "-sgn(x)"}, "success": "false"}}}"#;
    let run = assert_slides_on_x_zero(spec, 0.7, -1.0);
    assert!(run.transitions.is_empty());
}

#[test]
fn slide_ends_when_alpha_reaches_zero() {
    // ẋ = −sgn(x) + 1.5 sin y, ẏ = 1 from (0, 0): sliding while
    // |1.5 sin y| < 1; at sin y = 2/3 the upper field stops pushing back
    // (α = 0) and the state leaves into x > 0.
    let spec = SLIDE_2D.replace("0.5*sin(y)", "1.5*sin(y)");
    let sys = system_of(&spec);
    let run = simulate(
        &sys,
        &[0.0, 0.0],
        &Settings {
            horizon: 2.0,
            ..Settings::default()
        },
    );
    assert!(!run.sliding.is_empty(), "{run:?}");
    let exit = (2.0f64 / 3.0).asin();
    assert!(
        run.sliding[0].t_start == 0.0 && (run.sliding[0].t_end - exit).abs() < 1e-8,
        "{:?} vs exit at {exit}",
        run.sliding
    );
    // After leaving, x > 0 with ẋ = −1 + 1.5 sin y > 0 until sin y = 2/3 again.
    assert!(run.final_state[0] > 0.1, "{:?}", run.final_state);
}

#[test]
fn repulsive_surface_is_reported_and_the_tree_decides() {
    // x > 0 pushes right, x ≤ 0 pushes left: x = 0 repels. At x = 0 the
    // tree picks push_left (x > 0 is false there).
    let spec = r#"{"ctbt": 1, "name": "t", "state": ["x"], "input": ["u"], "dynamics": {"x": "u"},
        "domain": {"x": [-100, 100]},
        "tree": {"fallback": [{"sequence": ["right_side", "push_right"]}, "push_left"]},
        "leaves": {"right_side": {"condition": "x > 0"},
                   "push_right": {"control": {"u": "1"}, "success": "false"},
                   "push_left": {"control": {"u": "-1"}, "success": "false"}}}"#;
    let sys = system_of(spec);
    let run = simulate(
        &sys,
        &[0.0],
        &Settings {
            horizon: 5.0,
            ..Settings::default()
        },
    );
    assert_eq!(run.repulsive.len(), 1, "{run:?}");
    assert!(
        (run.final_state[0] + 5.0).abs() < 1e-9,
        "{:?}",
        run.final_state
    );
    assert!(run.sliding.is_empty());
}

#[test]
fn sliding_agrees_with_a_fine_euler_reference() {
    // A published-pendulum run that slides on δ = ε_a (seen in Monte Carlo):
    // the event-driven Filippov solution against forward Euler on the raw,
    // chattering closed loop with a tiny step.
    let design = shipped("pendulum-published.json");
    let sys = System::new(&design);
    let x0 = [2.6543930734703656, 0.9449526582630732];
    let horizon = 4.0;
    let run = simulate(
        &sys,
        &x0,
        &Settings {
            horizon,
            ..Settings::default()
        },
    );
    assert!(!run.sliding.is_empty(), "this start slides: {run:?}");
    let mut evaluator = PointEvaluator::new(&design);
    let fields = ctbt::eval::FieldEvaluator::new(&design);
    let mut point = Point::new(&design);
    let (mut x, dt) = (x0.to_vec(), 2e-5);
    for _ in 0..(horizon / dt).round() as usize {
        evaluator.evaluate(&x, &mut point);
        let (_, flow) = fields.evaluate(point.active, &x);
        for i in 0..2 {
            x[i] += dt * flow[i];
        }
    }
    let wrap = |a: f64| {
        (a + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI
    };
    let (dth, dom) = (wrap(run.final_state[0] - x[0]), run.final_state[1] - x[1]);
    assert!(
        dth.abs() < 2e-3 && dom.abs() < 2e-3,
        "event-driven {:?} vs Euler {x:?}",
        run.final_state
    );
}

// ------------------------------------------------------- periodic, domain

#[test]
fn periodic_state_wraps_and_atoms_see_the_wrap() {
    let spec = r#"{"ctbt": 1, "name": "t", "state": ["th"], "input": ["u"], "dynamics": {"th": "1"},
        "domain": {"th": [-3.141592653589793, 3.141592653589793]}, "periodic": ["th"],
        "tree": {"fallback": [{"sequence": ["upper", "a"]}, "b"]},
        "leaves": {"upper": {"condition": "th > 0"},
                   "a": {"control": {"u": "0"}, "success": "false"},
                   "b": {"control": {"u": "0"}, "success": "false"}}}"#;
    let sys = system_of(spec);
    let run = simulate(
        &sys,
        &[3.0],
        &Settings {
            horizon: 1.0,
            ..Settings::default()
        },
    );
    let expect = 4.0 - 2.0 * std::f64::consts::PI;
    assert!(
        (run.final_state[0] - expect).abs() < 1e-9,
        "{:?}",
        run.final_state
    );
    assert!(!run.left_domain);
    // th > 0 turns false at the wrap (t = π − 3): a → b there.
    assert_eq!(run.transitions.len(), 1, "{:?}", run.transitions);
    assert!((run.transitions[0].t - (std::f64::consts::PI - 3.0)).abs() < 1e-9);
    // Initial states outside the box are wrapped into it.
    let run = simulate(
        &sys,
        &[3.0 + 2.0 * std::f64::consts::PI],
        &Settings {
            horizon: 0.1,
            ..Settings::default()
        },
    );
    assert!(
        (run.final_state[0] - 3.1).abs() < 1e-9,
        "{:?}",
        run.final_state
    );
}

#[test]
fn leaving_the_box_ends_the_run() {
    let sys = system_of(&autonomous(&[("x", "1", 0.0, 10.0)], ""));
    let run = simulate(&sys, &[5.0], &Settings::default());
    assert!(run.left_domain);
    assert!(
        (run.t_end - 5.0).abs() < 1e-6 && (run.final_state[0] - 10.0).abs() < 1e-6,
        "{run:?}"
    );
}

#[test]
fn leaving_the_constraint_ends_the_run() {
    let sys = system_of(&autonomous(
        &[("x", "1", 0.0, 10.0)],
        r#""constraint": "x < 8","#,
    ));
    let run = simulate(&sys, &[5.0], &Settings::default());
    assert!(run.left_domain && (run.t_end - 3.0).abs() < 1e-9, "{run:?}");
    // A start outside the constraint leaves at once.
    let run = simulate(&sys, &[9.0], &Settings::default());
    assert!(run.left_domain && run.t_end == 0.0);
}

#[test]
fn approaching_a_closed_face_is_not_leaving() {
    // ḃ = 4(1 − b) tends to the face b = 1 of [0, 1] and never crosses it.
    let sys = system_of(&autonomous(&[("b", "4*(1 - b)", 0.0, 1.0)], ""));
    let run = simulate(&sys, &[0.5], &Settings::default());
    assert!(!run.left_domain && run.t_end == 30.0, "{run:?}");
}

// ------------------------------------------------------ tree and evidence

/// Every formula the simulator compiles, on a shipped spec: predicates,
/// constraint, closed loops, their switching surfaces and mode fields.
fn formulas(design: &ctbt::Design) -> Vec<ctbt::expr::ExprId> {
    let mut roots: Vec<_> = design
        .model
        .leaves
        .iter()
        .flat_map(|l| [l.success, l.failure])
        .collect();
    roots.extend(design.model.constraint);
    for k in 0..design.model.leaves.len() {
        let (field, switches) = ctbt::internals::dynamics::field_switches(design, k);
        roots.extend(&field);
        roots.extend(switches.iter().map(|s| s.g));
        for mode in ctbt::internals::dynamics::all_modes(switches.len().min(4)) {
            let mut mode = mode;
            mode.resize(switches.len(), 1);
            roots.extend(ctbt::internals::dynamics::specialise(
                &design.model.pool,
                &field,
                &switches,
                &mode,
            ));
        }
    }
    roots
}

#[test]
fn kernels_are_bit_identical_to_programs() {
    for name in [
        "thermostat.json",
        "kitchen.json",
        "pendulum-published.json",
        "pendulum-repaired.json",
    ] {
        let design = shipped(name);
        let roots = formulas(&design);
        let program = ctbt::expr::Program::compile(&design.model.pool, &roots);
        let kernel =
            ctbt::internals::sim::Kernel::compile(&design.model.pool, &roots, &design.model.states);
        let mut vars = ctbt::eval::parameter_values(&design);
        let mut regs = vec![0.0; kernel.slots()];
        let mut rng = ctbt::sim::SplitMix64::new(9);
        for _ in 0..500 {
            // Some states on round values, where comparisons tie.
            let x: Vec<f64> = design
                .model
                .domain
                .iter()
                .map(|b| {
                    let (lo, hi) = b.unwrap();
                    let u = rng.next_f64();
                    if u < 0.2 {
                        (lo + (hi - lo) * (u * 25.0).floor() / 5.0).clamp(lo, hi)
                    } else {
                        lo + u * (hi - lo)
                    }
                })
                .collect();
            for (v, xi) in design.model.states.iter().zip(&x) {
                vars[v.index()] = *xi;
            }
            let want = program.eval(&vars);
            kernel.run(&x, &mut regs);
            for (k, w) in want.iter().enumerate() {
                let got = kernel.output(&regs, k);
                assert!(
                    got.to_bits() == w.to_bits() || (got.is_nan() && w.is_nan()),
                    "{name}: {} at {x:?}: kernel {got} vs program {w}",
                    design.model.pool.display(roots[k])
                );
            }
        }
    }
}

#[test]
fn tree_state_agrees_with_the_point_evaluator() {
    let design = shipped("kitchen.json");
    let sys = System::new(&design);
    let mut evaluator = PointEvaluator::new(&design);
    let mut point = Point::new(&design);
    let mut r = sys.registers();
    let mut rng = ctbt::sim::SplitMix64::new(5);
    for _ in 0..2000 {
        let x: Vec<f64> = design
            .model
            .domain
            .iter()
            .map(|b| {
                let (lo, hi) = b.unwrap();
                lo + rng.next_f64() * (hi - lo)
            })
            .collect();
        evaluator.evaluate(&x, &mut point);
        let ts = sys.tree_state(&mut r, &x);
        assert_eq!(ts.active, point.active, "at {x:?}");
        assert_eq!(ts.root, point.node_status[0], "at {x:?}");
    }
}

#[test]
fn tree_state_agrees_with_the_point_evaluator_on_random_trees() {
    for seed in 0..40 {
        let design = common::random::random_design(seed, 8);
        let sys = System::new(&design);
        let mut evaluator = PointEvaluator::new(&design);
        let mut point = Point::new(&design);
        let mut r = sys.registers();
        let mut g = common::random::Gen(seed + 1000);
        for _ in 0..300 {
            let x = common::random::sample(&mut g);
            evaluator.evaluate(&x, &mut point);
            let ts = sys.tree_state(&mut r, &x);
            assert_eq!(
                (ts.active, ts.root),
                (point.active, point.node_status[0]),
                "seed {seed} at {x:?}"
            );
        }
    }
}

#[test]
fn evidence_flags_contradicted_assumptions_and_unexpected_transitions() {
    // ẋ = −1 from x ∈ [0, 10] reaches x ≤ 1 after up to 9 time units; an
    // assumed τ = 2 for `approach` is contradicted by most runs.
    let spec = r#"{"ctbt": 1, "name": "t", "state": ["x"], "input": ["u"], "dynamics": {"x": "u"},
        "domain": {"x": [0, 10]},
        "tree": {"fallback": ["near", "approach"]},
        "leaves": {"near": {"condition": "x <= 1"},
                   "approach": {"control": {"u": "-1"}, "success": "x <= 1", "exit_time": {"assume": 2}}}}"#;
    let design = design_of(spec);
    let approach = design.model.leaf_index("approach").unwrap();
    let mut tau = vec![None; design.model.leaves.len()];
    tau[approach] = Some(2.0);
    let none = HashSet::new();
    let ev = ctbt::sim::evidence(&design, 200, 3, 12.0, 2, Some(&none), &tau).unwrap();
    assert_eq!(ev.runs, 200);
    assert_eq!(ev.reached_success, 200);
    assert!((ev.fraction_reached - 1.0).abs() < 1e-12);
    let exits = &ev.exit_times[approach];
    assert!(
        exits.exits > 150
            && exits.max_exit_time.unwrap() <= 9.0 + 1e-9
            && exits.max_exit_time.unwrap() > 8.5,
        "{exits:?}"
    );
    assert!(ev.contradicted_assumption_count > 100, "{ev:?}");
    let c = &ev.contradicted_assumptions[0];
    assert!(c.observed > 2.0 && c.exited);
    // The witness's initial state explains its exit time.
    assert!((c.initial["x"] - 1.0 - c.observed).abs() < 1e-6, "{c:?}");
    // With an empty prepares graph, every approach → near change (one per
    // run that starts above x = 1) is unexpected, with its run's start.
    assert_eq!(ev.unexpected_transition_count, exits.exits);
    let u = &ev.unexpected_transitions[0];
    assert_eq!((u.from.as_str(), u.to.as_str()), ("approach", "near"));
    assert!((u.initial["x"] - 1.0 - u.t).abs() < 1e-6, "{u:?}");
    assert!(ev.transitions_checked);
}

// ------------------------------------------------------------ Monte Carlo

#[test]
fn monte_carlo_is_deterministic_across_thread_counts() {
    let design = shipped("pendulum-repaired.json");
    let sys = System::new(&design);
    let settings = Settings {
        horizon: 10.0,
        ..Settings::default()
    };
    let one = monte_carlo(&sys, &settings, 40, 11, 1, None).unwrap();
    let two = monte_carlo(&sys, &settings, 40, 11, 3, None).unwrap();
    assert_eq!(one, two);
    let other = monte_carlo(&sys, &settings, 40, 12, 1, None).unwrap();
    assert_ne!(one[0].initial, other[0].initial);
    // Samples respect the constraint (E in [−1.9, 1]).
    for run in &one {
        let (th, om) = (run.initial[0], run.initial[1]);
        let e = om * om / 2.0 + th.cos() - 1.0;
        assert!((-1.9..=1.0).contains(&e), "E = {e}");
    }
}

#[test]
fn sampling_needs_a_box_for_every_state() {
    let spec = r#"{"ctbt": 1, "name": "t", "state": ["x"], "input": ["u"], "dynamics": {"x": "u"},
        "tree": "a", "leaves": {"a": {"control": {"u": "0"}, "success": "false"}}}"#;
    let sys = system_of(spec);
    let err = monte_carlo(&sys, &Settings::default(), 3, 0, 1, None).unwrap_err();
    assert!(err.to_string().contains("`x` has no domain box"), "{err}");
    let empty = system_of(&autonomous(
        &[("x", "0", 0.0, 1.0)],
        r#""constraint": "x > 2","#,
    ));
    assert!(matches!(
        monte_carlo(&empty, &Settings::default(), 1, 0, 1, None),
        Err(ctbt::sim::SimError::EmptyDomain(_))
    ));
}

/// The derived prepares graph's leaf edges (the abstraction must be complete).
fn prepares_edges(design: &ctbt::Design) -> HashSet<(usize, usize)> {
    let solver = ctbt::SolverSettings {
        timeout: std::time::Duration::from_secs(20),
        jobs: 2,
    };
    let abs = ctbt::Abstraction::build(design, solver);
    assert!(
        abs.incomplete.is_none(),
        "abstraction incomplete: {:?}",
        abs.incomplete
    );
    let leaves: Vec<usize> = (0..design.model.leaves.len()).collect();
    let graph = ctbt::Prepares::new(&abs, &leaves);
    graph.edges.iter().map(|e| (e.from, e.to)).collect()
}

#[test]
fn monte_carlo_shows_no_transition_the_prepares_graph_rules_out() {
    // The repaired pendulum's abstraction takes the SMT layer ~40 s; its
    // Monte Carlo is checked in `repaired_pendulum_runs_stay_within_the_chain`.
    for name in ["thermostat.json", "kitchen.json", "pendulum-published.json"] {
        let design = shipped(name);
        let allowed = prepares_edges(&design);
        let sys = System::new(&design);
        let runs = monte_carlo(&sys, &Settings::default(), 300, 1, 2, None).unwrap();
        let summary = summarise(&runs, Some(&allowed));
        assert!(summary.checked);
        assert!(
            summary.unexpected_transitions.is_empty(),
            "{name}: {:?} not in {allowed:?}",
            summary.unexpected_transitions
        );
        assert_eq!(summary.stopped, 0, "{name}: runs hit a limit");
        assert!(
            summary.max_transitions >= 1,
            "{name}: no transitions at all is a weak test"
        );
    }
}

#[test]
fn repaired_pendulum_runs_stay_within_the_chain() {
    let design = shipped("pendulum-repaired.json");
    let allowed = prepares_edges(&design);
    let sys = System::new(&design);
    let runs = monte_carlo(&sys, &Settings::default(), 300, 2, 2, None).unwrap();
    let summary = summarise(&runs, Some(&allowed));
    assert!(
        summary.unexpected_transitions.is_empty(),
        "{:?}",
        summary.unexpected_transitions
    );
    assert_eq!(summary.left_domain, 0, "the constraint band is invariant");
    // The chain swing_up ≤ balance has N = 2 leaves: a run reaches S_0
    // within N − 1 = 1 transition.
    for run in runs.iter().filter(|r| r.reached_success) {
        let t = run.time_to_success.unwrap();
        let before = run.transitions.iter().filter(|tr| tr.t <= t).count();
        assert!(
            before <= 1,
            "{} transitions before success from {:?}",
            before,
            run.initial
        );
    }
    assert!(summary.reached_success >= 290, "{summary:?}");
}

// --------------------------------------------------------------------- CLI

#[test]
fn cli_simulate_from_on_the_thermostat() {
    let out = ctbt()
        .args(["simulate"])
        .arg(spec("thermostat.json"))
        .args(["--from", "x=10", "--format", "json"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let run = &r["runs"][0];
    assert_eq!(run["initial"]["x"], 10.0);
    assert!((run["final"]["x"].as_f64().unwrap() - 20.0).abs() < 1e-12);
    assert!((run["time_to_success"].as_f64().unwrap() - 10.0).abs() < 1e-9);
    assert_eq!(run["reached_success"], true);
    assert_eq!(
        run["sliding"][0]["leaves"],
        serde_json::json!(["heat", "cool"])
    );
    assert_eq!(run["sliding"][0]["t_end"], 30.0);
    assert!(run["steps"].as_u64().unwrap() < 1000);
    assert_eq!(run["transitions"], serde_json::json!([]));
    for key in [
        "runs",
        "reached_success",
        "max_transitions",
        "max_time_to_success",
        "unexpected_transitions",
    ] {
        assert!(r["summary"].get(key).is_some(), "summary.{key} missing");
    }
    assert_eq!(r["summary"]["runs"], 1);
}

#[test]
fn cli_simulate_text_and_trajectories() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    let out = ctbt()
        .args(["simulate"])
        .arg(spec("thermostat.json"))
        .args(["--from", "x=30", "--horizon", "15", "--trajectories"])
        .arg(&csv)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("t = 10: cool -> heat")
            && text.contains("sliding on heat|cool from t = 10 to 15"),
        "{text}"
    );
    assert!(text.contains("evidence, not proof"));
    let csv = std::fs::read_to_string(&csv).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("run,t,x,leaf"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.len() > 10);
    assert_eq!(rows[0], ["0", "0", "30", "cool"]);
    assert_eq!(rows.last().unwrap()[3], "heat");
}

#[test]
fn cli_monte_carlo_is_identical_at_any_jobs() {
    let run = |jobs: &str| {
        let out = ctbt()
            .args(["simulate"])
            .arg(spec("pendulum-published.json"))
            .args([
                "--samples",
                "30",
                "--seed",
                "9",
                "--horizon",
                "10",
                "--format",
                "json",
                "--jobs",
                jobs,
            ])
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        // A pipe never gets a progress bar.
        assert!(
            out.stderr.is_empty(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        out.stdout
    };
    let one = run("1");
    assert_eq!(one, run("2"));
    let r: serde_json::Value = serde_json::from_slice(&one).unwrap();
    assert_eq!(r["runs"].as_array().unwrap().len(), 30);
    assert_eq!(r["summary"]["runs"], 30);
}

#[test]
fn cli_checks_transitions_against_the_derived_prepares_graph() {
    let out = ctbt()
        .args(["simulate"])
        .arg(spec("thermostat.json"))
        .args(["--samples", "20", "--check-transitions", "--format", "json"])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["summary"]["unexpected_transitions_checked"], true);
    assert_eq!(
        r["summary"]["unexpected_transitions"],
        serde_json::json!([])
    );
    let unchecked = ctbt()
        .args(["simulate"])
        .arg(spec("thermostat.json"))
        .args(["--samples", "2", "--format", "json"])
        .output()
        .unwrap();
    let r: serde_json::Value = serde_json::from_slice(&unchecked.stdout).unwrap();
    assert_eq!(r["summary"]["unexpected_transitions_checked"], false);
}

#[test]
fn cli_bad_from_exits_2_with_a_suggestion() {
    let p = spec("pendulum-published.json");
    let cases: [(&[&str], &str); 6] = [
        (&["--from", "thetta=1,omega=0"], "did you mean `theta`?"),
        (&["--from", "theta=1"], "no value for omega"),
        (&["--from", "theta=one,omega=0"], "not a finite number"),
        (&["--from", "theta=1,omega=9"], "outside the domain"),
        (&["--from", "theta=1,theta=2,omega=0"], "given twice"),
        (&["--samples", "0"], "--samples 0"),
    ];
    for (args, message) in cases {
        ctbt()
            .arg("simulate")
            .arg(&p)
            .args(args)
            .assert()
            .code(2)
            .stderr(predicates::str::contains(message));
    }
    ctbt().arg("simulate").arg(&p).assert().code(2);
    ctbt()
        .arg("simulate")
        .arg(&p)
        .args(["--from", "theta=0,omega=0", "--horizon", "-1"])
        .assert()
        .code(2)
        .stderr(predicates::str::contains("--horizon"));
    ctbt()
        .arg("simulate")
        .arg(&p)
        .args(["--from", "theta=0,omega=0", "--samples", "3"])
        .assert()
        .code(2);
}

/// `--trajectories` writes the same bytes as before the CSV writer moved
/// from `sim` to `report` (fixtures made by the earlier writer): one run,
/// and seeded Monte Carlo runs (whose order does not depend on --jobs).
#[test]
fn trajectory_csv_is_byte_identical_to_the_pinned_fixtures() {
    let fixtures =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/trajectories");
    let cases: [(&str, &[&str], &str); 2] = [
        (
            "thermostat.json",
            &["--from", "x=30", "--horizon", "15"],
            "thermostat-from-x30-horizon15.csv",
        ),
        (
            "pendulum-published.json",
            &["--samples", "2", "--seed", "7", "--horizon=2", "--jobs=2"],
            "pendulum-published-samples2-seed7-horizon2.csv",
        ),
    ];
    for (name, args, fixture) in cases {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("t.csv");
        let mut simulate = ctbt();
        simulate.arg("simulate").arg(spec(name)).args(args);
        simulate.args(["--quiet", "--trajectories"]).arg(&csv);
        simulate.assert().success();
        let written = std::fs::read(&csv).unwrap();
        let pinned = std::fs::read(fixtures.join(fixture)).unwrap();
        assert!(
            pinned.len() > 1000,
            "{fixture} is too short to pin anything"
        );
        assert!(
            written == pinned,
            "{name} {args:?}: the CSV differs from tests/fixtures/trajectories/{fixture}"
        );
    }
}
