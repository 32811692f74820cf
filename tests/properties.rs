//! Properties over random trees: the symbolic Ω formulas agree with direct
//! execution of Definitions 3–4, and solver verdicts agree with sampling.

mod common;
use common::random::{random_design, sample, Gen};
use ctbt::checks::{self, Settings, Verdict};
use ctbt::eval::{Point, PointEvaluator};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, .. ProptestConfig::default() })]

    /// Theorem 2 pointwise: exactly one Ω holds, and it is the active leaf.
    #[test]
    fn operating_regions_match_direct_execution(seed in any::<u64>(), budget in 1u64..40) {
        let design = random_design(seed, budget);
        let mut eval = PointEvaluator::new(&design);
        let mut point = Point::new(&design);
        let mut g = Gen(seed ^ 0x9e37_79b9);
        for _ in 0..200 {
            let s = sample(&mut g);
            eval.evaluate(&s, &mut point);
            prop_assert_eq!(&point.operating, &vec![point.active], "at {:?}", s);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]

    /// The solver's verdicts agree with sampling: proved partitions have no
    /// sampled counterexample, and a leaf seen active is never called dead.
    #[test]
    fn solver_verdicts_agree_with_sampling(seed in any::<u64>(), budget in 1u64..12) {
        let design = random_design(seed, budget);
        let analysis = checks::analyse_theorem2(&design, &Settings { timeout: std::time::Duration::from_secs(20), jobs: 2 });
        for c in &analysis.checks {
            if c.name.starts_with("operating.") && c.name != "operating.nonempty" {
                prop_assert_eq!(c.verdict, Verdict::Proved, "{:?}", c);
            }
        }
        let mut eval = PointEvaluator::new(&design);
        let mut point = Point::new(&design);
        let mut g = Gen(seed);
        for _ in 0..2000 {
            let s = sample(&mut g);
            eval.evaluate(&s, &mut point);
            prop_assert!(analysis.active_leaves.contains(&point.active), "leaf {} is active at {:?} but was shown empty", point.active, s);
        }
    }
}
