//! `ctbt check --format html`: one self-contained page per run — the
//! verdict, the checks table (filterable by verdict with a small inline
//! script), each refutation's witness, the bounds, the prepares graph and,
//! for designs with two or more states, a phase portrait. Everything is
//! inline (CSS, SVG, script): the page loads nothing from the network.
//!
//! The page is built from the same [`Report`] the JSON is serialised from,
//! plus the pictures, which need the design (see [`html_pictures`]). The
//! markup is XHTML-compatible (every element closed, attributes quoted), so
//! it parses as XML as well as HTML.

use super::{prepares_graph, Report};
use crate::checks::Analysis;
use crate::design::Design;
use crate::plot::svg::esc;
use crate::plot::{phase_portrait, PlotSettings};
use std::fmt::Write;

/// The pictures of one design for its section of the page.
#[derive(Debug, Clone, Default)]
pub struct HtmlPictures {
    /// The prepares graph (SVG), when it was derived.
    pub prepares: Option<String>,
    /// The phase portrait over the first two states (SVG).
    pub portrait: Option<String>,
    /// Why a picture is missing (e.g. a state without a domain box).
    pub notes: Vec<String>,
}

/// Grid and arrows of the page's portrait: coarser than `ctbt plot`'s
/// defaults, so the page stays small and quick to make.
const PORTRAIT_RESOLUTION: usize = 100;
const PORTRAIT_ARROWS: usize = 14;
const PORTRAIT_SAMPLES: usize = 4;

/// The pictures of `design`: the prepares graph and, with two or more
/// states, a portrait over the first two (the others at their box middles).
pub fn html_pictures(design: &Design, analysis: &Analysis) -> HtmlPictures {
    let mut pictures = HtmlPictures::default();
    if analysis.prepares.is_some() {
        let graph = prepares_graph(design, analysis);
        pictures.prepares = Some(graph.to_svg(&format!("{}: prepares graph", design.model.name)));
    }
    let states: Vec<String> = design
        .model
        .state_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    if states.len() >= 2 {
        let settings = PlotSettings {
            x: states[0].clone(),
            y: states[1].clone(),
            resolution: PORTRAIT_RESOLUTION,
            arrows: PORTRAIT_ARROWS,
            samples: PORTRAIT_SAMPLES,
            ..PlotSettings::default()
        };
        match phase_portrait(design, &settings) {
            Ok(svg) => pictures.portrait = Some(svg),
            Err(e) => pictures.notes.push(format!("no phase portrait: {e}")),
        }
    }
    pictures
}

const STYLE: &str = r#"
body { font-family: system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto; max-width: 1200px; padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; }
.file { font-size: 0.6em; color: #666; font-weight: normal; }
.verdict { font-size: 1.3em; font-weight: bold; padding: 0.4em 0.8em; border-radius: 6px; display: inline-block; }
.v-proved { background: #d4f4dd; color: #0b5d1e; } .v-proved-with-assumptions, .v-assumed { background: #fff3cd; color: #7a5b00; }
.v-refuted { background: #f8d7da; color: #842029; } .v-unknown { background: #e2e3e5; color: #41464b; }
table { border-collapse: collapse; width: 100%; font-size: 0.9em; }
th, td { border: 1px solid #ddd; padding: 4px 8px; text-align: left; vertical-align: top; }
th { background: #f4f4f4; }
td.detail { white-space: pre-wrap; }
.filter label { margin-right: 1em; }
.witness { font-family: ui-monospace, monospace; }
figure { margin: 1em 0; overflow-x: auto; } figure svg { max-width: 100%; height: auto; }
"#;

/// The filter: per section, a row is shown when its verdict's box is ticked.
/// Written without `<` or `&` so it is also well-formed XML.
const SCRIPT: &str = r#"
document.querySelectorAll('section.spec').forEach(function (section) {
  var boxes = section.querySelectorAll('input[data-filter]');
  function apply() {
    var shown = {};
    boxes.forEach(function (b) { shown[b.getAttribute('data-filter')] = b.checked; });
    section.querySelectorAll('tr.check').forEach(function (row) {
      row.hidden = !shown[row.getAttribute('data-verdict')];
    });
  }
  boxes.forEach(function (b) { b.addEventListener('change', apply); });
  apply();
});
"#;

/// The page for `reports` (one section each, with the matching pictures).
pub fn render_html(reports: &[Report], pictures: &[HtmlPictures]) -> String {
    let title = match reports {
        [one] => format!("ctbt check: {}", one.spec),
        _ => format!("ctbt check: {} specs", reports.len()),
    };
    let mut out = String::new();
    let _ = writeln!(
        out,
        "<!DOCTYPE html>\n<html xmlns=\"http://www.w3.org/1999/xhtml\" lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>",
        esc(&title),
        esc(&title)
    );
    if reports.len() > 1 {
        summary(&mut out, reports);
    }
    let none = HtmlPictures::default();
    for (k, report) in reports.iter().enumerate() {
        section(&mut out, k, report, pictures.get(k).unwrap_or(&none));
    }
    let _ = writeln!(out, "<script>{SCRIPT}</script>\n</body>\n</html>");
    out
}

/// One line per spec: its verdict.
fn summary(out: &mut String, reports: &[Report]) {
    out.push_str("<table class=\"summary\"><thead><tr><th>spec</th><th>file</th><th>verdict</th></tr></thead><tbody>\n");
    for (k, r) in reports.iter().enumerate() {
        let _ = writeln!(
            out,
            "<tr><td><a href=\"#spec-{k}\">{}</a></td><td>{}</td><td class=\"v-{v}\">{v}</td></tr>",
            esc(&r.spec),
            esc(&r.file),
            v = esc(r.verdict.name())
        );
    }
    out.push_str("</tbody></table>\n");
}

fn section(out: &mut String, k: usize, report: &Report, pictures: &HtmlPictures) {
    let _ = writeln!(
        out,
        "<section class=\"spec\" id=\"spec-{k}\">\n<h2>{} <span class=\"file\">{}</span></h2>\n<p class=\"verdict v-{v}\" data-verdict=\"{v}\">verdict: {v}</p>\n<p>active leaves (P): {}</p>",
        esc(&report.spec),
        esc(&report.file),
        esc(&report.active_leaves.join(", ")),
        v = esc(report.verdict.name()),
    );
    list(
        out,
        "spec-warnings",
        "warnings about the spec",
        &report.spec_warnings,
    );
    checks_table(out, report);
    let not_run: Vec<String> = report
        .not_run
        .iter()
        .map(|n| format!("{}: {}", n.check, n.reason))
        .collect();
    list(out, "not-run", "not decided", &not_run);
    bounds(out, report);
    list(out, "picture-notes", "pictures", &pictures.notes);
    figure(
        out,
        k,
        "prepares",
        "prepares graph",
        pictures.prepares.as_deref(),
    );
    figure(
        out,
        k,
        "portrait",
        "phase portrait",
        pictures.portrait.as_deref(),
    );
    let _ = writeln!(
        out,
        "<p class=\"queries\">{} solver queries, {} ms</p>\n</section>",
        report.queries, report.solver_millis
    );
}

fn list(out: &mut String, class: &str, heading: &str, items: &[String]) {
    if items.is_empty() {
        return;
    }
    let _ = writeln!(out, "<div class=\"{class}\"><h3>{}</h3><ul>", esc(heading));
    for item in items {
        let _ = writeln!(out, "<li>{}</li>", esc(item));
    }
    out.push_str("</ul></div>\n");
}

/// The checks, one row each, with a box per verdict present to filter them.
fn checks_table(out: &mut String, report: &Report) {
    let mut verdicts: Vec<&str> = Vec::new();
    for c in &report.checks {
        if !verdicts.contains(&c.verdict.name()) {
            verdicts.push(c.verdict.name());
        }
    }
    out.push_str("<h3>checks</h3>\n<p class=\"filter\">show: ");
    for v in &verdicts {
        let count = report.checks.iter().filter(|c| c.verdict == *v).count();
        let _ = write!(
            out,
            "<label><input type=\"checkbox\" data-filter=\"{v}\" checked=\"checked\"/> {v} ({count})</label>",
            v = esc(v)
        );
    }
    out.push_str("</p>\n<table class=\"checks\"><thead><tr><th>check</th><th>subject</th><th>verdict</th><th>severity</th><th>detail</th><th>ms</th></tr></thead><tbody>\n");
    for c in &report.checks {
        let witness = c.witness.as_ref().map_or(String::new(), |w| {
            let values: Vec<String> = w
                .iter()
                .map(|(n, &v)| format!("{n} = {}", crate::expr::decimal::shortest(v)))
                .collect();
            format!(
                "<div class=\"witness\">witness: {}</div>",
                esc(&values.join(", "))
            )
        });
        let _ = writeln!(
            out,
            "<tr class=\"check\" data-verdict=\"{v}\"><td>{}</td><td>{}</td><td class=\"v-{v}\">{v}</td><td>{}</td><td class=\"detail\">{}{witness}</td><td>{}</td></tr>",
            esc(c.check.name()),
            esc(&c.subject.join(", ")),
            esc(c.severity.name()),
            esc(&c.detail),
            c.millis,
            v = esc(c.verdict.name()),
        );
    }
    out.push_str("</tbody></table>\n");
}

fn bounds(out: &mut String, report: &Report) {
    let Some(b) = &report.bounds else { return };
    // Upper bounds: printed upward (short, never below the bound).
    let t_prime = b
        .t_prime
        .map_or("unknown".to_string(), crate::expr::decimal::upper_short);
    let _ = writeln!(
        out,
        "<h3>bounds (Theorem 4)</h3>\n<p class=\"bounds\">N = {}, t′ = {} ({})</p>\n<table class=\"tau\"><thead><tr><th>leaf</th><th>τ</th><th>source</th></tr></thead><tbody>",
        b.n,
        esc(&t_prime),
        esc(b.t_prime_verdict.name())
    );
    for (leaf, tau) in &b.tau {
        let value = tau
            .value
            .map_or("unknown".to_string(), crate::expr::decimal::upper_short);
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(leaf),
            esc(&value),
            esc(tau.source.name())
        );
    }
    out.push_str("</tbody></table>\n");
}

/// An inline SVG, its ids made unique per section (two pictures on one page
/// must not share a clip path or marker id).
fn figure(out: &mut String, k: usize, class: &str, caption: &str, svg: Option<&str>) {
    let Some(svg) = svg else { return };
    let body = svg.trim_start_matches(r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let prefix = format!("s{k}-{class}-");
    let body = body
        .replace("id=\"", &format!("id=\"{prefix}"))
        .replace("url(#", &format!("url(#{prefix}"));
    let _ = writeln!(
        out,
        "<h3>{}</h3>\n<figure class=\"{class}\">{}</figure>",
        esc(caption),
        body.trim()
    );
}
