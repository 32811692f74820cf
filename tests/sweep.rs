//! The exact line sweep (`smt/sweep.rs`): affine queries with one free
//! direction decided without z3. Pinned cases where f64 or a careless
//! sweep would go wrong (a bound met exactly, decimals, strict sides of one
//! surface, corners, inconsistent equalities), and a differential test
//! against z3 on random affine queries.

mod common;

use common::random::Gen;
use common::space::{limits, Space};
use ctbt::internals::smt::{check_sat_by_solver, decide_by_sweep, Certificate, SatOutcome};

fn x_in(lo: f64, hi: f64) -> Space {
    Space::new().state("x", Some((lo, hi)))
}

fn xy_in(lo: f64, hi: f64) -> Space {
    x_in(lo, hi).state("y", Some((lo, hi)))
}

fn sweep(space: &mut Space, src: &str) -> Option<SatOutcome> {
    let f = space.f(src);
    decide_by_sweep(&space.problem(None), f)
}

/// The sweep decides `src`: Some(state) if satisfiable (certified
/// exactly), None if unsat.
fn decided(space: &mut Space, src: &str) -> Option<Vec<f64>> {
    match sweep(space, src) {
        Some(SatOutcome::Unsat) => None,
        Some(SatOutcome::Sat(w)) => {
            assert_eq!(w.certificate, Certificate::Exact, "`{src}`");
            Some(w.state)
        }
        other => panic!("`{src}`: the sweep should decide it, got {other:?}"),
    }
}

#[test]
fn one_state_bounds_met_exactly_and_strict_sides() {
    let mut s = x_in(0.0, 10.0);
    assert_eq!(decided(&mut s, "x >= 3 and x <= 3"), Some(vec![3.0]));
    assert_eq!(decided(&mut s, "x > 3 and x < 3"), None);
    assert_eq!(decided(&mut s, "x < 3 and not (x < 3)"), None);
    assert_eq!(
        decided(&mut s, "x > 10"),
        None,
        "the box is part of the query"
    );
    assert_eq!(decided(&mut s, "x >= 10"), Some(vec![10.0]));
    // Between two roots: a point strictly inside.
    let w = decided(&mut s, "x > 2.5 and x < 2.75").expect("sat");
    assert!(w[0] > 2.5 && w[0] < 2.75, "{w:?}");
    assert_eq!(decided(&mut s, "x != 3 and x >= 3 and x <= 3"), None);
    assert!(decided(&mut s, "x != 3 and x >= 3").is_some());
}

#[test]
fn literals_are_their_decimals() {
    let mut s = x_in(-1.0, 1.0);
    // 10·x = 1 holds at x = 1/10 exactly (not at the f64 nearest 0.1 times 10).
    assert_eq!(decided(&mut s, "10 * x == 1 and x != 0.1"), None);
    assert!(decided(&mut s, "10 * x == 1 and x == 0.1").is_some());
    // 3·0.1 = 0.3 exactly, though 3.0 * 0.1 != 0.3 in f64.
    assert!(decided(&mut s, "x == 3 * 0.1 and x == 0.3").is_some());
    assert!(decided(&mut s, "x / 4 == 0.025 and x == 0.1").is_some());
}

#[test]
fn on_a_line_in_the_plane() {
    let mut s = xy_in(-1.0, 1.0);
    assert_eq!(decided(&mut s, "x + y == 1 and x > 0.5 and y > 0.5"), None);
    assert_eq!(
        decided(&mut s, "x + y == 1 and x >= 0.5 and y >= 0.5"),
        Some(vec![0.5, 0.5])
    );
    // The same surface written two ways is one line: its strict sides
    // never meet on it.
    assert_eq!(decided(&mut s, "2 * x - 1 == 0 and x < 0.5"), None);
    assert_eq!(decided(&mut s, "-x <= -0.5 and x == 0.5 and x > 0.5"), None);
    assert!(decided(&mut s, "x == 0.5 and -x >= -0.5 and y > 0.9").is_some());
    // A corner: two equalities leave a point.
    assert_eq!(
        decided(&mut s, "x + 0.4 * y == 0.56 and 0.2 * x - 0.6 * y == 0"),
        Some(vec![42.0 / 85.0, 14.0 / 85.0])
    );
    // Inconsistent equalities.
    assert_eq!(decided(&mut s, "x + y == 1 and 2 * x + 2 * y == 3"), None);
    // Outside the box along the line.
    assert_eq!(decided(&mut s, "x - y == 3"), None);
    assert!(decided(&mut s, "x - y == 2").is_some());
}

#[test]
fn what_it_does_not_decide() {
    let mut s = xy_in(-1.0, 1.0);
    // Full-dimensional in the plane: two free directions.
    assert_eq!(sweep(&mut s, "x + y > 1"), None);
    // Not affine.
    assert_eq!(sweep(&mut s, "x * y == 1 and x > 0"), None);
    assert_eq!(sweep(&mut s, "x == 0.5 and abs(y) > 0.5"), None);
    assert_eq!(sweep(&mut s, "x == 0.5 and sin(y) > 0.5"), None);
    assert_eq!(sweep(&mut s, "x == 0.5 and y / x > 0.5"), None);
    let mut one = x_in(-1.0, 1.0);
    assert_eq!(sweep(&mut one, "x ^ 2 < 0.25"), None);
}

/// A random affine form with one-decimal coefficients over the states.
fn affine(g: &mut Gen, states: &[&str]) -> String {
    let mut terms: Vec<String> = states
        .iter()
        .map(|v| format!("{} * {v}", g.coef()))
        .collect();
    terms.push(format!("{}", g.coef()));
    terms.join(" + ")
}

fn comparison(g: &mut Gen, states: &[&str]) -> String {
    let op = ["<", "<=", ">", ">=", "==", "!="][g.below(6) as usize];
    // Comparisons with a small share of equalities (they make cells thin).
    let op = if op == "==" && g.below(3) > 0 {
        "<="
    } else {
        op
    };
    format!("{} {op} {}", affine(g, states), g.coef())
}

fn formula(g: &mut Gen, states: &[&str], depth: u32) -> String {
    if depth == 0 || g.below(3) == 0 {
        return comparison(g, states);
    }
    let a = formula(g, states, depth - 1);
    let b = formula(g, states, depth - 1);
    match g.below(3) {
        0 => format!("({a}) and ({b})"),
        1 => format!("({a}) or ({b})"),
        _ => format!("not (({a}) and ({b}))"),
    }
}

/// On random affine queries (one state, or two states on a line), the
/// sweep always decides and z3 never contradicts it: no sweep Unsat where
/// z3 finds a model, no sweep witness where z3 proves unsat.
#[test]
fn the_sweep_agrees_with_z3_on_random_affine_queries() {
    let mut g = Gen(2026);
    let (mut sat, mut unsat) = (0, 0);
    for case in 0..300 {
        let two = case % 2 == 1;
        let mut s = if two {
            xy_in(-1.0, 1.0)
        } else {
            x_in(-1.0, 1.0)
        };
        let states: &[&str] = if two { &["x", "y"] } else { &["x"] };
        let body = formula(&mut g, states, 3);
        let src = if two {
            let (a, b) = loop {
                let (a, b) = (g.coef(), g.coef());
                if a != 0.0 || b != 0.0 {
                    break (a, b);
                }
            };
            format!("{a} * x + {b} * y == {} and ({body})", g.coef())
        } else {
            body
        };
        let f = s.f(&src);
        let by_sweep = decide_by_sweep(&s.problem(None), f)
            .unwrap_or_else(|| panic!("case {case}: `{src}` is affine on a line"));
        let by_z3 = check_sat_by_solver(&s.problem(None), f, &limits(10));
        match (&by_sweep, &by_z3) {
            (SatOutcome::Unsat, SatOutcome::Sat(w)) => {
                panic!("case {case}: `{src}`: the sweep says unsat, z3 has {w:?}")
            }
            (SatOutcome::Sat(w), SatOutcome::Unsat) => {
                panic!("case {case}: `{src}`: z3 proves unsat, the sweep has {w:?}")
            }
            (SatOutcome::Sat(w), _) => {
                assert_eq!(w.certificate, Certificate::Exact);
                sat += 1;
            }
            (SatOutcome::Unsat, _) => unsat += 1,
            (other, _) => panic!("case {case}: the sweep gave {other:?}"),
        }
    }
    // Both answers occur often enough for the comparison to mean something.
    assert!(sat >= 60 && unsat >= 60, "sat {sat}, unsat {unsat}");
}
