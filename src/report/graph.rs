//! `ctbt graph`: the tree and the prepares graph as Graphviz DOT or JSON.
//!
//! Tree pictures use a shape and a fill colour per node kind (sequences and
//! fallbacks are boxes labelled `→` / `?`, decorators diamonds, actions
//! rounded boxes, conditions ellipses) and keep the paper's pre-order ids in
//! the labels. Prepares-graph pictures label each leaf of P with its τ and
//! highlight the longest chain of ≤_f (most leaves, ties broken by the
//! larger Σ τ); on a cyclic graph there is no chain, a note says so and the
//! cycle found is picked out instead.

use crate::checks::Analysis;
use crate::design::Design;
use crate::tree::NodeKind;
use serde::Serialize;
use std::fmt::Write;

#[derive(Serialize, Debug, Clone)]
pub struct GraphReport {
    pub nodes: Vec<GraphNode>,
    pub edges: Vec<[String; 2]>,
    /// Prepares graph only: the longest chain of ≤_f, by node id, first to
    /// last (empty when the graph is cyclic or has no leaves).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub longest_chain: Option<Vec<String>>,
    /// Prepares graph only: a cycle of leaves, by node id, the first repeated
    /// at the end (present when the graph is or may be cyclic).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycle: Option<Vec<String>>,
    /// A remark shown with the picture (e.g. that the graph is cyclic).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

#[derive(Serialize, Debug, Clone)]
pub struct GraphNode {
    pub id: String,
    pub label: String,
    pub kind: super::NodeType,
    /// A second line (τ for prepares-graph nodes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub detail: Option<String>,
}

fn quote(s: &str) -> String {
    format!(
        "\"{}\"",
        s.replace('\\', "\\\\")
            .replace('"', "\\\"")
            .replace('\n', "\\n")
    )
}

/// The tree with the paper's pre-order ids.
pub fn tree_graph(design: &Design) -> GraphReport {
    let t = &design.tree;
    let nodes = (0..t.len())
        .map(|i| {
            let n = t.node(i);
            // A composite's own name when it has one, else its kind
            // (`fallback#0` would repeat the id).
            let kind = n.kind.name();
            let given = n.name != format!("{kind}#{i}");
            let name = if given { n.name.as_str() } else { kind };
            let label = match n.kind {
                NodeKind::Composite(crate::spec::CompositeKind::Sequence) => format!("→ {name}"),
                NodeKind::Composite(crate::spec::CompositeKind::Fallback) => format!("? {name}"),
                NodeKind::Decorator(_) if given => format!("{kind}: {name}"),
                NodeKind::Decorator(_) => kind.to_string(),
                NodeKind::Leaf(..) => n.name.clone(),
            };
            GraphNode {
                id: i.to_string(),
                label: format!("{i}: {label}"),
                kind: n.kind.into(),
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
    GraphReport {
        nodes,
        edges,
        longest_chain: None,
        cycle: None,
        note: None,
    }
}

/// The longest chain of the strict part of `le` among `among`: most
/// elements, ties broken by the larger Σ weight, then by the earlier start
/// in `among`. Returned first to last (`le[a][b]`: a before b). The chains
/// are the bounds' (`checks::Chains`), so the drawn chain has N leaves.
pub fn longest_chain(
    le: &[Vec<bool>],
    among: &[usize],
    weight: &dyn Fn(usize) -> f64,
) -> Vec<usize> {
    crate::checks::Chains::new(le, among, &|_| None, weight).longest()
}

/// The derived prepares graph over P, nodes labelled with τ, the longest
/// chain of ≤_f picked out (none on a cyclic graph).
pub fn prepares_graph(design: &Design, analysis: &Analysis) -> GraphReport {
    let name = |k: usize| design.model.leaves[k].name.clone();
    let nodes = analysis
        .active_leaves
        .iter()
        .map(|&k| {
            let tau = match analysis.tau.get(k) {
                Some((Some(t), v)) => format!(
                    "τ = {} ({})",
                    crate::checks::upward::upper_decimal_digits(*t, 4),
                    v.name()
                ),
                _ => "τ unknown".into(),
            };
            GraphNode {
                id: name(k),
                label: name(k),
                kind: super::NodeType::Leaf,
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
    let (chain, note) = match analysis.prepares.as_ref() {
        None => (vec![], Some("prepares graph not derived".to_string())),
        Some(p) if p.acyclic == Some(false) => (
            vec![],
            Some("the prepares graph is cyclic: no longest chain".to_string()),
        ),
        Some(p) if p.acyclic.is_none() => {
            let n = p.graph.leaves.iter().max().map_or(0, |m| m + 1);
            let note = if p.graph.cycle(n).is_some() {
                "the prepares graph is cyclic (not every edge on the cycle is confirmed): no longest chain"
            } else {
                "acyclicity of the prepares graph is unknown: no longest chain"
            };
            (vec![], Some(note.to_string()))
        }
        Some(p) => {
            let tau = |k: usize| analysis.tau.get(k).and_then(|t| t.0).unwrap_or(f64::NAN);
            let chain = longest_chain(&p.order, &analysis.active_leaves, &tau);
            (chain.into_iter().map(name).collect(), None)
        }
    };
    let cycle = analysis.prepares.as_ref().and_then(|p| {
        if p.acyclic == Some(true) {
            return None;
        }
        let n = p.graph.leaves.iter().max().map_or(0, |m| m + 1);
        p.graph
            .cycle(n)
            .map(|(c, _)| c.into_iter().map(name).collect())
    });
    GraphReport {
        nodes,
        edges,
        longest_chain: Some(chain),
        cycle,
        note,
    }
}

/// How a node of one kind is drawn (Graphviz attribute values).
#[derive(Clone, Copy)]
pub(super) struct NodeStyle {
    pub(super) shape: &'static str,
    pub(super) style: &'static str,
    /// The fill colour.
    pub(super) fill: &'static str,
}

/// Shape, style and fill colour by node kind.
pub(super) fn node_style(kind: super::NodeType) -> NodeStyle {
    use super::NodeType;
    let (shape, style, fill) = match kind {
        NodeType::Sequence => ("box", "filled", "#cfe2ff"),
        NodeType::Fallback => ("box", "filled", "#ffe5b4"),
        NodeType::Not | NodeType::ForceSuccess | NodeType::ForceFailure => {
            ("diamond", "filled", "#e8d9ff")
        }
        NodeType::Condition => ("ellipse", "filled", "#fff6b3"),
        NodeType::Action | NodeType::Leaf => ("box", "rounded,filled", "#d4f4dd"),
    };
    NodeStyle { shape, style, fill }
}

impl GraphReport {
    pub fn to_dot(&self, title: &str) -> String {
        let chain: &[String] = self.longest_chain.as_deref().unwrap_or(&[]);
        let on_chain = |id: &str| chain.iter().any(|c| c == id);
        let chain_edge = |a: &str, b: &str| chain.windows(2).any(|w| w[0] == a && w[1] == b);
        let mut out = String::new();
        let _ = writeln!(out, "digraph {} {{", quote(title));
        let _ = writeln!(out, "  node [fontname=\"Helvetica\"];");
        if let Some(note) = &self.note {
            let _ = writeln!(
                out,
                "  label={}; labelloc=t; fontname=\"Helvetica\";",
                quote(&format!("note: {note}"))
            );
        } else if chain.len() > 1 {
            let _ = writeln!(
                out,
                "  label={}; labelloc=t; fontname=\"Helvetica\";",
                quote(&format!("longest chain: {}", chain.join(" → ")))
            );
        }
        for n in &self.nodes {
            let NodeStyle { shape, style, fill } = node_style(n.kind);
            let label = match &n.detail {
                Some(d) => quote(&format!("{}\n{}", n.label, d)),
                None => quote(&n.label),
            };
            let highlight = if on_chain(&n.id) {
                ", color=\"red\", penwidth=2.5, fontcolor=\"red\""
            } else {
                ""
            };
            let style = if on_chain(&n.id) {
                format!("{style},bold")
            } else {
                style.to_string()
            };
            let _ = writeln!(
                out,
                "  {} [label={label}, shape={shape}, style=\"{style}\", fillcolor=\"{fill}\"{highlight}];",
                quote(&n.id)
            );
        }
        let cycle: &[String] = self.cycle.as_deref().unwrap_or(&[]);
        let cycle_edge = |a: &str, b: &str| cycle.windows(2).any(|w| w[0] == a && w[1] == b);
        for [a, b] in &self.edges {
            if cycle_edge(a, b) {
                let _ = writeln!(
                    out,
                    "  {} -> {} [color=\"#d95f02\", penwidth=2.5, style=bold];",
                    quote(a),
                    quote(b)
                );
            } else if chain_edge(a, b) {
                let _ = writeln!(
                    out,
                    "  {} -> {} [color=\"red\", penwidth=2.5, style=bold];",
                    quote(a),
                    quote(b)
                );
            } else {
                let _ = writeln!(out, "  {} -> {};", quote(a), quote(b));
            }
        }
        out.push_str("}\n");
        out
    }
}
