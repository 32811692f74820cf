//! Theorems 3 and 4 on the shipped specs (pinned), soundness of witnesses,
//! mutated specs, and the abstraction against simulation.

mod common;
use ctbt::checks::{self, Analysis, Check, Settings, Verdict};
use ctbt::eval::{Point, PointEvaluator};
use ctbt::expr::Program;
use ctbt::Abstraction;
use ctbt::Design;
use ctbt::Prepares;
use ctbt::SolverSettings;
use std::time::Duration;

fn settings() -> Settings {
    Settings {
        timeout: Duration::from_secs(20),
        jobs: 2,
    }
}

fn shipped(name: &str) -> Design {
    Design::new(ctbt::spec::load(&common::spec(name)).unwrap_or_else(|e| panic!("{e}")))
}

fn from_text(text: &str) -> Design {
    Design::new(ctbt::spec::parse_str(text, "mutant.json").unwrap_or_else(|e| panic!("{e}")))
}

fn find<'a>(a: &'a Analysis, name: &str, subject: &str) -> &'a Check {
    a.checks
        .iter()
        .find(|c| c.name == name && c.subject.first().map(String::as_str) == Some(subject))
        .unwrap_or_else(|| panic!("no {name} for {subject}: {:#?}", a.checks))
}

/// Evaluates a numeric expression of the spec's language at a state.
fn value_at(d: &Design, text: &str, state: &[f64]) -> f64 {
    struct Names<'a>(&'a ctbt::expr::ExprPool);
    impl ctbt::expr::Resolve for Names<'_> {
        fn resolve(&self, name: &str) -> ctbt::expr::Resolved {
            match self.0.vars().iter().position(|v| v.name == name) {
                Some(i) => ctbt::expr::Resolved::Var(ctbt::expr::VarId(i as u32)),
                None => ctbt::expr::Resolved::Unknown,
            }
        }
        fn candidates(&self) -> Vec<String> {
            vec![]
        }
    }
    let snapshot = d.model.pool.clone();
    let e = ctbt::expr::parse(
        text,
        &d.model.pool,
        &Names(&snapshot),
        ctbt::expr::Type::Number,
    )
    .unwrap();
    let mut vars = ctbt::eval::parameter_values(d);
    for (v, x) in d.model.states.iter().zip(state) {
        vars[v.index()] = *x;
    }
    Program::compile(&d.model.pool, &[e]).eval(&vars)[0]
}

#[test]
fn kitchen_prepares_graph_is_fig_3_and_converges() {
    let d = shipped("kitchen.json");
    let a = checks::analyse(&d, &settings());
    let p = a.prepares.as_ref().unwrap();
    let edges: Vec<(&str, &str)> = p
        .graph
        .edges
        .iter()
        .map(|e| {
            (
                d.model.leaves[e.from].name.as_str(),
                d.model.leaves[e.to].name.as_str(),
            )
        })
        .collect();
    assert_eq!(
        edges,
        [
            ("go_to_kitchen", "lamp_a"),
            ("go_to_kitchen", "lamp_b"),
            ("lamp_a", "lamp_b")
        ]
    );
    assert!(
        p.graph.edges.iter().all(|e| e.witness.is_some()),
        "every Fig. 3 edge has a crossing state"
    );
    assert_eq!(p.acyclic, Some(true));
    assert_eq!(p.claimed_order_holds, Some(true));
    let b = a.bounds.as_ref().unwrap();
    assert_eq!(b.n, 3);
    // τ: 9 (walk) + 1 (lamp A's patience) + 0.9/0.35 (lamp B).
    let t = b.t_prime.unwrap();
    assert!((t - (9.0 + 1.0 + 0.9 / 0.35)).abs() < 1e-6, "t' = {t}");
    assert_eq!(b.t_prime_verdict, Verdict::Proved);
    for c in &a.checks {
        assert_eq!(c.verdict, Verdict::Proved, "{c:#?}");
    }
}

#[test]
fn thermostat_surface_is_attractive_sliding() {
    let d = shipped("thermostat.json");
    let a = checks::analyse(&d, &settings());
    let surface = a
        .checks
        .iter()
        .find(|c| c.name == "theorem3.surface" && c.subject.contains(&"cool".to_string()))
        .unwrap_or_else(|| panic!("no theorem3.surface with cool: {:#?}", a.checks));
    assert_eq!(surface.verdict, Verdict::Proved, "{surface:#?}");
    assert!(surface.subject.contains(&"x <= T".to_string()));
    // Cool crosses into heat's surface x = T: a certified move, so H1 of
    // cool is refuted there. Heat and cool then slide on x = T: heat → cool
    // stands for that sliding and is not certified, so the cycle makes
    // acyclicity unknown (not refuted, and never proved).
    let h1 = find(&a, "theorem4.invariance", "cool");
    assert_eq!(h1.verdict, Verdict::Refuted, "{h1:#?}");
    assert_eq!(h1.witness.as_deref(), Some(&[20.0][..]));
    let acyclic = a
        .checks
        .iter()
        .find(|c| c.name == "theorem4.acyclic")
        .unwrap();
    assert_eq!(acyclic.verdict, Verdict::Unknown, "{acyclic:#?}");
    assert!(acyclic.detail.contains("cycle"), "{}", acyclic.detail);
    assert!(acyclic.detail.contains("not necessary"));
}

#[test]
fn published_pendulum_balance_region_is_not_invariant() {
    let d = shipped("pendulum-published.json");
    let a = checks::analyse(&d, &settings());
    let h1 = find(&a, "theorem4.invariance", "balance");
    assert_eq!(h1.verdict, Verdict::Refuted, "{h1:#?}");
    let w = h1.witness.clone().unwrap();
    // On the boundary δ = ε_a, the balance loop increases δ².
    let delta = value_at(&d, "sqrt(l_theta*(cos(theta) - 1)^2 + l_omega*omega^2)", &w);
    assert!((delta - 0.4).abs() < 1e-6, "δ = {delta} at {w:?}");
    let d_delta2 = value_at(&d, "2*(cos(theta) - 1)*(-sin(theta))*omega + 2*omega*(sin(theta) - (k_theta*sin(theta) + k_omega*omega)*cos(theta))", &w);
    assert!(d_delta2 > 0.0, "d/dt δ² = {d_delta2} at {w:?}");
    assert!(h1.detail.contains("balance"));
}

#[test]
fn published_pendulum_swing_up_has_the_downward_equilibrium() {
    let d = shipped("pendulum-published.json");
    let a = checks::analyse(&d, &settings());
    let h2 = find(&a, "theorem4.exit_time", "swing_up");
    assert_eq!(h2.verdict, Verdict::Refuted, "{h2:#?}");
    let w = h2.witness.clone().unwrap();
    assert!(
        (w[0].abs() - std::f64::consts::PI).abs() < 1e-6 && w[1].abs() < 1e-6,
        "downward rest state, got {w:?}"
    );
    // balance ↔ swing_up: a cycle, never proved acyclic.
    assert_ne!(
        a.checks
            .iter()
            .find(|c| c.name == "theorem4.acyclic")
            .unwrap()
            .verdict,
        Verdict::Proved
    );
}

#[test]
fn repaired_pendulum_converges_with_an_assumed_swing_up_time() {
    let d = shipped("pendulum-repaired.json");
    let a = checks::analyse(
        &d,
        &Settings {
            timeout: Duration::from_secs(30),
            jobs: 2,
        },
    );
    assert_eq!(
        find(&a, "theorem4.invariance", "balance").verdict,
        Verdict::Proved
    );
    assert_eq!(
        find(&a, "theorem4.invariance", "swing_up").verdict,
        Verdict::Proved
    );
    let h2 = find(&a, "theorem4.exit_time", "balance");
    assert_eq!(h2.verdict, Verdict::Proved, "{h2:#?}");
    let tau_b = (10f64).ln() / 0.5;
    assert!(
        (a.tau[1].0.unwrap() - tau_b).abs() < 1e-6,
        "τ_balance = {:?}",
        a.tau[1]
    );
    assert_eq!(
        find(&a, "theorem4.exit_time", "swing_up").verdict,
        Verdict::Assumed
    );
    for leaf in ["swing_up", "balance"] {
        assert_eq!(find(&a, "domain.invariance", leaf).verdict, Verdict::Proved);
    }
    let b = a.bounds.as_ref().unwrap();
    assert_eq!(b.n, 2);
    assert!((b.t_prime.unwrap() - (30.0 + tau_b)).abs() < 1e-6);
    assert_eq!(b.t_prime_verdict, Verdict::Assumed);
    let report = ctbt::Report::new(&d, &a, Default::default());
    assert_eq!(report.verdict, "proved-with-assumptions");
    let edges: Vec<(usize, usize)> = a
        .prepares
        .as_ref()
        .unwrap()
        .graph
        .edges
        .iter()
        .map(|e| (e.from, e.to))
        .collect();
    assert_eq!(edges, [(0, 1)]);
}

#[test]
fn flipping_a_controller_sign_flips_the_verdict() {
    let text = std::fs::read_to_string(common::spec("kitchen.json"))
        .unwrap()
        .replace("\"v\": \"10 - pos\"", "\"v\": \"pos - 10\"");
    let d = from_text(&text);
    let a = checks::analyse(&d, &settings());
    assert_eq!(
        find(&a, "theorem4.exit_time", "go_to_kitchen").verdict,
        Verdict::Refuted
    );
    let exit = find(&a, "domain.invariance", "go_to_kitchen");
    assert_eq!(exit.verdict, Verdict::Refuted);
    assert_eq!(
        exit.witness.as_ref().unwrap()[0],
        0.0,
        "leaves through pos = 0"
    );

    let text = std::fs::read_to_string(common::spec("pendulum-repaired.json"))
        .unwrap()
        .replace(
            "k_theta*sin(theta) + k_omega*omega",
            "-(k_theta*sin(theta) + k_omega*omega)",
        );
    let d = from_text(&text);
    let a = checks::analyse(&d, &settings());
    assert_eq!(
        find(&a, "theorem4.exit_time", "balance").verdict,
        Verdict::Refuted
    );
    assert_ne!(
        find(&a, "theorem4.invariance", "balance").verdict,
        Verdict::Proved
    );
}

/// Every refuted check's witness satisfies the refuting condition in f64:
/// checked per kind above; here, that it lies in the domain box.
#[test]
fn witnesses_lie_in_the_domain() {
    for spec in ["thermostat.json", "pendulum-published.json"] {
        let d = shipped(spec);
        let a = checks::analyse(&d, &settings());
        for c in a.checks.iter().filter(|c| c.verdict == Verdict::Refuted) {
            let Some(w) = &c.witness else { continue };
            for (x, b) in w.iter().zip(&d.model.domain) {
                if let Some((lo, hi)) = b {
                    assert!(*x >= *lo && *x <= *hi, "{spec}: {c:#?}");
                }
            }
        }
    }
}

/// A random linear design in 1 or 2 dimensions.
fn random_linear(g: &mut common::random::Gen, dims: usize) -> Design {
    let coef = |g: &mut common::random::Gen| (g.below(9) as f64 - 4.0) / 2.0;
    let states = ["x", "y"][..dims].to_vec();
    let pred = |g: &mut common::random::Gen| {
        let s = states[g.below(dims as u64) as usize];
        format!(
            "{s} {} {}",
            ["<", "<=", ">", ">="][g.below(4) as usize],
            coef(g) / 2.0
        )
    };
    let n = 2 + g.below(2) as usize;
    let names: Vec<String> = (0..n).map(|k| format!("\"l{k}\"")).collect();
    let leaves: Vec<String> = (0..n)
        .map(|k| {
            let controls: Vec<String> = (0..dims)
                .map(|j| {
                    format!(
                        "\"u{j}\": \"{} + {}*{}\"",
                        coef(g),
                        coef(g) / 2.0,
                        states[j]
                    )
                })
                .collect();
            format!(
                "\"l{k}\": {{\"control\": {{{}}}, \"success\": \"{}\", \"failure\": \"{}\"}}",
                controls.join(", "),
                pred(g),
                pred(g)
            )
        })
        .collect();
    let kind = if g.below(2) == 0 {
        "sequence"
    } else {
        "fallback"
    };
    let inputs: Vec<String> = (0..dims).map(|j| format!("\"u{j}\"")).collect();
    let dynamics: Vec<String> = (0..dims)
        .map(|j| format!("\"{}\": \"u{j}\"", states[j]))
        .collect();
    let domain: Vec<String> = states.iter().map(|s| format!("\"{s}\": [-2, 2]")).collect();
    let state_list: Vec<String> = states.iter().map(|s| format!("\"{s}\"")).collect();
    from_text(&format!(
        r#"{{"ctbt": 1, "name": "linear", "state": [{}], "input": [{}], "dynamics": {{{}}}, "domain": {{{}}},
            "tree": {{"{kind}": [{}]}}, "leaves": {{{}}}}}"#,
        state_list.join(", "),
        inputs.join(", "),
        dynamics.join(", "),
        domain.join(", "),
        names.join(", "),
        leaves.join(", ")
    ))
}

/// Fixed-step RK4 on the active leaf's closed loop; returns the observed
/// leaf changes.
fn simulate(d: &Design, start: &[f64], steps: usize, dt: f64) -> Vec<(usize, usize)> {
    let fields: Vec<Program> = (0..d.model.leaves.len())
        .map(|k| {
            let f = d.closed_loop(k);
            Program::compile(&d.model.pool, &f)
        })
        .collect();
    let mut eval = PointEvaluator::new(d);
    let mut point = Point::new(d);
    let base = ctbt::eval::parameter_values(d);
    let idx: Vec<usize> = d.model.states.iter().map(|v| v.index()).collect();
    let f = |k: usize, x: &[f64]| {
        let mut vars = base.clone();
        for (i, v) in idx.iter().zip(x) {
            vars[*i] = *v;
        }
        fields[k].eval(&vars)
    };
    let mut x = start.to_vec();
    let mut out = Vec::new();
    eval.evaluate(&x, &mut point);
    let mut leaf = point.active;
    for _ in 0..steps {
        let axpy = |a: &[f64], b: &[f64], h: f64| {
            a.iter().zip(b).map(|(p, q)| p + h * q).collect::<Vec<_>>()
        };
        let k1 = f(leaf, &x);
        let k2 = f(leaf, &axpy(&x, &k1, dt / 2.0));
        let k3 = f(leaf, &axpy(&x, &k2, dt / 2.0));
        let k4 = f(leaf, &axpy(&x, &k3, dt));
        for i in 0..x.len() {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        if x.iter().any(|v| v.abs() > 2.0) {
            break;
        }
        eval.evaluate(&x, &mut point);
        if point.active != leaf {
            out.push((leaf, point.active));
            leaf = point.active;
        }
    }
    out
}

#[test]
fn every_simulated_transition_is_an_edge() {
    let mut g = common::random::Gen(2024);
    let mut seen = 0;
    for case in 0..24 {
        let dims = 1 + case % 2;
        let d = random_linear(&mut g, dims);
        let abs = Abstraction::build(
            &d,
            SolverSettings {
                timeout: Duration::from_secs(20),
                jobs: 2,
            },
        );
        assert!(abs.incomplete.is_none(), "{:?}", abs.incomplete);
        let all: Vec<usize> = (0..d.model.leaves.len()).collect();
        let graph = Prepares::new(&abs, &all);
        for _ in 0..20 {
            let start: Vec<f64> = (0..dims)
                .map(|_| (g.below(3601) as f64 - 1800.0) / 1000.0)
                .collect();
            for (from, to) in simulate(&d, &start, 2000, 2e-3) {
                seen += 1;
                assert!(
                    graph.edges.iter().any(|e| e.from == from && e.to == to),
                    "case {case}: observed {from} -> {to} from {start:?}, edges {:?}",
                    graph
                        .edges
                        .iter()
                        .map(|e| (e.from, e.to))
                        .collect::<Vec<_>>()
                );
            }
        }
    }
    assert!(
        seen > 20,
        "the simulations should switch leaves ({seen} transitions)"
    );
}

/// Two running leaves that push away from the surface between them: no
/// move crosses it, yet Theorem 3 must look at it (solutions that start
/// on it are not unique, and a run from there may begin with either
/// leaf). Once as `x <= 0 | x > 0` and once with the surface owned by the
/// other side, written another way.
#[test]
fn a_repulsive_face_no_move_crosses_is_a_theorem3_finding() {
    for (fa, fb) in [
        ("x > 0", "false"),
        ("not (x <= 0)", "false"),
        ("x >= 0", "false"),
    ] {
        let text = format!(
            r#"{{"ctbt": 1, "name": "rep", "state": ["x"], "input": ["v"], "dynamics": {{"x": "v"}},
              "domain": {{"x": [-3, 3]}}, "tree": {{"fallback": ["a", "b"]}},
              "leaves": {{
                "a": {{"control": {{"v": "-1"}}, "success": "x <= -2", "failure": "{fa}", "exit_time": {{"assume": 3}}}},
                "b": {{"control": {{"v": "1"}}, "success": "x >= 2", "failure": "{fb}", "exit_time": {{"assume": 3}}}}}}}}"#
        );
        let d = from_text(&text);
        let a = checks::analyse(&d, &settings());
        let surface = a
            .checks
            .iter()
            .find(|c| c.name == "theorem3.surface")
            .unwrap_or_else(|| panic!("no theorem3.surface for {fa}: {:#?}", a.checks));
        assert_eq!(surface.verdict, Verdict::Refuted, "{fa}: {surface:#?}");
        assert_eq!(
            surface.witness.as_deref(),
            Some(&[0.0][..]),
            "{fa}: {surface:#?}"
        );
        let edges = a.prepares.as_ref().expect("a graph").graph.edges.len();
        assert!(edges <= 1, "{fa}: {edges} edges");
    }
}

/// Regions that touch only at a corner of two surfaces share no face:
/// `a` (x < 0, y < 0) and `b` (x > 0, y > 0), both fields pointing away
/// from the origin, and `c` elsewhere with a field along the axes' bisector
/// away as well. a and b meet at the origin only, so no Theorem 3 check
/// names the two of them; a and c share faces, and those are checked.
#[test]
fn regions_that_touch_at_a_corner_only_share_no_face() {
    let text = r#"{"ctbt": 1, "name": "corner", "state": ["x", "y"], "input": ["vx", "vy"], "dynamics": {"x": "vx", "y": "vy"},
      "domain": {"x": [-2, 2], "y": [-2, 2]}, "tree": {"fallback": ["a", "b", "c"]},
      "leaves": {
        "a": {"control": {"vx": "-1", "vy": "-1"}, "success": "false", "failure": "not (x < 0 and y < 0)", "exit_time": {"assume": 3}},
        "b": {"control": {"vx": "1", "vy": "1"}, "success": "false", "failure": "not (x > 0 and y > 0)", "exit_time": {"assume": 3}},
        "c": {"control": {"vx": "0", "vy": "0"}, "success": "false", "exit_time": {"assume": 3}}}}"#;
    let d = from_text(text);
    let a = checks::analyse(&d, &settings());
    let named = |c: &Check, x: &str| c.subject.iter().any(|s| s == x);
    let t3: Vec<&Check> = a
        .checks
        .iter()
        .filter(|c| c.name.starts_with("theorem3."))
        .collect();
    assert!(
        !t3.iter().any(|c| named(c, "a") && named(c, "b")),
        "a and b touch at a corner only: {t3:#?}"
    );
    assert!(
        t3.iter()
            .any(|c| c.name == "theorem3.surface" && named(c, "a") && named(c, "c")),
        "a and c share faces: {t3:#?}"
    );
}

/// Two leaves that meet on one line both ways round (a checkerboard): on
/// x = 0, b crosses into a above the axis, and below it the two push away
/// from each other. The crossing's adjacency must not hide the repulsive
/// half (red team 9).
#[test]
fn a_checkerboard_repulsive_half_is_not_hidden_by_the_crossing_half() {
    let text = r#"{"ctbt": 1, "name": "cb1", "state": ["x", "y"], "input": ["vx", "vy"], "dynamics": {"x": "vx", "y": "vy"},
      "domain": {"x": [-2, 2], "y": [-2, 2]}, "tree": {"fallback": ["a", "b"]},
      "leaves": {
        "a": {"control": {"vx": "-1", "vy": "1"}, "success": "false", "failure": "not ((x < 0 and y < 0) or (x > 0 and y > 0))", "exit_time": {"assume": 3}},
        "b": {"control": {"vx": "1", "vy": "1"}, "success": "false", "exit_time": {"assume": 3}}}}"#;
    let a = checks::analyse(&from_text(text), &settings());
    let refuted: Vec<&Check> = a
        .checks
        .iter()
        .filter(|c| c.name == "theorem3.surface" && c.verdict == Verdict::Refuted)
        .collect();
    assert!(
        refuted.iter().any(|c| c
            .witness
            .as_deref()
            .is_some_and(|w| w[0] == 0.0 && w[1] < 0.0)),
        "the repulsive half of x = 0 (y < 0) is not reported: {:#?}",
        a.checks
    );
}

/// A leaf that owns a single point on the line between two others is no
/// side of that line: its field (−1) never acts there, and the run passes
/// with +1 on both sides. No Theorem 3 finding (red team 9).
#[test]
fn a_point_held_for_an_instant_is_no_side_of_a_surface() {
    let text = r#"{"ctbt": 1, "name": "thin5", "state": ["x"], "input": ["v"], "dynamics": {"x": "v"}, "domain": {"x": [-3, 3]}, "tree": {"fallback": ["a", "b", "c"]},
      "leaves": {
        "a": {"control": {"v": "1"}, "success": "false", "failure": "not (x < 0)", "exit_time": {"assume": 3}},
        "b": {"control": {"v": "-1"}, "success": "false", "failure": "not (x == 0)", "exit_time": {"assume": 3}},
        "c": {"control": {"v": "1"}, "success": "false", "failure": "false", "exit_time": {"assume": 3}}}}"#;
    let a = checks::analyse(&from_text(text), &settings());
    let t3: Vec<&Check> = a
        .checks
        .iter()
        .filter(|c| c.name == "theorem3.surface")
        .collect();
    assert!(
        !t3.is_empty(),
        "the a–c surface is checked: {:#?}",
        a.checks
    );
    assert!(
        t3.iter().all(|c| c.verdict == Verdict::Proved),
        "no repulsive point: {t3:#?}"
    );
}

/// The wrap of a periodic state is a switching surface for Theorem 3 like
/// any other (issue 8, item 3): two leaves meeting at the seam ±π are
/// compared at their own ends of it, and so is one leaf whose field jumps
/// there.
#[test]
fn the_periodic_wrap_is_a_theorem3_surface() {
    let seam = |text: &str| -> Verdict {
        let a = checks::analyse(&from_text(text), &settings());
        let at_seam: Vec<&Check> = a
            .checks
            .iter()
            .filter(|c| {
                c.name == "theorem3.surface" && c.subject.iter().any(|s| s.contains("3.14159"))
            })
            .collect();
        assert_eq!(at_seam.len(), 1, "one check at the seam: {:#?}", a.checks);
        at_seam[0].verdict
    };
    let two = |va: &str, vb: &str| {
        format!(
            r#"{{"ctbt": 1, "name": "per", "state": ["x"], "input": ["v"], "dynamics": {{"x": "v"}},
              "domain": {{"x": [-3.141592653589793, 3.141592653589793]}}, "periodic": ["x"], "tree": {{"fallback": ["a", "b"]}},
              "leaves": {{
                "a": {{"control": {{"v": "{va}"}}, "success": "false", "failure": "x >= 0", "exit_time": {{"assume": 3}}}},
                "b": {{"control": {{"v": "{vb}"}}, "success": "false", "exit_time": {{"assume": 3}}}}}}}}"#
        )
    };
    // b (x ≥ 0) at +π and a (x < 0) at −π push away from the seam.
    assert_eq!(seam(&two("1", "-1")), Verdict::Refuted);
    // Both push across it (attractive), or both the same way (crossing).
    assert_eq!(seam(&two("-1", "1")), Verdict::Proved);
    assert_eq!(seam(&two("1", "1")), Verdict::Proved);
    let one = |v: &str| {
        format!(
            r#"{{"ctbt": 1, "name": "self", "state": ["x"], "input": ["v"], "dynamics": {{"x": "v"}},
              "domain": {{"x": [-3.141592653589793, 3.141592653589793]}}, "periodic": ["x"], "tree": "a",
              "leaves": {{"a": {{"control": {{"v": "{v}"}}, "success": "false", "exit_time": {{"assume": 3}}}}}}}}"#
        )
    };
    // ẋ = −x pushes away from ±π on both ends; ẋ = x toward them.
    assert_eq!(seam(&one("-x")), Verdict::Refuted);
    assert_eq!(seam(&one("x")), Verdict::Proved);
}
