//! The one-state picture: the state over time, the operating regions as
//! horizontal bands (filled by active leaf), the region boundaries, the
//! controller discontinuities and the boundary of S_0 as horizontal lines,
//! and trajectories coloured by active leaf. Same classes as the portrait.

use super::layers::{self, Drawn, Frame, TermValues};
use super::svg::{esc, num};
use super::{PlotSettings, Slice, BOTTOM, LEFT, LEGEND, SIZE, TOP};
use crate::design::Design;
use crate::dynamics::design_atoms;
use crate::expr::ExprId;
use crate::sim::{Sample, System};
use crate::tree::Status;
use std::fmt::Write;

/// Cells along the state: active leaf (None outside the constraint), and
/// whether the root succeeds there.
struct Bands {
    n: usize,
    lo: f64,
    step: f64,
    active: Vec<Option<usize>>,
    success: Vec<bool>,
}

impl Bands {
    fn sample(sys: &System, slice: &Slice, n: usize) -> Bands {
        let mut regs = sys.registers();
        let (lo, hi) = slice.x_box;
        let step = (hi - lo) / n as f64;
        let mut bands = Bands {
            n,
            lo,
            step,
            active: vec![None; n],
            success: vec![false; n],
        };
        for i in 0..n {
            let ts = sys.tree_state(
                &mut regs,
                &slice.state_at(lo + (i as f64 + 0.5) * step, 0.0),
            );
            bands.active[i] = ts.in_constraint.then_some(ts.active);
            bands.success[i] = ts.root == Status::Success;
        }
        bands
    }

    fn node(&self, i: usize) -> f64 {
        self.lo + i as f64 * self.step
    }
}

pub(super) fn draw(
    design: &Design,
    sys: &System,
    slice: &Slice,
    settings: &PlotSettings,
    notes: &mut Vec<String>,
) -> String {
    let bands = Bands::sample(sys, slice, settings.resolution);
    let frame = Frame {
        x: (0.0, settings.horizon),
        y: slice.x_box,
    };
    let name = &slice.names[slice.x];
    let title = layers::title(design, slice, &format!("{name} over time"));
    let mut out = String::new();
    let mut drawn = Drawn::default();
    layers::header(
        &mut out,
        (LEFT + SIZE + LEGEND, TOP + SIZE + BOTTOM),
        &title,
    );
    band_layer(&mut out, &frame, &bands, sys.leaf_names(), &mut drawn);
    let _ = writeln!(out, r#"<g clip-path="url(#plot-area)" fill="none">"#);
    boundaries(&mut out, design, slice, &frame, &bands, &mut drawn);
    success_levels(&mut out, &frame, &bands, &mut drawn);
    let _ = writeln!(out, "</g>");
    let runs = layers::simulate_starts(sys, slice, settings.horizon, notes);
    let project = |s: &Sample| (frame.px(s.t), frame.py(s.state[slice.x]));
    let jumps = |a: &Sample, b: &Sample| {
        slice.periodic[slice.x]
            && (a.state[slice.x] - b.state[slice.x]).abs() > 0.5 * (slice.x_box.1 - slice.x_box.0)
    };
    layers::trajectories(
        &mut out,
        &runs,
        sys.leaf_names(),
        &project,
        &jumps,
        &mut drawn,
    );
    layers::axes(&mut out, &frame, ("time", name));
    layers::legend(&mut out, &drawn, sys.leaf_names());
    out.push_str("</svg>\n");
    out
}

/// One full-width band per run of cells with one active leaf.
fn band_layer(
    out: &mut String,
    frame: &Frame,
    bands: &Bands,
    leaf_names: &[String],
    drawn: &mut Drawn,
) {
    let mut groups: Vec<Option<usize>> = (0..leaf_names.len()).map(Some).collect();
    groups.push(None);
    for who in groups {
        let mut rects = String::new();
        let mut i = 0;
        while i < bands.n {
            if bands.active[i] != who {
                i += 1;
                continue;
            }
            let start = i;
            while i < bands.n && bands.active[i] == who {
                i += 1;
            }
            let (top, bottom) = (frame.py(bands.node(i)), frame.py(bands.node(start)));
            let _ = writeln!(
                rects,
                r#"<rect x="{LEFT}" y="{}" width="{SIZE}" height="{}"/>"#,
                num(top),
                num(bottom - top)
            );
        }
        if rects.is_empty() {
            continue;
        }
        let (class, leaf, colour) = match who {
            Some(k) => {
                drawn.leaf(k);
                (
                    "region",
                    format!(" data-leaf=\"{}\"", esc(&leaf_names[k])),
                    layers::fill(k),
                )
            }
            None => {
                drawn.layer("outside");
                ("outside", String::new(), layers::OUTSIDE_COLOUR)
            }
        };
        let _ = write!(
            out,
            "<g class=\"{class}\"{leaf} fill=\"{colour}\" shape-rendering=\"crispEdges\">\n{rects}</g>\n"
        );
    }
}

/// Where `values` (at the n+1 nodes) changes sign, by linear interpolation,
/// among the nodes `keep` allows.
fn zero_levels(values: &[f64], bands: &Bands, keep: &dyn Fn(usize) -> bool) -> Vec<f64> {
    let mut levels = Vec::new();
    for i in 0..bands.n {
        let (a, b) = (values[i], values[i + 1]);
        if !(a.is_finite() && b.is_finite() && keep(i)) {
            continue;
        }
        if a == 0.0 {
            levels.push(bands.node(i));
        } else if a * b < 0.0 {
            levels.push(bands.node(i) + a / (a - b) * bands.step);
        }
    }
    levels
}

/// A group of full-width horizontal lines at `levels` (none: nothing drawn).
fn level_group(out: &mut String, frame: &Frame, levels: &[f64], attrs: &str) -> bool {
    if levels.is_empty() {
        return false;
    }
    let _ = writeln!(out, "<g {attrs}>");
    for &v in levels {
        let y = num(frame.py(v));
        let _ = writeln!(
            out,
            r#"<polyline points="{},{y} {},{y}"/>"#,
            num(LEFT),
            num(LEFT + SIZE)
        );
    }
    let _ = writeln!(out, "</g>");
    true
}

/// `terms` at the n+1 nodes.
fn node_values(design: &Design, slice: &Slice, bands: &Bands, terms: &[ExprId]) -> Vec<Vec<f64>> {
    let mut eval = TermValues::new(design, terms);
    let mut values = vec![vec![0.0; bands.n + 1]; terms.len()];
    for i in 0..=bands.n {
        eval.eval_into(&slice.state_at(bands.node(i), 0.0), &mut values, i);
    }
    values
}

/// Region boundaries (atoms) and, within each leaf's band, its controller
/// discontinuities.
fn boundaries(
    out: &mut String,
    design: &Design,
    slice: &Slice,
    frame: &Frame,
    bands: &Bands,
    drawn: &mut Drawn,
) {
    let atoms = design_atoms(design);
    let gs: Vec<ExprId> = atoms.iter().map(|a| a.g).collect();
    for (atom, v) in atoms.iter().zip(node_values(design, slice, bands, &gs)) {
        let levels = zero_levels(&v, bands, &|_| true);
        if level_group(
            out,
            frame,
            &levels,
            &layers::surface_attrs(design, atom.term),
        ) {
            drawn.layer("surface");
        }
    }
    let shown = |k: usize| bands.active.contains(&Some(k));
    for (k, sw) in layers::controller_switches(design, &gs, &shown) {
        let in_band = |i: usize| bands.active[i] == Some(k);
        for (g, v) in sw.iter().zip(node_values(design, slice, bands, &sw)) {
            let levels = zero_levels(&v, bands, &in_band);
            if level_group(
                out,
                frame,
                &levels,
                &layers::discontinuity_attrs(design, k, *g),
            ) {
                drawn.layer("discontinuity");
            }
        }
    }
}

/// The boundary of S_0: between cells where root success changes.
fn success_levels(out: &mut String, frame: &Frame, bands: &Bands, drawn: &mut Drawn) {
    let levels: Vec<f64> = (1..bands.n)
        .filter(|&i| bands.success[i] != bands.success[i - 1])
        .map(|i| bands.node(i))
        .collect();
    let attrs = format!(
        "class=\"success\" stroke=\"{}\" stroke-width=\"2.2\"",
        layers::SUCCESS_COLOUR
    );
    if level_group(out, frame, &levels, &attrs) {
        drawn.layer("success");
    }
}
