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
    pub kind: super::NodeType,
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

/// Most terms the formulas of `ctbt regions` may print (docs/limits.md):
/// about 600 MB of text. The size is inherent in the output, not in how it
/// is built: the k-th child of a composite has an I and an Ω of about k
/// terms each (it names the k − 1 siblings before it), so one composite of
/// K children prints about 1.5·K² terms (5 000 children: 3.8·10⁷ terms,
/// 420 MB; 40 000 children: 2.4·10⁹ terms, 29 GB).
pub const MAX_PRINTED_TERMS: u64 = 50_000_000;

/// Terms one printed formula can hold: the printer cuts a formula at 1 MiB
/// of text (`expr::print`), and a term prints at least one byte.
const MAX_TERMS_PER_FORMULA: u64 = 1 << 20;

/// How many terms (variables and constants, counted once per occurrence,
/// as the formulas are printed, each formula at most as far as the printer
/// goes) the report of `design` writes. Linear in the terms' DAG: each
/// distinct term is visited once.
pub fn printed_terms(design: &Design) -> u64 {
    let pool = &design.model.pool;
    let mut roots = Vec::new();
    for i in 0..design.tree.len() {
        let m = design.regions.metadata[i];
        roots.extend([m.running, m.success, m.failure]);
        roots.extend([design.regions.influence[i], design.regions.operating[i]]);
    }
    for l in &design.model.leaves {
        roots.extend([l.success, l.failure]);
        roots.extend(l.running);
    }
    let mut size = vec![0u64; pool.len()];
    for e in pool.topological(&roots) {
        let kids = pool.children(e);
        size[e.index()] = if kids.is_empty() {
            1
        } else {
            kids.iter()
                .fold(0u64, |n, c| n.saturating_add(size[c.index()]))
        };
    }
    roots.iter().fold(0u64, |n, r| {
        n.saturating_add(size[r.index()].min(MAX_TERMS_PER_FORMULA))
    })
}

impl RegionsReport {
    /// Refuses, with the message to print, a report whose formulas would
    /// print more than `MAX_PRINTED_TERMS` terms: checked right after
    /// loading, before any formula is analysed or printed.
    pub fn check_size(design: &Design) -> Result<(), String> {
        let terms = printed_terms(design);
        if terms <= MAX_PRINTED_TERMS {
            return Ok(());
        }
        let widest = (0..design.tree.len())
            .map(|i| design.tree.node(i).children.len())
            .max()
            .unwrap_or(0);
        Err(format!(
            "error: the region formulas of {} would print up to {terms} terms, more than the limit of {MAX_PRINTED_TERMS}\n   = help: the k-th child of a composite names the k − 1 siblings before it, so a composite of K children prints about 1.5·K² terms (the widest composite here has {widest} children); nest wide composites (a fallback of fallbacks) (docs/limits.md)",
            design.model.file
        ))
    }

    pub fn new(design: &Design, active: &[usize]) -> RegionsReport {
        let pool = &design.model.pool;
        let show = |e| pool.display(e);
        let nodes = (0..design.tree.len())
            .map(|i| {
                let n = design.tree.node(i);
                let m = design.regions.metadata[i];
                let predicates = match n.kind {
                    crate::tree::NodeKind::Leaf(k, _) => {
                        // The predicates as the user wrote them (defines by name).
                        let l = &design.model.leaves[k];
                        let written = |e| design.model.show(e);
                        Some(LeafPredicates {
                            success: written(l.success),
                            failure: written(l.failure),
                            running: l.running.map(written),
                        })
                    }
                    _ => None,
                };
                NodeRegions {
                    id: i,
                    name: n.name.clone(),
                    kind: n.kind.into(),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn design(text: &str) -> Design {
        Design::new(crate::spec::parse_str(text, "t.json").unwrap())
    }

    /// A fallback of `k` conditions; leaf `i` succeeds where `success(i)`.
    fn fallback(k: usize, define: &str, success: &dyn Fn(usize) -> String) -> String {
        let names: Vec<String> = (0..k).map(|i| format!("\"l{i}\"")).collect();
        let leaves: Vec<String> = (0..k)
            .map(|i| format!("\"l{i}\": {{\"condition\": \"{}\"}}", success(i)))
            .collect();
        format!(
            r#"{{"ctbt": 1, "name": "w", "state": ["x"], "define": {{{define}}}, "dynamics": {{"x": "0"}}, "domain": {{"x": [0, 1]}}, "tree": {{"fallback": [{}]}}, "leaves": {{{}}}}}"#,
            names.join(", "),
            leaves.join(", ")
        )
    }

    #[test]
    fn a_wide_fallback_prints_quadratically_many_terms() {
        let terms = |k: usize| printed_terms(&design(&fallback(k, "", &|i| format!("x > {i}"))));
        let (t40, t80) = (terms(40), terms(80));
        // I_k and Ω_k of child k name the k − 1 siblings before it.
        assert!(t40 >= 40 * 40, "{t40}");
        let ratio = t80 as f64 / t40 as f64;
        assert!((3.6..4.4).contains(&ratio), "{t40} -> {t80}");
        assert!(
            RegionsReport::check_size(&design(&fallback(80, "", &|i| format!("x > {i}")))).is_ok()
        );
    }

    /// `d{n}` unfolds to 2^n copies of `x` (a DAG of n terms).
    fn doubling(n: usize) -> String {
        let mut defs = vec![r#""d0": "x""#.to_string()];
        defs.extend((1..=n).map(|i| format!("\"d{i}\": \"d{j} + d{j}\"", j = i - 1)));
        defs.join(", ")
    }

    #[test]
    fn each_formula_counts_only_as_far_as_it_is_printed() {
        // One predicate of 2^40 terms is cut by the printer at 1 MiB.
        let d = design(&fallback(1, &doubling(40), &|_| "d40 > 0".into()));
        assert!(printed_terms(&d) < 8 * MAX_TERMS_PER_FORMULA);
        assert!(RegionsReport::check_size(&d).is_ok());
        // 120 predicates of 2^19 terms each: over the limit.
        let d = design(&fallback(120, &doubling(19), &|i| format!("d19 > {i}")));
        let err = RegionsReport::check_size(&d).unwrap_err();
        assert!(err.contains("more than the limit of 50000000"), "{err}");
        assert!(
            err.contains("t.json") && err.contains("120 children"),
            "{err}"
        );
    }
}
