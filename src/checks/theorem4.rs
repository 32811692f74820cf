//! Theorem 4 from the abstraction: the prepares graph (`theorem4.acyclic`),
//! sink cells (`theorem4.sinks`), H1 per leaf (`theorem4.invariance`), the
//! order ≤_f and the bounds N and t′.

use super::{format_state, Check, CheckKind, Engine, Verdict};
use crate::design::Design;
use crate::dynamics::abstraction::{Abstraction, Move, Target};
use crate::dynamics::graph::Prepares;
use crate::dynamics::solve::{Answer, Query, Solver, SolverSettings, Witness};
use crate::tree::Status;

/// Where ≤_f came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OrderSource {
    /// The spec's `prepares` claim (checked against the derived edges).
    Claimed,
    /// Reachability in the derived (acyclic) prepares graph.
    Derived,
    /// The tree's left-to-right leaf order, used when the derived graph
    /// has a cycle and no claim is given (the paper's ≤_s, eq. 26).
    TreeOrder,
}

/// The derived graph and the order used for H1.
#[derive(Clone, Debug)]
pub struct PreparesResult {
    pub graph: Prepares,
    pub acyclic: Option<bool>,
    pub sinks_in_success: Option<bool>,
    /// `None` when no claim is made or it cannot be decided.
    pub claimed_order_holds: Option<bool>,
    pub order: Vec<Vec<bool>>,
    pub order_source: OrderSource,
}

pub(super) fn graph_checks(
    design: &Design,
    abs: &Abstraction,
    active: &[usize],
    settings: SolverSettings,
) -> (Vec<Check>, PreparesResult) {
    let graph = Prepares::new(abs, active);
    let mut checks = Vec::new();
    let (acyclic_check, acyclic) = acyclic(design, abs, &graph, active);
    checks.push(acyclic_check);
    let Order {
        le: order,
        source: order_source,
        claimed_order_holds,
    } = order(design, &graph, acyclic);
    let (sinks_check, sinks_in_success) = sinks(design, abs, active, settings);
    checks.push(sinks_check);
    for &leaf in active {
        checks.push(invariance(design, abs, leaf, &order, order_source));
    }
    (
        checks,
        PreparesResult {
            graph,
            acyclic,
            sinks_in_success,
            claimed_order_holds,
            order,
            order_source,
        },
    )
}

/// "1 edge", "3 edges".
fn plural(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
}

fn names(design: &Design, leaves: &[usize]) -> Vec<String> {
    leaves
        .iter()
        .map(|&k| design.model.leaves[k].name.clone())
        .collect()
}

fn new_check(
    kind: CheckKind,
    subject: Vec<String>,
    verdict: Verdict,
    witness: Option<Witness>,
    detail: String,
    path: String,
) -> Check {
    Check::new(kind, subject, verdict, detail, path).witnessed(witness)
}

/// The check as unknown when the abstraction may be missing cells or moves.
fn unknown_if_incomplete(name: CheckKind, subject: &[String], abs: &Abstraction) -> Option<Check> {
    incomplete_note(abs).map(|note| {
        new_check(
            name,
            subject.to_vec(),
            Verdict::Unknown,
            None,
            note,
            "tree".into(),
        )
        // Unknown for what building the moves met, not for a query.
        .engine(super::decided_by(abs.z3_checks, abs.swept))
    })
}

fn incomplete_note(abs: &Abstraction) -> Option<String> {
    abs.incomplete
        .as_ref()
        .map(|why| format!("the abstraction is incomplete ({why})"))
}

/// Decided by a cycle search over the derived edges (engine `graph`);
/// unknown from the abstraction's own gaps otherwise.
fn acyclic(
    design: &Design,
    abs: &Abstraction,
    graph: &Prepares,
    active: &[usize],
) -> (Check, Option<bool>) {
    let n = design.model.leaves.len();
    let subject = names(design, active);
    let Some((cycle, witnessed)) = graph.cycle(n) else {
        if let Some(unknown) = unknown_if_incomplete(CheckKind::Theorem4Acyclic, &subject, abs) {
            return (unknown, None);
        }
        let detail = format!(
            "the prepares graph over P is acyclic ({})",
            plural(graph.edges.len(), "edge", "edges")
        );
        return (
            new_check(
                CheckKind::Theorem4Acyclic,
                subject,
                Verdict::Proved,
                None,
                detail,
                "tree".into(),
            )
            .engine(Engine::Graph),
            Some(true),
        );
    };
    let edges = graph.cycle_edges(&cycle);
    let path: Vec<String> = names(design, &cycle);
    let mut detail = format!("the leaves can switch in a cycle: {}", path.join(" → "));
    let witness = edges.first().and_then(|e| e.witness.clone());
    if let Some(w) = &witness {
        detail += &format!(
            " (e.g. {} → {} at {})",
            path[0],
            path[1],
            format_state(design, &w.state)
        );
    }
    detail += "; acyclicity is sufficient for Theorem 4, not necessary — cyclic switching can still converge";
    let verdict = if witnessed {
        Verdict::Refuted
    } else {
        Verdict::Unknown
    };
    if !witnessed {
        detail += "; not every transition on the cycle is confirmed by a crossing state";
    }
    let cycle_subject = path[..path.len() - 1].to_vec();
    (
        new_check(
            CheckKind::Theorem4Acyclic,
            cycle_subject,
            verdict,
            witness.filter(|_| witnessed),
            detail,
            "tree".into(),
        )
        .engine(Engine::Graph),
        if witnessed { Some(false) } else { None },
    )
}

/// The order ≤_f used for H1.
struct Order {
    /// `le[i][j]`: leaf i ≤_f leaf j.
    le: Vec<Vec<bool>>,
    source: OrderSource,
    /// Whether the derived edges follow the claimed order (`None` when no
    /// claim is made or it cannot be decided).
    claimed_order_holds: Option<bool>,
}

/// ≤_f: the claim if given, else derived reachability if acyclic, else the tree order.
fn order(design: &Design, graph: &Prepares, acyclic: Option<bool>) -> Order {
    let order = |le, source, claimed_order_holds| Order {
        le,
        source,
        claimed_order_holds,
    };
    let n = design.model.leaves.len();
    // A cyclic claim is no partial order: the CLI refuses it as bad input
    // (`claimed_cycle`); a library caller gets it reported as not holding
    // and the order derived as if there were no claim.
    let cyclic_claim = claimed_cycle(&design.model).is_some();
    if !design.model.prepares.is_empty() && !cyclic_claim {
        let claim = claimed_graph(&design.model, graph.leaves.clone());
        let le = claim.reachability(n);
        let violations: Vec<_> = graph.edges.iter().filter(|e| !le[e.from][e.to]).collect();
        let holds = if violations.is_empty() {
            Some(true)
        } else if violations.iter().any(|e| e.witness.is_some()) {
            Some(false)
        } else {
            None
        };
        return order(le, OrderSource::Claimed, holds);
    }
    let holds = Some(false).filter(|_| cyclic_claim);
    if acyclic == Some(true) {
        return order(graph.reachability(n), OrderSource::Derived, holds);
    }
    let le = (0..n).map(|i| (0..n).map(|j| i <= j).collect()).collect();
    order(le, OrderSource::TreeOrder, holds)
}

/// The spec's claimed `prepares` pairs as a graph over `leaves`.
fn claimed_graph(model: &crate::spec::Model, leaves: Vec<usize>) -> Prepares {
    Prepares {
        leaves,
        edges: model
            .prepares
            .iter()
            .map(|&(from, to)| crate::dynamics::graph::Edge {
                from,
                to,
                witness: None,
            })
            .collect(),
    }
}

/// A cycle in the spec's claimed `prepares` order (leaves, the first
/// repeated at the end), including a leaf claimed to prepare itself.
pub fn claimed_cycle(model: &crate::spec::Model) -> Option<Vec<usize>> {
    if model.prepares.is_empty() {
        return None;
    }
    let n = model.leaves.len();
    let claim = claimed_graph(model, (0..n).collect());
    if claim.edges.iter().any(|e| e.from >= n || e.to >= n) {
        return None;
    }
    claim.cycle(n).map(|(cycle, _)| cycle)
}

/// Parts outside S_0 without any move out (to another part or out of the
/// space): trajectories in them stay there forever, never reaching S_0.
/// A part whose region is empty is no sink (the solver shows it empty).
fn sinks(
    design: &Design,
    abs: &Abstraction,
    active: &[usize],
    settings: SolverSettings,
) -> (Check, Option<bool>) {
    let subject = names(design, active);
    let stuck: Vec<usize> = (0..abs.parts.len())
        .filter(|&p| abs.parts[p].root != Status::Success && abs.moves_from(p).next().is_none())
        .collect();
    let queries: Vec<Query> = stuck
        .iter()
        .map(|&p| Query::from(abs.parts[p].formula))
        .collect();
    let solved = Solver::new(&design.model, settings).ask_all(&queries);
    let mut open = None;
    for (&p, s) in stuck.iter().zip(&solved) {
        let part = &abs.parts[p];
        let leaf = design.model.leaves[part.leaf].name.clone();
        match &s.answer {
            Answer::No => {}
            Answer::Yes(w) => {
                let detail = format!(
                    "at {} (leaf `{leaf}` active, root {}): no surface of this part of Ω_{leaf} can be crossed, so trajectories here never leave it and never reach S_0",
                    format_state(design, &w.state),
                    part.root.name()
                );
                let (verdict, witness) = if abs.incomplete.is_some() {
                    (Verdict::Unknown, None)
                } else {
                    (Verdict::Refuted, Some(w.clone()))
                };
                return (
                    new_check(
                        CheckKind::Theorem4Sinks,
                        vec![leaf],
                        verdict,
                        witness,
                        detail,
                        design.model.leaves[part.leaf].path.clone(),
                    ),
                    Some(false).filter(|_| verdict == Verdict::Refuted),
                );
            }
            Answer::Maybe(why) => {
                open.get_or_insert(format!("could not decide whether the part of Ω_{leaf} with root {} (which nothing leaves) is empty: {why}", part.root.name()));
            }
        }
    }
    if let Some(detail) = open {
        return (
            new_check(
                CheckKind::Theorem4Sinks,
                subject,
                Verdict::Unknown,
                None,
                detail,
                "tree".into(),
            ),
            None,
        );
    }
    if let Some(unknown) = unknown_if_incomplete(CheckKind::Theorem4Sinks, &subject, abs) {
        return (unknown, None);
    }
    let detail = "every part of an operating region without a way out lies in S_0".to_string();
    (
        new_check(
            CheckKind::Theorem4Sinks,
            subject,
            Verdict::Proved,
            None,
            detail,
            "tree".into(),
        ),
        Some(true),
    )
}

/// H1 for leaf i: from Ω_i \ F_0 the field of i only moves to cells of
/// leaves j ≥_f i outside F_0.
fn invariance(
    design: &Design,
    abs: &Abstraction,
    leaf: usize,
    le: &[Vec<bool>],
    source: OrderSource,
) -> Check {
    let name = design.model.leaves[leaf].name.clone();
    let order = match source {
        OrderSource::Claimed => "the claimed `prepares` order",
        OrderSource::Derived => "the derived order",
        OrderSource::TreeOrder => "the tree's leaf order (the derived graph has a cycle)",
    };
    let path = design.model.leaves[leaf].path.clone();
    let (verdict, witness, detail) = if let Some(m) = violation(abs, leaf, le) {
        let shown = shown_violation(design, abs, leaf, m, order);
        (shown.verdict, shown.witness, shown.detail)
    } else if let Some(note) = incomplete_note(abs) {
        (Verdict::Unknown, None, note)
    } else {
        let detail =
            format!("Λ_{name} is invariant under the controller of `{name}` (w.r.t. {order})");
        (Verdict::Proved, None, detail)
    };
    new_check(
        CheckKind::Theorem4Invariance,
        vec![name],
        verdict,
        witness,
        detail,
        path,
    )
}

/// The move that best shows `leaf` breaking H1 (one with a certified
/// escape first): from its part outside F_0 into F_0, or into a leaf not
/// ≥_f it. Exits from the space are `domain.invariance`'s business.
fn violation<'a>(abs: &'a Abstraction, leaf: usize, le: &[Vec<bool>]) -> Option<&'a Move> {
    let bad = |m: &Move| match m.target {
        Target::Part(d) => abs.parts[d].root == Status::Failure || !le[leaf][abs.parts[d].leaf],
        _ => false,
    };
    let violations: Vec<&Move> = abs
        .moves
        .iter()
        .filter(|m| {
            abs.parts[m.from].leaf == leaf && abs.parts[m.from].root != Status::Failure && bad(m)
        })
        .collect();
    violations
        .iter()
        .find(|m| m.escape.is_some())
        .or(violations.first())
        .copied()
}

/// What a violating move shows: refuted at a crossing state, or unknown
/// with why the crossing could not be ruled out.
struct ShownViolation {
    verdict: Verdict,
    witness: Option<Witness>,
    detail: String,
}

fn shown_violation(
    design: &Design,
    abs: &Abstraction,
    leaf: usize,
    m: &Move,
    order: &str,
) -> ShownViolation {
    let name = &design.model.leaves[leaf].name;
    let Target::Part(d) = m.target else {
        unreachable!("only part targets are violations")
    };
    let to = &abs.parts[d];
    let into = if to.root == Status::Failure {
        "F_0 (the tree fails there)".to_string()
    } else {
        format!(
            "Ω({}), which is not ≥_f {name} in {order}",
            design.model.leaves[to.leaf].name
        )
    };
    let surface = design.model.show(m.crossed.term);
    // H1 is about the leaf's own field f(x, u_i(x)): a certified escape
    // under it refutes, even where the closed loop would slide.
    let answer = match &m.escape {
        Some(w) => Answer::Yes(w.clone()),
        None => m.answer.clone(),
    };
    match &answer {
        Answer::Yes(w) => {
            let rate = crossing_rate(design, leaf, m, &w.state);
            let detail = format!("at {}: on the surface of `{surface}`, {rate}: the controller of `{name}` drives the state out of Λ_{name} into {into}", format_state(design, &w.state));
            ShownViolation {
                verdict: Verdict::Refuted,
                witness: Some(w.clone()),
                detail,
            }
        }
        other => {
            let why = if let Answer::Maybe(r) = other {
                r.to_string()
            } else {
                String::new()
            };
            let detail = format!("could not rule out that the controller of `{name}` crosses `{surface}` into {into}: {why}");
            ShownViolation {
                verdict: Verdict::Unknown,
                witness: None,
                detail,
            }
        }
    }
}

/// "d/dt g = 0.072 > 0" at a witness, for the crossed surface g under the
/// leaf's actual field.
pub(super) fn crossing_rate(design: &Design, leaf: usize, m: &Move, w: &[f64]) -> String {
    let field = design.closed_loop(leaf);
    let pool = &design.model.pool;
    let l1 = match crate::dynamics::lie::lie(pool, m.crossed.g, &field, &design.model.states) {
        Ok(l1) => l1,
        Err(stop) => {
            return format!(
                "d/dt ({}) not computed: {stop}",
                design.model.show(m.crossed.g)
            )
        }
    };
    let vars = crate::dynamics::abstraction::state_vars(design, w);
    let rate = crate::expr::Program::compile(pool, &[l1]).eval(&vars)[0];
    let g = design.model.show(m.crossed.g);
    let cmp = if rate > 0.0 {
        ">"
    } else if rate < 0.0 {
        "<"
    } else {
        "="
    };
    // The f64 value in its shortest form: rounding it to a few digits
    // could print `0.0000 > 0` for a small rate.
    format!(
        "d/dt ({g}) = {} {cmp} 0",
        crate::expr::decimal::shortest(rate)
    )
}

/// Theorem 4's bounds over L = P.
#[derive(Clone, Debug)]
pub struct Bounds {
    /// Leaves on the longest chain of ≤_f.
    pub n: usize,
    /// The largest Σ τ over a chain, when every τ is known.
    pub t_prime: Option<f64>,
    pub t_prime_verdict: Verdict,
    /// Per leaf of P: N and t′ for chains starting there.
    pub per_leaf: Vec<LeafChains>,
}

/// The longest chains of ≤_f from one leaf.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeafChains {
    /// The model leaf the chains start at.
    pub leaf: usize,
    /// Most leaves on a chain of the strict order starting here.
    pub n: usize,
    /// The largest Σ τ over those chains rounded upward; `None` if any
    /// leaf reachable on a chain has an unknown τ.
    pub t_prime: Option<f64>,
}

/// N and t′ from the order and the exit times (`tau[k]`: value and verdict).
///
/// t′ is an upper bound: sums are rounded upward, and a τ that is unknown
/// (no value, NaN, infinite, or a verdict other than proved or assumed) on
/// any chain makes that chain's t′ unknown, and so the global t′. The
/// verdict of t′ is unknown unless `premises_hold` (Theorem 2 and H1,
/// acyclicity, sinks and domain invariance all proved).
pub(super) fn bounds(
    order: &[Vec<bool>],
    active: &[usize],
    tau: &[(Option<f64>, Verdict)],
    premises_hold: bool,
) -> Bounds {
    let known_tau = |k: usize| {
        tau.get(k)
            .filter(|t| matches!(t.1, Verdict::Proved | Verdict::Assumed))
            .and_then(|t| t.0)
            .and_then(super::upward::finite)
    };
    let chains = Chains::new(order, active, &known_tau, &|_| 0.0).per_leaf();
    let n = chains.iter().map(|c| c.n).max().unwrap_or(0);
    let t_prime = chains
        .iter()
        .map(|c| c.t_prime)
        .try_fold(0f64, |acc, t| t.map(|t| acc.max(t)))
        .and_then(super::upward::finite);
    let verdicts: Vec<Verdict> = active
        .iter()
        .map(|&k| tau.get(k).map_or(Verdict::Unknown, |t| t.1))
        .collect();
    let t_prime_verdict = if !premises_hold
        || t_prime.is_none()
        || verdicts
            .iter()
            .any(|v| !matches!(v, Verdict::Proved | Verdict::Assumed))
    {
        Verdict::Unknown
    } else if verdicts.contains(&Verdict::Assumed) {
        Verdict::Assumed
    } else {
        Verdict::Proved
    };
    Bounds {
        n,
        t_prime,
        t_prime_verdict,
        per_leaf: chains,
    }
}

/// The chains of the strict part of an order `le` among some leaves: the
/// one longest-chain computation, read by the bounds (N and t′ per start
/// leaf) and by the chain the prepares graph draws, so the two cannot
/// disagree. `le` is transitive (a reachability relation), so an
/// element's strict successors are a strict subset of its predecessors'
/// and sorting by their number is a topological order.
pub(crate) struct Chains {
    /// The start leaves: those of `among` inside `le`, in `among`'s order.
    starts: Vec<usize>,
    /// Per leaf: the most leaves on a chain starting there.
    count: Vec<usize>,
    /// Per leaf: the largest Σ τ over those chains rounded upward (`None`
    /// if any leaf reachable on a chain has an unknown τ).
    total: Vec<Option<f64>>,
    /// Per leaf: Σ weight along its drawn chain (most leaves, ties broken
    /// by the larger Σ weight, then the earlier successor in `among`) and
    /// the next leaf on it.
    drawn: Vec<f64>,
    next: Vec<Option<usize>>,
}

impl Chains {
    /// The chains among `among`; `tau` gives the τ that t′ sums (`None`:
    /// unknown), `weight` what breaks ties between drawn chains (a value
    /// that is not finite counts 0).
    pub(crate) fn new(
        le: &[Vec<bool>],
        among: &[usize],
        tau: &dyn Fn(usize) -> Option<f64>,
        weight: &dyn Fn(usize) -> f64,
    ) -> Chains {
        let n = le.len();
        let strict = |i: usize, j: usize| i != j && le[i][j] && !le[j][i];
        let successors = |i: usize| -> Vec<usize> {
            among
                .iter()
                .copied()
                .filter(|&j| j < n && strict(i, j))
                .collect()
        };
        let starts: Vec<usize> = among.iter().copied().filter(|&i| i < n).collect();
        // Each leaf's successors once: sorting by a key that recomputed
        // them made this O(K² log K) on a K-sequence.
        let mut succ: Vec<Vec<usize>> = vec![Vec::new(); n];
        for &i in &starts {
            succ[i] = successors(i);
        }
        let mut order = starts.clone();
        order.sort_by_key(|&i| succ[i].len());
        let mut chains = Chains {
            starts,
            count: vec![0; n],
            total: vec![None; n],
            drawn: vec![0.0; n],
            next: vec![None; n],
        };
        for &i in &order {
            let (mut best_c, mut best_t) = (0usize, Some(0f64));
            let (mut top_w, mut top_next) = (0.0, None);
            for &j in &succ[i] {
                let c = chains.count[j];
                if c > best_c || (c == best_c && chains.drawn[j] > top_w) {
                    (top_w, top_next) = (chains.drawn[j], Some(j));
                }
                best_c = best_c.max(c);
                best_t = best_t.zip(chains.total[j]).map(|(a, b)| a.max(b));
            }
            chains.count[i] = best_c + 1;
            chains.total[i] = best_t
                .zip(tau(i))
                .map(|(a, b)| super::upward::upper_add(a, b))
                .and_then(super::upward::finite);
            let w = weight(i);
            chains.drawn[i] = top_w + if w.is_finite() { w } else { 0.0 };
            chains.next[i] = top_next;
        }
        chains
    }

    /// N and t′ per start leaf.
    fn per_leaf(&self) -> Vec<LeafChains> {
        self.starts
            .iter()
            .map(|&i| LeafChains {
                leaf: i,
                n: self.count[i],
                t_prime: self.total[i],
            })
            .collect()
    }

    /// A longest chain, first to last: most leaves, ties broken by the
    /// larger Σ weight, then by the earlier start in `among`.
    pub(crate) fn longest(&self) -> Vec<usize> {
        let mut start: Option<usize> = None;
        for &i in &self.starts {
            let better = start.is_none_or(|b| {
                let (c, bc) = (self.count[i], self.count[b]);
                c > bc || (c == bc && self.drawn[i] > self.drawn[b])
            });
            if better {
                start = Some(i);
            }
        }
        let mut chain = Vec::new();
        let mut at = start;
        while let Some(i) = at {
            chain.push(i);
            at = self.next[i];
        }
        chain
    }
}
