//! The two-state phase portrait: regions, surfaces, discontinuities, S_0,
//! the field, trajectories, axes and legend (see the module docs of
//! [`super`] for the layers and their classes).

use super::layers::{self, Drawn, Frame, TermValues};
use super::svg::{self, esc, num};
use super::{contour, PlotSettings, Slice, BOTTOM, LEFT, LEGEND, SIZE, TOP};
use crate::design::Design;
use crate::dynamics::design_atoms;
use crate::eval::FieldEvaluator;
use crate::expr::ExprId;
use crate::sim::{Sample, System};
use crate::tree::Status;
use std::fmt::Write;

/// The slice sampled at cell centres: the active leaf (None outside the
/// constraint) and ±1 for root success.
struct Cells {
    n: usize,
    active: Vec<Option<usize>>,
    success: Vec<f64>,
}

impl Cells {
    fn sample(sys: &System, slice: &Slice, n: usize) -> Cells {
        let mut regs = sys.registers();
        let (bx, by) = (slice.x_box, slice.y_box);
        let (sx, sy) = ((bx.1 - bx.0) / n as f64, (by.1 - by.0) / n as f64);
        let mut cells = Cells {
            n,
            active: vec![None; n * n],
            success: vec![-1.0; n * n],
        };
        for j in 0..n {
            for i in 0..n {
                let s = slice.state_at(bx.0 + (i as f64 + 0.5) * sx, by.0 + (j as f64 + 0.5) * sy);
                let ts = sys.tree_state(&mut regs, &s);
                if ts.in_constraint {
                    cells.active[j * n + i] = Some(ts.active);
                }
                if ts.root == Status::Success {
                    cells.success[j * n + i] = 1.0;
                }
            }
        }
        cells
    }

    /// Whether grid node (i, j) touches a cell where leaf `k` is active.
    fn node_touches(&self, i: usize, j: usize, k: usize) -> bool {
        let n = self.n;
        let (i0, j0) = (i.saturating_sub(1), j.saturating_sub(1));
        (j0..=j.min(n - 1))
            .any(|cj| (i0..=i.min(n - 1)).any(|ci| self.active[cj * n + ci] == Some(k)))
    }
}

pub(super) fn draw(
    design: &Design,
    sys: &System,
    slice: &Slice,
    settings: &PlotSettings,
    notes: &mut Vec<String>,
) -> String {
    let iy = slice.y.expect("a portrait has two axes");
    let cells = Cells::sample(sys, slice, settings.resolution);
    let frame = Frame {
        x: slice.x_box,
        y: slice.y_box,
    };
    let (xn, yn) = (&slice.names[slice.x], &slice.names[iy]);
    let title = layers::title(design, slice, &format!("{xn} × {yn}"));
    let mut out = String::new();
    let mut drawn = Drawn::default();
    layers::header(
        &mut out,
        (LEFT + SIZE + LEGEND, TOP + SIZE + BOTTOM),
        &title,
    );
    regions(&mut out, &cells, sys.leaf_names(), &mut drawn);
    let _ = writeln!(out, r#"<g clip-path="url(#plot-area)" fill="none">"#);
    surfaces(&mut out, design, slice, &cells, &mut drawn);
    discontinuities(&mut out, design, slice, &cells, &mut drawn);
    success_outline(&mut out, &cells, &mut drawn);
    let _ = writeln!(out, "</g>");
    if settings.arrows > 0 {
        field(&mut out, design, sys, slice, settings.arrows, &mut drawn);
    }
    let runs = layers::simulate_starts(sys, slice, settings.horizon, notes);
    let project = |s: &Sample| (frame.px(s.state[slice.x]), frame.py(s.state[iy]));
    let jumps = |a: &Sample, b: &Sample| {
        wraps(slice, slice.x, slice.x_box, a, b) || wraps(slice, iy, slice.y_box, a, b)
    };
    layers::trajectories(
        &mut out,
        &runs,
        sys.leaf_names(),
        &project,
        &jumps,
        &mut drawn,
    );
    layers::axes(&mut out, &frame, (xn, yn));
    layers::legend(&mut out, &drawn, sys.leaf_names());
    out.push_str("</svg>\n");
    out
}

/// A periodic axis wrapped between two samples (a jump of over half the box).
fn wraps(slice: &Slice, k: usize, b: (f64, f64), p: &Sample, q: &Sample) -> bool {
    slice.periodic[k] && (p.state[k] - q.state[k]).abs() > 0.5 * (b.1 - b.0)
}

/// Per leaf (and for "outside"), one rectangle per row run of its cells.
fn regions(out: &mut String, cells: &Cells, leaf_names: &[String], drawn: &mut Drawn) {
    let n = cells.n;
    let c = SIZE / n as f64;
    let mut groups: Vec<Option<usize>> = (0..leaf_names.len()).map(Some).collect();
    groups.push(None);
    for who in groups {
        let mut rects = String::new();
        for j in 0..n {
            let row = &cells.active[j * n..(j + 1) * n];
            for (start, end) in runs_of(row, &who) {
                let _ = writeln!(
                    rects,
                    r#"<rect x="{}" y="{}" width="{}" height="{}"/>"#,
                    num(LEFT + start as f64 * c),
                    num(TOP + SIZE - (j + 1) as f64 * c),
                    num((end - start) as f64 * c),
                    num(c)
                );
            }
        }
        if rects.is_empty() {
            continue;
        }
        match who {
            Some(k) => {
                drawn.leaf(k);
                let _ = write!(
                    out,
                    "<g class=\"region\" data-leaf=\"{}\" fill=\"{}\" shape-rendering=\"crispEdges\">\n{rects}</g>\n",
                    esc(&leaf_names[k]),
                    layers::fill(k)
                );
            }
            None => {
                drawn.layer("outside");
                let _ = write!(
                    out,
                    "<g class=\"outside\" fill=\"{}\" shape-rendering=\"crispEdges\">\n{rects}</g>\n",
                    layers::OUTSIDE_COLOUR
                );
            }
        }
    }
}

/// The maximal runs [start, end) of `row` equal to `who`.
fn runs_of<T: PartialEq>(row: &[T], who: &T) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < row.len() {
        if row[i] != *who {
            i += 1;
            continue;
        }
        let start = i;
        while i < row.len() && row[i] == *who {
            i += 1;
        }
        out.push((start, i));
    }
    out
}

/// `terms` on the (n+1)² grid nodes of the slice.
fn node_values(design: &Design, slice: &Slice, n: usize, terms: &[ExprId]) -> Vec<Vec<f64>> {
    let mut eval = TermValues::new(design, terms);
    let (bx, by) = (slice.x_box, slice.y_box);
    let (sx, sy) = ((bx.1 - bx.0) / n as f64, (by.1 - by.0) / n as f64);
    let mut values = vec![vec![0.0; (n + 1) * (n + 1)]; terms.len()];
    for j in 0..=n {
        for i in 0..=n {
            let s = slice.state_at(bx.0 + i as f64 * sx, by.0 + j as f64 * sy);
            eval.eval_into(&s, &mut values, j * (n + 1) + i);
        }
    }
    values
}

/// Grid coordinates (node units) to pixels.
fn node_px(n: usize, (i, j): (f64, f64)) -> (f64, f64) {
    let c = SIZE / n as f64;
    (LEFT + i * c, TOP + SIZE - j * c)
}

/// One group of zero-level polylines, if any: `attrs` names and styles it.
fn contour_group(out: &mut String, values: &[f64], n: usize, attrs: &str) -> bool {
    let lines = contour::zero_contours(values, n + 1, n + 1);
    if lines.is_empty() {
        return false;
    }
    let _ = writeln!(out, "<g {attrs}>");
    for line in lines {
        let pts: Vec<_> = line.into_iter().map(|p| node_px(n, p)).collect();
        let _ = writeln!(out, r#"<polyline points="{}"/>"#, svg::points(&pts));
    }
    let _ = writeln!(out, "</g>");
    true
}

/// The region atoms' zero sets: where leaf predicates change truth value.
fn surfaces(out: &mut String, design: &Design, slice: &Slice, cells: &Cells, drawn: &mut Drawn) {
    let atoms = design_atoms(design);
    let gs: Vec<ExprId> = atoms.iter().map(|a| a.g).collect();
    let values = node_values(design, slice, cells.n, &gs);
    for (atom, values) in atoms.iter().zip(&values) {
        if contour_group(
            out,
            values,
            cells.n,
            &layers::surface_attrs(design, atom.term),
        ) {
            drawn.layer("surface");
        }
    }
}

/// Where a leaf's closed-loop field switches branch, drawn only near the
/// cells where that leaf is active (elsewhere the switch changes nothing).
fn discontinuities(
    out: &mut String,
    design: &Design,
    slice: &Slice,
    cells: &Cells,
    drawn: &mut Drawn,
) {
    let atom_gs: Vec<ExprId> = design_atoms(design).iter().map(|a| a.g).collect();
    let n = cells.n;
    let shown = |k: usize| cells.active.contains(&Some(k));
    for (k, gs) in layers::controller_switches(design, &atom_gs, &shown) {
        let mut values = node_values(design, slice, n, &gs);
        for v in &mut values {
            for j in 0..=n {
                for i in 0..=n {
                    if !cells.node_touches(i, j, k) {
                        v[j * (n + 1) + i] = f64::NAN;
                    }
                }
            }
        }
        for (g, v) in gs.iter().zip(&values) {
            if contour_group(out, v, n, &layers::discontinuity_attrs(design, k, *g)) {
                drawn.layer("discontinuity");
            }
        }
    }
}

/// The outline of S_0 (root success), through the cell centres.
fn success_outline(out: &mut String, cells: &Cells, drawn: &mut Drawn) {
    let n = cells.n;
    let lines = contour::zero_contours(&cells.success, n, n);
    if lines.is_empty() {
        return;
    }
    let _ = writeln!(
        out,
        "<g class=\"success\" stroke=\"{}\" stroke-width=\"2.2\">",
        layers::SUCCESS_COLOUR
    );
    for line in lines {
        let pts: Vec<_> = line
            .into_iter()
            .map(|(i, j)| node_px(n, (i + 0.5, j + 0.5)))
            .collect();
        let _ = writeln!(out, r#"<polyline points="{}"/>"#, svg::points(&pts));
    }
    let _ = writeln!(out, "</g>");
    drawn.layer("success");
}

/// The closed-loop field of the active leaf, as unit arrows on an m × m grid.
fn field(
    out: &mut String,
    design: &Design,
    sys: &System,
    slice: &Slice,
    m: usize,
    drawn: &mut Drawn,
) {
    let iy = slice.y.expect("a portrait has two axes");
    let fields = FieldEvaluator::new(design);
    let mut regs = sys.registers();
    let (bx, by) = (slice.x_box, slice.y_box);
    let frame = Frame { x: bx, y: by };
    let len = 0.7 * SIZE / m as f64;
    let mut lines = String::new();
    for j in 0..m {
        for i in 0..m {
            let x = bx.0 + (i as f64 + 0.5) * (bx.1 - bx.0) / m as f64;
            let y = by.0 + (j as f64 + 0.5) * (by.1 - by.0) / m as f64;
            let s = slice.state_at(x, y);
            let ts = sys.tree_state(&mut regs, &s);
            if !ts.in_constraint {
                continue;
            }
            let (_, flow) = fields.evaluate(ts.active, &s);
            // Direction in pixels (the axes scale differently).
            let dx = flow[slice.x] / (bx.1 - bx.0) * SIZE;
            let dy = -flow[iy] / (by.1 - by.0) * SIZE;
            let norm = (dx * dx + dy * dy).sqrt();
            if !(norm.is_finite() && norm > 1e-12) {
                continue;
            }
            let (cx, cy) = (frame.px(x), frame.py(y));
            let (hx, hy) = (0.5 * len * dx / norm, 0.5 * len * dy / norm);
            let _ = writeln!(
                lines,
                r#"<line x1="{}" y1="{}" x2="{}" y2="{}"/>"#,
                num(cx - hx),
                num(cy - hy),
                num(cx + hx),
                num(cy + hy)
            );
        }
    }
    if lines.is_empty() {
        return;
    }
    let _ = write!(
        out,
        "<g class=\"field\" stroke=\"#252525\" stroke-width=\"1\" marker-end=\"url(#arrow-head)\">\n{lines}</g>\n"
    );
    drawn.layer("field");
}
