//! `ctbt regions`: pathways, I_i and Ω_i of every node as formulas.

use crate::design::Design;
use serde::Serialize;
use std::fmt::Write;

#[derive(Serialize, Debug, Clone)]
pub struct RegionsReport {
    pub spec: String,
    pub nodes: Vec<NodeRegions>,
    /// P of Theorem 2.
    pub active_leaves: Vec<String>,
}

#[derive(Serialize, Debug, Clone)]
pub struct NodeRegions {
    pub id: usize,
    pub name: String,
    pub kind: String,
    pub success_pathway: bool,
    pub failure_pathway: bool,
    pub running: String,
    pub success: String,
    pub failure: String,
    pub influence: String,
    pub operating: String,
    /// For leaves: the predicates behind R(·), S(·), F(·).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub predicates: Option<LeafPredicates>,
}

#[derive(Serialize, Debug, Clone)]
pub struct LeafPredicates {
    pub success: String,
    pub failure: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub running: Option<String>,
}

impl RegionsReport {
    pub fn new(design: &Design, active: &[usize]) -> RegionsReport {
        let pool = &design.model.pool;
        let show = |e| pool.display(e);
        let nodes = (0..design.tree.len())
            .map(|i| {
                let n = design.tree.node(i);
                let m = design.regions.metadata[i];
                let predicates = match n.kind {
                    crate::tree::NodeKind::Leaf(k, _) => {
                        let l = &design.model.leaves[k];
                        Some(LeafPredicates {
                            success: show(l.success),
                            failure: show(l.failure),
                            running: l.running.map(show),
                        })
                    }
                    _ => None,
                };
                NodeRegions {
                    id: i,
                    name: n.name.clone(),
                    kind: n.kind.name().into(),
                    success_pathway: design.tree.success_pathway(i),
                    failure_pathway: design.tree.failure_pathway(i),
                    running: show(m.running),
                    success: show(m.success),
                    failure: show(m.failure),
                    influence: show(design.regions.influence[i]),
                    operating: show(design.regions.operating[i]),
                    predicates,
                }
            })
            .collect();
        RegionsReport {
            spec: design.model.name.clone(),
            nodes,
            active_leaves: active
                .iter()
                .map(|&k| design.model.leaves[k].name.clone())
                .collect(),
        }
    }

    pub fn to_text(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{}: regions (R(l), S(l), F(l) are leaf l's running, success and failure regions)",
            self.spec
        );
        for n in &self.nodes {
            let mark = |b: bool| if b { "yes" } else { "no" };
            let _ = writeln!(
                out,
                "{} {} ({}): success pathway {}, failure pathway {}",
                n.id,
                n.name,
                n.kind,
                mark(n.success_pathway),
                mark(n.failure_pathway)
            );
            if let Some(p) = &n.predicates {
                let _ = writeln!(out, "    success := {}", p.success);
                let _ = writeln!(out, "    failure := {}", p.failure);
                if let Some(r) = &p.running {
                    let _ = writeln!(out, "    running := {r}");
                }
            } else {
                let _ = writeln!(
                    out,
                    "    R = {}\n    S = {}\n    F = {}",
                    n.running, n.success, n.failure
                );
            }
            let _ = writeln!(out, "    I = {}", n.influence);
            let _ = writeln!(out, "    Ω = {}", n.operating);
        }
        let _ = writeln!(
            out,
            "P (leaves with non-empty Ω) = {{{}}}",
            self.active_leaves.join(", ")
        );
        out
    }
}
