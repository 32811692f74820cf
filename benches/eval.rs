//! Pointwise evaluation throughput on a 100-leaf random tree (target: ≥ 1
//! million states per second per core), with the leaf predicates alone as
//! the same-run baseline.
//!
//! - `statuses_active_and_omega`: [`PointEvaluator::evaluate`], what
//!   `ctbt eval` runs: leaf and node statuses, the active leaf, and the Ω
//!   formulas of every leaf.
//! - `statuses_and_active_only`: [`PointEvaluator::evaluate_statuses`],
//!   without the Ω formulas.
//! - `baseline_leaf_predicates_only`: one [`Program::run`] of the leaves'
//!   success/failure predicates.
//! - `stream_csv_active` (group `eval_stream_100_leaves`): what `ctbt eval
//!   --format csv --only active` runs per state, [`ctbt::report::stream`]:
//!   parse a CSV line, evaluate the statuses, write the active leaf
//!   (target: ≥ 1 million states per second).
//!
//! After criterion's report, `cargo bench --bench eval` prints each
//! benchmark's best-of-N throughput and its ratio to the baseline measured
//! in the same run, interleaved, which is steadier than the absolute numbers
//! on a shared machine.
//!
//! Measured (2-core VM, best of 400 × 1000 states, with other builds
//! running): full evaluation 672 K states/s before the compiler and
//! execution rework, 1.7 M after; baseline 1.7 M before, 9.2 M after
//! (criterion's means are lower and noisier under load).

use criterion::{criterion_group, Criterion, Throughput};
use ctbt::eval::{Point, PointEvaluator};
use ctbt::expr::Program;
use ctbt::report::{stream, Column, RowFormat, RowWriter};
use ctbt::spec::StateReader;
use ctbt::Design;
use std::time::Instant;

#[path = "../tests/common/random.rs"]
mod random;

const STATES: usize = 1000;

fn states() -> Vec<[f64; 2]> {
    let mut g = random::Gen(42);
    (0..STATES).map(|_| random::sample(&mut g)).collect()
}

fn design() -> Design {
    let design = random::design_with_leaves(7, 100);
    assert_eq!(design.tree.leaf_count(), 100);
    design
}

/// The baseline: the leaves' success/failure predicates compiled the same
/// way, run with the state written into the variable vector.
struct Baseline {
    program: Program,
    vars: Vec<f64>,
    regs: Vec<f64>,
    x: usize,
    y: usize,
}

impl Baseline {
    fn new(design: &Design) -> Baseline {
        let roots: Vec<_> = design.model.leaf_predicates();
        let program = Program::compile(&design.model.pool, &roots);
        Baseline {
            regs: vec![0.0; program.slots()],
            vars: ctbt::eval::parameter_values(design),
            x: design.model.states[0].index(),
            y: design.model.states[1].index(),
            program,
        }
    }

    fn run(&mut self, states: &[[f64; 2]]) -> f64 {
        let mut acc = 0.0;
        for s in states {
            self.vars[self.x] = s[0];
            self.vars[self.y] = s[1];
            self.program.run(&self.vars, &mut self.regs);
            acc += self.program.output(&self.regs, 0);
        }
        acc
    }
}

fn full(evaluator: &mut PointEvaluator, point: &mut Point, states: &[[f64; 2]]) -> usize {
    let mut active = 0;
    for s in states {
        evaluator.evaluate(s, point);
        active += point.active + point.operating.len();
    }
    active
}

fn statuses_only(evaluator: &mut PointEvaluator, point: &mut Point, states: &[[f64; 2]]) -> usize {
    let mut active = 0;
    for s in states {
        evaluator.evaluate_statuses(s, point);
        active += point.active;
    }
    active
}

fn eval_throughput(c: &mut Criterion) {
    let design = design();
    let states = states();
    let mut group = c.benchmark_group("eval_100_leaves");
    group.throughput(Throughput::Elements(STATES as u64));

    let mut evaluator = PointEvaluator::new(&design);
    let mut point = Point::new(&design);
    group.bench_function("statuses_active_and_omega", |b| {
        b.iter(|| full(&mut evaluator, &mut point, &states))
    });
    group.bench_function("statuses_and_active_only", |b| {
        b.iter(|| statuses_only(&mut evaluator, &mut point, &states))
    });
    let mut baseline = Baseline::new(&design);
    group.bench_function("baseline_leaf_predicates_only", |b| {
        b.iter(|| baseline.run(&states))
    });
    group.finish();
}

/// Best-of-N throughput of each, interleaved with the baseline, and the
/// ratios.
fn ratios() {
    let design = design();
    let states = states();
    let mut evaluator = PointEvaluator::new(&design);
    let mut point = Point::new(&design);
    let mut baseline = Baseline::new(&design);
    let mut best = [f64::INFINITY; 3];
    let mut sink = 0.0;
    let time = |best: &mut f64, f: &mut dyn FnMut() -> f64| {
        let t = Instant::now();
        let v = f();
        *best = best.min(t.elapsed().as_secs_f64());
        v
    };
    for _ in 0..400 {
        sink += time(&mut best[0], &mut || {
            full(&mut evaluator, &mut point, &states) as f64
        });
        sink += time(&mut best[1], &mut || {
            statuses_only(&mut evaluator, &mut point, &states) as f64
        });
        sink += time(&mut best[2], &mut || baseline.run(&states));
    }
    std::hint::black_box(sink);
    let rate = |t: f64| STATES as f64 / t;
    println!("\neval_100_leaves, best of 400 runs of {STATES} states, same run:");
    for (name, t) in [
        ("statuses_active_and_omega", best[0]),
        ("statuses_and_active_only", best[1]),
        ("baseline_leaf_predicates_only", best[2]),
    ] {
        println!(
            "  {name:<30} {:>6.2} M states/s   {:.3} × baseline",
            rate(t) / 1e6,
            best[2] / t
        );
    }
}

/// `STREAMED` states as CSV text, the input `ctbt eval --states` reads.
fn csv_input() -> String {
    let mut g = random::Gen(43);
    let mut text = String::from("x,y\n");
    for _ in 0..STREAMED {
        let [x, y] = random::sample(&mut g);
        text += &format!("{x},{y}\n");
    }
    text
}

const STREAMED: usize = 100_000;

/// CSV in, statuses evaluated, the active leaf out as CSV.
fn stream_active(design: &Design, input: &[u8], out: &mut impl std::io::Write) -> u64 {
    let names = design.model.state_names();
    let mut states = StateReader::new(input, "bench.csv", &names).expect("valid CSV");
    let rows = RowWriter::new(design, RowFormat::Csv, &[Column::Active]);
    stream(design, &mut states, &rows, out)
        .expect("streams")
        .states
}

fn stream_throughput(c: &mut Criterion) {
    let design = design();
    let input = csv_input();
    let mut group = c.benchmark_group("eval_stream_100_leaves");
    group.throughput(Throughput::Elements(STREAMED as u64));
    group.sample_size(10);
    group.bench_function("stream_csv_active", |b| {
        b.iter(|| stream_active(&design, input.as_bytes(), &mut std::io::sink()))
    });
    group.finish();
    // The rows are the active leaves of the same evaluation, one a line.
    let mut out = Vec::new();
    assert_eq!(
        stream_active(&design, input.as_bytes(), &mut out),
        STREAMED as u64
    );
    assert_eq!(out.iter().filter(|&&b| b == b'\n').count(), STREAMED + 1);
}

criterion_group!(benches, eval_throughput, stream_throughput);

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    // Only under `cargo bench` (criterion's own flag), not `cargo test --benches`.
    if std::env::args().any(|a| a == "--bench") {
        ratios();
    }
}
