//! A small SVG drawing of a [`GraphReport`] (layered: each node one level
//! below its deepest predecessor), so ctbt can picture a prepares graph
//! without Graphviz.

use super::graph::GraphReport;
use std::fmt::Write;

const NODE_W: f64 = 190.0;
const NODE_H: f64 = 46.0;
const GAP_X: f64 = 40.0;
const GAP_Y: f64 = 70.0;
const MARGIN: f64 = 20.0;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Level of each node: 0 for sources, else 1 + the deepest predecessor
/// (cycles are cut by stopping after as many rounds as there are nodes).
fn levels(g: &GraphReport) -> Vec<usize> {
    let index = |id: &str| g.nodes.iter().position(|n| n.id == id);
    let mut level = vec![0usize; g.nodes.len()];
    for _ in 0..g.nodes.len() {
        for [a, b] in &g.edges {
            if let (Some(i), Some(j)) = (index(a), index(b)) {
                level[j] = level[j].max(level[i] + 1).min(g.nodes.len());
            }
        }
    }
    level
}

impl GraphReport {
    /// The graph as a standalone SVG document.
    pub fn to_svg(&self, title: &str) -> String {
        let level = levels(self);
        let depth = level.iter().copied().max().map_or(0, |d| d + 1);
        let mut slot = vec![0usize; self.nodes.len()];
        let mut per_level = vec![0usize; depth.max(1)];
        for (i, &l) in level.iter().enumerate() {
            slot[i] = per_level[l];
            per_level[l] += 1;
        }
        let widest = per_level.iter().copied().max().unwrap_or(1) as f64;
        let width =
            2.0 * MARGIN + widest * NODE_W + (widest - 1.0).max(0.0) * GAP_X + NODE_W * 0.75;
        let height = 2.0 * MARGIN + 24.0 + depth as f64 * (NODE_H + GAP_Y);
        let centre = |i: usize| {
            let row = per_level[level[i]] as f64;
            let row_width = row * NODE_W + (row - 1.0) * GAP_X;
            let x = (width - row_width) / 2.0 + slot[i] as f64 * (NODE_W + GAP_X) + NODE_W / 2.0;
            let y = MARGIN + 24.0 + level[i] as f64 * (NODE_H + GAP_Y) + NODE_H / 2.0;
            (x, y)
        };
        let mut out = String::new();
        let _ = writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="Helvetica, Arial, sans-serif">"#
        );
        let _ = writeln!(
            out,
            r##"<defs><marker id="arrow" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="8" markerHeight="8" orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="#333"/></marker></defs>"##
        );
        let _ = writeln!(
            out,
            r#"<rect width="100%" height="100%" fill="white"/><text x="{MARGIN}" y="{}" font-size="14" font-weight="bold">{}</text>"#,
            MARGIN + 4.0,
            escape(title)
        );
        let index = |id: &str| self.nodes.iter().position(|n| n.id == id);
        for [a, b] in &self.edges {
            let (Some(i), Some(j)) = (index(a), index(b)) else {
                continue;
            };
            let ((x1, y1), (x2, y2)) = (centre(i), centre(j));
            let (from_y, to_y) = if y2 > y1 {
                (y1 + NODE_H / 2.0, y2 - NODE_H / 2.0)
            } else {
                (y1 - NODE_H / 2.0, y2 + NODE_H / 2.0)
            };
            // An edge that skips levels bends aside, so it does not run
            // through the nodes in between.
            let skips = level[j].abs_diff(level[i]) > 1;
            let bend = if skips { NODE_W * 1.25 } else { 0.0 };
            let (cx, cy) = ((x1 + x2) / 2.0 + bend, (from_y + to_y) / 2.0);
            let _ = writeln!(
                out,
                r##"<path class="edge" d="M{x1:.1},{from_y:.1} Q{cx:.1},{cy:.1} {x2:.1},{to_y:.1}" fill="none" stroke="#333" stroke-width="1.5" marker-end="url(#arrow)"/>"##
            );
        }
        for (i, n) in self.nodes.iter().enumerate() {
            let (x, y) = centre(i);
            let _ = writeln!(
                out,
                r##"<g class="node" data-id="{}"><rect x="{:.1}" y="{:.1}" width="{NODE_W}" height="{NODE_H}" rx="10" fill="#dbe9f6" stroke="#2b5d8a"/>"##,
                escape(&n.id),
                x - NODE_W / 2.0,
                y - NODE_H / 2.0
            );
            let label_y = if n.detail.is_some() { y - 4.0 } else { y + 5.0 };
            let _ = writeln!(
                out,
                r#"<text x="{x:.1}" y="{label_y:.1}" font-size="14" text-anchor="middle">{}</text>"#,
                escape(&n.label)
            );
            if let Some(d) = &n.detail {
                let _ = writeln!(
                    out,
                    r##"<text x="{x:.1}" y="{:.1}" font-size="11" fill="#444" text-anchor="middle">{}</text>"##,
                    y + 13.0,
                    escape(d)
                );
            }
            out.push_str("</g>\n");
        }
        out.push_str("</svg>\n");
        out
    }
}
