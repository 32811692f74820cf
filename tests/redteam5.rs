//! Red-team of the exact line sweep (`smt/sweep.rs`): every attack is a
//! query whose true answer is known by hand (and checked against z3 through
//! `check_sat_by_solver`). A wrong Unsat of the sweep would be a false
//! "proved", a wrong Sat a false refutation; a query outside its fragment
//! must make it decline (`None`), never guess.

mod common;

use common::random::Gen;
use common::space::{limits, Space};
use ctbt::internals::smt::{
    check_sat, check_sat_by_solver, decide_by_sweep, Certificate, SatOutcome,
};

/// What the sweep must answer.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Expect {
    Sat,
    Unsat,
    /// Outside the fragment: the sweep declines.
    Declines,
}
use Expect::*;

fn xy(lo: f64, hi: f64) -> Space {
    Space::new()
        .state("x", Some((lo, hi)))
        .state("y", Some((lo, hi)))
}

fn xyz(lo: f64, hi: f64) -> Space {
    xy(lo, hi).state("z", Some((lo, hi)))
}

fn x_in(lo: f64, hi: f64) -> Space {
    Space::new().state("x", Some((lo, hi)))
}

/// The sweep's answer on `src` under `constraint` is `expect`, a Sat is
/// certified exactly, and z3 does not contradict it (nor the expectation).
/// Returns the witness of a Sat.
fn attack(s: &mut Space, src: &str, constraint: Option<&str>, expect: Expect) -> Option<Vec<f64>> {
    let f = s.f(src);
    let c = constraint.map(|c| s.f(c));
    let problem = s.problem(c);
    let by_sweep = decide_by_sweep(&problem, f);
    let by_z3 = check_sat_by_solver(&problem, f, &limits(10));
    let ctx = format!("`{src}` under {constraint:?}: sweep {by_sweep:?}, z3 {by_z3:?}");
    match (expect, &by_z3) {
        (Sat, SatOutcome::Unsat) | (Unsat, SatOutcome::Sat(_)) => {
            panic!("{ctx}: z3 contradicts the expectation {expect:?}")
        }
        _ => {}
    }
    match (expect, by_sweep) {
        (Declines, None) => None,
        (Unsat, Some(SatOutcome::Unsat)) => None,
        (Sat, Some(SatOutcome::Sat(w))) => {
            assert_eq!(w.certificate, Certificate::Exact, "{ctx}");
            // The full pipeline gives the same verdict.
            let full = check_sat(&problem, f, &limits(10));
            assert!(
                matches!(full, SatOutcome::Sat(_)),
                "{ctx}: check_sat {full:?}"
            );
            Some(w.state)
        }
        (_, got) => panic!("{ctx}: expected {expect:?}, the sweep gave {got:?}"),
    }
}

#[test]
fn equalities_inside_or_and_not_are_not_carriers() {
    let mut s = xy(-1.0, 1.0);
    // Sat at (0.95, 0.95) on x == y: using x + y == 1 as the carrier would
    // be a false Unsat. Two free directions: the sweep must decline.
    attack(
        &mut s,
        "(x + y == 1 or x == y) and x > 0.9 and y > 0.9",
        None,
        Declines,
    );
    attack(
        &mut s,
        "not (x + y == 1) and x > 0.9 and y > 0.9",
        None,
        Declines,
    );
    attack(&mut s, "not (x + y != 1) and x > 0.9", None, Declines);
    // One top-level equality next to an `or` of equalities: the line is
    // x + y = 1, and the disjunction is evaluated along it.
    attack(&mut s, "x + y == 1 and (x == 0.25 or y == 0.25)", None, Sat);
    attack(&mut s, "x + y == 1 and (x == 2 or y == 2)", None, Unsat);
    // An equality under a double negation is folded by the pool into a
    // top-level one: still sound.
    attack(
        &mut s,
        "not (not (x == 0.5)) and y > 0.5 and x + y < 1",
        None,
        Unsat,
    );
}

#[test]
fn redundant_degenerate_and_inconsistent_equalities() {
    let mut s = xy(-1.0, 1.0);
    attack(
        &mut s,
        "x + y == 1 and 2 * x + 2 * y == 2 and x > 0.5",
        None,
        Sat,
    );
    attack(
        &mut s,
        "x + y == 1 and 2 * x + 2 * y == 2 and x > 0.5 and y > 0.5",
        None,
        Unsat,
    );
    // 0 = 0 (not folded: x - x is a term) removes no direction.
    attack(&mut s, "x - x == 0 and x + y == 1 and y > 0.9", None, Sat);
    attack(&mut s, "x - x == 0 and x + y > 1", None, Declines);
    // 0 = 1 is inconsistent: nothing holds, whatever else is there.
    attack(&mut s, "x - x == 1 and x + y > 1", None, Unsat);
    attack(&mut s, "y - y + 0.5 == 0 and x > 0", None, Unsat);
    // Inconsistent only through decimals: 0.1 + 0.2 = 0.3 exactly.
    attack(
        &mut s,
        "x + y == 0.3 and x + y == 0.1 + 0.2 and x > 0.9",
        None,
        Sat,
    );
    attack(
        &mut s,
        "x + y == 0.3 and x + y == 0.30000000000000004",
        None,
        Unsat,
    );
    // Zero-coefficient atoms are constants along any line.
    attack(&mut s, "x + y == 1 and y - y < 0", None, Unsat);
    attack(
        &mut s,
        "x + y == 1 and y - y <= 0 and x - x >= 0",
        None,
        Sat,
    );
    attack(&mut s, "x + y == 1 and x - x != 0", None, Unsat);
}

#[test]
fn one_surface_written_several_ways() {
    let mut s = xy(-1.0, 1.0);
    attack(&mut s, "2 * x - 1 == 0 and x < 0.5", None, Unsat);
    attack(&mut s, "x / 2 == 0.25 and not (x >= 0.5)", None, Unsat);
    attack(&mut s, "-(1 - 2 * x) == 0 and x > 0.5", None, Unsat);
    attack(&mut s, "x * (1 / 3) == 1 / 6 and 2 * x != 1", None, Unsat);
    attack(&mut s, "x / 3 == 1 / 6 and x >= 0.5 and y == x", None, Sat);
    // 0.1·x + 0.2·x = 0.3·x over the reals (not in f64).
    let w = attack(
        &mut s,
        "x == 1 and 0.1 * x + 0.2 * x == 0.3 and y == 0",
        None,
        Sat,
    );
    assert_eq!(w, Some(vec![1.0, 0.0]));
    attack(&mut s, "x == 1 and 0.1 * x + 0.2 * x != 0.3", None, Unsat);
    // Coincident roots of different atoms, strict and not.
    attack(
        &mut s,
        "x == y and x >= 0.5 and 2 * x <= 1 and 4 * y - 2 != 0",
        None,
        Unsat,
    );
    let w = attack(
        &mut s,
        "x == y and x >= 0.5 and 2 * x <= 1 and 4 * y - 2 == 0",
        None,
        Sat,
    );
    assert_eq!(w, Some(vec![0.5, 0.5]));
    // A root sample only where no open cell holds.
    let mut one = x_in(-1.0, 1.0);
    assert_eq!(
        attack(&mut one, "x >= 0.5 and x <= 0.5", None, Sat),
        Some(vec![0.5])
    );
    attack(
        &mut one,
        "x != 0.5 and 2 * x >= 1 and x * 2 <= 1",
        None,
        Unsat,
    );
    attack(
        &mut one,
        "not (x < 0.5) and not (x > 0.5) and not (x == 0.5)",
        None,
        Unsat,
    );
}

#[test]
fn the_box_and_points_outside_it() {
    let mut s = xy(-1.0, 1.0);
    attack(&mut s, "x == 2 and y == 0", None, Unsat);
    attack(&mut s, "x == 1.0000000000000002 and y == 0", None, Unsat);
    assert_eq!(
        attack(&mut s, "x == 1 and y == -1", None, Sat),
        Some(vec![1.0, -1.0])
    );
    // The line meets the box at a single corner.
    assert_eq!(
        attack(&mut s, "x - y == 2", None, Sat),
        Some(vec![1.0, -1.0])
    );
    attack(&mut s, "x - y == 2 and x < 1", None, Unsat);
    // A box of one point.
    let mut p = x_in(0.3, 0.3);
    assert_eq!(attack(&mut p, "x > 0.2", None, Sat), Some(vec![0.3]));
    attack(&mut p, "x != 0.3", None, Unsat);
    attack(&mut p, "3 * x < 0.9", None, Unsat);
    attack(&mut p, "3 * x <= 0.9", None, Sat);
}

#[test]
fn unbounded_states() {
    let mut one = Space::new().state("x", None);
    attack(&mut one, "x > 5", None, Sat);
    attack(&mut one, "x < -1e20", None, Sat);
    attack(&mut one, "x > 3 and x < 3.0000000000000004", None, Sat);
    attack(&mut one, "x > 3 and x < 3", None, Unsat);
    attack(&mut one, "true", None, Sat);
    let mut s = Space::new().state("x", None).state("y", Some((0.0, 1.0)));
    attack(&mut s, "x + y == 1 and x > 1e6", None, Unsat);
    attack(&mut s, "x - y == 1e6 and x > 1e6", None, Sat);
    attack(&mut s, "x > 0", None, Declines);
    let mut free = Space::new().state("x", None).state("y", None);
    attack(&mut free, "x + y == 1 and x - y > 1e15", None, Sat);
    attack(&mut free, "x + y == 1 and x + y != 1", None, Unsat);
}

#[test]
fn the_constraint_is_part_of_the_query() {
    let mut s = xy(-1.0, 1.0);
    attack(&mut s, "x + y == 1 and x > 0.5", Some("y > 0.6"), Unsat);
    attack(&mut s, "x + y == 1 and x > 0.5", Some("y > 0.4"), Sat);
    attack(&mut s, "x == 0.5 and y == 0.5", Some("x != y"), Unsat);
    attack(
        &mut s,
        "x == 0.5 and y == 0.5",
        Some("x == y or x > 2"),
        Sat,
    );
    attack(&mut s, "x == 0.5", Some("false"), Unsat);
    attack(&mut s, "x == 0.5 and y > 0", Some("true"), Sat);
    // A constraint equality is not a carrier of the formula: still two
    // free directions for the formula alone.
    attack(&mut s, "x > 0.5", Some("x + y == 1"), Declines);
    // A non-affine constraint makes the query leave the fragment.
    attack(&mut s, "x == 0.5 and y > 0", Some("x * y < 0.1"), Declines);
}

#[test]
fn periodic_states_are_their_box() {
    let mut s = Space::new().angle("th", 0.0, std::f64::consts::TAU);
    attack(&mut s, "th == 7", None, Unsat);
    attack(&mut s, "th == 6.283185307179586", None, Sat);
    attack(&mut s, "th > 6.283185307179586", None, Unsat);
    attack(&mut s, "sin(th) > 0.5", None, Declines);
}

#[test]
fn overflowing_and_tiny_literals_decline_or_stay_exact() {
    let mut one = x_in(-1.0, 1.0);
    // 10^30 still fits the sweep's i128 bound (< 2^100): exact.
    attack(&mut one, "x * 1e30 > 1e30", None, Unsat);
    attack(&mut one, "x * 1e30 >= 1e30", None, Sat);
    // 10^31 does not: declines, never wraps.
    attack(&mut one, "x * 1e31 > 1", None, Declines);
    attack(&mut one, "x < 1e31", None, Declines);
    attack(&mut one, "x * 1e20 * 1e20 > 1", None, Declines);
    // Tiny: exact down to the roots.
    let w = attack(&mut one, "x == 1e-30", None, Sat).expect("sat");
    assert_eq!(w, vec![1e-30]);
    // The midpoint 3/(2·10^30) is past the i128 bound: declines.
    attack(&mut one, "x > 1e-30 and x < 2e-30", None, Declines);
    let w = attack(&mut one, "x > 1e-29 and x < 2e-29", None, Sat).expect("sat");
    assert!(w[0] > 1e-29 && w[0] < 2e-29, "{w:?}");
    attack(&mut one, "x > 1e-30 and x < 1e-30", None, Unsat);
    attack(&mut one, "x * 1e-20 * 1e-20 > 0", None, Declines);
    // Chains of multiplications by constants, until they overflow.
    let chain = |k: usize| format!("x{} > 1", " * 10".repeat(k));
    attack(&mut one, &chain(25), None, Sat);
    attack(&mut one, &chain(40), None, Declines);
    // Products of two 17-digit decimals overflow: declines.
    attack(
        &mut one,
        "x * 0.12345678901234567 * 0.7654321098765432 > 0.01",
        None,
        Declines,
    );
    // Long sums stay exact (the pool keeps x + x + … as a chain).
    let sum = vec!["0.1 * x"; 300].join(" + ");
    attack(&mut one, &format!("{sum} == 30"), None, Sat);
    attack(&mut one, &format!("{sum} > 30"), None, Unsat);
    // Near-ties of roots: 1/3 and 0.3333333333333333 are different roots.
    attack(
        &mut one,
        "3 * x > 1 and x < 0.3333333333333333",
        None,
        Unsat,
    );
    attack(&mut one, "3 * x < 1 and x > 0.3333333333333333", None, Sat);
}

#[test]
fn literal_booleans_parameters_and_no_states() {
    let mut s = xy(-1.0, 1.0).param("k", 0.3).param("zero", 0.0);
    attack(&mut s, "false or (x == 0.5 and y == 0.5)", None, Sat);
    attack(&mut s, "true and x == 0.5 and y > 1", None, Unsat);
    // Two free directions: it declines even on a literal (the interval
    // stage decides it).
    attack(&mut s, "false", None, Declines);
    attack(&mut s, "true", None, Declines);
    let w = attack(&mut s, "k * x == 0.1 and y == k", None, Sat).expect("sat");
    assert_eq!(w, vec![1.0 / 3.0, 0.3]);
    // Division by a parameter is division by its literal.
    attack(&mut s, "x / k == 1 and x != 0.3", None, Unsat);
    // A zero parameter is a zero coefficient: 0 = 1 is inconsistent.
    attack(&mut s, "zero * x == 1 and y > 0", None, Unsat);
    // Division by a zero parameter is undefined: outside the fragment.
    attack(&mut s, "x / zero == 1 and y == 0", None, Declines);
    let mut params = Space::new().param("k", 0.3);
    attack(&mut params, "k > 0.2", None, Sat);
    attack(&mut params, "k * 10 < 3", None, Unsat);
    attack(&mut params, "k * 10 == 3", None, Sat);
}

#[test]
fn outside_the_fragment_it_declines() {
    let mut s = xy(-1.0, 1.0).input("u");
    attack(
        &mut s,
        "x == 0.5 and if(y > 0, y, -y) < 0.25",
        None,
        Declines,
    );
    attack(
        &mut s,
        "x == 0.5 and if(y > 0, y > 0.5, y < -0.5)",
        None,
        Declines,
    );
    attack(&mut s, "x == 0.5 and min(y, 0) > 0", None, Declines);
    attack(&mut s, "x == 0.5 and clamp(y, 0, 1) > 0.5", None, Declines);
    attack(&mut s, "x == 0.5 and y ^ 1 > 0.5", None, Sat);
    attack(&mut s, "x == 0.5 and y ^ 2 > 0.5", None, Declines);
    attack(&mut s, "x == 0.5 and y / (x - x) > 0.5", None, Declines);
    attack(&mut s, "x == 0.5 and y + u > 0.5", None, Declines);
}

#[test]
fn three_states_two_equalities_leave_a_line() {
    let mut s = xyz(-1.0, 1.0);
    // x = y, z = 1 − 2x: z > 0.5 ⇔ x < 0.25.
    attack(
        &mut s,
        "x + y + z == 1 and x - y == 0 and z > 0.5 and x > 0.3",
        None,
        Unsat,
    );
    attack(
        &mut s,
        "x + y + z == 1 and x - y == 0 and z > 0.5 and x > 0.2",
        None,
        Sat,
    );
    attack(
        &mut s,
        "x + y + z == 1 and x - y == 0 and z >= 0.5 and x >= 0.25",
        None,
        Sat,
    );
    // Three equalities, one redundant: still a line.
    attack(
        &mut s,
        "x + y + z == 1 and 2 * x + 2 * y + 2 * z == 2 and x == y and z < -0.5",
        None,
        Sat,
    );
    attack(
        &mut s,
        "x + y + z == 1 and 2 * x + 2 * y + 2 * z == 2 and x == y and z < -0.5 and x <= 0.75",
        None,
        Unsat,
    );
    // Pivots in a later column: the first state is free.
    attack(&mut s, "y == 0.5 and z == -0.5 and x != 0", None, Sat);
    attack(
        &mut s,
        "y == 0.5 and z == -0.5 and x + y + z > 1",
        None,
        Unsat,
    );
    // One equality in three states: a plane, declines.
    attack(&mut s, "x + y + z == 1 and x > 0", None, Declines);
}

/// A random formula over atoms shared through a small pool of named
/// subformulas (so the skeleton is a DAG with heavy sharing), evaluated
/// directly and by the incremental evaluator.
fn shared_formula(g: &mut Gen, atoms: &[String], size: usize) -> String {
    let mut pool: Vec<String> = atoms.to_vec();
    for _ in 0..size {
        let pick =
            |g: &mut Gen, pool: &Vec<String>| pool[g.below(pool.len() as u64) as usize].clone();
        let (a, b) = (pick(g, &pool), pick(g, &pool));
        let c = pick(g, &pool);
        let f = match g.below(5) {
            0 => format!("({a}) and ({b})"),
            1 => format!("({a}) or ({b})"),
            2 => format!("not ({a})"),
            3 => format!("({a}) and ({b}) and ({c}) and ({a})"),
            _ => format!("({a}) or not ({b}) or ({c})"),
        };
        pool.push(f);
    }
    pool.last().cloned().unwrap_or_default()
}

/// Atoms whose roots coincide often (thresholds in steps of 1/4, and
/// multiples of one surface) so that many atoms change at one root.
fn atom(g: &mut Gen, vars: &[&str]) -> String {
    let ops = ["<", "<=", ">", ">=", "==", "!="];
    let op = ops[g.below(6) as usize];
    let k = (g.below(5) + 1) as f64;
    let c = (g.below(9) as f64 - 4.0) / 4.0;
    let v = vars[g.below(vars.len() as u64) as usize];
    match g.below(3) {
        0 => format!("{k} * {v} {op} {}", k * c),
        1 => format!("{v} / {k} {op} {}", c / k),
        _ => format!("{v} - {c} {op} 0"),
    }
}

#[test]
fn incremental_evaluation_on_shared_dags_agrees_with_z3() {
    let mut g = Gen(5);
    let (mut sat, mut unsat) = (0, 0);
    for case in 0..120 {
        let shape = case % 3;
        let (mut s, vars, carrier): (Space, Vec<&str>, &str) = match shape {
            0 => (x_in(-1.0, 1.0), vec!["x"], "true"),
            1 => (xy(-1.0, 1.0), vec!["x", "y"], "x + 2 * y == 0.5"),
            _ => (
                xyz(-1.0, 1.0),
                vec!["x", "y", "z"],
                "x - y == 0.25 and y + z == 0",
            ),
        };
        let atoms: Vec<String> = (0..6).map(|_| atom(&mut g, &vars)).collect();
        let body = shared_formula(&mut g, &atoms, 8);
        let src = format!("{carrier} and ({body})");
        let constraint = (g.below(3) == 0).then(|| atom(&mut g, &vars));
        let f = s.f(&src);
        let c = constraint.as_deref().map(|c| s.f(c));
        let problem = s.problem(c);
        let by_sweep = decide_by_sweep(&problem, f)
            .unwrap_or_else(|| panic!("case {case}: `{src}` is affine on a line"));
        let by_z3 = check_sat_by_solver(&problem, f, &limits(10));
        match (&by_sweep, &by_z3) {
            (SatOutcome::Unsat, SatOutcome::Sat(w)) => {
                panic!("case {case}: `{src}` / {constraint:?}: sweep unsat, z3 has {w:?}")
            }
            (SatOutcome::Sat(w), SatOutcome::Unsat) => {
                panic!("case {case}: `{src}` / {constraint:?}: z3 unsat, sweep has {w:?}")
            }
            (SatOutcome::Sat(_), _) => sat += 1,
            (SatOutcome::Unsat, _) => unsat += 1,
            (other, _) => panic!("case {case}: the sweep gave {other:?}"),
        }
    }
    assert!(sat >= 25 && unsat >= 25, "sat {sat}, unsat {unsat}");
}

/// n states chained by n − 1 equalities x_i = x_{i+1} + 0.1 (a line), and
/// a comparison on the last: elimination is cubic in n and runs outside
/// the solver's watchdog, so its cost must stay small.
fn chain_space(n: usize) -> (Space, String) {
    let mut s = Space::new();
    for i in 0..n {
        s = s.state(&format!("x{i}"), Some((-1000.0, 1000.0)));
    }
    let eqs: Vec<String> = (0..n - 1)
        .map(|i| format!("x{i} - x{} == 0.1", i + 1))
        .collect();
    (s, eqs.join(" and "))
}

#[test]
fn many_states_on_a_chain_of_equalities() {
    let (mut s, eqs) = chain_space(8);
    // x0 = x7 + 0.7.
    let start = std::time::Instant::now();
    attack(&mut s, &format!("{eqs} and x0 - x7 < 0.7"), None, Unsat);
    attack(
        &mut s,
        &format!("{eqs} and x0 - x7 <= 0.7 and x7 > 990"),
        None,
        Sat,
    );
    assert!(start.elapsed().as_secs_f64() < 5.0, "{:?}", start.elapsed());
    // Past MAX_STATES (8) the sweep does not try: its cost grows with the
    // states and lines in many dimensions are rare.
    let (mut s, eqs) = chain_space(9);
    let f = s.f(&format!("{eqs} and x0 - x8 < 0.8"));
    assert_eq!(decide_by_sweep(&s.problem(None), f), None);
}

#[test]
#[ignore]
fn measure_cost_of_many_states() {
    for n in [50, 100, 200, 400] {
        let (mut s, eqs) = chain_space(n);
        let f = s.f(&format!("{eqs} and x0 - x{} < 1", n - 1));
        let start = std::time::Instant::now();
        let out = decide_by_sweep(&s.problem(None), f);
        eprintln!(
            "chain n={n}: {:?} {:?}",
            start.elapsed(),
            out.map(|o| matches!(o, SatOutcome::Unsat))
        );
    }
    for (n, len) in [(50, 20000), (200, 20000), (400, 40000)] {
        let mut s = Space::new();
        for i in 0..n {
            s = s.state(&format!("x{i}"), Some((-1.0, 1.0)));
        }
        let terms: Vec<String> = (0..len).map(|i| format!("x{}", i % n)).collect();
        let f = s.f(&format!("{} > 1", terms.join(" + ")));
        let start = std::time::Instant::now();
        let out = decide_by_sweep(&s.problem(None), f);
        eprintln!(
            "sum n={n} len={len}: {:?} {:?}",
            start.elapsed(),
            out.is_some()
        );
    }
}

#[test]
fn opposite_slopes_crossing_at_one_root() {
    let mut one = x_in(-1.0, 1.0);
    assert_eq!(
        attack(&mut one, "x >= 0.5 and -x >= -0.5", None, Sat),
        Some(vec![0.5])
    );
    attack(&mut one, "x > 0.5 and -x > -0.5", None, Unsat);
    attack(
        &mut one,
        "(x > 0.5 or -x > -0.5) and 2 * x == 1",
        None,
        Unsat,
    );
    assert_eq!(
        attack(&mut one, "not (x > 0.5 or -x > -0.5)", None, Sat),
        Some(vec![0.5])
    );
    attack(
        &mut one,
        "not (not (x > 0.5) or not (x < 0.75)) and x * 4 >= 3",
        None,
        Unsat,
    );
    // The formula is also the constraint (one root term, twice).
    let mut s = x_in(-1.0, 1.0);
    let f = s.f("x > 0.25 and x < 0.5");
    let out = decide_by_sweep(&s.problem(Some(f)), f);
    assert!(matches!(out, Some(SatOutcome::Sat(_))), "{out:?}");
}

#[test]
fn boolean_operands_built_directly_in_the_pool_make_it_decline() {
    use ctbt::expr::{Op2, Op3};
    let mut s = x_in(-1.0, 1.0);
    let (a, b) = (s.f("x > 0.5"), s.f("x < 0.25"));
    // (x > 0.5) == (x < 0.25): true where both fail. Not a numeric
    // equality: it must not be read as h = 0.
    let iff = s.pool.binary(Op2::Eq, a, b);
    assert_eq!(decide_by_sweep(&s.problem(None), iff), None);
    let lt = s.pool.binary(Op2::Lt, a, b);
    assert_eq!(decide_by_sweep(&s.problem(None), lt), None);
    // if(x > 0.5, x < 0.25, x > 0.75) with boolean branches.
    let c = s.f("x > 0.75");
    let ite = s.pool.ternary(Op3::If, a, b, c);
    assert_eq!(decide_by_sweep(&s.problem(None), ite), None);
}

/// The thermostat of tests/fixtures/soundness with `too_cold` and cool's
/// success written `cold`.
fn thermostat(cold: &str) -> String {
    format!(
        r#"{{"ctbt": 1, "name": "thermostat", "state": ["x"], "input": ["u"],
  "params": {{"T": 20}}, "dynamics": {{"x": "u"}}, "domain": {{"x": [0, 40]}},
  "tree": {{"fallback": [{{"sequence": ["too_cold", "heat"]}}, "cool"]}},
  "leaves": {{
    "too_cold": {{"condition": "{cold}"}},
    "heat": {{"control": {{"u": "1"}}, "success": "not ({cold})", "exit_time": {{"assume": 20}}}},
    "cool": {{"control": {{"u": "-1"}}, "success": "{cold}", "exit_time": {{"assume": 20}}}}
  }}}}"#
    )
}

/// A 2-D design whose leaves switch on the line x + y = 1, written `edge`.
fn diagonal(edge: &str) -> String {
    format!(
        r#"{{"ctbt": 1, "name": "diagonal", "state": ["x", "y"], "input": ["vx", "vy"],
  "dynamics": {{"x": "vx", "y": "vy"}}, "domain": {{"x": [-2, 2], "y": [-2, 2]}},
  "tree": {{"fallback": ["done", "go"]}},
  "leaves": {{
    "done": {{"condition": "{edge}"}},
    "go": {{"control": {{"vx": "1", "vy": "1"}}, "success": "{edge}",
            "exit_time": {{"progress": {{"V": "1 - x - y", "rate": 2, "bounds": [0, 5]}}}}}}
  }}}}"#
    )
}

/// Each obligation's verdict (sorted), and how many the sweep alone decided.
fn verdicts(text: &str) -> (Vec<String>, usize) {
    let mut d = ctbt::Design::new(ctbt::spec::parse_str(text, "redteam5.json").expect("spec"));
    let settings = ctbt::checks::Settings {
        timeout: std::time::Duration::from_secs(20),
        jobs: 1,
    };
    let a = ctbt::checks::analyse(&mut d, &settings);
    let mut v: Vec<String> = a
        .checks
        .iter()
        // Leaf names only: theorem 3 also names its surface by its text.
        .map(|c| {
            format!(
                "{} {:?} {:?}",
                c.name.name(),
                &c.subject[..c.subject.len().min(2)],
                c.verdict
            )
        })
        .collect();
    v.sort();
    let exact = a
        .checks
        .iter()
        .filter(|c| c.engine == ctbt::checks::Engine::Exact)
        .count();
    (v, exact)
}

/// One design written several equivalent ways gets the same verdict on
/// every obligation (the sweep decides some spellings, z3 others).
#[test]
fn equivalent_spellings_of_whole_designs_agree() {
    let mut total_exact = 0;
    for (make, spellings) in [
        (
            thermostat as fn(&str) -> String,
            &[
                "x < T",
                "2 * x - 2 * T < 0",
                "-x > -T",
                "x / 4 < T / 4",
                "T > x",
                "x - T < 0",
            ][..],
        ),
        (
            diagonal,
            &[
                "x + y >= 1",
                "1 <= x + y",
                "2 * x + 2 * y - 2 >= 0",
                "not (x + y < 1)",
                "x >= 1 - y",
            ][..],
        ),
    ] {
        let run = |spelling: &str| verdicts(&make(spelling));
        let (reference, mut exact) = run(spellings[0]);
        assert!(
            reference.iter().filter(|v| v.ends_with("Proved")).count() >= 5,
            "{}: {reference:#?}",
            spellings[0]
        );
        for s in &spellings[1..] {
            let (v, e) = run(s);
            assert_eq!(v, reference, "`{s}` vs `{}`", spellings[0]);
            exact += e;
        }
        total_exact += exact;
    }
    // The comparison means something only if the sweep took part.
    assert!(total_exact > 0, "the sweep decided no obligation");
}

/// A chain of exclusive ors g_{i+1} = a_i ⊕ g_i over atoms x > c_i with
/// distinct roots: every root passed flips every gate above its atom, the
/// worst case of the incremental evaluator (quadratic in the formula). The
/// sweep runs before the solver's watchdog, so this bounds the time a
/// query can take past its limit.
fn xor_chain(s: &mut Space, atoms: usize) -> ctbt::expr::ExprId {
    use ctbt::expr::Op2;
    let x = s.pool.var_ref(s.states[0]);
    let mut g = s.pool.bool(false);
    for i in 0..atoms {
        let c = s.pool.num(i as f64 / atoms as f64);
        let a = s.pool.binary(Op2::Gt, x, c);
        let (na, ng) = (s.pool.not(a), s.pool.not(g));
        let left = s.pool.and([a, ng]);
        let right = s.pool.and([na, g]);
        g = s.pool.or([left, right]);
    }
    g
}

#[test]
fn a_deep_xor_chain_is_swept_exactly() {
    // Parity of #{i : x > i/n}: odd just above 0 (one atom true), even
    // below; with n = 200 atoms, true on (k/n, (k+1)/n] … for even k.
    let mut s = x_in(-1.0, 1.0);
    let f = xor_chain(&mut s, 200);
    let out = decide_by_sweep(&s.problem(None), f);
    assert!(matches!(out, Some(SatOutcome::Sat(_))), "{out:?}");
    let c = s.f("x < 0");
    let out = decide_by_sweep(&s.problem(Some(c)), f);
    assert_eq!(
        out,
        Some(SatOutcome::Unsat),
        "no atom is true below 0: parity 0"
    );
}

#[test]
#[ignore]
fn measure_xor_chain() {
    for n in [1000, 2000, 4000, 7000] {
        let mut s = x_in(-1.0, 1.0);
        let f = xor_chain(&mut s, n);
        let nodes = s.pool.topological(&[f]).len();
        // Unsat: every root is passed.
        let c = s.f("x < 0");
        let start = std::time::Instant::now();
        let out = decide_by_sweep(&s.problem(Some(c)), f);
        eprintln!("xor n={n} nodes={nodes}: {:?} {:?}", start.elapsed(), out);
    }
}

/// The witness follows `Problem::states`, whatever the pool's order.
#[test]
fn states_listed_out_of_pool_order() {
    let mut s = xy(-1.0, 1.0);
    let f = s.f("x == 0.25 and y + x == -0.25");
    let mut p = s.problem(None);
    p.states.reverse();
    p.domain = vec![Some((-1.0, 0.0)), Some((0.0, 1.0))];
    match decide_by_sweep(&p, f) {
        Some(SatOutcome::Sat(w)) => assert_eq!(w.state, vec![-0.5, 0.25]),
        other => panic!("{other:?}"),
    }
    // y = 0.25 is outside y's box, now [-1, 0].
    let g = s.f("x == 0.25 and y + x == 0.5");
    let mut p = s.problem(None);
    p.states.reverse();
    p.domain = vec![Some((-1.0, 0.0)), Some((0.0, 1.0))];
    assert_eq!(decide_by_sweep(&p, g), Some(SatOutcome::Unsat));
    assert_eq!(check_sat_by_solver(&p, g, &limits(10)), SatOutcome::Unsat);
}

/// A coefficient of varied magnitude: thousandths, units, thousands.
fn wide_coef(g: &mut Gen) -> f64 {
    let base = g.below(41) as f64 - 20.0;
    [0.001, 0.1, 1.0, 1000.0][g.below(4) as usize] * base
}

fn wide_affine(g: &mut Gen, vars: &[&str]) -> String {
    let mut terms = Vec::new();
    for v in vars {
        if g.below(4) == 0 {
            continue;
        }
        terms.push(match g.below(3) {
            0 => format!("{} * {v}", wide_coef(g)),
            1 => format!("{v} / {}", (g.below(7) + 1) as f64 * 0.5),
            _ => format!("-({v} - {})", wide_coef(g)),
        });
    }
    terms.push(format!("{}", wide_coef(g)));
    terms.join(" + ")
}

/// Random queries over one to three states, some unbounded, with an
/// equality carrier, a constraint and coefficients of varied magnitude:
/// the sweep, when it decides, never contradicts z3.
fn wide_differential(cases: u64, seed: u64) -> (usize, usize, usize) {
    let mut g = Gen(seed);
    let (mut sat, mut unsat, mut declined) = (0, 0, 0);
    let ops = ["<", "<=", ">", ">=", "==", "!="];
    for case in 0..cases {
        let n = 1 + (case % 3) as usize;
        let names = ["x", "y", "z"];
        let mut s = Space::new();
        for v in &names[..n] {
            let dom = (g.below(3) > 0).then(|| {
                let lo = wide_coef(&mut g).min(0.0);
                (lo, lo + 1.0 + g.below(5) as f64)
            });
            s = s.state(v, dom);
        }
        let vars = &names[..n];
        let cmp = |g: &mut Gen| {
            let op = ops[g.below(6) as usize];
            format!("{} {op} {}", wide_affine(g, vars), wide_affine(g, vars))
        };
        let eqs: Vec<String> = (0..n - 1)
            .map(|_| format!("{} == {}", wide_affine(&mut g, vars), wide_coef(&mut g)))
            .collect();
        let atoms: Vec<String> = (0..5).map(|_| cmp(&mut g)).collect();
        let body = shared_formula(&mut g, &atoms, 6);
        let src = if eqs.is_empty() {
            body
        } else {
            format!("{} and ({body})", eqs.join(" and "))
        };
        let constraint =
            (g.below(2) == 0).then(|| format!("({}) or ({})", cmp(&mut g), cmp(&mut g)));
        let f = s.f(&src);
        let c = constraint.as_deref().map(|c| s.f(c));
        let problem = s.problem(c);
        let Some(by_sweep) = decide_by_sweep(&problem, f) else {
            declined += 1;
            continue;
        };
        let by_z3 = check_sat_by_solver(&problem, f, &limits(10));
        match (&by_sweep, &by_z3) {
            (SatOutcome::Unsat, SatOutcome::Sat(w)) => {
                panic!("case {case}: `{src}` / {constraint:?}: sweep unsat, z3 has {w:?}")
            }
            (SatOutcome::Sat(w), SatOutcome::Unsat) => {
                panic!("case {case}: `{src}` / {constraint:?}: z3 unsat, sweep has {w:?}")
            }
            (SatOutcome::Sat(w), _) => {
                assert_eq!(w.certificate, Certificate::Exact);
                sat += 1
            }
            (SatOutcome::Unsat, _) => unsat += 1,
            (other, _) => panic!("case {case}: the sweep gave {other:?}"),
        }
    }
    (sat, unsat, declined)
}

#[test]
fn wide_coefficients_unbounded_states_and_constraints_agree_with_z3() {
    let (sat, unsat, declined) = wide_differential(150, 55);
    assert!(
        sat >= 20 && unsat >= 20,
        "sat {sat}, unsat {unsat}, declined {declined}"
    );
}

#[test]
#[ignore]
fn wide_differential_long() {
    for seed in 0..20 {
        let r = wide_differential(500, 1000 + seed);
        eprintln!("seed {seed}: {r:?}");
    }
}
