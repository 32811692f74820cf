//! Red-team of the lazily built corner conjuncts, the exit-box vanishing
//! filter (src/dynamics/abstraction.rs) and the per-thread affine-form
//! memo of the sweep (src/smt/sweep.rs).
//!
//! - Cone designs: every atom is a half-plane (or line) through one point
//!   c, so every surface meets at c and every part touches c, often only at
//!   that corner. The leaves' fields are constant, so the real switches
//!   through c are known exactly: a leaf whose own field points from its
//!   cone straight at c reaches c (the whole open ray c − s·v, s > 0, has
//!   one active leaf), and the owner of c whose field points into a cone
//!   whose own field points the same way leaves into it. Each must be an
//!   edge of the prepares graph (a missing one is a wrong "proved").
//! - Hand designs: a corner-only touch, a move into a part that is a single
//!   point, an arrival through a triple point, unbounded domains, a
//!   periodic state, a constraint whose box differs from the domain's.
//! - The affine-form memo: two pool clones whose equal ids name different
//!   terms, and one pool asked in two state orders, on one thread.

mod common;

use common::random::Gen;
use common::space::{limits, Space};
use ctbt::checks::{self, Settings};
use ctbt::eval::{Point, PointEvaluator};
use ctbt::expr::{ExprPool, Op2, VarKind};
use ctbt::internals::smt::{check_sat_by_solver, decide_by_sweep, Problem, SatOutcome};
use ctbt::Design;
use std::collections::BTreeSet;
use std::time::Duration;

type Edges = BTreeSet<(usize, usize)>;

fn settings() -> Settings {
    Settings {
        timeout: Duration::from_secs(20),
        jobs: 1,
    }
}

fn design(text: &str) -> Design {
    Design::new(ctbt::spec::parse_str(text, "rt7.json").unwrap_or_else(|e| panic!("{e}\n{text}")))
}

/// The derived graph's edges, or `None` if the abstraction is incomplete
/// (then the test says so: no silent skips).
fn edges_of(a: &checks::Analysis) -> Option<Edges> {
    if a.abstraction_incomplete.is_some() {
        return None;
    }
    a.prepares
        .as_ref()
        .map(|p| p.graph.edges.iter().map(|e| (e.from, e.to)).collect())
}

fn leaf(d: &Design, name: &str) -> usize {
    d.model
        .leaves
        .iter()
        .position(|l| l.name == name)
        .unwrap_or_else(|| panic!("no leaf {name}"))
}

fn names(d: &Design, e: &Edges) -> Vec<String> {
    e.iter()
        .map(|&(i, j)| format!("{} -> {}", d.model.leaves[i].name, d.model.leaves[j].name))
        .collect()
}

/// Direct execution: the active leaf at a state.
struct Exec {
    eval: PointEvaluator,
    point: Point,
}

impl Exec {
    fn new(d: &Design) -> Exec {
        Exec {
            eval: PointEvaluator::new(d),
            point: Point::new(d),
        }
    }
    fn at(&mut self, x: &[f64]) -> usize {
        self.eval.evaluate(x, &mut self.point);
        assert_eq!(
            self.point.operating,
            [self.point.active],
            "Ω disagrees with execution at {x:?}"
        );
        self.point.active
    }
}

fn analyse_edges(text: &str) -> (Design, Edges) {
    let d = design(text);
    let a = checks::analyse(&d, &settings());
    let e = edges_of(&a).unwrap_or_else(|| {
        panic!(
            "abstraction incomplete: {:?}\n{text}",
            a.abstraction_incomplete
        )
    });
    (d, e)
}

fn assert_edges(d: &Design, edges: &Edges, want: &[(&str, &str)], text: &str) {
    for (i, j) in want {
        assert!(
            edges.contains(&(leaf(d, i), leaf(d, j))),
            "real move {i} -> {j} missing from {:?}:\n{text}",
            names(d, edges)
        );
    }
}

/// Whether the design is proved, and its graph.
fn proved(text: &str) -> (bool, Edges) {
    let d = design(text);
    let a = checks::analyse(&d, &settings());
    let v = ctbt::Report::new(&d, &a, Default::default()).verdict == "proved";
    (v, edges_of(&a).expect("complete abstraction"))
}

// ---------------------------------------------------------------------------
// Cone designs.

struct Cone {
    text: String,
    c: Vec<f64>,
}

fn num(v: f64) -> String {
    format!("{v}")
}

const VARS: [&str; 3] = ["x", "y", "z"];

/// A half-space (or hyperplane) through c: a·(x − c) ⋈ 0, written in one
/// of several equivalent ways.
fn cone_atom(g: &mut Gen, c: &[f64]) -> String {
    let coefs = [-2.0, -1.0, 0.0, 0.0, 1.0, 2.0];
    let a: Vec<f64> = loop {
        let a: Vec<f64> = c.iter().map(|_| coefs[g.below(6) as usize]).collect();
        if a.iter().any(|&v| v != 0.0) {
            break a;
        }
    };
    let k: f64 = a.iter().zip(c).map(|(a, c)| a * c).sum();
    let ops = ["<", "<=", ">", ">=", "<", ">", "=="];
    let width = if g.below(5) == 0 { 7 } else { 6 };
    let op = ops[g.below(width) as usize];
    let lhs: Vec<String> = a
        .iter()
        .zip(VARS)
        .filter(|(a, _)| **a != 0.0)
        .map(|(a, v)| format!("{}*{v}", num(*a)))
        .collect();
    let lhs = lhs.join(" + ");
    match g.below(3) {
        0 => format!("{lhs} {op} {}", num(k)),
        1 => format!("{lhs} - {} {op} 0", num(k)),
        _ => {
            let flipped = match op {
                "<" => ">",
                "<=" => ">=",
                ">" => "<",
                ">=" => "<=",
                other => other,
            };
            format!("{} {flipped} {lhs}", num(k))
        }
    }
}

/// A fallback of leaves, each failing outside a union or intersection of
/// cones at c (the last never fails), with constant fields.
fn cone(seed: u64, dim: usize) -> Cone {
    let mut g = Gen(seed);
    let c: Vec<f64> = [[0.0, 0.0, 0.0], [0.5, -0.5, 0.25], [-1.0, 0.25, 0.5]][g.below(3) as usize]
        [..dim]
        .to_vec();
    let n = 3 + g.below(3) as usize;
    let mut leaves = Vec::new();
    let mut names = Vec::new();
    let fields = [-1.0, 0.0, 1.0, 0.5];
    let vars = &VARS[..dim];
    let inputs: Vec<String> = vars.iter().map(|v| format!("v{v}")).collect();
    for k in 0..n {
        let failure = if k + 1 == n {
            "false".to_string()
        } else {
            let a = cone_atom(&mut g, &c);
            match g.below(4) {
                0 => a,
                1 => format!("{a} or {}", cone_atom(&mut g, &c)),
                2 => format!("not ({a} and {})", cone_atom(&mut g, &c)),
                _ => format!("{a} and {}", cone_atom(&mut g, &c)),
            }
        };
        let control: Vec<String> = inputs
            .iter()
            .map(|u| format!(r#""{u}": "{}""#, num(fields[g.below(4) as usize])))
            .collect();
        names.push(format!("\"l{k}\""));
        leaves.push(format!(
            r#""l{k}": {{"control": {{{}}}, "success": "false", "failure": "{failure}", "exit_time": {{"assume": 2}}}}"#,
            control.join(", ")
        ));
    }
    let boxed = |vs: &[&str]| -> String {
        let d: Vec<String> = vs.iter().map(|v| format!(r#""{v}": [-3, 3]"#)).collect();
        format!(r#""domain": {{{}}},"#, d.join(", "))
    };
    let (domain, constraint) = match g.below(5) {
        // Unbounded in x (and in every state).
        0 => (boxed(&vars[1..]), ""),
        1 => (String::new(), ""),
        2 => (format!(r#"{} "periodic": ["x"],"#, boxed(vars)), ""),
        3 => (
            boxed(vars),
            r#""constraint": "(x - 1)^2 + (y + 0.5)^2 <= 16","#,
        ),
        _ => (boxed(vars), ""),
    };
    let quoted = |xs: &[String]| -> String {
        xs.iter()
            .map(|x| format!("\"{x}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let dynamics: Vec<String> = vars
        .iter()
        .zip(&inputs)
        .map(|(v, u)| format!(r#""{v}": "{u}""#))
        .collect();
    let states: Vec<String> = vars.iter().map(|v| v.to_string()).collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "cone", "state": [{}], "input": [{}], "dynamics": {{{}}},
            {domain} {constraint} "tree": {{"fallback": [{}]}}, "leaves": {{{}}}}}"#,
        quoted(&states),
        quoted(&inputs),
        dynamics.join(", "),
        names.join(", "),
        leaves.join(", "),
    );
    Cone { text, c }
}

/// The real switches through the cone point c (see the module docs).
fn cone_oracle(d: &Design, cone: &Cone) -> Edges {
    let mut ex = Exec::new(d);
    let fields = ctbt::eval::FieldEvaluator::new(d);
    let n = d.model.leaves.len();
    let c = &cone.c;
    let v: Vec<Vec<f64>> = (0..n).map(|k| fields.evaluate(k, c).1).collect();
    let pt = |s: f64, w: &[f64]| -> Vec<f64> { c.iter().zip(w).map(|(c, w)| c + s * w).collect() };
    let still = |w: &[f64]| w.iter().all(|&v| v == 0.0);
    let owner = ex.at(c);
    let mut out = Edges::new();
    for (i, vi) in v.iter().enumerate() {
        if still(vi) || i == owner {
            continue;
        }
        // The open ray c − s·v_i (s > 0) has one active leaf (scale
        // invariance); it is i when i's field points at c along it.
        if ex.at(&pt(-1.0, vi)) == i && ex.at(&pt(-0.25, vi)) == i {
            out.insert((i, owner));
        }
    }
    // The owner's field and l's own field point the same way, into l's
    // cone: the departure the 1-D oracle of tests/soundness_fuzz.rs
    // asserts (the owner's field and the side's own field both point
    // away). Not asserted: fields that only meet in a nonconvex region of
    // l (seed 8_200_006, see `a_pass_through_an_instant_is_no_switch`),
    // or along a line part of l while the owner's field points into its
    // open part (seed 8_200_910: Filippov sliding between two tangent
    // fields, outside the module's completeness argument).
    let vo = &v[owner];
    if !still(vo) {
        let l = ex.at(&pt(1.0, vo));
        let w = &v[l];
        let cross: f64 = if vo.len() == 2 {
            vo[0] * w[1] - vo[1] * w[0]
        } else {
            let c = [
                vo[1] * w[2] - vo[2] * w[1],
                vo[2] * w[0] - vo[0] * w[2],
                vo[0] * w[1] - vo[1] * w[0],
            ];
            c.iter().map(|x| x.abs()).sum()
        };
        let dot: f64 = vo.iter().zip(w).map(|(a, b)| a * b).sum();
        if l != owner && cross == 0.0 && dot > 0.0 && ex.at(&pt(0.25, vo)) == l {
            out.insert((owner, l));
        }
    }
    out
}

#[derive(Default, Debug)]
struct Tally {
    designs: usize,
    moves: usize,
    incomplete: usize,
}

fn check_cone(seed: u64, dim: usize, tally: &mut Tally) {
    let cone = cone(seed, dim);
    let d = design(&cone.text);
    let oracle = cone_oracle(&d, &cone);
    let a = checks::analyse(&d, &settings());
    tally.designs += 1;
    let Some(edges) = edges_of(&a) else {
        tally.incomplete += 1;
        return;
    };
    tally.moves += oracle.len();
    let missing: Edges = oracle.difference(&edges).copied().collect();
    assert!(
        missing.is_empty(),
        "seed {seed}: real moves through {:?} missing: {:?} (graph {:?}):\n{}",
        cone.c,
        names(&d, &missing),
        names(&d, &edges),
        cone.text
    );
}

#[test]
fn moves_through_a_point_where_every_surface_meets_are_edges() {
    let mut tally = Tally::default();
    for seed in 0..10 {
        check_cone(7_000_000 + seed, 2, &mut tally);
    }
    for seed in 0..4 {
        check_cone(7_100_000 + seed, 3, &mut tally);
    }
    eprintln!("cones: {tally:?}");
    assert!(tally.moves >= 5, "too few real moves to test: {tally:?}");
    assert!(tally.incomplete * 4 <= tally.designs, "{tally:?}");
}

fn cone_run(dim: usize, seeds: u64) {
    let mut tally = Tally::default();
    for seed in 0..seeds {
        check_cone(8_000_000 + 100_000 * dim as u64 + seed, dim, &mut tally);
    }
    eprintln!("{dim}-D cones: {tally:?}");
    assert!(tally.moves > seeds as usize / 4, "{tally:?}");
    assert!(tally.incomplete * 10 <= tally.designs, "{tally:?}");
}

#[test]
#[ignore = "long run: cargo test --release --test redteam7 -- --ignored --nocapture"]
fn cone_long_run_2d() {
    cone_run(2, 1200);
}

#[test]
#[ignore = "long run: cargo test --release --test redteam7 -- --ignored --nocapture"]
fn cone_long_run_3d() {
    cone_run(3, 400);
}

// ---------------------------------------------------------------------------
// Hand designs.

fn two_d(domain: &str, extra: &str, tree: &str, leaves: &[(&str, &str, &str, &str)]) -> String {
    let leaves: Vec<String> = leaves
        .iter()
        .map(|(name, vx, vy, failure)| {
            format!(
                r#""{name}": {{"control": {{"vx": "{vx}", "vy": "{vy}"}}, "success": "false", "failure": "{failure}", "exit_time": {{"assume": 2}}}}"#
            )
        })
        .collect();
    format!(
        r#"{{"ctbt": 1, "name": "rt7", "state": ["x", "y"], "input": ["vx", "vy"], "dynamics": {{"x": "vx", "y": "vy"}},
            {domain} {extra} "tree": {tree}, "leaves": {{{}}}}}"#,
        leaves.join(", ")
    )
}

/// `a` (x < 0 ∧ y < 0) drives along the diagonal into the corner (0, 0),
/// which `b` (x ≥ 0 ∧ y ≥ 0) owns: the two parts touch only there. Both
/// surfaces vanish at the crossing point.
#[test]
fn a_corner_only_touch_is_a_move() {
    for (domain, extra) in [
        (r#""domain": {"x": [-2, 2], "y": [-2, 2]},"#, ""),
        ("", ""),
        (r#""domain": {"y": [-2, 2]},"#, ""),
        (
            r#""domain": {"x": [-2, 2], "y": [-2, 2]},"#,
            r#""constraint": "x + y <= 1","#,
        ),
        (
            r#""domain": {"x": [-2, 2], "y": [-2, 2]}, "periodic": ["x", "y"],"#,
            "",
        ),
    ] {
        let text = two_d(
            domain,
            extra,
            r#"{"fallback": ["a", "b", "c"]}"#,
            &[
                ("a", "1", "1", "not (x < 0 and y < 0)"),
                ("b", "0", "0", "not (x >= 0 and y >= 0)"),
                ("c", "0", "0", "false"),
            ],
        );
        let (d, edges) = analyse_edges(&text);
        let mut ex = Exec::new(&d);
        assert_eq!(ex.at(&[-1.0, -1.0]), leaf(&d, "a"));
        assert_eq!(ex.at(&[0.0, 0.0]), leaf(&d, "b"));
        // Elsewhere on the axes: c (a reaches them too off the diagonal).
        assert_eq!(ex.at(&[-0.5, 0.0]), leaf(&d, "c"));
        assert_edges(&d, &edges, &[("a", "b"), ("a", "c")], &text);
    }
}

/// The target part is a single point: `p` owns only (0.5, −0.5), where
/// x − y = 1 and x + y = 0 meet; `a` drives straight at it along x + y = 0
/// from the side x − y < 1, and from it `p` drives on into `z` (whose
/// own field carries the state on: a classical solution).
#[test]
fn a_part_that_is_a_point_is_entered_and_left() {
    let text = two_d(
        r#""domain": {"x": [-3, 3], "y": [-3, 3]},"#,
        "",
        r#"{"fallback": ["p", "a", "z"]}"#,
        &[
            ("p", "1", "-1", "not (x - y == 1 and x + y == 0)"),
            ("a", "1", "-1", "not (x - y < 1)"),
            ("z", "1", "-1", "false"),
        ],
    );
    let (d, edges) = analyse_edges(&text);
    let mut ex = Exec::new(&d);
    assert_eq!(ex.at(&[0.5, -0.5]), leaf(&d, "p"));
    assert_eq!(ex.at(&[0.0, 0.0]), leaf(&d, "a"));
    assert_eq!(ex.at(&[1.0, -1.0]), leaf(&d, "z"));
    assert_edges(&d, &edges, &[("a", "p"), ("p", "z")], &text);
}

/// A segment part: `s` owns x = 0 for |y| ≤ 1; `a` (x < 0) drives across
/// it at its end point (0, 1), where y = 1 vanishes too, into `b` (x > 0).
#[test]
fn a_crossing_at_the_end_of_a_segment_part() {
    let text = two_d(
        r#""domain": {"x": [-2, 2], "y": [-2, 2]},"#,
        "",
        r#"{"fallback": ["s", "a", "b"]}"#,
        &[
            ("s", "0", "1", "not (x == 0 and y <= 1 and y >= -1)"),
            ("a", "1", "0", "not (x < 0)"),
            ("b", "0", "0", "false"),
        ],
    );
    let (d, edges) = analyse_edges(&text);
    let mut ex = Exec::new(&d);
    assert_eq!(ex.at(&[0.0, 1.0]), leaf(&d, "s"));
    assert_eq!(ex.at(&[0.0, 1.5]), leaf(&d, "b"));
    // a → s on |y| ≤ 1, a → b above; s slides up to (0, 1) and leaves
    // into b (its own field points along x = 0 out of the segment).
    assert_edges(&d, &edges, &[("a", "s"), ("a", "b"), ("s", "b")], &text);
}

/// A departure at a corner: `s` owns the ray y = 0, x ≤ 1 and slides along
/// it (its field (1, 0)); at (1, 0) the segment ends where x = 1 vanishes
/// too, and the state goes on into `r` (x > 1), which `u` (y > 0) and `d`
/// (y < 0) both push back toward y = 0.
#[test]
fn a_sliding_departure_at_a_corner() {
    let text = two_d(
        r#""domain": {"x": [-2, 3], "y": [-2, 2]},"#,
        "",
        r#"{"fallback": ["r", "s", "u", "d"]}"#,
        &[
            ("r", "1", "0", "not (x > 1)"),
            ("s", "1", "0", "not (y == 0)"),
            ("u", "1", "-1", "not (y > 0)"),
            ("d", "1", "1", "false"),
        ],
    );
    let (d, edges) = analyse_edges(&text);
    let mut ex = Exec::new(&d);
    assert_eq!(ex.at(&[1.0, 0.0]), leaf(&d, "s"));
    assert_eq!(ex.at(&[1.5, 0.0]), leaf(&d, "r"));
    assert_eq!(ex.at(&[0.0, 0.5]), leaf(&d, "u"));
    assert_eq!(ex.at(&[0.0, -0.5]), leaf(&d, "d"));
    assert_edges(
        &d,
        &edges,
        &[("u", "s"), ("d", "s"), ("s", "r"), ("u", "r"), ("d", "r")],
        &text,
    );
}

/// Three surfaces meet at (0, 0): x = 0, y = 0 and x = y. `g` owns the
/// diagonal x = y < 0 and slides along it (field (1, 1)) into the corner,
/// owned by `o`; `a` (x < y ∧ x < 0) runs parallel to the diagonal and
/// reaches the y-axis at y > 0, owned by `b`. (o's own departure into a's
/// cone is not classical: a's field turns the state back, not asserted.)
#[test]
fn three_surfaces_meeting_at_the_crossing_point() {
    let text = two_d(
        r#""domain": {"x": [-2, 2], "y": [-2, 2]},"#,
        "",
        r#"{"fallback": ["o", "g", "a", "b"]}"#,
        &[
            ("o", "-1", "2", "not (x == 0 and y == 0)"),
            ("g", "1", "1", "not (x == y and x < 0)"),
            ("a", "1", "1", "not (x < y and x < 0)"),
            ("b", "0", "0", "false"),
        ],
    );
    let (d, edges) = analyse_edges(&text);
    let mut ex = Exec::new(&d);
    assert_eq!(ex.at(&[0.0, 0.0]), leaf(&d, "o"));
    assert_eq!(ex.at(&[-1.0, -1.0]), leaf(&d, "g"));
    assert_eq!(ex.at(&[-1.0, -0.5]), leaf(&d, "a"));
    assert_eq!(ex.at(&[1.0, 1.0]), leaf(&d, "b"));
    assert_eq!(ex.at(&[0.0, 0.5]), leaf(&d, "b"));
    assert_edges(&d, &edges, &[("g", "o"), ("a", "b")], &text);
}

// ---------------------------------------------------------------------------
// The sweep's affine-form memo.

/// What the sweep answered, as Sat / Unsat / declined.
fn sweep_answer(problem: &Problem, f: ctbt::expr::ExprId) -> &'static str {
    match decide_by_sweep(problem, f) {
        Some(SatOutcome::Sat(_)) => "sat",
        Some(SatOutcome::Unsat) => "unsat",
        Some(_) => "unknown",
        None => "declined",
    }
}

fn z3_answer(problem: &Problem, f: ctbt::expr::ExprId) -> &'static str {
    match check_sat_by_solver(problem, f, &limits(10)) {
        SatOutcome::Sat(_) => "sat",
        SatOutcome::Unsat => "unsat",
        _ => "unknown",
    }
}

/// Two clones of one pool grow differently: the same new id is x + y in
/// one and x − y in the other. Asked one after the other on this thread,
/// each must be answered on its own terms (a memo keyed by id alone would
/// give the second the first's form: a false Unsat).
#[test]
fn pool_clones_with_equal_ids_for_different_terms() {
    let mut base = ExprPool::new();
    let x = base.add_var("x", VarKind::State);
    let y = base.add_var("y", VarKind::State);
    let (xr, yr) = (base.var_ref(x), base.var_ref(y));
    let (half, quarter) = (base.num(0.5), base.num(0.25));
    let lower_x = base.binary(Op2::Ge, xr, half);
    let lower_y = base.binary(Op2::Ge, yr, quarter);
    let problem_of = |pool: &ExprPool| -> (Vec<_>, Vec<_>, Vec<_>) {
        let _ = pool;
        (vec![x, y], vec![Some((-2.0, 2.0)); 2], vec![false; 2])
    };
    for round in 0..3 {
        let (c1, c2) = (base.clone(), base.clone());
        let sum = c1.binary(Op2::Add, xr, yr);
        let diff = c2.binary(Op2::Sub, xr, yr);
        assert_eq!(
            sum, diff,
            "the clones should reuse one id for different terms"
        );
        let f1 = {
            let eq = c1.binary(Op2::Eq, sum, half);
            c1.and([eq, lower_x, lower_y])
        };
        let f2 = {
            let eq = c2.binary(Op2::Eq, diff, half);
            c2.and([eq, lower_x, lower_y])
        };
        assert_eq!(f1, f2, "round {round}: the queries should share ids too");
        let mk = |pool| {
            let (states, domain, periodic) = problem_of(pool);
            Problem {
                pool,
                states,
                domain,
                periodic,
                constraint: None,
            }
        };
        let (p1, p2) = (mk(&c1), mk(&c2));
        // x + y = 0.5 with x ≥ 0.5, y ≥ 0.25: none; x − y = 0.5: (0.75, 0.25).
        for _ in 0..2 {
            assert_eq!(sweep_answer(&p1, f1), "unsat", "round {round}: x + y");
            assert_eq!(sweep_answer(&p2, f2), "sat", "round {round}: x − y");
        }
        assert_eq!(z3_answer(&p1, f1), "unsat");
        assert_eq!(z3_answer(&p2, f2), "sat");
    }
}

/// One pool asked with its states in two orders (and with a state left
/// out), alternately: the witness must satisfy the formula in the order
/// asked, and the answers must not depend on which order came first.
#[test]
fn one_pool_in_two_state_orders() {
    let mut s = Space::new()
        .state("x", Some((-4.0, 4.0)))
        .state("y", Some((-1.0, 1.0)))
        .param("k", 3.0);
    // Sat only at x = 3, y = 0.5 (up to the line): x − 2y = 2 with x ≥ 3,
    // y ≥ 0.5 and x + y ≤ 3.5 is the single point (3, 0.5).
    let f = s.f("x - 2*y == k - 1 and x >= k and y >= 0.5 and x + y <= 3.5");
    let g = s.f("x - 2*y == k - 1 and x >= k and y >= 0.6");
    let forward = s.problem(None);
    let mut backward = s.problem(None);
    backward.states.reverse();
    backward.domain.reverse();
    backward.periodic.reverse();
    for round in 0..3 {
        for (name, p) in [("forward", &forward), ("backward", &backward)] {
            match decide_by_sweep(p, f) {
                Some(SatOutcome::Sat(w)) => {
                    let state = if name == "forward" {
                        w.state.clone()
                    } else {
                        w.state.iter().rev().copied().collect()
                    };
                    assert_eq!(s.eval(f, &state), 1.0, "round {round} {name}: {w:?}");
                    assert_eq!(state, vec![3.0, 0.5], "round {round} {name}");
                }
                other => panic!("round {round} {name}: {other:?}"),
            }
            // x ≥ 3, y ≥ 0.6 forces x − 2y ≤ ... x = 2 + 2y ≥ 3.2 within
            // x ≤ 4, y ≤ 1: sat at (3.2, 0.6).
            assert_eq!(sweep_answer(p, g), "sat", "round {round} {name}");
            assert_eq!(z3_answer(p, g), "sat", "round {round} {name}");
        }
    }
}

/// A correct design whose only way from `a` into `b` is the corner (0, 0):
/// proved (checked by hand: every run reaches x ≥ 1 within 3 s; the CLI's
/// `--simulate 100` agrees), with the corner move a → b in the graph and
/// the surfaces of a and b checked at it.
#[test]
fn a_corner_move_in_a_proved_design() {
    let text = r#"{"ctbt": 1, "name": "corner-goal", "state": ["x", "y"], "input": ["vx", "vy"], "dynamics": {"x": "vx", "y": "vy"},
      "domain": {"x": [-2, 2], "y": [-2, 2]},
      "tree": {"fallback": ["goal", "b", "a", "c"]},
      "leaves": {
        "goal": {"condition": "x >= 1"},
        "b": {"control": {"vx": "1", "vy": "0"}, "success": "false", "failure": "not (x >= 0 and y >= 0)", "exit_time": {"progress": {"V": "1 - x", "rate": 1}}},
        "a": {"control": {"vx": "1", "vy": "1"}, "success": "false", "failure": "not (x < 0 and y < 0)", "exit_time": {"progress": {"V": "-x", "rate": 1}}},
        "c": {"control": {"vx": "1", "vy": "0"}, "success": "false", "failure": "false", "exit_time": {"progress": {"V": "1 - x", "rate": 1}}}}}"#;
    let d = design(text);
    let (v, edges) = proved(text);
    assert!(v, "the design is correct and was proved before");
    assert_edges(&d, &edges, &[("a", "b"), ("a", "c"), ("c", "b")], text);
    assert!(
        !edges.contains(&(leaf(&d, "b"), leaf(&d, "a"))),
        "b never enters a (its field is (1, 0) on x ≥ 0)"
    );
}

/// Unbounded in both states, with nonlinear surfaces (x·y = 1 and
/// x / (1 + y²) = 3): the exit and part boxes have infinite bounds. `a`
/// (field (y, x), so d(xy)/dt = x² + y² > 0) reaches x·y = 1, owned by
/// `b`, and `c` (field (1, 0)) does too where y > 0.
#[test]
fn unbounded_boxes_with_nonlinear_surfaces() {
    let text = r#"{"ctbt": 1, "name": "hyp", "state": ["x", "y"], "input": ["vx", "vy"], "dynamics": {"x": "vx", "y": "vy"},
      "tree": {"fallback": ["b", "c", "a"]},
      "leaves": {
        "b": {"control": {"vx": "0", "vy": "0"}, "success": "false", "failure": "not (x*y >= 1)", "exit_time": {"assume": 1}},
        "c": {"control": {"vx": "1", "vy": "0"}, "success": "false", "failure": "not (x / (1 + y*y) > 3 and x*y < 1)", "exit_time": {"assume": 1}},
        "a": {"control": {"vx": "y", "vy": "x"}, "success": "false", "failure": "false", "exit_time": {"assume": 1}}}}"#;
    let (d, edges) = analyse_edges(text);
    let mut ex = Exec::new(&d);
    assert_eq!(ex.at(&[0.5, 0.5]), leaf(&d, "a"));
    assert_eq!(ex.at(&[4.0, 0.1]), leaf(&d, "c"));
    assert_eq!(ex.at(&[10.0, 0.1]), leaf(&d, "b"));
    // a reaches b from (0.5, 0.5) along x = y; c reaches b from (4, 0.1)
    // at x = 10.
    assert_edges(&d, &edges, &[("a", "b"), ("c", "b")], text);
}

/// A corner on the wrap of a periodic state: `a` (x > 2 ∧ y < 0) drives
/// along (1, 1) from (2.5, −0.5) to (3, 0) ≡ (−3, 0), where `b` (x < −2 ∧
/// y ≥ 0) owns it: the wrap and y = 0 are crossed at the same instant.
#[test]
fn a_corner_on_the_wrap() {
    let text = two_d(
        r#""domain": {"x": [-3, 3], "y": [-2, 2]}, "periodic": ["x"],"#,
        "",
        r#"{"fallback": ["a", "b", "c"]}"#,
        &[
            ("a", "1", "1", "not (x > 2 and y < 0)"),
            ("b", "0", "0", "not (x < -2 and y >= 0)"),
            ("c", "0", "0", "false"),
        ],
    );
    let (d, edges) = analyse_edges(&text);
    let mut ex = Exec::new(&d);
    assert_eq!(ex.at(&[2.5, -0.5]), leaf(&d, "a"));
    assert_eq!(ex.at(&[-3.0, 0.0]), leaf(&d, "b"));
    assert_edges(&d, &edges, &[("a", "b"), ("a", "c")], &text);
}

/// The graph as named edges.
fn named(d: &Design, e: &Edges) -> BTreeSet<String> {
    names(d, e).into_iter().collect()
}

/// One design analysed on one thread with its states in both orders,
/// twice each (the sweep memo and the answer cache see both orders of
/// one text, and equal ids in different pools): one graph.
#[test]
fn state_order_and_reanalysis_do_not_change_the_graph() {
    let forward = two_d(
        r#""domain": {"x": [-2, 2], "y": [-2, 2]},"#,
        "",
        r#"{"fallback": ["o", "g", "a", "b"]}"#,
        &[
            ("o", "-1", "2", "not (x == 0 and y == 0)"),
            ("g", "1", "1", "not (x == y and x < 0)"),
            ("a", "1", "1", "not (x < y and x < 0)"),
            ("b", "0", "0", "false"),
        ],
    );
    let backward = forward.replace(r#""state": ["x", "y"]"#, r#""state": ["y", "x"]"#);
    assert_ne!(forward, backward);
    let mut graphs = Vec::new();
    for text in [&forward, &backward, &forward, &backward] {
        let (d, e) = analyse_edges(text);
        graphs.push(named(&d, &e));
    }
    for g in &graphs[1..] {
        assert_eq!(g, &graphs[0]);
    }
    for want in ["g -> o", "a -> b"] {
        assert!(graphs[0].contains(want), "{want} missing: {:?}", graphs[0]);
    }
}

/// The 1-D pass-through: `o` owns x = 5 with its field pointing back
/// (−1), `l` (x < 5) and `r` (x > 5) both drive right: the state passes
/// x = 5 (o holds it for an instant and never acts). The switch is l → r;
/// the graph also has the visit l → o and (the 1-D sweep decides the
/// departure exactly) o → r.
#[test]
fn pass_through_a_point_in_one_dimension() {
    let text = r#"{"ctbt": 1, "name": "pass", "state": ["x"], "input": ["u"], "dynamics": {"x": "u"}, "domain": {"x": [0, 10]},
      "tree": {"fallback": ["o", "l", "r"]},
      "leaves": {
        "o": {"control": {"u": "-1"}, "success": "false", "failure": "not (x == 5)", "exit_time": {"assume": 1}},
        "l": {"control": {"u": "1"}, "success": "false", "failure": "not (x < 5)", "exit_time": {"assume": 1}},
        "r": {"control": {"u": "1"}, "success": "false", "failure": "false", "exit_time": {"assume": 1}}}}"#;
    let (d, edges) = analyse_edges(text);
    assert_edges(&d, &edges, &[("l", "r"), ("l", "o"), ("o", "r")], text);
}

/// The leaf at x0 + k·dt·v for k < steps (direct execution).
fn leaves_on_line(d: &Design, x0: [f64; 2], v: [f64; 2], dt: f64, steps: usize) -> Vec<usize> {
    let mut ex = Exec::new(d);
    (0..steps)
        .map(|k| {
            let t = k as f64 * dt;
            ex.at(&[x0[0] + t * v[0], x0[1] + t * v[1]])
        })
        .collect()
}

/// The same pass-through in 2-D (reduced from cone seed 8_200_006): `l1`
/// owns the segment x = 0, x + y ≤ 0 (field (−1, −1)); `l2` owns x < 0 and
/// x + y > 0 (field (0.5, 0)); `l0` owns x > 0 ∧ x + y ≤ 0 (field (0, −1)).
/// x(t) = (0.5 (t − 2), 0) from (−1, 0) is a classical (Carathéodory and
/// Filippov) solution: l2 on [0, 2), l1 at t = 2 only (the origin), l2
/// after. l1's field never acts, so this is no switch (module docs of
/// src/dynamics/abstraction.rs): the graph needs no move out of l1, and
/// has none (`stayed_on` rules out the departure at the origin). It has
/// the move into l1, so an instant in a leaf is seen.
#[test]
fn a_pass_through_an_instant_is_no_switch() {
    let text = two_d(
        r#""domain": {"x": [-3, 3], "y": [-3, 3]},"#,
        "",
        r#"{"fallback": ["l0", "l1", "l2"]}"#,
        &[
            ("l0", "0", "-1", "not (x > 0 and x + y <= 0)"),
            ("l1", "-1", "-1", "not (x == 0 and x + y <= 0)"),
            ("l2", "0.5", "0", "false"),
        ],
    );
    let (d, edges) = analyse_edges(&text);
    let mut ex = Exec::new(&d);
    assert_eq!(ex.at(&[-1.0, 0.0]), leaf(&d, "l2"));
    assert_eq!(ex.at(&[0.0, 0.0]), leaf(&d, "l1"));
    assert_eq!(ex.at(&[0.5, 0.0]), leaf(&d, "l2"));
    // The line (−1, 0) + t (0.5, 0) meets the origin at t = 2 (k = 8); l2
    // holds every other point of it, and l2's field is (0.5, 0), so the
    // line is the solution.
    let run = leaves_on_line(&d, [-1.0, 0.0], [0.5, 0.0], 0.25, 16);
    assert_eq!(
        run[8],
        leaf(&d, "l1"),
        "the run meets l1 at the origin: {run:?}"
    );
    assert!(
        run.iter()
            .enumerate()
            .all(|(k, &l)| k == 8 || l == leaf(&d, "l2")),
        "{run:?}"
    );
    assert_edges(&d, &edges, &[("l2", "l1")], &text);
}

/// The switch around an instant: as above, but the leaf after the origin
/// is `l3` (x ≥ 0 ∧ x + y > 0, field (0.5, 0)), not the one before. l2
/// acts before t = 2 and l3 after, l1 holds the origin at t = 2 only: the
/// switch l2 → l3 is an edge (found across x = 0 at the corner with
/// x + y = 0, whatever holds the origin).
#[test]
fn the_leaves_acting_around_an_instant_are_an_edge() {
    let text = two_d(
        r#""domain": {"x": [-3, 3], "y": [-3, 3]},"#,
        "",
        r#"{"fallback": ["l0", "l1", "l2", "l3"]}"#,
        &[
            ("l0", "0", "-1", "not (x > 0 and x + y <= 0)"),
            ("l1", "-1", "-1", "not (x == 0 and x + y <= 0)"),
            ("l2", "0.5", "0", "not (x < 0)"),
            ("l3", "0.5", "0", "false"),
        ],
    );
    let (d, edges) = analyse_edges(&text);
    // l2 and l3 both have the field (0.5, 0), so the line through the
    // origin is the solution.
    let run = leaves_on_line(&d, [-1.0, 0.0], [0.5, 0.0], 0.25, 16);
    let (l1, l2, l3) = (leaf(&d, "l1"), leaf(&d, "l2"), leaf(&d, "l3"));
    assert_eq!(run[..8], [l2; 8], "{run:?}");
    assert_eq!(run[8], l1, "{run:?}");
    assert_eq!(run[9..], [l3; 7], "{run:?}");
    assert_edges(&d, &edges, &[("l2", "l3"), ("l2", "l1")], &text);
}
