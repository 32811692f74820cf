//! The SMT layer through its public API: one test per lifting rule, the
//! angle encodings, witness validation, time limits and threads.

mod common;

use common::space::{limits, Space};
use std::f64::consts::PI;
use std::time::{Duration, Instant};

use ctbt::expr::VarKind;
use ctbt::internals::smt::{check_sat, check_sat_with_stats, engine_name, Limits, SatOutcome};

fn x_in(lo: f64, hi: f64) -> Space {
    Space::new().state("x", Some((lo, hi)))
}

fn xy_in(lo: f64, hi: f64) -> Space {
    x_in(lo, hi).state("y", Some((lo, hi)))
}

fn unknown_reason(out: SatOutcome) -> String {
    match out {
        SatOutcome::Unknown(why) => why.to_string(),
        other => panic!("expected unknown, got {other:?}"),
    }
}

#[test]
fn engine_is_named() {
    assert_eq!(engine_name(), "z3");
}

// ---- polynomial core and exact boundaries ----

#[test]
fn squares_are_nonnegative() {
    Space::new().state("x", None).unsat("x * x < 0");
    Space::new().state("x", None).unsat("x^2 + 1 <= 0");
}

#[test]
fn exact_boundary_witness() {
    let w = x_in(0.0, 1.0).sat("x >= 1 and x <= 1");
    assert_eq!(w, vec![1.0]);
}

#[test]
fn algebraic_witness_is_validated_near_the_root() {
    let w = x_in(0.0, 1.0).sat("x^2 >= 0.5 and x^2 <= 0.5000001");
    assert!((w[0] - 0.5f64.sqrt()).abs() < 1e-6, "{w:?}");
}

/// x² = 1/2 has the real solution 1/√2, but no f64 x has x*x == 0.5
/// (0.7071067811865475² rounds to 0.4999999999999999, the next f64 to
/// 0.5000000000000001): the answer must not be Sat, and not Unsat either.
#[test]
fn equality_without_f64_solution_is_certified_by_a_box() {
    // x² = 0.5 has no f64 solution: the witness is certified by the
    // intermediate value theorem on a tiny box around 1/√2.
    match x_in(0.0, 1.0).check("x^2 == 0.5") {
        SatOutcome::Sat(w) => {
            assert!(
                matches!(w.certificate, ctbt::internals::smt::Certificate::Box(_)),
                "{w:?}"
            );
            assert!((w.state[0] - 0.5f64.sqrt()).abs() < 1e-9, "{w:?}");
        }
        other => panic!("expected a box-certified witness, got {other:?}"),
    }
}

/// Models on surfaces are rationals that f64 cannot hold: a corner of two
/// lines (Miranda's theorem certifies a box around it), or a corner given
/// by tight non-strict bounds, which no box can certify (the bounds fail
/// on every box) — exact rational arithmetic on the model does.
#[test]
fn corners_are_certified_by_a_box_or_exactly() {
    // (42/85, 14/85); a box certificate places it within 1e-4 of the state.
    let near_corner =
        |w: &[f64], tol: f64| (w[0] - 42.0 / 85.0).abs() < tol && (w[1] - 14.0 / 85.0).abs() < tol;
    let corner = "x + 0.4 * y == 0.56 and 0.2 * x - 0.6 * y == 0";
    match xy_in(-1.0, 1.0).check(corner) {
        SatOutcome::Sat(w) => assert!(near_corner(&w.state, 2e-4), "{w:?}"),
        other => panic!("expected a witness, got {other:?}"),
    }
    let tight = "x + 0.4 * y >= 0.56 and x + 0.4 * y <= 0.56 and 0.2 * x - 0.6 * y >= 0 and 0.2 * x - 0.6 * y <= 0";
    match xy_in(-1.0, 1.0).check(tight) {
        SatOutcome::Sat(w) => {
            assert_eq!(
                w.certificate,
                ctbt::internals::smt::Certificate::Exact,
                "{w:?}"
            );
            assert!(near_corner(&w.state, 1e-15), "{w:?}");
        }
        other => panic!("expected an exact witness, got {other:?}"),
    }
}

/// Literals are the decimals written: 10 · 0.1 = 1 over the reals (not in
/// f64 at every step), and 3 · 0.1 is not 0.30000000000000004.
#[test]
fn exact_witnesses_read_literals_as_decimals() {
    assert!(matches!(
        x_in(0.0, 1.0).check("x == 0.1 and 10 * x == 1"),
        SatOutcome::Sat(_)
    ));
    x_in(0.0, 1.0).unsat("x == 0.1 and 3 * x == 0.30000000000000004");
    // Box bounds too: 0.1 is inside [0, 0.1], nothing above it is.
    let mut s = Space::new().state("x", Some((0.0, 0.1)));
    assert!(matches!(
        s.check("x == 0.1 and 10 * x >= 1"),
        SatOutcome::Sat(_)
    ));
    s.unsat("x == 0.1 and 10 * x > 1");
}

#[test]
fn a_violation_within_rounding_is_not_a_witness() {
    // Two equalities whose only real solution f64 cannot hold, with the
    // second one in no box coordinate of its own: no certificate.
    let why = unknown_reason(x_in(0.0, 1.0).check("x^2 == 0.5 and x * x * 2 == 1"));
    assert!(why.contains("certified"), "{why}");
}

#[test]
fn domain_box_is_enforced() {
    x_in(0.0, 1.0).unsat("x > 1");
    x_in(-2.0, -1.0).unsat("x >= -0.5 or x < -2");
}

#[test]
fn unbounded_states_get_witnesses() {
    let w = Space::new().state("x", None).sat("x * x == 4 and x < 0");
    assert_eq!(w, vec![-2.0]);
}

#[test]
fn constraint_is_asserted() {
    let mut s = x_in(0.0, 1.0);
    let (f, c) = (s.f("x > 0.5"), s.f("x < 0.4"));
    assert_eq!(
        check_sat(&s.problem(Some(c)), f, &limits(10)),
        SatOutcome::Unsat
    );
    let c2 = s.f("x > 0.75");
    match check_sat(&s.problem(Some(c2)), f, &limits(10)) {
        SatOutcome::Sat(w) => assert!(w.state[0] > 0.75, "{w:?}"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn parameters_are_constants() {
    let mut s = x_in(-10.0, 10.0).param("k", 2.5);
    let w = s.sat("x * k == 5");
    assert_eq!(w, vec![2.0]);
    s.unsat("x > k and x < k");
}

// ---- piecewise functions ----

#[test]
fn abs_rule() {
    x_in(-5.0, 5.0).unsat("abs(x) < -0.1");
    let w = x_in(-5.0, 5.0).sat("abs(x) > 4 and x < 0");
    assert!(w[0] < -4.0);
}

#[test]
fn sgn_rule() {
    x_in(-5.0, 5.0).unsat("sgn(x) == 0 and x > 0.1");
    x_in(-5.0, 5.0).unsat("sgn(x) > 1 or sgn(x) < -1");
    let w = x_in(-5.0, 5.0).sat("sgn(x) == -1");
    assert!(w[0] < 0.0);
    assert_eq!(x_in(-5.0, 5.0).sat("sgn(x) == 0"), vec![0.0]);
}

#[test]
fn sat_rule() {
    x_in(-10.0, 10.0).unsat("sat(x, 2) > 2 or sat(x, 2) < -2");
    let w = x_in(-10.0, 10.0).sat("sat(x, 2) == 2 and x < 3");
    assert!((2.0..3.0).contains(&w[0]), "{w:?}");
}

#[test]
fn clamp_rule() {
    x_in(-10.0, 10.0).unsat("clamp(x, 1, 3) < 1 or clamp(x, 1, 3) > 3");
    let w = x_in(-10.0, 10.0).sat("clamp(x, 1, 3) == x and x > 2.5");
    assert!((2.5..=3.0).contains(&w[0]) && w[0] > 2.5, "{w:?}");
}

#[test]
fn min_max_rule() {
    xy_in(-1.0, 1.0).unsat("min(x, y) > max(x, y)");
    xy_in(-1.0, 1.0).unsat("max(x, y) - min(x, y) > 2.0001");
    let w = xy_in(-1.0, 1.0).sat("max(x, y) - min(x, y) > 1.5");
    assert!((w[0] - w[1]).abs() > 1.5);
}

#[test]
fn if_rule() {
    x_in(-5.0, 5.0).unsat("if(x > 0, x, -x) < 0");
    x_in(-5.0, 5.0).unsat("if(x > 0, 1, 2) == 2 and x > 0");
    let w = x_in(-5.0, 5.0).sat("if(x > 1, x > 4, x < -4)");
    assert!(w[0] > 4.0 || w[0] < -4.0);
}

// ---- partial functions ----

#[test]
fn sqrt_rule() {
    x_in(-1.0, 1.0).unsat("sqrt(x) < -1");
    x_in(0.0, 4.0).unsat("sqrt(x) > 2.0001");
    let w = x_in(0.0, 4.0).sat("sqrt(x) == 1.5");
    assert_eq!(w, vec![2.25]);
}

/// sqrt of a negative is undefined, so its comparisons are false there —
/// but an `or` whose other side holds keeps those states.
#[test]
fn undefined_terms_make_comparisons_false_not_the_state_impossible() {
    x_in(-1.0, -0.5).unsat("sqrt(x) >= 0");
    let w = x_in(-1.0, 1.0).sat("x < 0 or sqrt(x) > 5");
    assert!(w[0] < 0.0);
    let w = x_in(-1.0, 1.0).sat("if(x >= 0, sqrt(x), 0 - x) > 0.9");
    assert!(w[0] < -0.9 || w[0] > 0.81);
}

#[test]
fn division_rule() {
    xy_in(-10.0, 10.0).unsat("x / y > 1 and y > 0 and x < y");
    x_in(-1.0, 1.0).unsat("1 / x == 0");
    assert_eq!(x_in(-10.0, 10.0).sat("x / 2 == 0.75"), vec![1.5]);
    // Undefined over the reals, so both comparisons are false (f64 would
    // say -inf < 2 for x < 0: division by zero is outside the semantics).
    x_in(-10.0, 10.0).unsat("x / 0 == 1 or x / 0 != 1 and x / 0 < 2");
}

#[test]
fn exp_rule() {
    x_in(-5.0, 5.0).unsat("exp(x) < 1 + x - 0.01");
    x_in(-5.0, 5.0).unsat("exp(x) <= 0");
    x_in(0.0, 5.0).unsat("exp(x) > 148.5"); // e^5 ≈ 148.41
    x_in(0.0, 1.0).unsat("exp(x) < 0.999");
}

#[test]
fn log_rule() {
    x_in(0.1, 10.0).unsat("log(x) > x - 1 + 0.01");
    x_in(0.5, 10.0).unsat("log(x) > 2.31"); // log 10 ≈ 2.3026
    x_in(-1.0, 0.0).unsat("log(x) > -1000");
    let w = x_in(-1.0, 10.0).sat("x <= 0 or log(x) > 5");
    assert!(w[0] <= 0.0);
}

#[test]
fn atan2_rule() {
    xy_in(-1.0, 1.0).unsat("atan2(y, x) > 3.1416 or atan2(y, x) < -3.1416");
    xy_in(-1.0, 1.0).unsat("y > 0 and atan2(y, x) <= 0");
    xy_in(-1.0, 1.0).unsat("x > 0 and abs(atan2(y, x)) > 1.5708");
}

#[test]
fn powers() {
    x_in(-2.0, 2.0).unsat("x^4 < 0");
    x_in(-2.0, 2.0).unsat("x^3 > 8.0001");
    x_in(0.5, 2.0).unsat("x^(-2) > 4.0001");
    let w = x_in(-2.0, 2.0).sat("x^3 == -8");
    assert_eq!(w, vec![-2.0]);
}

#[test]
fn huge_exponent_returns_promptly() {
    let start = Instant::now();
    let mut s = x_in(0.0, 1.5);
    let f = s.f("x^1000000000 > 2");
    match check_sat(&s.problem(None), f, &limits(5)) {
        SatOutcome::Sat(w) => assert_eq!(s.eval(f, &w.state), 1.0),
        SatOutcome::Unknown(why) => eprintln!("x^1e9 > 2: unknown ({why})"),
        SatOutcome::Unsat => panic!("x^1e9 > 2 holds at x = 1.5"),
    }
    assert!(
        start.elapsed() < Duration::from_secs(8),
        "{:?}",
        start.elapsed()
    );
    // The facts still prove what monotonicity gives.
    x_in(0.0, 1.0).unsat("x^1000000000 > 1");
    x_in(0.0, 1.0).unsat("x^0.5 < 0");
}

// ---- trigonometry and angles ----

#[test]
fn pythagoras_holds_for_any_argument() {
    Space::new()
        .state("t", None)
        .unsat("sin(t)^2 + cos(t)^2 > 1.0001");
    Space::new()
        .state("t", Some((-10.0, 10.0)))
        .unsat("sin(t)^2 + cos(t)^2 < 0.9999");
    // A compound argument, with t also used outside trig.
    Space::new()
        .state("t", None)
        .unsat("t > 0 and sin(2 * t)^2 + cos(2 * t)^2 > 1.0001");
}

#[test]
fn pendulum_energy_bound_is_proved() {
    let mut s = Space::new()
        .angle("theta", -PI, PI)
        .state("omega", Some((-5.0, 5.0)));
    s.unsat("omega^2 / 2 + cos(theta) - 1 < -2.0001");
}

#[test]
fn pendulum_witness_near_upright() {
    let mut s = Space::new()
        .angle("theta", -PI, PI)
        .state("omega", Some((-5.0, 5.0)));
    let w = s.sat("cos(theta) < -0.99 and omega > 4");
    assert!(w[0].abs() > PI - 0.15 && w[0].abs() <= PI, "{w:?}");
    assert!(w[1] > 4.0 && w[1] <= 5.0);
}

#[test]
fn small_angle_box_is_encoded_by_the_arc() {
    let mut s = Space::new().angle("theta", 0.0, 0.5);
    s.unsat("sin(theta) > 0.6"); // sin 0.5 ≈ 0.479
    s.unsat("cos(theta) < 0.87"); // cos 0.5 ≈ 0.8776
    let w = s.sat("sin(theta) > 0.47");
    assert!(w[0] > 0.489 && w[0] <= 0.5, "{w:?}"); // asin 0.47 ≈ 0.4893
}

#[test]
fn angle_box_away_from_zero() {
    let mut s = Space::new().angle("theta", 3.0, 3.3);
    s.unsat("cos(theta) > -0.98"); // cos 3.0 ≈ −0.98999, cos 3.3 ≈ −0.98748
    let w = s.sat("sin(theta) < -0.1");
    assert!(w[0] > 3.24 && w[0] <= 3.3, "{w:?}");
}

/// theta also occurs outside trig, so only the arc and (after a spurious
/// first model) the Taylor enclosure link sin(theta) to theta.
#[test]
fn kept_angle_needs_refinement() {
    let mut s = Space::new().state("theta", Some((0.0, 0.5)));
    let f = s.f("theta > 0.1 and sin(theta) < 0.05");
    let (out, stats) = check_sat_with_stats(&s.problem(None), f, &limits(10));
    assert_eq!(out, SatOutcome::Unsat);
    // Interval propagation decides it before z3 (0 checks), or z3 needs the
    // refinement after a spurious first model (2 checks).
    assert!(
        stats.checks == 0 || stats.checks == 2,
        "checks: {}",
        stats.checks
    );
    let w = s.sat("theta > 0.3 and sin(theta) > 0.29");
    assert!(w[0] > 0.3);
    s.unsat("theta < 0.4 and tan(theta) > 0.5"); // tan 0.4 ≈ 0.4228
}

/// A wide box (x ∈ [-2, 2]): the first refinement level splits it into
/// pieces with their own Taylor enclosures (sin 1.4 ≈ 0.98545).
#[test]
fn wide_kept_argument_uses_piecewise_enclosures() {
    let mut s = x_in(-2.0, 2.0);
    s.unsat("sin(x) > 0.99 and x < 1.4");
    let w = s.sat("sin(x) > 0.985 and x < 1.4");
    assert!(w[0] > 1.39 && w[0] < 1.4, "{w:?}");
}

#[test]
fn tan_is_sin_over_cos() {
    let mut s = Space::new().angle("t", -1.0, 1.0);
    s.unsat("tan(t) > 1.5575"); // tan 1 ≈ 1.5574
    let w = s.sat("tan(t) > 1.5");
    assert!(w[0] > 0.98, "{w:?}");
}

// ---- robustness ----

#[test]
fn inputs_are_refused_with_a_reason() {
    let mut s = x_in(0.0, 1.0).input("u");
    let why = unknown_reason(s.check("x + u > 0"));
    assert!(why.contains("input `u`"), "{why}");
}

#[test]
fn region_placeholders_are_refused_with_a_reason() {
    let mut s = x_in(0.0, 1.0);
    let flag = s.pool.add_var("R_1", VarKind::Flag);
    let (r, g) = (s.pool.var_ref(flag), s.f("x > 0.5"));
    let f = s.pool.and([r, g]);
    let why = unknown_reason(check_sat(&s.problem(None), f, &limits(1)));
    assert!(why.contains("`R_1`"), "{why}");
}

#[test]
fn odd_state_names_reach_z3_safely() {
    let s = Space::new()
        .state("a\u{0}b ∂", Some((0.0, 1.0)))
        .angle("\u{0}", 0.0, 1.0);
    let (x, t) = (s.pool.var_ref(s.states[0]), s.pool.var_ref(s.states[1]));
    let (half, sin_t) = (s.pool.num(0.5), s.pool.unary(ctbt::expr::Op1::Sin, t));
    let (g, h) = (
        s.pool.binary(ctbt::expr::Op2::Gt, x, half),
        s.pool.binary(ctbt::expr::Op2::Gt, sin_t, half),
    );
    let f = s.pool.and([g, h]);
    assert!(matches!(
        check_sat(&s.problem(None), f, &limits(5)),
        SatOutcome::Sat(_)
    ));
}

#[test]
fn malformed_problems_are_unknown_not_panics() {
    let mut s = x_in(0.0, 1.0);
    let f = s.f("x > 0.5");
    let mut p = s.problem(None);
    p.domain.clear();
    assert!(unknown_reason(check_sat(&p, f, &limits(1))).contains("invalid query"));
    let mut p = s.problem(None);
    p.domain[0] = Some((1.0, 0.0));
    assert!(unknown_reason(check_sat(&p, f, &limits(1))).contains("lo <= hi"));
    let mut p = s.problem(None);
    p.domain[0] = Some((0.0, f64::INFINITY));
    assert!(unknown_reason(check_sat(&p, f, &limits(1))).contains("finite"));
    let (x, n) = (s.pool.var_ref(s.states[0]), s.pool.num(f64::NAN));
    let g = s.pool.binary(ctbt::expr::Op2::Lt, x, n);
    assert!(
        unknown_reason(check_sat(&s.problem(None), g, &limits(1))).contains("not a finite number")
    );
}

#[test]
fn deep_terms_do_not_overflow_the_stack() {
    let s = x_in(0.0, 1.0);
    let x = s.pool.var_ref(s.states[0]);
    let mut sum = x;
    for _ in 0..5000 {
        sum = s.pool.binary(ctbt::expr::Op2::Add, sum, x);
    }
    let bound = s.pool.num(5001.5);
    let f = s.pool.binary(ctbt::expr::Op2::Gt, sum, bound);
    assert_eq!(
        check_sat(&s.problem(None), f, &limits(30)),
        SatOutcome::Unsat
    );
}

#[test]
fn zero_timeout_is_a_timeout() {
    // A query that interval propagation cannot decide, so z3 must run.
    let mut s = xy_in(-2.0, 2.0);
    let f = s.f("x * y > 1.5 and x + y < 0.1 and x * x * y > 0.2");
    let (out, stats) = check_sat_with_stats(
        &s.problem(None),
        f,
        &Limits {
            timeout: Duration::ZERO,
        },
    );
    assert!(unknown_reason(out).contains("timeout after 0 s"));
    assert!(stats.millis < 2000);
}

#[test]
fn stats_count_checks() {
    // Decided by intervals: no z3 check.
    let mut s = x_in(0.0, 1.0);
    let f = s.f("x > 0.5");
    let (out, stats) = check_sat_with_stats(&s.problem(None), f, &limits(10));
    assert!(matches!(out, SatOutcome::Sat(_)));
    assert_eq!(stats.checks, 0);
    // Needs z3: one check.
    let mut s = xy_in(-2.0, 2.0);
    let f = s.f("x * y > 1.5 and x + y < -0.1");
    let (out, stats) = check_sat_with_stats(&s.problem(None), f, &limits(10));
    assert!(matches!(out, SatOutcome::Sat(_)), "{out:?}");
    assert!(stats.checks >= 1);
}

#[test]
fn queries_on_two_threads_are_independent() {
    let run = |sat: bool| {
        move || {
            for i in 0..10 {
                let mut s = Space::new()
                    .angle("theta", -PI, PI)
                    .state("omega", Some((-5.0, 5.0)));
                let bound = 4.0 + i as f64 * 0.05;
                if sat {
                    let w = s.sat(&format!("cos(theta) < -0.9 and omega > {bound}"));
                    assert!(w[1] > bound);
                } else {
                    s.unsat(&format!("omega^2 / 2 + cos(theta) - 1 < -2.0001 - {i}"));
                }
            }
        }
    };
    let a = std::thread::spawn(run(true));
    let b = std::thread::spawn(run(false));
    a.join().expect("sat thread");
    b.join().expect("unsat thread");
}
