//! The behavior tree as an ordered tree (V, ≤_S, ≤_P): pre-order ids with
//! the root 0, the parent map p, sibling order, the uncle relations and the
//! success/failure pathways (Definition 6, corrected, with decorators).
//!
//! Invariants: node ids are pre-order positions, so a parent's id is less
//! than its children's and siblings are numbered left to right; leaf `k` of
//! the model is the k-th leaf in pre-order.

mod exec;

pub use crate::spec::{CompositeKind, DecoratorKind};
use crate::spec::{LeafKind, Model, NodeSpec};

/// A vertex of the tree, by pre-order position.
pub type NodeId = usize;

/// A status r_i(x) ∈ {R, S, F} (Definition 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Status {
    Running,
    Success,
    Failure,
}

impl Status {
    pub const ALL: [Status; 3] = [Status::Running, Status::Success, Status::Failure];

    pub fn name(self) -> &'static str {
        match self {
            Status::Running => "running",
            Status::Success => "success",
            Status::Failure => "failure",
        }
    }
}

impl DecoratorKind {
    /// The decorator's status given its child's.
    pub fn map(self, s: Status) -> Status {
        match (self, s) {
            (_, Status::Running) => Status::Running,
            (DecoratorKind::Not, Status::Success) => Status::Failure,
            (DecoratorKind::Not, Status::Failure) => Status::Success,
            (DecoratorKind::ForceSuccess, _) => Status::Success,
            (DecoratorKind::ForceFailure, _) => Status::Failure,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NodeKind {
    Composite(CompositeKind),
    Decorator(DecoratorKind),
    /// Leaf `k` of the model.
    Leaf(usize, LeafKind),
}

impl NodeKind {
    pub fn name(self) -> &'static str {
        match self {
            NodeKind::Composite(CompositeKind::Sequence) => "sequence",
            NodeKind::Composite(CompositeKind::Fallback) => "fallback",
            NodeKind::Decorator(DecoratorKind::Not) => "not",
            NodeKind::Decorator(DecoratorKind::ForceSuccess) => "force_success",
            NodeKind::Decorator(DecoratorKind::ForceFailure) => "force_failure",
            NodeKind::Leaf(_, LeafKind::Action) => "action",
            NodeKind::Leaf(_, LeafKind::Condition) => "condition",
        }
    }
}

#[derive(Clone, Debug)]
pub struct TreeNode {
    pub kind: NodeKind,
    /// The leaf name, the composite's `name`, or `<kind>#<id>`.
    pub name: String,
    pub parent: Option<NodeId>,
    /// The node's position among its parent's children (0 for the root).
    pub sibling: usize,
    pub children: Vec<NodeId>,
    /// JSON path in the spec.
    pub path: String,
}

#[derive(Clone, Debug)]
pub struct Tree {
    nodes: Vec<TreeNode>,
    /// Node id of each model leaf.
    leaf_nodes: Vec<NodeId>,
}

/// Which of a node's statuses reach the root without a right uncle taking
/// over the execution (the general form of the pathways of Definition 6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Terminal {
    pub running: bool,
    pub success: bool,
    pub failure: bool,
}

impl Terminal {
    pub fn contains(self, s: Status) -> bool {
        match s {
            Status::Running => self.running,
            Status::Success => self.success,
            Status::Failure => self.failure,
        }
    }
}

impl Tree {
    pub fn build(model: &Model) -> Tree {
        let mut tree = Tree {
            nodes: Vec::new(),
            leaf_nodes: vec![0; model.leaves.len()],
        };
        tree.add(&model.tree, None, model);
        tree
    }

    fn add(&mut self, spec: &NodeSpec, parent: Option<NodeId>, model: &Model) -> NodeId {
        let id = self.nodes.len();
        let (kind, name, path) = match spec {
            NodeSpec::Leaf { leaf, path } => (
                NodeKind::Leaf(*leaf, model.leaves[*leaf].kind),
                Some(model.leaves[*leaf].name.clone()),
                path,
            ),
            NodeSpec::Composite {
                kind, name, path, ..
            } => (NodeKind::Composite(*kind), name.clone(), path),
            NodeSpec::Decorator {
                kind, name, path, ..
            } => (NodeKind::Decorator(*kind), name.clone(), path),
        };
        let name = name.unwrap_or_else(|| format!("{}#{id}", kind.name()));
        // Earlier siblings are already in the parent's list.
        let sibling = parent.map_or(0, |p| self.nodes[p].children.len());
        self.nodes.push(TreeNode {
            kind,
            name,
            parent,
            sibling,
            children: vec![],
            path: path.clone(),
        });
        if let NodeKind::Leaf(k, _) = kind {
            self.leaf_nodes[k] = id;
        }
        let children: Vec<&NodeSpec> = match spec {
            NodeSpec::Leaf { .. } => vec![],
            NodeSpec::Composite { children, .. } => children.iter().collect(),
            NodeSpec::Decorator { child, .. } => vec![child],
        };
        for c in children {
            let cid = self.add(c, Some(id), model);
            self.nodes[id].children.push(cid);
        }
        id
    }

    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    pub fn node(&self, i: NodeId) -> &TreeNode {
        &self.nodes[i]
    }

    pub fn nodes(&self) -> &[TreeNode] {
        &self.nodes
    }

    /// The node of model leaf `k`.
    pub fn leaf_node(&self, k: usize) -> NodeId {
        self.leaf_nodes[k]
    }

    pub fn leaf_count(&self) -> usize {
        self.leaf_nodes.len()
    }

    /// Looks a node up by its name.
    pub fn find(&self, name: &str) -> Option<NodeId> {
        self.nodes.iter().position(|n| n.name == name)
    }

    /// `a` and then its ancestors up to the root.
    pub fn ancestors_or_self(&self, a: NodeId) -> impl Iterator<Item = NodeId> + '_ {
        std::iter::successors(Some(a), |&n| self.nodes[n].parent)
    }

    /// The siblings of `a` to its left, nearest last.
    pub fn left_siblings(&self, a: NodeId) -> &[NodeId] {
        match self.nodes[a].parent {
            None => &[],
            Some(p) => &self.nodes[p].children[..self.nodes[a].sibling],
        }
    }

    /// The siblings of `a` to its right.
    pub fn right_siblings(&self, a: NodeId) -> &[NodeId] {
        match self.nodes[a].parent {
            None => &[],
            // By position, not by search: a search made every pathway
            // question linear in the number of siblings (a 40 000-leaf
            // fallback took minutes in `ctbt regions`).
            Some(p) => &self.nodes[p].children[self.nodes[a].sibling + 1..],
        }
    }

    /// { j : j <_LU i }: left siblings of i and of its ancestors (§III-A).
    pub fn left_uncles(&self, i: NodeId) -> Vec<NodeId> {
        let mut out: Vec<NodeId> = self
            .ancestors_or_self(i)
            .flat_map(|a| self.left_siblings(a).iter().copied())
            .collect();
        out.sort_unstable();
        out
    }

    /// { j : j >_RU i }: right siblings of i and of its ancestors.
    pub fn right_uncles(&self, i: NodeId) -> Vec<NodeId> {
        let mut out: Vec<NodeId> = self
            .ancestors_or_self(i)
            .flat_map(|a| self.right_siblings(a).iter().copied())
            .collect();
        out.sort_unstable();
        out
    }

    /// Which statuses of `i` are passed to the root rather than handed to a
    /// right uncle. Without decorators this is Definition 6 with the
    /// corrected negation (DESIGN.md §1): S is terminal iff no right uncle
    /// has a Sequence parent, F iff none has a Fallback parent. Decorators
    /// rename the status on the way up (`not` swaps S and F, ...).
    pub fn terminal(&self, i: NodeId) -> Terminal {
        let reaches_root = |start: Status| {
            let mut status = start;
            let mut node = i;
            while let Some(p) = self.nodes[node].parent {
                let last = self.right_siblings(node).is_empty();
                match self.nodes[p].kind {
                    NodeKind::Decorator(d) => status = d.map(status),
                    NodeKind::Composite(CompositeKind::Sequence)
                        if status == Status::Success && !last =>
                    {
                        return false
                    }
                    NodeKind::Composite(CompositeKind::Fallback)
                        if status == Status::Failure && !last =>
                    {
                        return false
                    }
                    _ => {}
                }
                node = p;
            }
            true
        };
        Terminal {
            running: reaches_root(Status::Running),
            success: reaches_root(Status::Success),
            failure: reaches_root(Status::Failure),
        }
    }

    /// i ∈ 𝔖 (eq. 10, corrected).
    pub fn success_pathway(&self, i: NodeId) -> bool {
        self.terminal(i).success
    }

    /// i ∈ 𝔉 (eq. 11, corrected).
    pub fn failure_pathway(&self, i: NodeId) -> bool {
        self.terminal(i).failure
    }
}

#[cfg(test)]
mod tests;
