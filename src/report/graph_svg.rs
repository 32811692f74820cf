//! A small SVG drawing of a [`GraphReport`], so ctbt can picture a graph
//! without Graphviz.
//!
//! Layout: the strongly connected components (petgraph's Tarjan) are
//! layered by their condensation — each component one row below its deepest
//! predecessor — so a cyclic graph still reads top to bottom; the members of
//! a component with a cycle sit side by side inside a dashed box
//! (`class="scc"`). Edges are drawn after the boxes (above them) and end at
//! the box borders; edges on the reported cycle are orange
//! (`data-cycle="true"`), edges of the longest chain red
//! (`data-chain="true"`). The graph's note (e.g. "cyclic") is printed under
//! the title (`class="note"`).

use super::graph::GraphReport;
use petgraph::algo::tarjan_scc;
use petgraph::graph::{DiGraph, NodeIndex};
use std::fmt::Write;

const NODE_W: f64 = 190.0;
const NODE_H: f64 = 46.0;
const GAP_X: f64 = 40.0;
const GAP_Y: f64 = 80.0;
const MARGIN: f64 = 20.0;
/// Room for the title and the note above the first row.
const HEAD: f64 = 80.0;
/// Padding of a component's box around its members.
const SCC_PAD: f64 = 12.0;
const CYCLE_COLOUR: &str = "#d95f02";
const CHAIN_COLOUR: &str = "#cb181d";
const EDGE_COLOUR: &str = "#333";

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// Where each node goes: its row, its place in the row, and its component.
pub struct Layout {
    /// Row of each node (by node index).
    pub row: Vec<usize>,
    /// Position within its row.
    pub slot: Vec<usize>,
    /// Nodes per row.
    pub row_len: Vec<usize>,
    /// Components with a cycle (two or more members, or a self-loop), as
    /// node indices in row order.
    pub cyclic_components: Vec<Vec<usize>>,
}

fn index(g: &GraphReport, id: &str) -> Option<usize> {
    g.nodes.iter().position(|n| n.id == id)
}

/// Components layered by the condensation; members of one component are
/// adjacent in their row, in node order.
pub fn layout(g: &GraphReport) -> Layout {
    let mut dg: DiGraph<usize, ()> = DiGraph::new();
    let nodes: Vec<NodeIndex> = (0..g.nodes.len()).map(|k| dg.add_node(k)).collect();
    let mut self_loop = vec![false; g.nodes.len()];
    for [a, b] in &g.edges {
        if let (Some(i), Some(j)) = (index(g, a), index(g, b)) {
            dg.add_edge(nodes[i], nodes[j], ());
            self_loop[i] |= i == j;
        }
    }
    // Tarjan lists components in reverse topological order.
    let mut sccs: Vec<Vec<usize>> = tarjan_scc(&dg)
        .into_iter()
        .map(|c| {
            let mut m: Vec<usize> = c.into_iter().map(|x| dg[x]).collect();
            m.sort_unstable();
            m
        })
        .collect();
    sccs.reverse();
    let mut component = vec![0usize; g.nodes.len()];
    for (c, members) in sccs.iter().enumerate() {
        for &m in members {
            component[m] = c;
        }
    }
    let mut comp_row = vec![0usize; sccs.len()];
    for c in 0..sccs.len() {
        for &m in &sccs[c] {
            for p in dg.neighbors_directed(nodes[m], petgraph::Direction::Incoming) {
                let pc = component[dg[p]];
                if pc != c {
                    comp_row[c] = comp_row[c].max(comp_row[pc] + 1);
                }
            }
        }
    }
    place(g.nodes.len(), &sccs, &comp_row, &self_loop)
}

/// Rows and slots from the layered components.
fn place(n: usize, sccs: &[Vec<usize>], comp_row: &[usize], self_loop: &[bool]) -> Layout {
    let rows = comp_row.iter().copied().max().map_or(0, |r| r + 1);
    let mut layout = Layout {
        row: vec![0; n],
        slot: vec![0; n],
        row_len: vec![0; rows.max(1)],
        cyclic_components: Vec::new(),
    };
    // Components in the order of their first member, row by row.
    let mut order: Vec<usize> = (0..sccs.len()).collect();
    order.sort_by_key(|&c| (comp_row[c], sccs[c][0]));
    for c in order {
        let r = comp_row[c];
        for &m in &sccs[c] {
            layout.row[m] = r;
            layout.slot[m] = layout.row_len[r];
            layout.row_len[r] += 1;
        }
        if sccs[c].len() > 1 || self_loop[sccs[c][0]] {
            layout.cyclic_components.push(sccs[c].clone());
        }
    }
    layout
}

/// Pixel geometry of a layout.
struct Geometry<'a> {
    layout: &'a Layout,
    width: f64,
}

impl Geometry<'_> {
    fn centre(&self, i: usize) -> (f64, f64) {
        let l = self.layout;
        let row = l.row_len[l.row[i]] as f64;
        let row_width = row * NODE_W + (row - 1.0) * GAP_X;
        let x = (self.width - row_width) / 2.0 + l.slot[i] as f64 * (NODE_W + GAP_X) + NODE_W / 2.0;
        let y = MARGIN + HEAD + l.row[i] as f64 * (NODE_H + GAP_Y) + NODE_H / 2.0;
        (x, y)
    }
}

/// The point where the ray from the centre of a box towards `to` leaves it.
fn border((cx, cy): (f64, f64), (tx, ty): (f64, f64)) -> (f64, f64) {
    let (dx, dy) = (tx - cx, ty - cy);
    if dx == 0.0 && dy == 0.0 {
        return (cx, cy);
    }
    let sx = if dx != 0.0 {
        (NODE_W / 2.0) / dx.abs()
    } else {
        f64::INFINITY
    };
    let sy = if dy != 0.0 {
        (NODE_H / 2.0) / dy.abs()
    } else {
        f64::INFINITY
    };
    let s = sx.min(sy);
    (cx + s * dx, cy + s * dy)
}

impl GraphReport {
    /// The graph as a standalone SVG document.
    pub fn to_svg(&self, title: &str) -> String {
        let layout = layout(self);
        let widest = layout.row_len.iter().copied().max().unwrap_or(1).max(1) as f64;
        let width = 2.0 * MARGIN + widest * NODE_W + (widest - 1.0) * GAP_X + NODE_W * 1.5;
        let rows = layout.row_len.len() as f64;
        // The last row keeps room below for arcs that run back along it.
        let height = 2.0 * MARGIN + HEAD + rows * NODE_H + (rows - 1.0) * GAP_Y + 0.8 * GAP_Y;
        let geo = Geometry {
            layout: &layout,
            width,
        };
        let mut out = String::new();
        self.svg_head(&mut out, title, width, height);
        self.svg_components(&mut out, &geo);
        self.svg_nodes(&mut out, &geo);
        self.svg_edges(&mut out, &geo);
        out.push_str("</svg>\n");
        out
    }

    fn svg_head(&self, out: &mut String, title: &str, width: f64, height: f64) {
        let _ = writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="Helvetica, Arial, sans-serif">"#
        );
        out.push_str("<defs>");
        for (id, colour) in [
            ("arrow", EDGE_COLOUR),
            ("arrow-cycle", CYCLE_COLOUR),
            ("arrow-chain", CHAIN_COLOUR),
        ] {
            let _ = write!(
                out,
                r#"<marker id="{id}" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="8" markerHeight="8" orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="{colour}"/></marker>"#
            );
        }
        out.push_str("</defs>\n");
        let _ = writeln!(
            out,
            r#"<rect width="100%" height="100%" fill="white"/><text class="title" x="{MARGIN}" y="{}" font-size="14" font-weight="bold">{}</text>"#,
            MARGIN + 4.0,
            escape(title)
        );
        let subtitle = match (&self.note, self.longest_chain.as_deref()) {
            (Some(note), _) => Some(format!("note: {note}")),
            (None, Some(chain)) if chain.len() > 1 => {
                Some(format!("longest chain: {}", chain.join(" → ")))
            }
            _ => None,
        };
        if let Some(text) = subtitle {
            let _ = writeln!(
                out,
                r##"<text class="note" x="{MARGIN}" y="{}" font-size="12" fill="#444">{}</text>"##,
                MARGIN + 24.0,
                escape(&text)
            );
        }
    }

    /// A dashed box around each component with a cycle.
    fn svg_components(&self, out: &mut String, geo: &Geometry) {
        for members in &geo.layout.cyclic_components {
            let xs: Vec<f64> = members.iter().map(|&m| geo.centre(m).0).collect();
            let (_, y) = geo.centre(members[0]);
            let lo = xs.iter().copied().fold(f64::INFINITY, f64::min) - NODE_W / 2.0 - SCC_PAD;
            let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max) + NODE_W / 2.0 + SCC_PAD;
            let ids: Vec<String> = members.iter().map(|&m| escape(&self.nodes[m].id)).collect();
            let _ = writeln!(
                out,
                r##"<rect class="scc" data-members="{}" x="{lo:.1}" y="{:.1}" width="{:.1}" height="{:.1}" rx="14" fill="#fff5eb" stroke="{CYCLE_COLOUR}" stroke-dasharray="6 4"/>"##,
                ids.join(" "),
                y - NODE_H / 2.0 - SCC_PAD,
                hi - lo,
                NODE_H + 2.0 * SCC_PAD
            );
        }
    }

    fn svg_nodes(&self, out: &mut String, geo: &Geometry) {
        for (i, n) in self.nodes.iter().enumerate() {
            let (x, y) = geo.centre(i);
            let super::graph::NodeStyle { shape, style, fill } = super::graph::node_style(n.kind);
            let _ = writeln!(
                out,
                r##"<g class="node" data-id="{}" data-row="{}"><rect x="{:.1}" y="{:.1}" width="{NODE_W}" height="{NODE_H}" rx="{}" fill="{}" stroke="#2b5d8a"/>"##,
                escape(&n.id),
                geo.layout.row[i],
                x - NODE_W / 2.0,
                y - NODE_H / 2.0,
                if style.contains("rounded") || shape == "ellipse" {
                    10
                } else {
                    2
                },
                if n.kind == super::NodeType::Leaf {
                    "#dbe9f6"
                } else {
                    fill
                },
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
    }

    /// Whether a→b is on the reported cycle / the longest chain.
    fn edge_marks(&self, a: &str, b: &str) -> (bool, bool) {
        let on = |path: Option<&[String]>| {
            path.unwrap_or(&[])
                .windows(2)
                .any(|w| w[0] == a && w[1] == b)
        };
        (on(self.cycle.as_deref()), on(self.longest_chain.as_deref()))
    }

    fn svg_edges(&self, out: &mut String, geo: &Geometry) {
        for [a, b] in &self.edges {
            let (Some(i), Some(j)) = (index(self, a), index(self, b)) else {
                continue;
            };
            let d = edge_path(geo, i, j);
            let (cycle, chain) = self.edge_marks(a, b);
            let (colour, marker, width) = match (cycle, chain) {
                (true, _) => (CYCLE_COLOUR, "arrow-cycle", 2.5),
                (_, true) => (CHAIN_COLOUR, "arrow-chain", 2.5),
                _ => (EDGE_COLOUR, "arrow", 1.5),
            };
            let _ = writeln!(
                out,
                r#"<path class="edge" data-from="{}" data-to="{}" data-cycle="{cycle}" data-chain="{chain}" d="{d}" fill="none" stroke="{colour}" stroke-width="{width}" marker-end="url(#{marker})"/>"#,
                escape(a),
                escape(b),
            );
        }
    }
}

/// The path of edge i → j: straight down a row, bent aside when it skips
/// rows or points up, arched within a row (above when it runs left to
/// right, below when it runs back, so the two edges of a 2-cycle part).
fn edge_path(geo: &Geometry, i: usize, j: usize) -> String {
    let ((x1, y1), (x2, y2)) = (geo.centre(i), geo.centre(j));
    if i == j {
        let (top, right) = (y1 - NODE_H / 2.0, x1 + NODE_W / 2.0);
        let start = x1 + NODE_W / 4.0;
        return format!(
            "M{start:.1},{top:.1} C{start:.1},{:.1} {:.1},{:.1} {right:.1},{:.1}",
            top - 40.0,
            right + 40.0,
            y1 - 10.0,
            y1
        );
    }
    let (ri, rj) = (geo.layout.row[i], geo.layout.row[j]);
    let control = if ri == rj {
        let span = geo.layout.slot[i].abs_diff(geo.layout.slot[j]) as f64;
        let lift = (0.6 * GAP_Y * span).min(1.6 * GAP_Y);
        let mid = (x1 + x2) / 2.0;
        if x2 > x1 {
            (mid, y1 - NODE_H / 2.0 - lift)
        } else {
            (mid, y1 + NODE_H / 2.0 + lift)
        }
    } else if rj == ri + 1 {
        ((x1 + x2) / 2.0, (y1 + y2) / 2.0)
    } else {
        // Skips rows or points back up: bend beside the rows in between.
        ((x1 + x2) / 2.0 + NODE_W * 1.25, (y1 + y2) / 2.0)
    };
    let (sx, sy) = border((x1, y1), control);
    let (ex, ey) = border((x2, y2), control);
    format!(
        "M{sx:.1},{sy:.1} Q{:.1},{:.1} {ex:.1},{ey:.1}",
        control.0, control.1
    )
}
