//! Simulation throughput.
//!
//! (a) One right-hand-side evaluation of the pendulum's swing-up closed
//!     loop θ̇ = ω, ω̇ = sin θ − u cos θ, u = sat(k_E·E·sgn(ω cos θ), u_m):
//!     the compiled program the integrator runs (specialised to the state's
//!     mode), the compiled raw field (with sgn and sat), and a hand-written
//!     Rust function of the same field, in the same benchmark (target: the
//!     compiled field within 3× of the hand-written one).
//! (b) Monte Carlo runs per second on the pendulum specs at 1 and 2 threads
//!     (horizon 30, default tolerances); compare benches/scipy_pendulum.py.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use ctbt::expr::Program;
use ctbt::sim::{monte_carlo, Settings, System};
use ctbt::Design;
use std::time::Duration;

fn load(name: &str) -> Design {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("specs")
        .join(name);
    Design::new(ctbt::spec::load(&path).expect("shipped spec loads"))
}

const K_E: f64 = 1.0;
const U_M: f64 = 2.0;

/// The swing-up closed loop of specs/pendulum-published.json, by hand.
#[inline(never)]
fn swing_up_by_hand(y: &[f64; 2], out: &mut [f64; 2]) {
    let (th, om) = (y[0], y[1]);
    let (s, c) = th.sin_cos();
    let e = om * om / 2.0 + c - 1.0;
    let sgn = |x: f64| {
        if x > 0.0 {
            1.0
        } else if x < 0.0 {
            -1.0
        } else {
            0.0
        }
    };
    let u = (K_E * e * sgn(om * c)).clamp(-U_M, U_M);
    out[0] = om;
    out[1] = s - u * c;
}

/// States spread over the domain (fixed, so every variant sees the same).
fn states() -> Vec<[f64; 2]> {
    let mut rng = ctbt::sim::SplitMix64::new(1);
    (0..1024)
        .map(|_| {
            let th = std::f64::consts::PI * (2.0 * rng.next_f64() - 1.0);
            let om = -4.0 + 8.0 * rng.next_f64();
            [th, om]
        })
        .collect()
}

fn rhs(c: &mut Criterion) {
    let design = load("pendulum-published.json");
    let swing_up = design.model.leaf_index("swing_up").expect("leaf");
    let sys = System::new(&design);
    let xs = states();
    let mut group = c.benchmark_group("pendulum_rhs");
    group.throughput(Throughput::Elements(xs.len() as u64));

    group.bench_function("hand_written", |b| {
        let mut out = [0.0; 2];
        b.iter(|| {
            let mut acc = 0.0;
            for x in &xs {
                swing_up_by_hand(black_box(x), &mut out);
                acc += out[1];
            }
            acc
        })
    });

    // What the integrator runs: the mode's smooth field (sgn and sat
    // replaced by their branch). The mode is found once per state here, as
    // the integrator finds it once per segment.
    let mut r = sys.registers();
    let modes: Vec<_> = xs
        .iter()
        .map(|x| {
            let mode = sys.mode_at(&mut r, swing_up, x);
            ctbt::sim::Discrete {
                leaf: swing_up,
                mode,
            }
        })
        .collect();
    group.bench_function("compiled_mode_field", |b| {
        let mut out = [0.0; 2];
        b.iter(|| {
            let mut acc = 0.0;
            for (x, d) in xs.iter().zip(&modes) {
                sys.field(&mut r, *d, black_box(x), &mut out);
                acc += out[1];
            }
            acc
        })
    });

    // The raw closed loop with its sgn and sat, compiled the same way.
    let field = design.closed_loop(swing_up);
    let program = Program::compile(&design.model.pool, &field);
    let mut vars = ctbt::eval::parameter_values(&design);
    let mut regs = vec![0.0; program.slots()];
    let (ti, oi) = (
        design.model.states[0].index(),
        design.model.states[1].index(),
    );
    group.bench_function("compiled_raw_field", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for x in &xs {
                vars[ti] = black_box(x[0]);
                vars[oi] = x[1];
                program.run(&vars, &mut regs);
                acc += program.output(&regs, 1);
            }
            acc
        })
    });
    group.finish();

    // Same values, so the benchmark compares like with like.
    let mut out = [0.0; 2];
    let mut hand = [0.0; 2];
    for (x, d) in xs.iter().zip(&modes) {
        sys.field(&mut r, *d, x, &mut out);
        swing_up_by_hand(x, &mut hand);
        assert!(
            (out[1] - hand[1]).abs() < 1e-12 && out[0] == hand[0],
            "at {x:?}: {out:?} vs {hand:?}"
        );
    }
}

fn monte_carlo_throughput(c: &mut Criterion) {
    const RUNS: usize = 200;
    let mut group = c.benchmark_group("monte_carlo_pendulum");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8));
    group.throughput(Throughput::Elements(RUNS as u64));
    for spec in ["pendulum-repaired.json", "pendulum-published.json"] {
        let design = load(spec);
        let sys = System::new(&design);
        let settings = Settings::default();
        for jobs in [1usize, 2] {
            let id = BenchmarkId::new(spec.trim_end_matches(".json"), format!("{jobs}_threads"));
            group.bench_with_input(id, &jobs, |b, &jobs| {
                b.iter(|| {
                    monte_carlo(&sys, &settings, RUNS, 7, jobs, None)
                        .expect("runs")
                        .len()
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, rhs, monte_carlo_throughput);
criterion_main!(benches);
