//! The human-readable report.

use super::{CheckVerdict, Report};
use crate::checks::Severity;
use crate::expr::decimal::{lower_short, point, shortest};
use indexmap::IndexMap;
use std::fmt::Write;

const GREEN: &str = "\x1b[32m";
const RED: &str = "\x1b[1;31m";
const YELLOW: &str = "\x1b[33m";
const BOLD: &str = "\x1b[1m";
const RESET: &str = "\x1b[0m";

/// `x = 1, y = 0.5` for a state of the report, each coordinate in its
/// shortest round-trip form.
fn at(state: &IndexMap<String, f64>) -> String {
    point(state.iter().map(|(k, &v)| (k.as_str(), v)))
}

/// `text` wrapped in the ANSI `code` when `colour` is on.
fn paint(colour: bool, code: &str, text: &str) -> String {
    if colour {
        format!("{code}{text}{RESET}")
    } else {
        text.to_string()
    }
}

/// The colour of a verdict (by its printed name): green proved, red
/// refuted, yellow otherwise.
fn verdict_colour(verdict: &str) -> &'static str {
    match verdict {
        "proved" => GREEN,
        "refuted" => RED,
        _ => YELLOW,
    }
}

/// Renders `report` as plain text for a terminal or a log.
pub fn render_text(report: &Report) -> String {
    render_text_coloured(report, false)
}

/// Renders `report` as text; with `colour`, verdict marks and the final
/// verdict carry ANSI colours (green proved, red refuted, yellow unknown or
/// assumed).
pub fn render_text_coloured(report: &Report, colour: bool) -> String {
    let mut out = String::new();
    write_header(&mut out, report);
    write_checks(&mut out, report, colour);
    if let Some(p) = &report.prepares {
        let _ = writeln!(
            out,
            "  prepares graph: {} (order ≤_f: {})",
            prepares_edges(p),
            p.order
        );
    }
    if let Some(b) = &report.bounds {
        // An upper bound: printed upward (short, never below the bound).
        let t = b
            .t_prime
            .map_or("unknown".to_string(), crate::expr::decimal::upper_short);
        let _ = writeln!(
            out,
            "  bounds: N = {}, t′ = {t} ({})",
            b.n, b.t_prime_verdict
        );
    }
    if let Some(e) = &report.evidence {
        write_evidence(&mut out, e, colour);
    }
    for n in &report.not_run {
        let _ = writeln!(
            out,
            "  {}  {}: {}",
            paint(colour, YELLOW, "NOT RUN"),
            n.check,
            n.reason
        );
    }
    write_verdict_line(&mut out, report, colour);
    out
}

/// The spec's name and file, its warnings and P.
fn write_header(out: &mut String, report: &Report) {
    let _ = writeln!(out, "{} ({})", report.spec, report.file);
    for w in &report.spec_warnings {
        let _ = writeln!(out, "  warning: {w}");
    }
    let _ = writeln!(
        out,
        "  active leaves (P): {}",
        report.active_leaves.join(", ")
    );
}

/// One line per check (its ids aligned), with the witness below it.
fn write_checks(out: &mut String, report: &Report, colour: bool) {
    let width = report
        .checks
        .iter()
        .map(|c| c.check.name().len())
        .max()
        .unwrap_or(0);
    for c in &report.checks {
        let mark = match c.verdict {
            CheckVerdict::Proved => "ok     ",
            CheckVerdict::Refuted => "REFUTED",
            CheckVerdict::Assumed => "assumed",
            CheckVerdict::Unknown => "UNKNOWN",
        };
        let mark = paint(colour, verdict_colour(c.verdict.name()), mark);
        let sev = if c.severity == Severity::Warning && c.verdict != CheckVerdict::Proved {
            " (warning)"
        } else {
            ""
        };
        let _ = writeln!(
            out,
            "  {mark} {:width$}  {}{sev}: {}",
            c.check,
            c.subject.join(", "),
            c.detail
        );
        if let Some(w) = &c.witness {
            let _ = writeln!(out, "          witness: {}", at(w));
        }
    }
}

/// The prepares graph's edges, or why they may be incomplete.
fn prepares_edges(p: &super::PreparesReport) -> String {
    let edges: Vec<String> = p.edges.iter().map(|[a, b]| format!("{a} → {b}")).collect();
    if !p.edges_complete {
        let found = if edges.is_empty() {
            String::new()
        } else {
            format!(": {}", edges.join(", "))
        };
        format!(
            "unknown ({} edges found, some moves undecided){found}",
            edges.len()
        )
    } else if edges.is_empty() {
        "no edges".into()
    } else {
        edges.join(", ")
    }
}

/// The simulation evidence: the summary, observed exit times, and what
/// contradicts the analysis (marked in red).
fn write_evidence(out: &mut String, e: &super::evidence::Evidence, colour: bool) {
    // Observed durations print rounded down: a run took at least that.
    let _ = writeln!(out, "  evidence (simulation, not proof): {} runs (seed {}, horizon {}): {:.1}% reached S_0, at most {} transition{}, longest time to S_0 {}", e.runs, e.seed, shortest(e.horizon), 100.0 * e.fraction_reached, e.max_transitions, if e.max_transitions == 1 { "" } else { "s" }, e.max_time_to_success.map_or("-".into(), lower_short));
    for x in &e.exit_times {
        if let Some(t) = x.max_exit_time {
            let _ = writeln!(
                out,
                "    observed exit time of {}: max {} over {} exits",
                x.leaf,
                lower_short(t),
                x.exits
            );
        }
    }
    for u in &e.unexpected_transitions {
        let _ = writeln!(out, "  {}  run {} switched {} → {} at t = {}, which the prepares graph excludes (from {}); please report it", paint(colour, RED, "SOUNDNESS BUG"), u.run, u.from, u.to, shortest(u.t), at(&u.initial));
    }
    for c in &e.contradicted_assumptions {
        let _ = writeln!(
            out,
            "  {}  {}: assumed τ = {} but a run stayed {} (from {})",
            paint(colour, RED, "ASSUMPTION CONTRADICTED"),
            c.leaf,
            shortest(c.assumed_tau),
            lower_short(c.observed),
            at(&c.initial)
        );
    }
}

/// `verdict: proved (N checks, Q solver queries, T ms solver time)`.
fn write_verdict_line(out: &mut String, report: &Report, colour: bool) {
    let millis = report.solver_millis;
    let _ = writeln!(
        out,
        "{}: {} ({} checks, {} solver queries, {millis} ms solver time)",
        paint(colour, BOLD, "verdict"),
        paint(
            colour,
            verdict_colour(report.verdict.name()),
            report.verdict.name()
        ),
        report.checks.len(),
        report.queries
    );
}
