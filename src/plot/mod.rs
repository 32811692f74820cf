//! Phase portraits (`ctbt plot`): an SVG picture of a design over two state
//! variables, the others held fixed, like Fig. 1 and Fig. 5 of the paper.
//!
//! Layers, bottom to top: the operating regions filled by active leaf (one
//! `<g class="region" data-leaf=NAME>` per leaf that is active somewhere in
//! the picture, cells merged per row run), states outside the constraint
//! greyed, the switching surfaces (the zero sets of the region atoms, by
//! marching squares: `class="surface"` polylines), the outline of S_0 (root
//! success, `class="success"`), the closed-loop field of the active leaf as
//! arrows (`class="field"`), trajectories from [`crate::sim`]
//! (`class="trajectory"`, sliding spans `class="sliding"`), axes with ticks,
//! and a legend naming each leaf.
//!
//! The SVG is written directly rather than through `plotters`: the picture
//! needs rectangles, polylines and text only, and writing them ourselves
//! keeps full control of the markup (the classes and `data-` attributes
//! tests and users select on) and never loads a font — text is left to the
//! viewer (`font-family="sans-serif"`), so nothing can panic on a machine
//! without system fonts.

pub mod contour;
pub mod svg;

use crate::design::Design;
use crate::dynamics::design_atoms;
use crate::eval::{parameter_values, FieldEvaluator};
use crate::expr::Program;
use crate::sim::montecarlo::SplitMix64;
use crate::sim::{simulate, Settings, System};
use crate::tree::Status;
use std::fmt::Write;
use svg::{esc, num};

/// What to draw.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotSettings {
    /// The horizontal and vertical state variables.
    pub x: String,
    pub y: String,
    /// Values of the other state variables (default: the middle of their box).
    pub at: Vec<(String, f64)>,
    /// Trajectory start points; variables not named take the plane's values
    /// (`at`, or the middle of their box).
    pub from: Vec<Vec<(String, f64)>>,
    /// Further trajectories from uniform samples of the plotted box ∩ constraint.
    pub samples: usize,
    pub seed: u64,
    /// Simulated time per trajectory.
    pub horizon: f64,
    /// Grid cells per axis for the regions and surfaces.
    pub resolution: usize,
    /// Arrows per axis of the vector field (0: none).
    pub arrows: usize,
}

impl Default for PlotSettings {
    fn default() -> Self {
        PlotSettings {
            x: String::new(),
            y: String::new(),
            at: Vec::new(),
            from: Vec::new(),
            samples: 0,
            seed: 0,
            horizon: 20.0,
            resolution: 200,
            arrows: 20,
        }
    }
}

/// Why no portrait could be drawn (the CLI exits 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    #[error("a phase portrait needs two state variables; `{spec}` has {count} ({names})")]
    TooFewStates {
        spec: String,
        count: usize,
        names: String,
    },
    #[error("{flag}: `{name}` is not a state variable\n   = help: {help}")]
    UnknownState {
        flag: String,
        name: String,
        help: String,
    },
    #[error("state `{0}` has no domain box; a portrait needs one for each axis and for every variable not fixed by --at (add it under \"domain\")")]
    NoDomain(String),
    #[error("{0}")]
    Invalid(String),
}

/// Plot area and margins, in pixels.
const LEFT: f64 = 70.0;
const TOP: f64 = 20.0;
const SIZE: f64 = 600.0;
const BOTTOM: f64 = 60.0;
const LEGEND: f64 = 200.0;

/// Fill colours of the leaves, in leaf order (cycled).
const PALETTE: [&str; 10] = [
    "#9ecae1", "#fdae6b", "#a1d99b", "#bcbddc", "#fc9272", "#fdd0a2", "#c7e9c0", "#dadaeb",
    "#f7b6d2", "#c49c94",
];
const SURFACE_COLOUR: &str = "#636363";
const SUCCESS_COLOUR: &str = "#006d2c";
const TRAJECTORY_COLOUR: &str = "#08306b";
const SLIDING_COLOUR: &str = "#d7301f";

/// The SVG text of the phase portrait of `design`.
pub fn phase_portrait(design: &mut Design, settings: &PlotSettings) -> Result<String, PlotError> {
    phase_portrait_with_notes(design, settings).map(|(svg, _)| svg)
}

/// As [`phase_portrait`], with notes for the user (e.g. a trajectory that
/// starts outside the domain box ∩ constraint and so ends at once).
pub fn phase_portrait_with_notes(
    design: &mut Design,
    settings: &PlotSettings,
) -> Result<(String, Vec<String>), PlotError> {
    let mut notes = Vec::new();
    let names: Vec<String> = design
        .model
        .state_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    if names.len() < 2 {
        return Err(PlotError::TooFewStates {
            spec: design.model.name.clone(),
            count: names.len(),
            names: names.join(", "),
        });
    }
    if settings.resolution < 2 || settings.resolution > 2000 {
        return Err(PlotError::Invalid(format!(
            "resolution {} must be between 2 and 2000",
            settings.resolution
        )));
    }
    if settings.arrows > 200 {
        return Err(PlotError::Invalid(format!(
            "arrows {} must be at most 200",
            settings.arrows
        )));
    }
    if !(settings.horizon.is_finite() && settings.horizon > 0.0 && settings.horizon <= 1e6) {
        return Err(PlotError::Invalid(format!(
            "horizon {} is not a time in (0, 1e6]",
            settings.horizon
        )));
    }
    let find = |flag: &str, name: &str| -> Result<usize, PlotError> {
        names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| PlotError::UnknownState {
                flag: flag.into(),
                name: name.into(),
                help: crate::expr::suggest(name, &names)
                    .map(|s| format!("did you mean `{s}`?"))
                    .unwrap_or_else(|| format!("the states are {}", names.join(", "))),
            })
    };
    let ix = find("--x", &settings.x)?;
    let iy = find("--y", &settings.y)?;
    if ix == iy {
        return Err(PlotError::Invalid(format!(
            "--x and --y are both `{}`; choose two different state variables",
            names[ix]
        )));
    }
    let domain = design.model.domain.clone();
    let periodic = design.model.periodic.clone();
    let bounds = |i: usize| domain[i].ok_or_else(|| PlotError::NoDomain(names[i].clone()));
    let (bx, by) = (bounds(ix)?, bounds(iy)?);
    for (lo, hi) in [bx, by] {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(PlotError::Invalid(format!(
                "the domain box [{lo}, {hi}] of an axis is empty"
            )));
        }
    }
    // The plane: every other variable at its --at value or the box middle.
    let mut base = vec![f64::NAN; names.len()];
    for (name, v) in &settings.at {
        let k = find("--at", name)?;
        if k == ix || k == iy {
            return Err(PlotError::Invalid(format!(
                "--at: `{name}` is an axis of the plot; fix only the other states"
            )));
        }
        check_finite("--at", name, *v)?;
        base[k] = *v;
    }
    for (k, b) in base.iter_mut().enumerate() {
        if b.is_nan() && k != ix && k != iy {
            let (lo, hi) = bounds(k)?;
            *b = 0.5 * (lo + hi);
        }
    }
    let mut starts = Vec::new();
    for from in &settings.from {
        let mut x0 = base.clone();
        x0[ix] = 0.5 * (bx.0 + bx.1);
        x0[iy] = 0.5 * (by.0 + by.1);
        for (name, v) in from {
            let k = find("--from", name)?;
            check_finite("--from", name, *v)?;
            x0[k] = *v;
        }
        starts.push(x0);
    }

    let sys = System::new(design);
    let mut regs = sys.registers();
    let n = settings.resolution;
    let (sx, sy) = ((bx.1 - bx.0) / n as f64, (by.1 - by.0) / n as f64);
    let state_at = |x: f64, y: f64| {
        let mut s = base.clone();
        s[ix] = x;
        s[iy] = y;
        s
    };
    // Cell centres: active leaf (None outside the constraint), root success.
    let mut active = vec![None; n * n];
    let mut success = vec![0.0f64; n * n];
    for j in 0..n {
        for i in 0..n {
            let s = state_at(bx.0 + (i as f64 + 0.5) * sx, by.0 + (j as f64 + 0.5) * sy);
            let ts = sys.tree_state(&mut regs, &s);
            if ts.in_constraint {
                active[j * n + i] = Some(ts.active);
            }
            success[j * n + i] = if ts.root == Status::Success {
                1.0
            } else {
                -1.0
            };
        }
    }
    for x0 in (0..settings.samples).filter_map(|r| {
        // Uniform in the plotted box ∩ constraint, reproducible per seed and run.
        let mut rng = SplitMix64::for_run(settings.seed, r as u64);
        (0..10_000).find_map(|_| {
            let s = state_at(
                bx.0 + rng.next_f64() * (bx.1 - bx.0),
                by.0 + rng.next_f64() * (by.1 - by.0),
            );
            sys.tree_state(&mut regs, &s).in_constraint.then_some(s)
        })
    }) {
        starts.push(x0);
    }

    // Region atoms on the grid nodes.
    let atoms = design_atoms(design);
    let gs: Vec<_> = atoms.iter().map(|a| a.g).collect();
    let program = Program::compile(&design.model.pool, &gs);
    let mut vars = parameter_values(design);
    let state_vars: Vec<usize> = design.model.states.iter().map(|v| v.index()).collect();
    let mut atom_values = vec![vec![0.0; (n + 1) * (n + 1)]; gs.len()];
    let mut pregs = vec![0.0; program.slots()];
    for j in 0..=n {
        for i in 0..=n {
            let s = state_at(bx.0 + i as f64 * sx, by.0 + j as f64 * sy);
            for (&slot, &v) in state_vars.iter().zip(&s) {
                vars[slot] = v;
            }
            program.run(&vars, &mut pregs);
            for (a, values) in atom_values.iter_mut().enumerate() {
                values[j * (n + 1) + i] = program.output(&pregs, a);
            }
        }
    }

    let px = |x: f64| LEFT + (x - bx.0) / (bx.1 - bx.0) * SIZE;
    let py = |y: f64| TOP + SIZE - (y - by.0) / (by.1 - by.0) * SIZE;
    let leaf_names = sys.leaf_names().to_vec();
    let width = LEFT + SIZE + LEGEND;
    let height = TOP + SIZE + BOTTOM;
    let mut out = String::new();
    let _ = writeln!(
        out,
        r##"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="13">
<title>{title}: phase portrait over ({xn}, {yn})</title>
<rect x="0" y="0" width="{w}" height="{h}" fill="white"/>
<defs><clipPath id="plot-area"><rect x="{LEFT}" y="{TOP}" width="{SIZE}" height="{SIZE}"/></clipPath>
<marker id="arrow-head" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="5" markerHeight="5" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="#252525"/></marker></defs>"##,
        w = num(width),
        h = num(height),
        title = esc(&design.model.name),
        xn = esc(&names[ix]),
        yn = esc(&names[iy]),
    );

    // (1) Regions: per leaf, one rectangle per row run of its cells.
    let (cw, ch) = (SIZE / n as f64, SIZE / n as f64);
    let mut shown = Vec::new();
    let mut groups: Vec<Option<usize>> = (0..leaf_names.len()).map(Some).collect();
    groups.push(None);
    for who in groups {
        let mut rects = String::new();
        for j in 0..n {
            let mut i = 0;
            while i < n {
                if active[j * n + i] != who {
                    i += 1;
                    continue;
                }
                let start = i;
                while i < n && active[j * n + i] == who {
                    i += 1;
                }
                let _ = writeln!(
                    rects,
                    r#"<rect x="{}" y="{}" width="{}" height="{}"/>"#,
                    num(LEFT + start as f64 * cw),
                    num(TOP + SIZE - (j + 1) as f64 * ch),
                    num((i - start) as f64 * cw),
                    num(ch)
                );
            }
        }
        if rects.is_empty() {
            continue;
        }
        match who {
            Some(k) => {
                shown.push(k);
                let _ = write!(
                    out,
                    "<g class=\"region\" data-leaf=\"{}\" fill=\"{}\" shape-rendering=\"crispEdges\">\n{rects}</g>\n",
                    esc(&leaf_names[k]),
                    PALETTE[k % PALETTE.len()]
                );
            }
            None => {
                let _ = write!(
                    out,
                    "<g class=\"outside\" fill=\"#d9d9d9\" shape-rendering=\"crispEdges\">\n{rects}</g>\n"
                );
            }
        }
    }

    // (2) Switching surfaces and (4) S_0, clipped to the plot area.
    let _ = writeln!(out, r#"<g clip-path="url(#plot-area)" fill="none">"#);
    let node_px = |(i, j): (f64, f64)| (px(bx.0 + i * sx), py(by.0 + j * sy));
    let term_text = |k: usize| design.model.pool.display(atoms[k].term);
    for (a, values) in atom_values.iter().enumerate() {
        let lines = contour::zero_contours(values, n + 1, n + 1);
        if lines.is_empty() {
            continue;
        }
        let _ = writeln!(
            out,
            "<g class=\"surface\" data-atom=\"{}\" stroke=\"{SURFACE_COLOUR}\" stroke-width=\"1.2\" stroke-dasharray=\"5 3\">",
            esc(&term_text(a))
        );
        for line in lines {
            let pts: Vec<_> = line.into_iter().map(node_px).collect();
            let _ = writeln!(out, r#"<polyline points="{}"/>"#, svg::points(&pts));
        }
        let _ = writeln!(out, "</g>");
    }
    let s0 = contour::zero_contours(&success, n, n);
    if !s0.is_empty() {
        let _ = writeln!(
            out,
            "<g class=\"success\" stroke=\"{SUCCESS_COLOUR}\" stroke-width=\"2.2\">"
        );
        for line in s0 {
            let pts: Vec<_> = line
                .into_iter()
                .map(|(i, j)| node_px((i + 0.5, j + 0.5)))
                .collect();
            let _ = writeln!(out, r#"<polyline points="{}"/>"#, svg::points(&pts));
        }
        let _ = writeln!(out, "</g>");
    }
    let _ = writeln!(out, "</g>");

    // (3) The closed-loop field of the active leaf, as unit arrows.
    if settings.arrows > 0 {
        let fields = FieldEvaluator::new(design);
        let m = settings.arrows;
        let len = 0.7 * SIZE / m as f64;
        let _ = writeln!(
            out,
            r##"<g class="field" stroke="#252525" stroke-width="1" marker-end="url(#arrow-head)">"##
        );
        for j in 0..m {
            for i in 0..m {
                let x = bx.0 + (i as f64 + 0.5) * (bx.1 - bx.0) / m as f64;
                let y = by.0 + (j as f64 + 0.5) * (by.1 - by.0) / m as f64;
                let s = state_at(x, y);
                let ts = sys.tree_state(&mut regs, &s);
                if !ts.in_constraint {
                    continue;
                }
                let (_, flow) = fields.evaluate(ts.active, &s);
                // Direction in pixels (the axes scale differently).
                let dx = flow[ix] / (bx.1 - bx.0) * SIZE;
                let dy = -flow[iy] / (by.1 - by.0) * SIZE;
                let norm = (dx * dx + dy * dy).sqrt();
                if !(norm.is_finite() && norm > 1e-12) {
                    continue;
                }
                let (cx, cy) = (px(x), py(y));
                let (hx, hy) = (0.5 * len * dx / norm, 0.5 * len * dy / norm);
                let _ = writeln!(
                    out,
                    r#"<line x1="{}" y1="{}" x2="{}" y2="{}"/>"#,
                    num(cx - hx),
                    num(cy - hy),
                    num(cx + hx),
                    num(cy + hy)
                );
            }
        }
        let _ = writeln!(out, "</g>");
    }

    // (5) Trajectories, split where a periodic axis wraps.
    if !starts.is_empty() {
        let sim = Settings {
            horizon: settings.horizon,
            max_step: Some(settings.horizon / 1000.0),
            record_trajectory: true,
            ..Settings::default()
        };
        let _ = writeln!(out, r#"<g clip-path="url(#plot-area)" fill="none">"#);
        for (r, x0) in starts.iter().enumerate() {
            let run = simulate(&sys, x0, &sim);
            if run.left_domain && run.trajectory.len() <= 1 {
                let at: Vec<String> = names
                    .iter()
                    .zip(x0)
                    .map(|(n, v)| format!("{n}={v}"))
                    .collect();
                notes.push(format!(
                    "the trajectory from {} starts outside the domain box ∩ constraint and ends at once",
                    at.join(",")
                ));
            }
            let mut pts: Vec<(f64, f64, f64)> = vec![(0.0, x0[ix], x0[iy])];
            pts.extend(
                run.trajectory
                    .iter()
                    .filter(|s| s.t > 0.0)
                    .map(|s| (s.t, s.state[ix], s.state[iy])),
            );
            let jumps = |a: &(f64, f64, f64), b: &(f64, f64, f64)| {
                (periodic[ix] && (a.1 - b.1).abs() > 0.5 * (bx.1 - bx.0))
                    || (periodic[iy] && (a.2 - b.2).abs() > 0.5 * (by.1 - by.0))
            };
            let pieces = split(&pts, jumps);
            let _ = writeln!(
                out,
                "<g class=\"trajectory\" data-run=\"{r}\" stroke=\"{TRAJECTORY_COLOUR}\" stroke-width=\"1.6\">"
            );
            for piece in &pieces {
                if piece.len() >= 2 {
                    let p: Vec<_> = piece.iter().map(|q| (px(q.1), py(q.2))).collect();
                    let _ = writeln!(out, r#"<polyline points="{}"/>"#, svg::points(&p));
                }
            }
            let _ = writeln!(
                out,
                r#"<circle cx="{}" cy="{}" r="3.5" fill="{TRAJECTORY_COLOUR}" stroke="none"/>"#,
                num(px(x0[ix])),
                num(py(x0[iy]))
            );
            let _ = writeln!(out, "</g>");
            for span in &run.sliding {
                let on = |q: &&(f64, f64, f64)| q.0 >= span.t_start && q.0 <= span.t_end;
                let slide: Vec<(f64, f64, f64)> = pts.iter().filter(on).copied().collect();
                let _ = writeln!(
                    out,
                    "<g class=\"sliding\" data-run=\"{r}\" stroke=\"{SLIDING_COLOUR}\" stroke-width=\"3\">"
                );
                for piece in split(&slide, jumps) {
                    if piece.len() >= 2 {
                        let p: Vec<_> = piece.iter().map(|q| (px(q.1), py(q.2))).collect();
                        let _ = writeln!(out, r#"<polyline points="{}"/>"#, svg::points(&p));
                    }
                }
                let _ = writeln!(out, "</g>");
            }
        }
        let _ = writeln!(out, "</g>");
    }

    // Axes, ticks and names.
    let _ = writeln!(
        out,
        r#"<g class="axes" stroke="black" fill="none"><rect x="{LEFT}" y="{TOP}" width="{SIZE}" height="{SIZE}"/></g>"#
    );
    let _ = writeln!(out, r#"<g class="ticks" fill="black">"#);
    let xt = svg::ticks(bx.0, bx.1, 6);
    let xstep = xt.windows(2).next().map_or(1.0, |w| w[1] - w[0]);
    for &t in &xt {
        let x = px(t);
        let _ = writeln!(
            out,
            r#"<line x1="{0}" y1="{1}" x2="{0}" y2="{2}" stroke="black"/><text x="{0}" y="{3}" text-anchor="middle">{4}</text>"#,
            num(x),
            num(TOP + SIZE),
            num(TOP + SIZE + 5.0),
            num(TOP + SIZE + 20.0),
            esc(&svg::tick_label(t, xstep))
        );
    }
    let yt = svg::ticks(by.0, by.1, 6);
    let ystep = yt.windows(2).next().map_or(1.0, |w| w[1] - w[0]);
    for &t in &yt {
        let y = py(t);
        let _ = writeln!(
            out,
            r#"<line x1="{0}" y1="{1}" x2="{2}" y2="{1}" stroke="black"/><text x="{3}" y="{4}" text-anchor="end">{5}</text>"#,
            num(LEFT - 5.0),
            num(y),
            num(LEFT),
            num(LEFT - 8.0),
            num(y + 4.0),
            esc(&svg::tick_label(t, ystep))
        );
    }
    let _ = writeln!(out, "</g>");
    let _ = writeln!(
        out,
        r#"<text class="axis-label" x="{}" y="{}" text-anchor="middle" font-size="15">{}</text>"#,
        num(LEFT + SIZE / 2.0),
        num(TOP + SIZE + 45.0),
        esc(&names[ix])
    );
    let _ = writeln!(
        out,
        r#"<text class="axis-label" x="{0}" y="{1}" text-anchor="middle" font-size="15" transform="rotate(-90 {0} {1})">{2}</text>"#,
        num(22.0),
        num(TOP + SIZE / 2.0),
        esc(&names[iy])
    );

    // Legend.
    let lx = LEFT + SIZE + 20.0;
    let mut ly = TOP + 10.0;
    let _ = writeln!(out, r#"<g class="legend">"#);
    let _ = writeln!(
        out,
        r#"<text x="{}" y="{}" font-weight="bold">active leaf</text>"#,
        num(lx),
        num(ly + 4.0)
    );
    ly += 22.0;
    for &k in &shown {
        let _ = writeln!(
            out,
            r#"<rect x="{x}" y="{y}" width="14" height="14" fill="{fill}" stroke="black" stroke-width="0.5"/><text class="legend-leaf" data-leaf="{name}" x="{tx}" y="{ty}">{name}</text>"#,
            x = num(lx),
            y = num(ly - 11.0),
            fill = PALETTE[k % PALETTE.len()],
            name = esc(&leaf_names[k]),
            tx = num(lx + 22.0),
            ty = num(ly + 1.0),
        );
        ly += 22.0;
    }
    ly += 8.0;
    let keys = [
        ("switching surface", SURFACE_COLOUR, "1.2", "5 3"),
        ("S\u{2080} (root success)", SUCCESS_COLOUR, "2.2", "none"),
        ("trajectory", TRAJECTORY_COLOUR, "1.6", "none"),
        ("sliding", SLIDING_COLOUR, "3", "none"),
    ];
    for (label, colour, width, dash) in keys {
        let _ = writeln!(
            out,
            r#"<line x1="{x1}" y1="{y}" x2="{x2}" y2="{y}" stroke="{colour}" stroke-width="{width}" stroke-dasharray="{dash}"/><text x="{tx}" y="{ty}">{label}</text>"#,
            x1 = num(lx),
            x2 = num(lx + 14.0),
            y = num(ly - 4.0),
            tx = num(lx + 22.0),
            ty = num(ly + 1.0),
            label = esc(label),
        );
        ly += 22.0;
    }
    let _ = writeln!(out, "</g>\n</svg>");
    Ok((out, notes))
}

fn check_finite(flag: &str, name: &str, v: f64) -> Result<(), PlotError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(PlotError::Invalid(format!(
            "{flag}: the value of `{name}` is not a finite number"
        )))
    }
}

/// Splits a sequence where `jump(previous, next)` holds.
fn split<T: Copy>(pts: &[T], jump: impl Fn(&T, &T) -> bool) -> Vec<Vec<T>> {
    let mut pieces: Vec<Vec<T>> = Vec::new();
    for (k, p) in pts.iter().enumerate() {
        if k == 0 || jump(&pts[k - 1], p) {
            pieces.push(Vec::new());
        }
        pieces.last_mut().expect("a piece was started").push(*p);
    }
    pieces
}
