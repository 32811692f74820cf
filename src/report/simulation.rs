//! The `ctbt simulate` report: JSON (CONTRACT.md, with extensions noted
//! below), text, and the trajectory CSV of `--trajectories`. The simulator
//! hands over plain runs and summaries; this module alone decides how they
//! are written.

use super::rows::csv_field;
use super::{pretty, pretty_piece, JsonError};
use crate::knob::Knob;
use crate::sim::montecarlo::Summary;
use crate::sim::{Run, System};
use indexmap::IndexMap;
use serde::Serialize;
use std::io::Write;

/// `{"runs": [...], "summary": {...}}`.
#[derive(Serialize, Debug, Clone)]
pub struct SimReport {
    pub runs: Vec<RunReport>,
    pub summary: SummaryReport,
}

#[derive(Serialize, Debug, Clone)]
pub struct RunReport {
    pub initial: IndexMap<String, f64>,
    #[serde(rename = "final")]
    pub final_state: IndexMap<String, f64>,
    pub steps: usize,
    pub events: usize,
    pub transitions: Vec<TransitionReport>,
    pub sliding: Vec<SlidingReport>,
    pub reached_success: bool,
    pub time_to_success: Option<f64>,
    /// Extension: the run ended on leaving the domain box ∩ constraint.
    pub left_domain: bool,
    /// Extension: when the run ended.
    pub t_end: f64,
    /// Extension: repulsive surface points met (Theorem 3 fails there).
    pub repulsive: Vec<RepulsiveReport>,
    /// Extension: why the run stopped early (limits), if it did.
    pub stopped: Option<String>,
}

#[derive(Serialize, Debug, Clone)]
pub struct TransitionReport {
    pub t: f64,
    pub from: String,
    pub to: String,
}

#[derive(Serialize, Debug, Clone)]
pub struct SlidingReport {
    pub t_start: f64,
    pub t_end: f64,
    pub leaves: Vec<String>,
}

#[derive(Serialize, Debug, Clone)]
pub struct RepulsiveReport {
    pub t: f64,
    pub state: IndexMap<String, f64>,
    pub leaves: Vec<String>,
}

#[derive(Serialize, Debug, Clone)]
pub struct UnexpectedReport {
    pub run: usize,
    pub t: f64,
    pub from: String,
    pub to: String,
}

#[derive(Serialize, Debug, Clone)]
pub struct SummaryReport {
    pub runs: usize,
    pub reached_success: usize,
    pub max_transitions: usize,
    pub max_time_to_success: Option<f64>,
    pub unexpected_transitions: Vec<UnexpectedReport>,
    /// Extension: false when no prepares graph was available to check
    /// transitions against (the list is then empty by default, not by test).
    pub unexpected_transitions_checked: bool,
    /// Extension.
    pub left_domain: usize,
    /// Extension: runs that met a repulsive surface point.
    pub repulsive: usize,
    /// Extension: runs stopped by a limit.
    pub stopped: usize,
}

fn state_map(sys: &System, x: &[f64]) -> IndexMap<String, f64> {
    sys.state_names()
        .iter()
        .cloned()
        .zip(x.iter().copied())
        .collect()
}

fn leaf_names(sys: &System, leaves: &[usize]) -> Vec<String> {
    leaves
        .iter()
        .map(|&k| sys.leaf_names()[k].clone())
        .collect()
}

impl SummaryReport {
    pub fn new(sys: &System, summary: &Summary) -> SummaryReport {
        SummaryReport {
            runs: summary.runs,
            reached_success: summary.reached_success,
            max_transitions: summary.max_transitions,
            max_time_to_success: summary.max_time_to_success,
            unexpected_transitions: summary
                .unexpected_transitions
                .iter()
                .map(|u| UnexpectedReport {
                    run: u.run,
                    t: u.t,
                    from: sys.leaf_names()[u.from].clone(),
                    to: sys.leaf_names()[u.to].clone(),
                })
                .collect(),
            unexpected_transitions_checked: summary.checked,
            left_domain: summary.left_domain,
            repulsive: summary.repulsive,
            stopped: summary.stopped,
        }
    }
}

impl SimReport {
    pub fn new(sys: &System, runs: &[Run], summary: &Summary) -> SimReport {
        SimReport {
            runs: runs.iter().map(|r| RunReport::new(sys, r)).collect(),
            summary: SummaryReport::new(sys, summary),
        }
    }

    /// The whole report at once ([`JsonStream`] writes the same bytes run
    /// by run).
    pub fn json(&self) -> Result<String, JsonError> {
        pretty(self)
    }

    /// [`SimReport::json`], or on a serialisation failure a JSON object
    /// that names it (for callers without an error path).
    pub fn to_json(&self) -> String {
        self.json()
            .unwrap_or_else(|e| serde_json::json!({ "error": e.to_string() }).to_string() + "\n")
    }

    /// A few lines per run, then the summary.
    pub fn to_text(&self, max_runs: usize) -> String {
        let mut text = TextReport::new(max_runs);
        for r in &self.runs {
            text.add(r);
        }
        text.finish(&self.summary)
    }
}

/// The `simulate` JSON written one run at a time, so no run needs to stay
/// in memory: byte for byte what [`SimReport::to_json`] gives for the same
/// runs (serde_json's pretty format nests by two spaces per level, and no
/// JSON string holds a raw newline, so indenting each line places a run's
/// own pretty text inside the array).
#[derive(Debug, Default)]
pub struct JsonStream {
    runs: usize,
}

fn indented(json: &str, spaces: usize, skip_first: bool) -> String {
    let pad = " ".repeat(spaces);
    let mut out = String::with_capacity(json.len() + json.len() / 8);
    for (i, line) in json.lines().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        if i > 0 || !skip_first {
            out += &pad;
        }
        out += line;
    }
    out
}

/// A piece of the streamed document; a serialisation failure is an I/O
/// error of the stream (the CLI reports it and exits 2).
fn piece<T>(value: &T) -> std::io::Result<String>
where
    T: super::Document,
{
    pretty_piece(value).map_err(std::io::Error::other)
}

impl JsonStream {
    pub fn begin(w: &mut dyn Write) -> std::io::Result<JsonStream> {
        w.write_all(b"{\n  \"runs\": [")?;
        Ok(JsonStream { runs: 0 })
    }

    pub fn run(&mut self, w: &mut dyn Write, run: &RunReport) -> std::io::Result<()> {
        w.write_all(if self.runs == 0 { b"\n" } else { b",\n" })?;
        w.write_all(indented(&piece(run)?, 4, false).as_bytes())?;
        self.runs += 1;
        Ok(())
    }

    pub fn end(self, w: &mut dyn Write, summary: &SummaryReport) -> std::io::Result<()> {
        if self.runs > 0 {
            w.write_all(b"\n  ")?;
        }
        w.write_all(b"],\n  \"summary\": ")?;
        w.write_all(indented(&piece(summary)?, 2, true).as_bytes())?;
        w.write_all(b"\n}\n")
    }
}

/// The text report built one run at a time: the first `max_runs` runs in
/// full, then a count, then the summary (bounded whatever the number of
/// runs).
#[derive(Debug)]
pub struct TextReport {
    max_runs: usize,
    shown: String,
    runs: usize,
}

impl TextReport {
    pub fn new(max_runs: usize) -> TextReport {
        TextReport {
            max_runs,
            shown: String::new(),
            runs: 0,
        }
    }

    pub fn add(&mut self, run: &RunReport) {
        if self.runs < self.max_runs {
            self.shown += &run.to_text(self.runs);
        }
        self.runs += 1;
    }

    pub fn finish(self, s: &SummaryReport) -> String {
        let mut out = self.shown;
        if self.runs > self.max_runs {
            out += &format!(
                "... {} more runs (use {} json for all)\n",
                self.runs - self.max_runs,
                Knob::Format
            );
        }
        out += &format!(
            "summary: {}, {} reached success, at most {}",
            plural(s.runs, "run"),
            s.reached_success,
            plural(s.max_transitions, "transition")
        );
        if let Some(t) = s.max_time_to_success {
            out += &format!(", latest success at t = {}", fmt(t));
        }
        out += &format!(", {} left the domain", s.left_domain);
        if s.repulsive > 0 {
            out += &format!(", {} met a repulsive surface", s.repulsive);
        }
        if s.stopped > 0 {
            out += &format!(", {} stopped by a limit", s.stopped);
        }
        out += "\n";
        out += if s.unexpected_transitions_checked {
            if s.unexpected_transitions.is_empty() {
                "no unexpected transitions\n"
            } else {
                "UNEXPECTED TRANSITIONS (a soundness bug):\n"
            }
        } else {
            "transitions not checked against a prepares graph\n"
        };
        for u in &s.unexpected_transitions {
            out += &format!(
                "  run {} at t = {}: {} -> {}\n",
                u.run,
                fmt(u.t),
                u.from,
                u.to
            );
        }
        out += "(simulation is evidence, not proof)\n";
        out
    }
}

impl RunReport {
    pub fn new(sys: &System, r: &Run) -> RunReport {
        RunReport {
            initial: state_map(sys, &r.initial),
            final_state: state_map(sys, &r.final_state),
            steps: r.steps,
            events: r.events,
            transitions: r
                .transitions
                .iter()
                .map(|t| TransitionReport {
                    t: t.t,
                    from: sys.leaf_names()[t.from].clone(),
                    to: sys.leaf_names()[t.to].clone(),
                })
                .collect(),
            sliding: r
                .sliding
                .iter()
                .map(|s| SlidingReport {
                    t_start: s.t_start,
                    t_end: s.t_end,
                    leaves: leaf_names(sys, &s.leaves),
                })
                .collect(),
            reached_success: r.reached_success,
            time_to_success: r.time_to_success,
            left_domain: r.left_domain,
            t_end: r.t_end,
            repulsive: r
                .repulsive
                .iter()
                .map(|p| RepulsiveReport {
                    t: p.t,
                    state: state_map(sys, &p.state),
                    leaves: leaf_names(sys, &p.leaves),
                })
                .collect(),
            stopped: r.stopped.clone(),
        }
    }

    fn to_text(&self, i: usize) -> String {
        let state = |m: &IndexMap<String, f64>| {
            m.iter()
                .map(|(k, v)| format!("{k}={}", fmt(*v)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut out = format!(
            "run {i}: {} -> {} at t = {} ({}, {})\n",
            state(&self.initial),
            state(&self.final_state),
            fmt(self.t_end),
            plural(self.steps, "step"),
            plural(self.events, "event")
        );
        match self.time_to_success {
            Some(t) => out += &format!("  reached success at t = {}\n", fmt(t)),
            None => out += "  did not reach success\n",
        }
        for t in &self.transitions {
            out += &format!("  t = {}: {} -> {}\n", fmt(t.t), t.from, t.to);
        }
        for s in &self.sliding {
            out += &format!(
                "  sliding on {} from t = {} to {}\n",
                s.leaves.join("|"),
                fmt(s.t_start),
                fmt(s.t_end)
            );
        }
        for p in &self.repulsive {
            out += &format!(
                "  repulsive surface at t = {}: {} ({})\n",
                fmt(p.t),
                state(&p.state),
                p.leaves.join("|")
            );
        }
        if self.left_domain {
            out += "  left the domain\n";
        }
        if let Some(why) = &self.stopped {
            out += &format!("  stopped: {why}\n");
        }
        out
    }
}

fn plural(n: usize, what: &str) -> String {
    if n == 1 {
        format!("1 {what}")
    } else {
        format!("{n} {what}s")
    }
}

/// Six significant digits, without trailing noise.
fn fmt(x: f64) -> String {
    if x == 0.0 || (x.abs() >= 1e-4 && x.abs() < 1e6) {
        let s = format!("{x:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".into()
        } else {
            s.to_string()
        }
    } else {
        format!("{x:.5e}")
    }
}

/// CSV of recorded trajectories: `run,t,<states>,leaf`, a row per
/// recorded step.
pub fn trajectories_csv(sys: &System, runs: &[Run]) -> String {
    let mut out = trajectories_csv_header(sys);
    for (i, r) in runs.iter().enumerate() {
        out += &trajectory_rows(sys, i, r);
    }
    out
}

/// The trajectory CSV's header line (written before the runs, which are
/// streamed: [`trajectory_rows`] one run at a time).
pub fn trajectories_csv_header(sys: &System) -> String {
    let mut out = String::from("run,t");
    for n in sys.state_names() {
        out += ",";
        out += &csv_field(n);
    }
    out += ",leaf\n";
    out
}

/// The trajectory CSV's rows of run `i`.
pub fn trajectory_rows(sys: &System, i: usize, r: &Run) -> String {
    let mut out = String::new();
    for s in &r.trajectory {
        out += &format!("{i},{}", s.t);
        for x in &s.state {
            out += &format!(",{x}");
        }
        out += ",";
        out += &csv_field(&sys.leaf_names()[s.leaf]);
        out += "\n";
    }
    out
}
