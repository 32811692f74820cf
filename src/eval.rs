//! Pointwise evaluation of a design: leaf statuses, every node's status and
//! the active leaf by direct execution (Definitions 3–4), and membership in
//! the operating regions Ω_k from their formulas (Theorem 2 says these agree).
//!
//! The formulas are compiled once; [`PointEvaluator::evaluate`] does not
//! allocate.

use crate::design::Design;
use crate::expr::{ExprId, Program, VarKind};
use crate::tree::{Status, Tree};

pub struct PointEvaluator {
    program: Program,
    regs: Vec<f64>,
    vars: Vec<f64>,
    /// Pool variable index of each state.
    state_vars: Vec<usize>,
    leaves: usize,
    tree: Tree,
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
    pub fn new(design: &mut Design) -> PointEvaluator {
        let omegas = design.leaf_operating_predicates();
        let mut roots: Vec<ExprId> = design
            .model
            .leaves
            .iter()
            .flat_map(|l| [l.success, l.failure])
            .collect();
        roots.extend(omegas);
        let pool = &design.model.pool;
        let program = Program::compile(pool, &roots);
        PointEvaluator {
            regs: vec![0.0; program.slots()],
            vars: parameter_values(design),
            state_vars: design.model.states.iter().map(|v| v.index()).collect(),
            leaves: design.model.leaves.len(),
            tree: design.tree.clone(),
            program,
        }
    }

    /// Evaluates at `state` (in the model's state order) into `out`.
    pub fn evaluate(&mut self, state: &[f64], out: &mut Point) {
        for (&slot, &x) in self.state_vars.iter().zip(state) {
            self.vars[slot] = x;
        }
        self.program.run(&self.vars, &mut self.regs);
        for k in 0..self.leaves {
            let holds = |j: usize| self.program.output(&self.regs, j) != 0.0;
            out.leaf_status[k] = if holds(2 * k) {
                Status::Success
            } else if holds(2 * k + 1) {
                Status::Failure
            } else {
                Status::Running
            };
        }
        self.tree.statuses(&out.leaf_status, &mut out.node_status);
        out.active = self.tree.active_leaf(&out.node_status);
        out.operating.clear();
        for k in 0..self.leaves {
            if self.program.output(&self.regs, 2 * self.leaves + k) != 0.0 {
                out.operating.push(k);
            }
        }
    }
}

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
}

impl FieldEvaluator {
    pub fn new(design: &mut Design) -> FieldEvaluator {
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
        }
    }

    /// (u_k(x), f(x, u_k(x))) at `state`.
    pub fn evaluate(&self, leaf: usize, state: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut vars = self.vars.clone();
        for (&slot, &x) in self.state_vars.iter().zip(state) {
            vars[slot] = x;
        }
        let mut out = self.programs[leaf].eval(&vars);
        let flow = out.split_off(self.inputs);
        (out, flow)
    }
}

/// Reads a JSON array of objects `{state name: number}` into state vectors
/// (model order). Errors name the file, the array index and the fix.
pub fn parse_states(text: &str, file: &str, names: &[&str]) -> Result<Vec<Vec<f64>>, String> {
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
        format!(
            "error: {file}: not JSON: {e}\n   = help: give an array like [{{\"{}\": 1.0}}]",
            names.first().unwrap_or(&"x")
        )
    })?;
    let serde_json::Value::Array(items) = value else {
        return Err(format!("error: {file}: expected a JSON array of states"));
    };
    let known: Vec<String> = names.iter().map(|s| s.to_string()).collect();
    items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            let serde_json::Value::Object(obj) = item else {
                return Err(format!("error: {file}: [{i}] is not an object of state values"));
            };
            for k in obj.keys() {
                if !known.contains(k) {
                    let help = crate::expr::suggest(k, &known).map(|s| format!("did you mean `{s}`?")).unwrap_or_else(|| format!("the states are {}", known.join(", ")));
                    return Err(format!("error: {file}: [{i}].{k} is not a state variable\n   = help: {help}"));
                }
            }
            names
                .iter()
                .map(|n| match obj.get(*n).and_then(|v| v.as_f64()) {
                    Some(x) if x.is_finite() => Ok(x),
                    Some(_) | None if obj.contains_key(*n) => Err(format!("error: {file}: [{i}].{n} is not a finite number")),
                    _ => Err(format!("error: {file}: [{i}] has no value for `{n}`\n   = help: give every state: {}", known.join(", "))),
                })
                .collect()
        })
        .collect()
}
