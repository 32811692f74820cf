//! `ctbt check` cost on a Sequence of K leaves: the query count is linear
//! in K (2K + 1 for these leaves) and so, about, is the time. K = 4 is the
//! same-run baseline for the ratios.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ctbt::checks::{analyse, Settings};
use ctbt::Design;
use std::time::Duration;

/// The binary's allocator (Cargo.toml), so the figures are the command's.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

#[path = "../tests/common/random.rs"]
mod random;
#[path = "../tests/common/trees.rs"]
mod trees;

fn sequence_of(k: usize) -> Design {
    let names: Vec<String> = (0..k).map(|i| format!("\"l{i}\"")).collect();
    let leaves: Vec<String> = (0..k)
        .map(|i| {
            format!(
                r#""l{i}": {{"control": {{"u": "1"}}, "success": "x >= {}"}}"#,
                i + 1
            )
        })
        .collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "seq", "state": ["x"], "input": ["u"], "dynamics": {{"x": "u"}}, "domain": {{"x": [0, {k}]}},
            "tree": {{"sequence": [{}]}}, "leaves": {{{}}}}}"#,
        names.join(", "),
        leaves.join(", ")
    );
    Design::new(ctbt::spec::parse_str(&text, "seq.json").expect("valid spec"))
}

fn check_scaling(c: &mut Criterion) {
    let settings = Settings {
        timeout: Duration::from_secs(30),
        jobs: 1,
    };
    let mut group = c.benchmark_group("check_sequence");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    for k in [4usize, 8, 16, 32] {
        let design = sequence_of(k);
        let queries = ctbt::checks::analyse_theorem2(&design.clone(), &settings).queries;
        assert_eq!(queries, 2 * k + 1, "query count for K = {k}");
        group.bench_with_input(BenchmarkId::from_parameter(k), &design, |b, d| {
            b.iter(|| analyse(&d.clone(), &settings).checks.len())
        });
    }
    group.finish();
}

/// The issue-8 chain: a Sequence of K one-dimensional waypoints
/// (`x >= i+1`, u = 1, a progress certificate each; the last leaf brakes so
/// the space stays invariant). Fully checked and proved; K = 100 is the
/// same-run baseline for t(1000)/t(100).
fn waypoints(k: usize) -> Design {
    let names: Vec<String> = (0..k).map(|i| format!("\"w{i}\"")).collect();
    let leaves: Vec<String> = (0..k)
        .map(|i| {
            let (u, rate) = if i + 1 == k {
                (format!("{k} + 0.5 - x"), 0.5)
            } else {
                ("1".to_string(), 1.0)
            };
            format!(
                r#""w{i}": {{"control": {{"u": "{u}"}}, "success": "x >= {n}", "exit_time": {{"progress": {{"V": "{n} - x", "rate": {rate}}}}}}}"#,
                n = i + 1
            )
        })
        .collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "chain", "state": ["x"], "input": ["u"], "dynamics": {{"x": "u"}}, "domain": {{"x": [0, {}]}},
            "tree": {{"sequence": [{}]}}, "leaves": {{{}}}}}"#,
        k + 1,
        names.join(", "),
        leaves.join(", ")
    );
    Design::new(ctbt::spec::parse_str(&text, "chain.json").expect("valid spec"))
}

fn check_chain(c: &mut Criterion) {
    let settings = Settings {
        timeout: Duration::from_secs(10),
        jobs: 2,
    };
    let mut group = c.benchmark_group("check_chain");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(30));
    for k in [100usize, 1000] {
        let design = waypoints(k);
        let a = analyse(&design.clone(), &settings);
        assert!(
            a.checks
                .iter()
                .all(|c| c.verdict == ctbt::checks::Verdict::Proved),
            "chain K = {k} is fully proved"
        );
        eprintln!("chain K = {k}: {} queries per leaf", a.queries / k);
        // A clone has a pool of its own lineage, so no iteration is answered
        // by the process-wide cache of an earlier one.
        group.bench_with_input(BenchmarkId::from_parameter(k), &design, |b, d| {
            b.iter(|| analyse(&d.clone(), &settings).checks.len())
        });
    }
    group.finish();
    chain_ratio(&settings);
}

/// t(1000)/t(100) of the chain, pair by pair: the two are timed in turn,
/// so a drift of the machine's speed (a shared machine) cancels in each
/// pair; the median of 15 pairs is printed with its range.
fn chain_ratio(settings: &Settings) {
    let (small, large) = (waypoints(100), waypoints(1000));
    let time = |d: &Design| {
        let d = d.clone();
        let start = std::time::Instant::now();
        std::hint::black_box(analyse(&d, settings).checks.len());
        start.elapsed().as_secs_f64()
    };
    // The small one runs twice and the second is timed: right after the
    // large one its first run is cold (caches, allocator), which would
    // flatter the ratio.
    let mut ratios: Vec<f64> = (0..15)
        .map(|_| {
            time(&small);
            let t_small = time(&small);
            time(&large) / t_small
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    eprintln!(
        "chain t(1000)/t(100), 15 pairs: median {:.2} (min {:.2}, max {:.2})",
        ratios[7], ratios[0], ratios[14]
    );
}

/// The full check of shipped specs at 1 and 2 solver threads (the 1-thread
/// run is the baseline for the speed-up).
fn check_jobs(c: &mut Criterion) {
    let mut group = c.benchmark_group("check_jobs");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(20));
    for spec in ["kitchen.json", "pendulum-repaired.json"] {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("specs")
            .join(spec);
        let design = Design::new(ctbt::spec::load(&path).expect("shipped spec"));
        for jobs in [1usize, 2] {
            let settings = Settings {
                timeout: Duration::from_secs(30),
                jobs,
            };
            group.bench_with_input(BenchmarkId::new(spec, jobs), &design, |b, d| {
                b.iter(|| analyse(&d.clone(), &settings).queries)
            });
        }
    }
    group.finish();
}

/// The other issue-8 targets: a balanced binary tree of 1 023 nodes (the
/// staircase, 512 leaves, all running, proved), random trees of 100 leaves
/// (the property-test generator: few leaves run) and of 20 leaves whose
/// leaves mostly run (`busy_random`). Each prints its active-leaf count.
fn check_trees(c: &mut Criterion) {
    let settings = Settings {
        timeout: Duration::from_secs(10),
        jobs: 2,
    };
    let mut group = c.benchmark_group("check_trees");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(30));
    let parse = |t: &str| Design::new(ctbt::spec::parse_str(t, "bench.json").expect("valid spec"));
    let cases = [
        ("staircase_512", parse(&trees::staircase(9))),
        ("random_100", random::design_with_leaves(7, 100)),
        ("busy_random_20", parse(&trees::busy_random(1, 20))),
    ];
    for (name, design) in cases {
        let a = analyse(&design.clone(), &settings);
        eprintln!(
            "{name}: {} active leaves, {} queries, incomplete: {:?}",
            a.active_leaves.len(),
            a.queries,
            a.abstraction_incomplete
        );
        group.bench_with_input(BenchmarkId::from_parameter(name), &design, |b, d| {
            b.iter(|| analyse(&d.clone(), &settings).checks.len())
        });
    }
    group.finish();
}

criterion_group!(benches, check_scaling, check_chain, check_jobs, check_trees);
criterion_main!(benches);
