//! Drawing shared by the phase portrait and the one-state timeline: the
//! frame and its axes, the title, term values on a grid, trajectories
//! coloured by active leaf, and the legend of what was drawn.

use super::svg::{self, esc, num};
use super::{Slice, LEFT, SIZE, TOP};
use crate::design::Design;
use crate::eval::parameter_values;
use crate::expr::{ExprId, Program};
use crate::sim::record::{Run, Sample};
use crate::sim::{simulate, Settings, System};
use std::fmt::Write;

/// Fill colours of the regions, in leaf order (cycled).
pub const PALETTE: [&str; 10] = [
    "#9ecae1", "#fdae6b", "#a1d99b", "#bcbddc", "#fc9272", "#fdd0a2", "#c7e9c0", "#dadaeb",
    "#f7b6d2", "#c49c94",
];
/// Trajectory colours: a dark shade of each region's hue, so a stretch of a
/// trajectory reads as "this leaf was active here".
pub const LINE_PALETTE: [&str; 10] = [
    "#08519c", "#a63603", "#006d2c", "#54278f", "#a50f15", "#8c510a", "#00441b", "#3f007d",
    "#ae017e", "#5d4037",
];
pub const SURFACE_COLOUR: &str = "#636363";
pub const DISCONTINUITY_COLOUR: &str = "#e7298a";
pub const SUCCESS_COLOUR: &str = "#000000";
pub const SLIDING_COLOUR: &str = "#d7301f";
pub const OUTSIDE_COLOUR: &str = "#d9d9d9";

pub fn fill(leaf: usize) -> &'static str {
    PALETTE[leaf % PALETTE.len()]
}

pub fn line(leaf: usize) -> &'static str {
    LINE_PALETTE[leaf % LINE_PALETTE.len()]
}

/// The plot area's coordinates: data boxes to pixels.
pub struct Frame {
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Frame {
    pub fn px(&self, x: f64) -> f64 {
        LEFT + (x - self.x.0) / (self.x.1 - self.x.0) * SIZE
    }
    pub fn py(&self, y: f64) -> f64 {
        TOP + SIZE - (y - self.y.0) / (self.y.1 - self.y.0) * SIZE
    }
}

/// The document head: size, `<title>`, background, clip path, arrow head,
/// and the visible title (`class="title"`) with the held state values.
pub fn header(out: &mut String, size: (f64, f64), title: &str) {
    let (w, h) = (num(size.0), num(size.1));
    let _ = writeln!(
        out,
        r##"<?xml version="1.0" encoding="UTF-8"?>
<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="13">
<title>{t}</title>
<rect x="0" y="0" width="{w}" height="{h}" fill="white"/>
<defs><clipPath id="plot-area"><rect x="{LEFT}" y="{TOP}" width="{SIZE}" height="{SIZE}"/></clipPath>
<marker id="arrow-head" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="5" markerHeight="5" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="#252525"/></marker></defs>
<text class="title" x="{LEFT}" y="{ty}" font-size="15" font-weight="bold">{t}</text>"##,
        t = esc(title),
        ty = num(TOP - 14.0),
    );
}

/// "pendulum: theta × omega at v = 1": the design, the axes, the slice.
pub fn title(design: &Design, slice: &Slice, axes: &str) -> String {
    let held = slice.held_values();
    match held.is_empty() {
        true => format!("{}: {axes}", design.model.name),
        false => format!("{}: {axes} {held}", design.model.name),
    }
}

/// The frame, ticks and axis names.
pub fn axes(out: &mut String, frame: &Frame, names: (&str, &str)) {
    let _ = writeln!(
        out,
        r#"<g class="axes" stroke="black" fill="none"><rect x="{LEFT}" y="{TOP}" width="{SIZE}" height="{SIZE}"/></g>"#
    );
    let _ = writeln!(out, r#"<g class="ticks" fill="black">"#);
    let xt = svg::ticks(frame.x.0, frame.x.1, 6);
    let xstep = xt.windows(2).next().map_or(1.0, |w| w[1] - w[0]);
    for &t in &xt {
        let _ = writeln!(
            out,
            r#"<line x1="{0}" y1="{1}" x2="{0}" y2="{2}" stroke="black"/><text x="{0}" y="{3}" text-anchor="middle">{4}</text>"#,
            num(frame.px(t)),
            num(TOP + SIZE),
            num(TOP + SIZE + 5.0),
            num(TOP + SIZE + 20.0),
            esc(&svg::tick_label(t, xstep))
        );
    }
    let yt = svg::ticks(frame.y.0, frame.y.1, 6);
    let ystep = yt.windows(2).next().map_or(1.0, |w| w[1] - w[0]);
    for &t in &yt {
        let y = frame.py(t);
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
        esc(names.0)
    );
    let _ = writeln!(
        out,
        r#"<text class="axis-label" x="{0}" y="{1}" text-anchor="middle" font-size="15" transform="rotate(-90 {0} {1})">{2}</text>"#,
        num(22.0),
        num(TOP + SIZE / 2.0),
        esc(names.1)
    );
}

/// Numeric terms evaluated at states, through one compiled program.
pub struct TermValues {
    program: Program,
    vars: Vec<f64>,
    state_slots: Vec<usize>,
    regs: Vec<f64>,
}

impl TermValues {
    pub fn new(design: &Design, terms: &[ExprId]) -> TermValues {
        let program = Program::compile(&design.model.pool, terms);
        let regs = vec![0.0; program.slots()];
        TermValues {
            program,
            vars: parameter_values(design),
            state_slots: design.model.states.iter().map(|v| v.index()).collect(),
            regs,
        }
    }

    /// The terms' values at `state`, into `out[t][at]`.
    pub fn eval_into(&mut self, state: &[f64], out: &mut [Vec<f64>], at: usize) {
        for (&slot, &v) in self.state_slots.iter().zip(state) {
            self.vars[slot] = v;
        }
        self.program.run(&self.vars, &mut self.regs);
        for (t, values) in out.iter_mut().enumerate() {
            values[at] = self.program.output(&self.regs, t);
        }
    }
}

/// What the picture shows, for the legend: leaves (regions or trajectory
/// stretches) and the classes of the layers drawn, each once, in order.
#[derive(Default)]
pub struct Drawn {
    pub leaves: Vec<usize>,
    pub layers: Vec<&'static str>,
}

impl Drawn {
    pub fn leaf(&mut self, k: usize) {
        if !self.leaves.contains(&k) {
            self.leaves.push(k);
        }
    }
    pub fn layer(&mut self, class: &'static str) {
        if !self.layers.contains(&class) {
            self.layers.push(class);
        }
    }
}

/// The simulated runs from every start, with trajectories recorded, and a
/// note for each start that ends at once.
pub fn simulate_starts(
    sys: &System,
    slice: &Slice,
    horizon: f64,
    notes: &mut Vec<String>,
) -> Vec<Run> {
    let sim = Settings {
        horizon,
        max_step: Some(horizon / 1000.0),
        record_trajectory: true,
        ..Settings::default()
    };
    let mut regs = sys.registers();
    let mut runs = Vec::new();
    for x0 in &slice.starts {
        let mut run = simulate(sys, x0, &sim);
        if run.left_domain && run.trajectory.len() <= 1 {
            let at: Vec<String> = slice
                .names
                .iter()
                .zip(x0)
                .map(|(n, v)| format!("{n}={v}"))
                .collect();
            notes.push(format!(
                "the trajectory from {} starts outside the domain box ∩ constraint and ends at once",
                at.join(",")
            ));
        }
        let leaf = sys.tree_state(&mut regs, x0).active;
        let start = Sample {
            t: 0.0,
            state: x0.clone(),
            leaf,
        };
        run.trajectory.retain(|s| s.t > 0.0);
        run.trajectory.insert(0, start);
        runs.push(run);
    }
    runs
}

/// A projected trajectory point: pixel position, active leaf.
#[derive(Clone, Copy)]
pub struct Point {
    pub xy: (f64, f64),
    pub leaf: usize,
}

/// Trajectories (one `class="trajectory"` group per run, one polyline per
/// stretch of one active leaf, coloured by it; broken where `jumps` says the
/// picture wraps) and their sliding spans.
pub fn trajectories(
    out: &mut String,
    runs: &[Run],
    leaf_names: &[String],
    project: &dyn Fn(&Sample) -> (f64, f64),
    jumps: &dyn Fn(&Sample, &Sample) -> bool,
    drawn: &mut Drawn,
) {
    if runs.is_empty() {
        return;
    }
    let _ = writeln!(out, r#"<g clip-path="url(#plot-area)" fill="none">"#);
    for (r, run) in runs.iter().enumerate() {
        let _ = writeln!(
            out,
            "<g class=\"trajectory\" data-run=\"{r}\" stroke-width=\"1.8\">"
        );
        for piece in super::split(&run.trajectory, |a, b| jumps(a, b)) {
            for stretch in leaf_stretches(&piece, project) {
                let pts: Vec<_> = stretch.iter().map(|p| p.xy).collect();
                let _ = writeln!(
                    out,
                    r#"<polyline data-leaf="{k}" stroke="{c}" points="{p}"/>"#,
                    k = esc(&leaf_names[stretch[0].leaf]),
                    c = line(stretch[0].leaf),
                    p = svg::points(&pts)
                );
                drawn.leaf(stretch[0].leaf);
            }
        }
        let (x, y) = project(&run.trajectory[0]);
        let _ = writeln!(
            out,
            r#"<circle cx="{}" cy="{}" r="3.5" fill="{}" stroke="none"/>"#,
            num(x),
            num(y),
            line(run.trajectory[0].leaf)
        );
        let _ = writeln!(out, "</g>");
        drawn.layer("trajectory");
        sliding(out, r, run, project, jumps, drawn);
    }
    let _ = writeln!(out, "</g>");
}

/// Consecutive points with one active leaf; each stretch after the first
/// begins at the previous one's last point, so the line has no gaps.
fn leaf_stretches(piece: &[&Sample], project: &dyn Fn(&Sample) -> (f64, f64)) -> Vec<Vec<Point>> {
    let mut stretches: Vec<Vec<Point>> = Vec::new();
    for s in piece {
        let p = Point {
            xy: project(s),
            leaf: s.leaf,
        };
        match stretches.last_mut() {
            Some(last) if last[0].leaf == p.leaf => last.push(p),
            Some(last) => {
                let joint = Point {
                    leaf: p.leaf,
                    ..*last.last().expect("stretches are not empty")
                };
                stretches.push(vec![joint, p]);
            }
            None => stretches.push(vec![p]),
        }
    }
    stretches.retain(|s| s.len() >= 2);
    stretches
}

fn sliding(
    out: &mut String,
    r: usize,
    run: &Run,
    project: &dyn Fn(&Sample) -> (f64, f64),
    jumps: &dyn Fn(&Sample, &Sample) -> bool,
    drawn: &mut Drawn,
) {
    for span in &run.sliding {
        let on: Vec<&Sample> = run
            .trajectory
            .iter()
            .filter(|q| q.t >= span.t_start && q.t <= span.t_end)
            .collect();
        let mut lines = String::new();
        for piece in super::split(&on, |a, b| jumps(a, b)) {
            if piece.len() >= 2 {
                let p: Vec<_> = piece.iter().map(|q| project(q)).collect();
                let _ = writeln!(lines, r#"<polyline points="{}"/>"#, svg::points(&p));
            }
        }
        if lines.is_empty() {
            continue;
        }
        let _ = write!(
            out,
            "<g class=\"sliding\" data-run=\"{r}\" stroke=\"{SLIDING_COLOUR}\" stroke-width=\"3\" stroke-opacity=\"0.8\">\n{lines}</g>\n"
        );
        drawn.layer("sliding");
    }
}

/// A layer's entry in the legend: its name and line style (SVG attribute
/// values).
struct LayerKey {
    label: &'static str,
    colour: &'static str,
    width: &'static str,
    /// `stroke-dasharray`: `none` for a solid line.
    dash: &'static str,
}

/// What each layer class is called in the legend, and its line style.
fn layer_key(class: &str) -> Option<LayerKey> {
    let (label, colour, width, dash) = match class {
        "surface" => ("region boundary (atom = 0)", SURFACE_COLOUR, "1.2", "5 3"),
        "discontinuity" => (
            "controller discontinuity",
            DISCONTINUITY_COLOUR,
            "1.4",
            "2 2",
        ),
        "success" => ("S\u{2080} (root success)", SUCCESS_COLOUR, "2.2", "none"),
        "field" => ("closed-loop field", "#252525", "1", "none"),
        "trajectory" => ("trajectory (colour: active leaf)", "#525252", "1.8", "none"),
        "sliding" => ("sliding", SLIDING_COLOUR, "3", "none"),
        "outside" => ("outside the constraint", OUTSIDE_COLOUR, "8", "none"),
        _ => return None,
    };
    Some(LayerKey {
        label,
        colour,
        width,
        dash,
    })
}

/// The legend: the leaves shown (region fill and trajectory colour), then one
/// key per layer drawn — nothing that is not in the picture.
pub fn legend(out: &mut String, drawn: &Drawn, leaf_names: &[String]) {
    let lx = LEFT + SIZE + 20.0;
    let mut ly = TOP + 10.0;
    let _ = writeln!(out, r#"<g class="legend">"#);
    if !drawn.leaves.is_empty() {
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-weight="bold">active leaf</text>"#,
            num(lx),
            num(ly + 4.0)
        );
        ly += 22.0;
    }
    for &k in &drawn.leaves {
        let _ = writeln!(
            out,
            r#"<rect x="{x}" y="{y}" width="14" height="14" fill="{fill}" stroke="{line}" stroke-width="2"/><text class="legend-leaf" data-leaf="{name}" x="{tx}" y="{ty}">{name}</text>"#,
            x = num(lx),
            y = num(ly - 11.0),
            fill = fill(k),
            line = line(k),
            name = esc(&leaf_names[k]),
            tx = num(lx + 22.0),
            ty = num(ly + 1.0),
        );
        ly += 22.0;
    }
    ly += 8.0;
    for class in &drawn.layers {
        let Some(LayerKey {
            label,
            colour,
            width,
            dash,
        }) = layer_key(class)
        else {
            continue;
        };
        let _ = writeln!(
            out,
            r#"<g class="legend-key" data-key="{class}"><line x1="{x1}" y1="{y}" x2="{x2}" y2="{y}" stroke="{colour}" stroke-width="{width}" stroke-dasharray="{dash}"/><text x="{tx}" y="{ty}">{label}</text></g>"#,
            x1 = num(lx),
            x2 = num(lx + 14.0),
            y = num(ly - 4.0),
            tx = num(lx + 22.0),
            ty = num(ly + 1.0),
            label = esc(label),
        );
        ly += 22.0;
    }
    let _ = writeln!(out, "</g>");
}

/// The group attributes of one region boundary (`atom = 0`).
pub fn surface_attrs(design: &Design, term: ExprId) -> String {
    format!(
        "class=\"surface\" data-atom=\"{}\" stroke=\"{SURFACE_COLOUR}\" stroke-width=\"1.2\" stroke-dasharray=\"5 3\"",
        esc(&design.model.show(term))
    )
}

/// The group attributes of one controller discontinuity of `leaf`.
pub fn discontinuity_attrs(design: &Design, leaf: usize, g: ExprId) -> String {
    format!(
        "class=\"discontinuity\" data-leaf=\"{}\" data-term=\"{} = 0\" stroke=\"{DISCONTINUITY_COLOUR}\" stroke-width=\"1.4\" stroke-dasharray=\"2 2\"",
        esc(&design.model.leaves[leaf].name),
        esc(&design.model.show(g))
    )
}

/// Per leaf that `shown` accepts, the switching surfaces g = 0 of its
/// closed-loop field that are not already region boundaries (`atom_gs`).
pub fn controller_switches(
    design: &Design,
    atom_gs: &[ExprId],
    shown: &dyn Fn(usize) -> bool,
) -> Vec<(usize, Vec<ExprId>)> {
    (0..design.model.leaves.len())
        .filter(|&k| shown(k))
        .map(|k| {
            let (_, switches) = crate::dynamics::field_switches(design, k);
            let gs = switches
                .iter()
                .map(|s| s.g)
                .filter(|g| !atom_gs.contains(g))
                .collect();
            (k, gs)
        })
        .collect()
}
