//! `ctbt graph`: the tree and the prepares graph as Graphviz DOT or JSON.

use crate::checks::Analysis;
use crate::design::Design;
use crate::tree::NodeKind;
use serde::Serialize;
use std::fmt::Write;

#[derive(Serialize, Debug, Clone)]
pub struct GraphReport {
    pub nodes: Vec<GraphNode>,
    pub edges: Vec<[String; 2]>,
}

#[derive(Serialize, Debug, Clone)]
pub struct GraphNode {
    pub id: String,
    pub label: String,
    pub kind: String,
    /// A second line (τ for prepares-graph nodes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
}

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
}

/// The tree with the paper's pre-order ids.
pub fn tree_graph(design: &Design) -> GraphReport {
    let t = &design.tree;
    let nodes = (0..t.len())
        .map(|i| {
            let n = t.node(i);
            let symbol = match n.kind {
                NodeKind::Composite(crate::spec::CompositeKind::Sequence) => "→".to_string(),
                NodeKind::Composite(crate::spec::CompositeKind::Fallback) => "?".to_string(),
                NodeKind::Decorator(_) => n.kind.name().to_string(),
                NodeKind::Leaf(..) => n.name.clone(),
            };
            GraphNode {
                id: i.to_string(),
                label: format!("{i}: {symbol}"),
                kind: n.kind.name().into(),
                detail: None,
            }
        })
        .collect();
    let edges = (0..t.len())
        .flat_map(|i| {
            t.node(i)
                .children
                .iter()
                .map(move |c| [i.to_string(), c.to_string()])
        })
        .collect();
    GraphReport { nodes, edges }
}

/// The derived prepares graph over P, nodes labelled with τ.
pub fn prepares_graph(design: &Design, analysis: &Analysis) -> GraphReport {
    let name = |k: usize| design.model.leaves[k].name.clone();
    let nodes = analysis
        .active_leaves
        .iter()
        .map(|&k| {
            let tau = match analysis.tau.get(k) {
                Some((Some(t), v)) => format!("τ = {t:.3} ({})", v.name()),
                _ => "τ unknown".into(),
            };
            GraphNode {
                id: name(k),
                label: name(k),
                kind: "leaf".into(),
                detail: Some(tau),
            }
        })
        .collect();
    let edges = analysis.prepares.as_ref().map_or(vec![], |p| {
        p.graph
            .edges
            .iter()
            .map(|e| [name(e.from), name(e.to)])
            .collect()
    });
    GraphReport { nodes, edges }
}

impl GraphReport {
    pub fn to_dot(&self, title: &str) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "digraph {} {{", quote(title));
        let _ = writeln!(out, "  node [fontname=\"Helvetica\"];");
        for n in &self.nodes {
            let shape = match n.kind.as_str() {
                "sequence" | "fallback" => "box",
                "condition" => "ellipse",
                "not" | "force_success" | "force_failure" => "diamond",
                _ => "box, style=rounded",
            };
            let label = match &n.detail {
                Some(d) => format!(
                    "{}\\n{}",
                    quote(&n.label).trim_end_matches('"'),
                    quote(d).trim_start_matches('"')
                ),
                None => quote(&n.label),
            };
            let _ = writeln!(out, "  {} [label={label}, shape={shape}];", quote(&n.id));
        }
        for [a, b] in &self.edges {
            let _ = writeln!(out, "  {} -> {};", quote(a), quote(b));
        }
        out.push_str("}\n");
        out
    }
}
