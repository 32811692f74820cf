//! The validated design: names bound, expressions parsed and type-checked.
//! Later stages read this and never see raw JSON.

use super::diag::Diagnostic;
use super::source::SourceMap;
use crate::expr::{ExprId, ExprPool, Node, Op1, VarId};
use std::collections::HashMap;

/// A validated spec.
#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub description: Option<String>,
    /// The file it was read from, as given (for diagnostics and reports).
    pub file: String,
    pub pool: ExprPool,
    /// State variables x, in the spec's order.
    pub states: Vec<VarId>,
    /// Control inputs u, in the spec's order.
    pub inputs: Vec<VarId>,
    /// f(x, u), one term per state (same order as `states`).
    pub dynamics: Vec<ExprId>,
    /// The idle controller, one term per input.
    pub idle: Vec<ExprId>,
    /// Per state: the domain box, if given.
    pub domain: Vec<Option<(f64, f64)>>,
    /// Per state: an angle that wraps around its box.
    pub periodic: Vec<bool>,
    pub constraint: Option<ExprId>,
    /// Leaves in the order the tree uses them (pre-order).
    pub leaves: Vec<Leaf>,
    pub tree: NodeSpec,
    /// A claimed order ≤_f as (before, after) leaf indices.
    pub prepares: Vec<(usize, usize)>,
    pub source: SourceMap,
    /// Non-fatal findings (unused leaves, ...).
    pub warnings: Vec<Diagnostic>,
    /// How the user wrote each term the spec gives whole (a predicate, a
    /// control, ...: its text; a define: its name), for messages. Terms are
    /// shared, so a term written twice keeps its first spelling.
    pub written: HashMap<ExprId, String>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LeafKind {
    Action,
    /// success = e, failure = not e, no running region, idle controller.
    Condition,
}

#[derive(Clone, Debug)]
pub struct Leaf {
    pub name: String,
    pub kind: LeafKind,
    /// u_i, one term per input (idle where the leaf gives none).
    pub control: Vec<ExprId>,
    pub success: ExprId,
    pub failure: ExprId,
    /// The running predicate when the spec gives one (checked, not trusted).
    pub running: Option<ExprId>,
    pub exit_time: Option<ExitTime>,
    /// JSON path of the leaf's definition (`leaves.heat`).
    pub path: String,
}

/// A Lyapunov-like certificate for an exit time.
#[derive(Clone, Debug)]
pub struct Certificate {
    pub v: ExprId,
    pub rate: f64,
    pub bounds: Option<(f64, f64)>,
}

#[derive(Clone, Debug)]
pub enum ExitTime {
    Assume(f64),
    Progress(Certificate),
    Decay(Certificate),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CompositeKind {
    Sequence,
    Fallback,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DecoratorKind {
    /// Swaps success and failure.
    Not,
    /// Failure becomes success.
    ForceSuccess,
    /// Success becomes failure.
    ForceFailure,
}

/// The tree as the spec describes it (the tree stage numbers it).
#[derive(Clone, Debug)]
pub enum NodeSpec {
    Leaf {
        leaf: usize,
        path: String,
    },
    Composite {
        kind: CompositeKind,
        name: Option<String>,
        children: Vec<NodeSpec>,
        path: String,
    },
    Decorator {
        kind: DecoratorKind,
        name: Option<String>,
        child: Box<NodeSpec>,
        path: String,
    },
}

impl Model {
    pub fn state_names(&self) -> Vec<&str> {
        self.states
            .iter()
            .map(|v| self.pool.var(*v).name.as_str())
            .collect()
    }

    pub fn input_names(&self) -> Vec<&str> {
        self.inputs
            .iter()
            .map(|v| self.pool.var(*v).name.as_str())
            .collect()
    }

    /// Every leaf's success and failure predicate, in leaf order
    /// (`[S_0, F_0, S_1, F_1, ...]`): the terms all region formulas are built from.
    pub fn leaf_predicates(&self) -> Vec<ExprId> {
        self.leaves
            .iter()
            .flat_map(|l| [l.success, l.failure])
            .collect()
    }

    pub fn leaf_index(&self, name: &str) -> Option<usize> {
        self.leaves.iter().position(|l| l.name == name)
    }

    /// `e` for a message: as the user wrote it when the spec gives it whole
    /// (`b >= need`, not the define expanded), or its negation (a
    /// condition's failure); otherwise printed from the term. Only the
    /// text differs: the term is the one analysed either way.
    pub fn show(&self, e: ExprId) -> String {
        if let Some(text) = self.written.get(&e) {
            return text.clone();
        }
        if let Node::Unary(Op1::Not, inner) = self.pool.node(e) {
            if let Some(text) = self.written.get(inner) {
                let name = text.chars().all(|c| c.is_alphanumeric() || c == '_');
                return if name {
                    format!("not {text}")
                } else {
                    format!("not ({text})")
                };
            }
        }
        // A derived term (a surface, a Lie derivative): its subterms that
        // are defines keep their names.
        self.pool
            .display_named(e, &|t| self.written.get(&t).map(String::as_str))
    }
}
