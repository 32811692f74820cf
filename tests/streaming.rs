//! Monte Carlo streams its runs (issue 12): runs are handed on in index
//! order while later ones are still to be made, the streamed JSON is byte
//! for byte the whole report, the streamed evidence equals a recount over
//! all runs, and what any of it shows does not depend on `--jobs`.

mod common;
use common::*;
use ctbt::report::{JsonStream, RunReport, SimReport, SummaryReport};
use ctbt::sim::{condense, evidence};
use ctbt::sim::{for_each_run, monte_carlo, summarise};
use ctbt::sim::{Run, Settings, System};
use std::collections::HashSet;
use std::ops::ControlFlow;
use std::sync::atomic::{AtomicUsize, Ordering};

fn shipped(name: &str) -> ctbt::Design {
    ctbt::Design::new(ctbt::spec::load(&spec(name)).expect("shipped spec loads"))
}

fn short() -> Settings {
    Settings {
        horizon: 5.0,
        ..Settings::default()
    }
}

#[test]
fn runs_are_handed_on_before_the_last_is_made() {
    let design = shipped("thermostat.json");
    let sys = System::new(&design);
    let made = AtomicUsize::new(0);
    let tick = || {
        made.fetch_add(1, Ordering::Relaxed);
    };
    let samples = 2_000;
    let mut seen = Vec::new();
    let mut made_when_first_seen = None;
    for_each_run(&sys, &short(), samples, 5, 2, Some(&tick), |i, _run| {
        made_when_first_seen.get_or_insert(made.load(Ordering::Relaxed));
        seen.push(i);
        ControlFlow::Continue(())
    })
    .unwrap();
    assert_eq!(seen, (0..samples).collect::<Vec<_>>(), "index order");
    let first = made_when_first_seen.unwrap();
    assert!(
        first < samples / 4,
        "{first} of {samples} runs were made before the first was handed on"
    );
    // Break stops the runs.
    let mut count = 0;
    for_each_run(&sys, &short(), samples, 5, 2, None, |_, _| {
        count += 1;
        if count == 10 {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })
    .unwrap();
    assert_eq!(count, 10);
}

#[test]
fn streamed_runs_are_the_same_at_any_jobs_across_chunks() {
    let design = shipped("pendulum-repaired.json");
    let sys = System::new(&design);
    // More runs than one chunk at 1 thread, fewer than two at 3.
    let one = monte_carlo(&sys, &short(), 150, 4, 1, None).unwrap();
    let three = monte_carlo(&sys, &short(), 150, 4, 3, None).unwrap();
    assert_eq!(one.len(), 150);
    assert_eq!(one, three);
}

fn json_streamed(sys: &System, runs: &[Run], allowed: Option<&HashSet<(usize, usize)>>) -> String {
    let mut out = Vec::new();
    let mut stream = JsonStream::begin(&mut out).unwrap();
    for run in runs {
        stream.run(&mut out, &RunReport::new(sys, run)).unwrap();
    }
    let summary = summarise(runs, allowed);
    stream
        .end(&mut out, &SummaryReport::new(sys, &summary))
        .unwrap();
    String::from_utf8(out).unwrap()
}

#[test]
fn streamed_json_is_the_whole_report_byte_for_byte() {
    let design = shipped("kitchen.json");
    let sys = System::new(&design);
    let runs = monte_carlo(&sys, &short(), 12, 1, 2, None).unwrap();
    // One made-up allowed edge so unexpected transitions are listed too.
    let allowed: HashSet<(usize, usize)> = [(0, 1)].into_iter().collect();
    for n in [0, 1, 12] {
        for allowed in [None, Some(&allowed)] {
            let runs = &runs[..n];
            let whole = SimReport::new(&sys, runs, &summarise(runs, allowed)).to_json();
            assert_eq!(json_streamed(&sys, runs, allowed), whole, "{n} runs");
            let parsed: serde_json::Value = serde_json::from_str(&whole).unwrap();
            assert_eq!(parsed["runs"].as_array().unwrap().len(), n);
        }
    }
}

/// The longest of `ds`, if any.
fn max(ds: impl Iterator<Item = f64>) -> Option<f64> {
    ds.fold(None, |m: Option<f64>, d| Some(m.map_or(d, |m| m.max(d))))
}

#[test]
fn streamed_evidence_equals_a_recount_over_all_runs() {
    let design = shipped("pendulum-published.json");
    let (samples, seed, horizon) = (150, 8, 8.0);
    let leaves = design.model.leaves.len();
    // A short τ for every leaf, so stays contradict it.
    let tau = vec![Some(0.5); leaves];
    let allowed: HashSet<(usize, usize)> = HashSet::new();
    let streamed = evidence(&design, samples, seed, horizon, 2, Some(&allowed), &tau).unwrap();
    let sys = System::new(&design);
    let settings = Settings {
        horizon,
        ..Settings::default()
    };
    let runs = monte_carlo(&sys, &settings, samples, seed, 1, None).unwrap();
    assert_eq!(
        condense(&sys, &runs, seed, horizon, Some(&allowed), &tau),
        streamed
    );
    // Recounted from the kept runs, independently of the condenser.
    assert_eq!(streamed.runs, samples);
    let reached = runs.iter().filter(|r| r.reached_success).count();
    assert_eq!(streamed.reached_success, reached);
    for (k, e) in streamed.exit_times.iter().enumerate() {
        let visits: Vec<_> = runs
            .iter()
            .flat_map(|r| &r.visits)
            .filter(|v| v.leaf == k)
            .collect();
        let done: Vec<f64> = visits
            .iter()
            .filter(|v| v.exited)
            .map(|v| v.duration())
            .collect();
        assert_eq!(e.exits, done.len());
        assert_eq!(e.censored, visits.len() - done.len());
        assert_eq!(e.max_exit_time, max(done.iter().copied()));
        if !done.is_empty() {
            let mean = done.iter().sum::<f64>() / done.len() as f64;
            assert_eq!(e.mean_exit_time, Some(mean));
        }
    }
    let transitions: usize = runs.iter().map(|r| r.transitions.len()).sum();
    assert!(transitions > 0, "the sample shows no transition");
    assert_eq!(streamed.unexpected_transition_count, transitions);
    assert_eq!(streamed.unexpected_transitions.len(), transitions.min(100));
    let u = &streamed.unexpected_transitions[0];
    assert_eq!(u.initial["theta"], runs[u.run].initial[0]);
    let contradicting: usize = (0..leaves)
        .map(|k| {
            runs.iter()
                .filter(|r| r.visits.iter().any(|v| v.leaf == k && v.duration() > 0.5))
                .count()
        })
        .sum();
    assert!(contradicting > 0);
    assert_eq!(streamed.contradicted_assumption_count, contradicting);
}

#[test]
fn sample_counts_past_the_limit_are_refused_with_the_limit() {
    for (args, flag) in [
        (&["simulate", "--samples", "1000000001"][..], "--samples"),
        (
            &["check", "--simulate", "18446744073709551615"][..],
            "--simulate",
        ),
    ] {
        let out = ctbt()
            .args(args)
            .arg(spec("thermostat.json"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains(flag) && err.contains("limit of 1000000000"),
            "{err}"
        );
        assert!(err.contains("--seed"), "{err}");
    }
}
