//! Pointwise evaluation throughput on a 100-leaf random tree (target: ≥ 1
//! million states per second per core), with the leaf predicates alone as
//! the same-run baseline.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use ctbt::eval::{Point, PointEvaluator};
use ctbt::expr::Program;

#[path = "../tests/common/random.rs"]
mod random;

const STATES: usize = 1000;

fn states() -> Vec<[f64; 2]> {
    let mut g = random::Gen(42);
    (0..STATES).map(|_| random::sample(&mut g)).collect()
}

fn eval_throughput(c: &mut Criterion) {
    let mut design = random::design_with_leaves(7, 100);
    assert_eq!(design.tree.leaf_count(), 100);
    let states = states();
    let mut group = c.benchmark_group("eval_100_leaves");
    group.throughput(Throughput::Elements(STATES as u64));

    let mut evaluator = PointEvaluator::new(&mut design);
    let mut point = Point::new(&design);
    group.bench_function("statuses_active_and_omega", |b| {
        b.iter(|| {
            let mut active = 0;
            for s in &states {
                evaluator.evaluate(s, &mut point);
                active += point.active;
            }
            active
        })
    });

    // Baseline: only the leaves' success/failure predicates, compiled the same way.
    let roots: Vec<_> = design
        .model
        .leaves
        .iter()
        .flat_map(|l| [l.success, l.failure])
        .collect();
    let program = Program::compile(&design.model.pool, &roots);
    let mut vars = ctbt::eval::parameter_values(&design);
    let mut regs = vec![0.0; program.slots()];
    let (xi, yi) = (
        design.model.states[0].index(),
        design.model.states[1].index(),
    );
    group.bench_function("baseline_leaf_predicates_only", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for s in &states {
                vars[xi] = s[0];
                vars[yi] = s[1];
                program.run(&vars, &mut regs);
                acc += program.output(&regs, 0);
            }
            acc
        })
    });
    group.finish();
}

criterion_group!(benches, eval_throughput);
criterion_main!(benches);
