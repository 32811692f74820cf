//! Pointwise evaluation of a design: leaf statuses, every node's status and
//! the active leaf by direct execution (Definitions 3–4), and membership in
//! the operating regions Ω_k from their formulas (Theorem 2 says these agree).
//!
//! The formulas are compiled once (see `expr::compile`), and the tree's
//! execution is flattened once (`Execution`, tested against
//! [`Tree::statuses`] and [`Tree::active_leaf`]); [`PointEvaluator::evaluate`]
//! does not allocate.
//!
//! At scale, `report::rows::stream` reads states one at a time
//! (`spec::states::StateReader`: JSON lines or CSV, or a JSON array) and
//! writes a row per state as it goes (`report::rows::RowWriter`), so memory
//! does not grow with the number of states. Evaluation itself knows no
//! file format.

use crate::design::Design;
use crate::expr::{ExprId, Program, VarKind};
use crate::tree::{CompositeKind, DecoratorKind, NodeKind, Status, Tree};

pub struct PointEvaluator {
    program: Program,
    /// The leaf predicates alone, for [`PointEvaluator::evaluate_statuses`].
    predicates: Program,
    regs: Vec<f64>,
    vars: Vec<f64>,
    /// Pool variable index of each state.
    state_vars: Vec<usize>,
    tree: Tree,
    execution: Execution,
    /// Registers of each leaf's success and failure predicates in `program`
    /// and in `predicates`.
    leaf_regs: Vec<[u32; 2]>,
    predicate_regs: Vec<[u32; 2]>,
    /// Register of each leaf's Ω in `program`.
    omega_regs: Vec<usize>,
}

/// What holds at one state.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub leaf_status: Vec<Status>,
    pub node_status: Vec<Status>,
    /// The leaf that direct execution selects.
    pub active: usize,
    /// Leaves whose Ω formula holds (Theorem 2: exactly `[active]`).
    pub operating: Vec<usize>,
}

impl Point {
    pub fn new(design: &Design) -> Point {
        Point {
            leaf_status: vec![Status::Running; design.tree.leaf_count()],
            node_status: vec![Status::Running; design.tree.len()],
            active: 0,
            operating: Vec::with_capacity(4),
        }
    }
}

impl PointEvaluator {
    pub fn new(design: &Design) -> PointEvaluator {
        let omegas = design.leaf_operating_predicates();
        let mut roots: Vec<ExprId> = design.model.leaf_predicates();
        let leaves = design.model.leaves.len();
        let pool = &design.model.pool;
        let predicates = Program::compile(pool, &roots);
        roots.extend(omegas);
        let program = Program::compile(pool, &roots);
        let pairs = |p: &Program| {
            (0..leaves)
                .map(|k| [2 * k, 2 * k + 1].map(|j| p.output_register(j) as u32))
                .collect()
        };
        PointEvaluator {
            regs: vec![0.0; program.slots().max(predicates.slots())],
            vars: parameter_values(design),
            state_vars: design.model.states.iter().map(|v| v.index()).collect(),
            tree: design.tree.clone(),
            execution: Execution::new(&design.tree),
            leaf_regs: pairs(&program),
            predicate_regs: pairs(&predicates),
            omega_regs: (0..leaves)
                .map(|k| program.output_register(2 * leaves + k))
                .collect(),
            program,
            predicates,
        }
    }

    /// Evaluates at `state` (in the model's state order) into `out`: the
    /// statuses and active leaf by direct execution, and `operating` from
    /// the Ω formulas.
    pub fn evaluate(&mut self, state: &[f64], out: &mut Point) {
        self.load(state);
        self.program.run(&self.vars, &mut self.regs);
        self.execute(&self.leaf_regs, out);
        out.operating.clear();
        for (k, &r) in self.omega_regs.iter().enumerate() {
            if self.regs[r] != 0.0 {
                out.operating.push(k);
            }
        }
    }

    /// As [`PointEvaluator::evaluate`] without the Ω formulas: leaves
    /// `out.operating` empty.
    pub fn evaluate_statuses(&mut self, state: &[f64], out: &mut Point) {
        self.load(state);
        self.predicates.run(&self.vars, &mut self.regs);
        self.execute(&self.predicate_regs, out);
        out.operating.clear();
    }

    fn load(&mut self, state: &[f64]) {
        for (&slot, &x) in self.state_vars.iter().zip(state) {
            self.vars[slot] = x;
        }
    }

    /// Leaf statuses from the predicates in `leaf_regs`, then every node's
    /// status and the active leaf.
    fn execute(&self, leaf_regs: &[[u32; 2]], out: &mut Point) {
        assert_eq!(
            out.leaf_status.len(),
            leaf_regs.len(),
            "a Point of another design"
        );
        let leaves = out
            .leaf_status
            .iter_mut()
            .zip(leaf_regs)
            .zip(&self.execution.leaf_nodes);
        for ((status, &[s, f]), &node) in leaves {
            let holds = |r: u32| usize::from(self.regs[r as usize] != 0.0);
            // A table lookup, not branches: statuses vary from state to state.
            *status = LEAF_STATUS[holds(s) | holds(f) << 1];
            out.node_status[node] = *status;
        }
        self.execution.internal_statuses(&mut out.node_status);
        out.active = self.tree.active_leaf(&out.node_status);
    }
}

/// Direct execution of Definitions 3–4 as [`Tree::statuses`] computes it,
/// flattened for speed: the internal nodes grouped by height (children
/// before parents) and, within a height, by number of children, so each
/// group is one loop with a fixed, unrolled fold per node and no
/// data-dependent branch.
///
/// A composite's status is its first child's status that is not the pass
/// status (S for a Sequence, F for a Fallback), else the pass status:
/// folding the children from the right, `acc = if s != pass { s } else
/// { acc }` from `acc = pass` gives exactly that, with one conditional
/// move per child. A decorator folds with pass R, which makes `acc` its
/// child's status, and then maps it by [`MAP`].
struct Execution {
    groups: Vec<Group>,
    /// Internal nodes in group order.
    internal: Vec<Internal>,
    /// Each internal node's children, last child first, `arity` per node
    /// in group order.
    kids: Vec<u32>,
    /// Node of each model leaf.
    leaf_nodes: Vec<usize>,
}

/// `len` consecutive internal nodes with `arity` children each.
#[derive(Clone, Copy, Debug)]
struct Group {
    arity: usize,
    len: usize,
}

#[derive(Clone, Copy, Debug)]
struct Internal {
    node: u32,
    /// The status index that passes to the next child.
    pass: u32,
    /// `4 * rule`: the node's row of [`MAP`].
    map: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Rule {
    Composite,
    Not,
    ForceSuccess,
    ForceFailure,
}

use Status::{Failure as F, Running as R, Success as S};

/// `MAP[4 * rule + acc]`: a node's status from its fold (identity for
/// composites; padded so an index masked with 15 needs no bounds check).
static MAP: [Status; 16] = [R, S, F, R, R, F, S, R, R, S, S, R, R, F, F, R];

impl Execution {
    fn new(tree: &Tree) -> Execution {
        let n = tree.len();
        let mut height = vec![0usize; n];
        let mut nodes = Vec::new();
        for (i, node) in tree.nodes().iter().enumerate().rev() {
            let (rule, pass) = match node.kind {
                NodeKind::Leaf(..) => continue,
                NodeKind::Composite(CompositeKind::Sequence) => (Rule::Composite, S),
                NodeKind::Composite(CompositeKind::Fallback) => (Rule::Composite, F),
                NodeKind::Decorator(DecoratorKind::Not) => (Rule::Not, R),
                NodeKind::Decorator(DecoratorKind::ForceSuccess) => (Rule::ForceSuccess, R),
                NodeKind::Decorator(DecoratorKind::ForceFailure) => (Rule::ForceFailure, R),
            };
            let kids = &node.children;
            assert!(
                !kids.is_empty() && kids.iter().all(|&c| c > i),
                "children follow their parent in pre-order"
            );
            height[i] = 1 + kids.iter().map(|&c| height[c]).max().unwrap_or(0);
            let internal = Internal {
                node: i as u32,
                pass: pass as u32,
                map: 4 * rule as u32,
            };
            nodes.push((height[i], kids.len(), internal, kids));
        }
        // Children have smaller heights, so any order by height computes
        // them first; the sort is stable, so a group stays in reverse
        // pre-order.
        nodes.sort_by_key(|&(h, arity, ..)| (h, arity));
        let mut groups: Vec<Group> = Vec::new();
        let (mut internal, mut kids) = (Vec::new(), Vec::new());
        let mut last = None;
        for (h, arity, node, children) in nodes {
            match groups.last_mut() {
                Some(g) if last == Some((h, arity)) => g.len += 1,
                _ => groups.push(Group { arity, len: 1 }),
            }
            last = Some((h, arity));
            internal.push(node);
            kids.extend(children.iter().rev().map(|&c| c as u32));
        }
        Execution {
            groups,
            internal,
            kids,
            leaf_nodes: (0..tree.leaf_count()).map(|k| tree.leaf_node(k)).collect(),
        }
    }

    /// As [`Tree::statuses`], given the leaves' statuses already in `out`.
    fn internal_statuses(&self, out: &mut [Status]) {
        let (mut nodes, mut kids) = (&self.internal[..], &self.kids[..]);
        for g in &self.groups {
            let (these, rest) = nodes.split_at(g.len);
            nodes = rest;
            let (their_kids, rest) = kids.split_at(g.len * g.arity);
            kids = rest;
            match g.arity {
                1 => fold::<1>(these, their_kids, out),
                2 => fold::<2>(these, their_kids, out),
                3 => fold::<3>(these, their_kids, out),
                4 => fold::<4>(these, their_kids, out),
                n => fold_any(n, these, their_kids, out),
            }
        }
    }

    #[cfg(test)]
    fn statuses(&self, leaf_status: &[Status], out: &mut [Status]) {
        for (&node, &s) in self.leaf_nodes.iter().zip(leaf_status) {
            out[node] = s;
        }
        self.internal_statuses(out);
    }
}

/// The fold for nodes of `K` children (see [`Execution`]).
fn fold<const K: usize>(nodes: &[Internal], kids: &[u32], out: &mut [Status]) {
    for (n, kids) in nodes.iter().zip(kids.chunks_exact(K)) {
        let mut acc = n.pass;
        for &c in kids {
            let s = out[c as usize] as u32;
            acc = if s != n.pass { s } else { acc };
        }
        out[n.node as usize] = MAP[(n.map + acc) as usize & 15];
    }
}

fn fold_any(arity: usize, nodes: &[Internal], kids: &[u32], out: &mut [Status]) {
    for (n, kids) in nodes.iter().zip(kids.chunks_exact(arity)) {
        let mut acc = n.pass;
        for &c in kids {
            let s = out[c as usize] as u32;
            acc = if s != n.pass { s } else { acc };
        }
        out[n.node as usize] = MAP[(n.map + acc) as usize & 15];
    }
}

/// Leaf status by `success | failure << 1` (success wins where both
/// predicates hold).
const LEAF_STATUS: [Status; 4] = [
    Status::Running,
    Status::Success,
    Status::Failure,
    Status::Success,
];

/// A variable vector with every parameter's value in place (states and
/// flags are filled in later or never read).
pub fn parameter_values(design: &Design) -> Vec<f64> {
    design
        .model
        .pool
        .vars()
        .iter()
        .map(|v| {
            if let VarKind::Param(p) = v.kind {
                p
            } else {
                0.0
            }
        })
        .collect()
}

/// Controls u_k(x) and closed-loop fields f(x, u_k(x)) of every leaf.
pub struct FieldEvaluator {
    /// Per leaf: outputs are the inputs' controls, then the states' flows.
    programs: Vec<Program>,
    inputs: usize,
    vars: Vec<f64>,
    state_vars: Vec<usize>,
    /// Registers for [`FieldEvaluator::evaluate_into`].
    regs: Vec<f64>,
}

impl FieldEvaluator {
    pub fn new(design: &Design) -> FieldEvaluator {
        let programs = (0..design.model.leaves.len())
            .map(|k| {
                let mut roots = design.model.leaves[k].control.clone();
                roots.extend(design.closed_loop(k));
                Program::compile(&design.model.pool, &roots)
            })
            .collect();
        FieldEvaluator {
            programs,
            inputs: design.model.inputs.len(),
            vars: parameter_values(design),
            state_vars: design.model.states.iter().map(|v| v.index()).collect(),
            regs: Vec::new(),
        }
    }

    /// (u_k(x), f(x, u_k(x))) at `state`.
    pub fn evaluate(&self, leaf: usize, state: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let (mut control, mut flow) = (vec![0.0; self.inputs], vec![0.0; state.len()]);
        let mut regs = vec![0.0; self.programs[leaf].slots()];
        self.run(leaf, state, &mut self.vars.clone(), &mut regs);
        self.outputs(leaf, &regs, &mut control, &mut flow);
        (control, flow)
    }

    /// As [`FieldEvaluator::evaluate`] into `control` and `flow`, without
    /// allocating (after the first call per leaf).
    pub fn evaluate_into(
        &mut self,
        leaf: usize,
        state: &[f64],
        control: &mut [f64],
        flow: &mut [f64],
    ) {
        let mut regs = std::mem::take(&mut self.regs);
        regs.resize(regs.len().max(self.programs[leaf].slots()), 0.0);
        let mut vars = std::mem::take(&mut self.vars);
        self.run(leaf, state, &mut vars, &mut regs);
        self.outputs(leaf, &regs, control, flow);
        (self.regs, self.vars) = (regs, vars);
    }

    fn run(&self, leaf: usize, state: &[f64], vars: &mut [f64], regs: &mut [f64]) {
        for (&slot, &x) in self.state_vars.iter().zip(state) {
            vars[slot] = x;
        }
        self.programs[leaf].run(vars, regs);
    }

    fn outputs(&self, leaf: usize, regs: &[f64], control: &mut [f64], flow: &mut [f64]) {
        let p = &self.programs[leaf];
        for (k, out) in control.iter_mut().chain(flow.iter_mut()).enumerate() {
            *out = p.output(regs, k);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::parse_str;

    /// Every composite width from 1 to 5 (5 takes the generic fold), every
    /// decorator, nesting of mixed heights.
    const TREE: &str = r#"{"ctbt": 1, "name": "t", "state": ["x"], "dynamics": {"x": "0"},
      "tree": {"fallback": [
        {"sequence": ["a", {"not": "b"}, {"fallback": ["c"]}]},
        {"force_success": {"sequence": ["d", "e", "a2", "b2", {"force_failure": "c2"}]}},
        {"fallback": [{"not": {"sequence": ["d2", "e2"]}}, "a3"]}
      ]},
      "leaves": {"a": {"success": "x > 1"}, "b": {"success": "x > 2"}, "c": {"success": "x > 3"},
                 "d": {"success": "x > 4"}, "e": {"success": "x > 5"}, "a2": {"success": "x > 6"},
                 "b2": {"success": "x > 7"}, "c2": {"success": "x > 8"}, "d2": {"success": "x > 9"},
                 "e2": {"success": "x > 10"}, "a3": {"success": "x > 11"}}}"#;

    /// Definitions 3–4 as written: a composite returns its first child's
    /// status that is not the pass status, else the pass status.
    fn reference(tree: &Tree, i: usize, leaf_status: &[Status]) -> Status {
        let n = tree.node(i);
        match n.kind {
            NodeKind::Leaf(k, _) => leaf_status[k],
            NodeKind::Decorator(d) => d.map(reference(tree, n.children[0], leaf_status)),
            NodeKind::Composite(kind) => {
                let pass = if kind == CompositeKind::Sequence {
                    Status::Success
                } else {
                    Status::Failure
                };
                n.children
                    .iter()
                    .map(|&c| reference(tree, c, leaf_status))
                    .find(|&s| s != pass)
                    .unwrap_or(pass)
            }
        }
    }

    fn reference_active(tree: &Tree, node_status: &[Status]) -> usize {
        let mut i = 0;
        loop {
            let n = tree.node(i);
            i = match n.kind {
                NodeKind::Leaf(k, _) => return k,
                NodeKind::Decorator(_) => n.children[0],
                NodeKind::Composite(kind) => {
                    let pass = if kind == CompositeKind::Sequence {
                        Status::Success
                    } else {
                        Status::Failure
                    };
                    let last = *n.children.last().unwrap();
                    n.children
                        .iter()
                        .copied()
                        .find(|&c| node_status[c] != pass)
                        .unwrap_or(last)
                }
            };
        }
    }

    #[test]
    fn flattened_execution_matches_the_tree() {
        let tree = Tree::build(&parse_str(TREE, "t.json").unwrap());
        let execution = Execution::new(&tree);
        let leaves = tree.leaf_count();
        assert_eq!(leaves, 11);
        let (mut want, mut got) = (
            vec![Status::Running; tree.len()],
            vec![Status::Failure; tree.len()],
        );
        let mut leaf_status = vec![Status::Running; leaves];
        // Every assignment of the first seven leaves, the rest cycling.
        for code in 0..3usize.pow(7) {
            let mut c = code;
            for (k, s) in leaf_status.iter_mut().enumerate() {
                *s = Status::ALL[if k < 7 { c % 3 } else { (code + k) % 3 }];
                c /= 3;
            }
            tree.statuses(&leaf_status, &mut want);
            execution.statuses(&leaf_status, &mut got);
            assert_eq!(got, want, "leaf statuses {leaf_status:?}");
            for (i, &s) in want.iter().enumerate() {
                assert_eq!(
                    s,
                    reference(&tree, i, &leaf_status),
                    "node {i} at {leaf_status:?}"
                );
            }
            assert_eq!(tree.active_leaf(&want), reference_active(&tree, &want));
        }
    }

    #[test]
    fn leaf_status_prefers_success() {
        assert_eq!(
            LEAF_STATUS,
            [
                Status::Running,
                Status::Success,
                Status::Failure,
                Status::Success
            ]
        );
    }
}
