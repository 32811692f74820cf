//! Golden values from the paper, pinned on the shipped specs.

mod common;
use ctbt::checks::{self, Settings, Verdict};
use ctbt::expr::ExprId;
use ctbt::internals::smt::{self, Limits, Problem, SatOutcome};
use ctbt::Design;
use std::time::Duration;

fn shipped(name: &str) -> Design {
    Design::new(ctbt::spec::load(&common::spec(name)).unwrap_or_else(|e| panic!("{e}")))
}

fn settings() -> Settings {
    Settings {
        timeout: Duration::from_secs(20),
        jobs: 2,
    }
}

/// Proves a ≡ b over the design's domain (unsat of a xor b).
fn equivalent(d: &Design, a: ExprId, b: ExprId) -> bool {
    let pool = &d.model.pool;
    let (na, nb) = (pool.not(a), pool.not(b));
    let only_a = pool.and([a, nb]);
    let only_b = pool.and([na, b]);
    let xor = pool.or([only_a, only_b]);
    let m = &d.model;
    let problem = Problem {
        pool: &m.pool,
        states: m.states.clone(),
        domain: m.domain.clone(),
        periodic: m.periodic.clone(),
        constraint: m.constraint,
    };
    matches!(
        smt::check_sat(
            &problem,
            xor,
            &Limits {
                timeout: Duration::from_secs(20)
            }
        ),
        SatOutcome::Unsat
    )
}

fn parse(d: &Design, text: &str) -> ExprId {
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
    ctbt::expr::parse(
        text,
        &d.model.pool,
        &Names(&snapshot),
        ctbt::expr::Type::Boolean,
    )
    .unwrap()
}

#[test]
fn thermostat_operating_regions_and_p() {
    let d = shipped("thermostat.json");
    let omega = |d: &Design, node: usize| {
        let e = d.regions.operating[node];
        d.regions.lower(&d.model.pool, e)
    };
    let (o3, o4) = (omega(&d, 3), omega(&d, 4));
    let (cold, warm) = (parse(&d, "x <= T"), parse(&d, "x > T"));
    assert!(equivalent(&d, o3, cold), "Ω_3 = {{x <= T}}");
    assert!(equivalent(&d, o4, warm), "Ω_4 = {{x > T}}");
    let analysis = checks::analyse_theorem2(&d, &settings());
    let p: Vec<usize> = analysis
        .active_leaves
        .iter()
        .map(|&k| d.tree.leaf_node(k))
        .collect();
    assert_eq!(p, vec![3, 4], "P = {{3, 4}}");
    assert!(
        analysis.checks.iter().all(|c| c.verdict == Verdict::Proved),
        "{:#?}",
        analysis.checks
    );
}

#[test]
fn kitchen_pathways_influence_and_operating_regions() {
    let d = shipped("kitchen.json");
    let s: Vec<usize> = (0..d.tree.len())
        .filter(|&i| d.tree.success_pathway(i))
        .collect();
    let f: Vec<usize> = (0..d.tree.len())
        .filter(|&i| d.tree.failure_pathway(i))
        .collect();
    assert_eq!(s, [0, 2, 3, 4]);
    assert_eq!(f, [0, 1, 2, 4]);
    let show = |e| d.model.pool.display(e);
    let i: Vec<String> = d.regions.influence.iter().map(|&e| show(e)).collect();
    assert_eq!(
        i,
        [
            "true",
            "true",
            "S(go_to_kitchen)",
            "S(go_to_kitchen)",
            "S(go_to_kitchen) and F(lamp_a)"
        ]
    );
    let o: Vec<String> = d.regions.operating.iter().map(|&e| show(e)).collect();
    // Ω_1 = R_1 ∪ F_1 with F_1 = ∅ here (going to the kitchen cannot fail).
    assert_eq!(
        o,
        [
            "true",
            "R(go_to_kitchen)",
            "S(go_to_kitchen)",
            "S(go_to_kitchen) and (R(lamp_a) or S(lamp_a))",
            "S(go_to_kitchen) and F(lamp_a)"
        ]
    );
}

#[test]
fn pendulum_operating_regions_are_eq_24() {
    let d = shipped("pendulum-published.json");
    assert_eq!(d.model.pool.display(d.regions.operating[1]), "R(swing_up)");
    let o2 = d.regions.operating[2];
    let o2 = d.regions.lower(&d.model.pool, o2);
    // Eq. 24: Ω_2 = S_1 ∩ (R_2 ∪ S_2).
    let m1 = d.regions.metadata[1];
    let m2 = d.regions.metadata[2];
    let r2_or_s2 = d.model.pool.or([m2.running, m2.success]);
    let eq24 = d.model.pool.and([m1.success, r2_or_s2]);
    let eq24 = d.regions.lower(&d.model.pool, eq24);
    assert!(equivalent(&d, o2, eq24));
    let analysis = checks::analyse_theorem2(&d, &settings());
    assert_eq!(analysis.active_leaves, vec![0, 1]);
    for c in &analysis.checks {
        assert_eq!(c.verdict, Verdict::Proved, "{c:?}");
    }
}
