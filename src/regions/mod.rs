//! Region algebra: R/S/F of every node (Lemmas 1–2 and decorators), the
//! influence regions I_i (Definition 5) and operating regions Ω_i
//! (Definition 7), as shared formulas.
//!
//! Formulas are built over one boolean flag per leaf status (R_k, S_k, F_k)
//! so they print the way the paper writes them; [`Regions::lower`] turns
//! them into state-space predicates. Prefixes (∩_{l<k} S_l) are built once
//! per composite and shared, so formula size is linear in the tree size.
//!
//! Invariant: nothing here evaluates or solves; `regions` only builds terms.

use crate::expr::{ExprId, ExprPool, VarId, VarKind};
use crate::spec::{LeafKind, Model};
use crate::tree::{CompositeKind, DecoratorKind, NodeKind, Status, Tree};
use std::collections::HashMap;

/// The three metadata regions of one node (eq. 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Metadata {
    pub running: ExprId,
    pub success: ExprId,
    pub failure: ExprId,
}

impl Metadata {
    pub fn get(&self, s: Status) -> ExprId {
        match s {
            Status::Running => self.running,
            Status::Success => self.success,
            Status::Failure => self.failure,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Regions {
    /// Per node, over the leaf flags.
    pub metadata: Vec<Metadata>,
    /// I_i per node (eq. 9).
    pub influence: Vec<ExprId>,
    /// Ω_i per node (eq. 12).
    pub operating: Vec<ExprId>,
    /// Flag → the leaf predicate it stands for.
    lowering: HashMap<VarId, ExprId>,
}

impl Regions {
    /// Builds every node's regions in `pool` (which gains the leaf flags).
    pub fn compute(model: &Model, tree: &Tree, pool: &mut ExprPool) -> Regions {
        let mut lowering = HashMap::new();
        let leaf_regions: Vec<Metadata> = model
            .leaves
            .iter()
            .map(|leaf| leaf_metadata(leaf, pool, &mut lowering))
            .collect();
        let n = tree.len();
        let placeholder = pool.bool(false);
        let mut metadata = vec![
            Metadata {
                running: placeholder,
                success: placeholder,
                failure: placeholder
            };
            n
        ];
        for i in (0..n).rev() {
            let node = tree.node(i);
            let kids: Vec<Metadata> = node.children.iter().map(|&c| metadata[c]).collect();
            metadata[i] = match node.kind {
                NodeKind::Leaf(k, _) => leaf_regions[k],
                NodeKind::Decorator(d) => decorate(d, kids[0], pool),
                NodeKind::Composite(kind) => compose(kind, &kids, pool),
            };
        }
        let mut influence = vec![pool.bool(true); n];
        for i in 0..n {
            let node = tree.node(i);
            let NodeKind::Composite(kind) = node.kind else {
                if let Some(&c) = node.children.first() {
                    influence[c] = influence[i];
                }
                continue;
            };
            let mut prefix = influence[i];
            for &c in &node.children {
                influence[c] = prefix;
                let pass = if kind == CompositeKind::Sequence {
                    metadata[c].success
                } else {
                    metadata[c].failure
                };
                prefix = pool.and([prefix, pass]);
            }
        }
        let operating = (0..n)
            .map(|i| operating_region(influence[i], metadata[i], tree.terminal(i), pool))
            .collect();
        Regions {
            metadata,
            influence,
            operating,
            lowering,
        }
    }

    /// The state-space predicate of a region formula.
    pub fn lower(&self, pool: &ExprPool, e: ExprId) -> ExprId {
        self.lower_all(pool, &[e])[0]
    }

    /// Lowers several formulas sharing one substitution pass.
    pub fn lower_all(&self, pool: &ExprPool, es: &[ExprId]) -> Vec<ExprId> {
        pool.substitute_all(es, &|v| self.lowering.get(&v).copied())
    }
}

/// Ω_i (eq. 12): I_i restricted to the statuses of i that reach the root.
/// R_i, S_i, F_i partition the space (by construction for leaves, by
/// Lemmas 1–2 above them), so a withheld status whose region is literally
/// empty restricts nothing; when every withheld one is, Ω_i = I_i.
fn operating_region(
    influence: ExprId,
    m: Metadata,
    t: crate::tree::Terminal,
    pool: &ExprPool,
) -> ExprId {
    let withheld_nonempty = Status::ALL
        .iter()
        .any(|s| !t.contains(*s) && pool.as_bool(m.get(*s)) != Some(false));
    if !withheld_nonempty {
        return influence;
    }
    let allowed: Vec<ExprId> = Status::ALL
        .iter()
        .filter(|s| t.contains(**s))
        .map(|s| m.get(*s))
        .collect();
    let allowed = pool.or(allowed);
    pool.and([influence, allowed])
}

/// Leaf regions: S = success, F = failure ∧ ¬success, R = neither (success
/// wins where the predicates overlap; `leaf.partition` reports overlaps).
/// A condition has R = ∅ and F = ¬S.
fn leaf_metadata(
    leaf: &crate::spec::Leaf,
    pool: &mut ExprPool,
    lowering: &mut HashMap<VarId, ExprId>,
) -> Metadata {
    let mut flag = |pool: &mut ExprPool, letter: &str, meaning: ExprId| {
        let v = pool.add_var(&format!("{letter}({})", leaf.name), VarKind::Flag);
        lowering.insert(v, meaning);
        pool.var_ref(v)
    };
    // A predicate that is literally `false` gives an empty region, not a
    // flag, so Ω prints as the paper writes it (eq. 24: Ω_1 = R_1).
    let success = match pool.as_bool(leaf.success) {
        Some(b) => pool.bool(b),
        None => flag(pool, "S", leaf.success),
    };
    if leaf.kind == LeafKind::Condition {
        let failure = pool.not(success);
        return Metadata {
            running: pool.bool(false),
            success,
            failure,
        };
    }
    let not_success = pool.not(leaf.success);
    let fail_meaning = pool.and([leaf.failure, not_success]);
    let failure = match pool.as_bool(fail_meaning) {
        Some(b) => pool.bool(b),
        None => flag(pool, "F", fail_meaning),
    };
    let not_failure = pool.not(leaf.failure);
    let run_meaning = pool.and([not_success, not_failure]);
    let running = flag(pool, "R", run_meaning);
    Metadata {
        running,
        success,
        failure,
    }
}

fn decorate(d: DecoratorKind, c: Metadata, pool: &ExprPool) -> Metadata {
    match d {
        DecoratorKind::Not => Metadata {
            running: c.running,
            success: c.failure,
            failure: c.success,
        },
        DecoratorKind::ForceSuccess => Metadata {
            running: c.running,
            success: pool.or([c.success, c.failure]),
            failure: pool.bool(false),
        },
        DecoratorKind::ForceFailure => Metadata {
            running: c.running,
            success: pool.bool(false),
            failure: pool.or([c.success, c.failure]),
        },
    }
}

/// Lemma 1 (Sequence, eq. 7) and Lemma 2 (Fallback, eq. 8).
fn compose(kind: CompositeKind, kids: &[Metadata], pool: &ExprPool) -> Metadata {
    let mut prefix = pool.bool(true);
    let (mut running, mut stop) = (Vec::new(), Vec::new());
    for k in kids {
        let (pass, halt) = match kind {
            CompositeKind::Sequence => (k.success, k.failure),
            CompositeKind::Fallback => (k.failure, k.success),
        };
        running.push(pool.and([k.running, prefix]));
        stop.push(pool.and([halt, prefix]));
        prefix = pool.and([prefix, pass]);
    }
    let running = pool.or(running);
    let stop = pool.or(stop);
    match kind {
        CompositeKind::Sequence => Metadata {
            running,
            success: prefix,
            failure: stop,
        },
        CompositeKind::Fallback => Metadata {
            running,
            success: stop,
            failure: prefix,
        },
    }
}

#[cfg(test)]
mod tests;
