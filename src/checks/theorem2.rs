//! Theorem 2 obligations: `leaf.partition`, `operating.nonempty`,
//! `operating.disjoint`, `operating.cover`.
//!
//! Disjointness and cover are checked per node against its children
//! (Lemma 3), not pairwise over all leaves: with Ω_root = domain, "each
//! node's children partition it" for every node implies that the leaves'
//! regions partition the domain. Per composite with M children that is M−1
//! disjointness queries (child k against the union of children < k) and two
//! cover queries (parent ⊆ ∪ children, ∪ children ⊆ parent): about
//! 2·|nodes| queries in all, plus one per leaf for non-emptiness.

use super::{
    combine, engine_of, format_state, holds, solve_all, Analysis, Check, CheckKind, Combined,
    Polarity, Settings, Verdict,
};
use crate::design::Design;
use crate::expr::ExprId;
use crate::spec::LeafKind;

enum Kind {
    Partition {
        leaf: usize,
        running: Option<ExprId>,
    },
    Nonempty {
        leaf: usize,
    },
    Disjoint {
        node: usize,
    },
    Cover {
        node: usize,
    },
}

struct Obligation {
    kind: Kind,
    polarity: Polarity,
    /// Indices into the shared query list.
    queries: Vec<usize>,
}

pub(super) fn analyse(design: &Design, settings: &Settings) -> Analysis {
    let Plan {
        obligations,
        formulas,
    } = build(design);
    let answers = solve_all(design, &formulas, settings);
    let mut checks = Vec::new();
    let mut active = Vec::new();
    for ob in &obligations {
        let mine: Vec<_> = ob.queries.iter().map(|&q| &answers[q]).collect();
        let combined = combine(ob.polarity, &mine);
        let verdict = combined.verdict;
        let millis = mine.iter().map(|a| a.millis).sum();
        let engine = engine_of(&mine);
        if let Kind::Nonempty { leaf } = ob.kind {
            if verdict != Verdict::Refuted {
                active.push(leaf);
            }
            // An empty condition is normal (it only decides); say nothing.
            if design.model.leaves[leaf].kind == LeafKind::Condition && verdict == Verdict::Refuted
            {
                continue;
            }
        }
        checks.push(report(design, ob, combined, millis).engine(engine));
    }
    Analysis {
        checks,
        active_leaves: active,
        queries: formulas.len(),
        solver_millis: answers.iter().map(|a| a.millis).sum(),
        prepares: None,
        tau: vec![],
        bounds: None,
        not_run: vec![],
        abstraction_incomplete: None,
    }
}

/// The Theorem 2 obligations and the one list of queries they index.
#[derive(Default)]
struct Plan {
    obligations: Vec<Obligation>,
    formulas: Vec<ExprId>,
}

impl Plan {
    /// Adds query `f`; its index in the list.
    fn ask(&mut self, f: ExprId) -> usize {
        self.formulas.push(f);
        self.formulas.len() - 1
    }

    fn oblige(&mut self, kind: Kind, polarity: Polarity, queries: Vec<usize>) {
        self.obligations.push(Obligation {
            kind,
            polarity,
            queries,
        });
    }
}

/// Every obligation with its queries, in the order the report lists them:
/// leaf partitions, non-empty Ω per leaf, then per composite node the
/// disjointness and cover of its children.
fn build(design: &Design) -> Plan {
    let mut plan = Plan::default();
    partitions(design, &mut plan);
    let omega = design
        .regions
        .lower_all(&design.model.pool, &design.regions.operating);
    let boxes = outer_boxes(design, &omega);
    for k in 0..design.tree.leaf_count() {
        let q = plan.ask(omega[design.tree.leaf_node(k)]);
        plan.oblige(Kind::Nonempty { leaf: k }, Polarity::SatProves, vec![q]);
    }
    for node in 0..design.tree.len() {
        if !design.tree.node(node).children.is_empty() {
            children_partition(design, &omega, &boxes, node, &mut plan);
        }
    }
    plan
}

/// `leaf.partition` of every action (and of a condition that can fail):
/// exactly one of running, success and failure holds, or success and
/// failure are disjoint when running is not given.
fn partitions(design: &Design, plan: &mut Plan) {
    let pool = &design.model.pool;
    for (k, leaf) in design.model.leaves.iter().enumerate() {
        if leaf.kind == LeafKind::Condition {
            continue;
        }
        let bad = match leaf.running {
            Some(r) => {
                let exactly_one = exactly_one(pool, [r, leaf.success, leaf.failure]);
                pool.not(exactly_one)
            }
            None if pool.as_bool(leaf.failure) == Some(false) => continue,
            None => pool.and([leaf.success, leaf.failure]),
        };
        let q = plan.ask(bad);
        let kind = Kind::Partition {
            leaf: k,
            running: leaf.running,
        };
        plan.oblige(kind, Polarity::UnsatProves, vec![q]);
    }
}

/// Outer boxes of every node's Ω (interval propagation over the relaxed
/// formula): children whose boxes do not meet cannot overlap, so each
/// disjointness query only names the earlier siblings that might.
fn outer_boxes(design: &Design, omega: &[ExprId]) -> Vec<Option<Vec<(f64, f64)>>> {
    let relaxed: Vec<ExprId> = omega
        .iter()
        .map(|&o| crate::dynamics::closure::closure(&design.model.pool, o))
        .collect();
    let solver = crate::dynamics::solve::Solver::new(
        &design.model,
        crate::dynamics::solve::SolverSettings {
            timeout: std::time::Duration::from_secs(1),
            jobs: 1,
        },
    );
    relaxed.iter().map(|&r| solver.enclosing_box(r)).collect()
}

/// Lemma 3 at `node`: each child against the union of the earlier ones
/// whose boxes meet it (`operating.disjoint`), and the union of the
/// children equal to Ω(node) (`operating.cover`).
fn children_partition(
    design: &Design,
    omega: &[ExprId],
    boxes: &[Option<Vec<(f64, f64)>>],
    node: usize,
    plan: &mut Plan,
) {
    let meet = |a: usize, b: usize| match (&boxes[a], &boxes[b]) {
        (Some(x), Some(y)) => x.iter().zip(y).all(|(p, q)| p.0 <= q.1 && q.0 <= p.1),
        _ => false,
    };
    let pool = &design.model.pool;
    let children = &design.tree.node(node).children;
    let mut disjoint = Vec::new();
    let mut earlier = Vec::new();
    for (k, &c) in children.iter().enumerate() {
        if k > 0 {
            let near: Vec<ExprId> = children[..k]
                .iter()
                .filter(|&&b| meet(b, c))
                .map(|&b| omega[b])
                .collect();
            let union = pool.or(near);
            let overlap = pool.and([omega[c], union]);
            disjoint.push(plan.ask(overlap));
        }
        earlier.push(omega[c]);
    }
    if !disjoint.is_empty() {
        plan.oblige(Kind::Disjoint { node }, Polarity::UnsatProves, disjoint);
    }
    let union = pool.or(earlier);
    let not_union = pool.not(union);
    let uncovered = pool.and([omega[node], not_union]);
    let not_parent = pool.not(omega[node]);
    let outside = pool.and([union, not_parent]);
    let cover = vec![plan.ask(uncovered), plan.ask(outside)];
    plan.oblige(Kind::Cover { node }, Polarity::UnsatProves, cover);
}

/// Exactly one of three predicates holds.
fn exactly_one(pool: &crate::expr::ExprPool, [a, b, c]: [ExprId; 3]) -> ExprId {
    let (na, nb, nc) = (pool.not(a), pool.not(b), pool.not(c));
    let only_a = pool.and([a, nb, nc]);
    let only_b = pool.and([na, b, nc]);
    let only_c = pool.and([na, nb, c]);
    pool.or([only_a, only_b, only_c])
}

fn report(design: &Design, ob: &Obligation, combined: Combined, millis: u64) -> Check {
    let Combined {
        verdict,
        witness,
        unknown: why,
    } = combined;
    let tree = &design.tree;
    let leaf_name = |k: usize| design.model.leaves[k].name.clone();
    let (kind, subject, path) = match ob.kind {
        Kind::Partition { leaf, .. } => (
            CheckKind::LeafPartition,
            vec![leaf_name(leaf)],
            design.model.leaves[leaf].path.clone(),
        ),
        Kind::Nonempty { leaf } => (
            CheckKind::OperatingNonempty,
            vec![leaf_name(leaf)],
            design.model.leaves[leaf].path.clone(),
        ),
        Kind::Disjoint { node } => (
            CheckKind::OperatingDisjoint,
            children_names(design, node),
            tree.node(node).path.clone(),
        ),
        Kind::Cover { node } => (
            CheckKind::OperatingCover,
            vec![tree.node(node).name.clone()],
            tree.node(node).path.clone(),
        ),
    };
    let detail = match (&why, &witness) {
        (Some(why), _) => format!("unknown: {why}"),
        (None, w) => describe(design, ob, verdict, w.as_ref().map(|w| w.state.as_slice())),
    };
    let witness = if verdict == Verdict::Refuted {
        witness
    } else {
        None
    };
    Check::new(kind, subject, verdict, detail, path)
        .witnessed(witness)
        .millis(millis)
}

fn children_names(design: &Design, node: usize) -> Vec<String> {
    design
        .tree
        .node(node)
        .children
        .iter()
        .map(|&c| design.tree.node(c).name.clone())
        .collect()
}

fn describe(design: &Design, ob: &Obligation, verdict: Verdict, state: Option<&[f64]>) -> String {
    let at = |d: &Design| state.map(|s| format_state(d, s)).unwrap_or_default();
    let refuted = verdict == Verdict::Refuted;
    match ob.kind {
        Kind::Partition { leaf, running } => {
            let l = &design.model.leaves[leaf];
            let what = if running.is_some() {
                "running, success and failure partition the domain"
            } else {
                "success and failure are disjoint"
            };
            if !refuted {
                return what.to_string();
            }
            let s = state.unwrap_or(&[]);
            let pool = &design.model.pool;
            let mut hold: Vec<&str> = Vec::new();
            for (name, e) in [
                ("running", running),
                ("success", Some(l.success)),
                ("failure", Some(l.failure)),
            ] {
                if e.is_some_and(|e| holds(pool, design, e, s)) {
                    hold.push(name);
                }
            }
            let list = if hold.is_empty() {
                "none of running, success, failure holds".to_string()
            } else {
                format!("{} hold", hold.join(" and "))
            };
            format!(
                "at {}: {list} for leaf `{}`; fix its predicates so exactly one holds",
                at(design),
                l.name
            )
        }
        Kind::Nonempty { leaf } => {
            let name = &design.model.leaves[leaf].name;
            match (refuted, design.model.leaves[leaf].kind) {
                (true, _) => format!(
                    "Ω({name}) is empty: the controller of `{name}` never runs (a dead leaf)"
                ),
                (false, LeafKind::Condition) => format!(
                    "Ω({name}) is not empty (the idle controller runs there), e.g. at {}",
                    at(design)
                ),
                (false, LeafKind::Action) => {
                    format!("Ω({name}) is not empty, e.g. at {}", at(design))
                }
            }
        }
        Kind::Disjoint { node } => {
            if !refuted {
                return "the children's operating regions are pairwise disjoint".into();
            }
            let inside = children_holding(design, node, state.unwrap_or(&[]));
            format!("at {}: the operating regions of {} overlap (Lemma 3 violated: a bug in ctbt's region formulas, please report it)", at(design), inside.join(" and "))
        }
        Kind::Cover { node } => {
            let name = design.tree.node(node).name.clone();
            if !refuted {
                return format!(
                    "the children's operating regions cover Ω({name}) and lie inside it"
                );
            }
            let inside = children_holding(design, node, state.unwrap_or(&[]));
            let what = if inside.is_empty() {
                format!("Ω({name}) holds but no child's does")
            } else {
                format!("Ω of {} holds outside Ω({name})", inside.join(", "))
            };
            format!("at {}: {what} (Lemma 3 violated: a bug in ctbt's region formulas, please report it)", at(design))
        }
    }
}

fn children_holding(design: &Design, node: usize, state: &[f64]) -> Vec<String> {
    let children = &design.tree.node(node).children;
    let omegas: Vec<ExprId> = children
        .iter()
        .map(|&c| design.regions.operating[c])
        .collect();
    let lowered = design.regions.lower_all(&design.model.pool, &omegas);
    let pool = &design.model.pool;
    children
        .iter()
        .zip(lowered)
        .filter(|(_, e)| holds(pool, design, *e, state))
        .map(|(&c, _)| format!("`{}`", design.tree.node(c).name))
        .collect()
}
