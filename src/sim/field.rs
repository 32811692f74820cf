//! The design compiled for simulation: every formula the integrator needs
//! as a flat [`Kernel`], built once, evaluated without allocation.
//!
//! A leaf's closed-loop field f(x, u_k(x)) is piecewise smooth: its
//! non-smooth nodes (sgn, abs, min, max, sat, clamp, numeric `if`) switch on
//! surfaces g_s = 0. Between surfaces the integrator must see a *smooth*
//! field, or every step across a surface is rejected until it is tiny. So
//! each leaf is compiled once per mode (one side of every surface), with
//! every non-smooth node replaced by its branch (`dynamics::modes::specialise`):
//! the mode's field extends smoothly across its surfaces, the integrator
//! steps over a surface, and the event locator finds where it was crossed.

use super::kernel::Kernel;
use crate::design::Design;
use crate::dynamics::atoms::{region_atoms, Switch};
use crate::dynamics::modes::specialise;
use crate::expr::{ExprId, ExprPool, Op1, Op2, VarId};
use crate::tree::{Status, Tree};

/// Above this many switching surfaces a leaf is not specialised per mode
/// (2^n programs); its raw field is integrated and its surfaces are still
/// event functions, but sliding on them uses fields evaluated just off the
/// surface instead of the smooth extensions.
pub const MAX_SPECIALISED_SWITCHES: usize = 6;

/// The discrete part of the hybrid state: which leaf drives the flow, and
/// on which side of each of its switching surfaces the state is (bit s set:
/// g_s ≥ 0).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Discrete {
    pub leaf: usize,
    pub mode: usize,
}

/// A surface g = 0 of the state space that ends an integration step.
#[derive(Clone, Debug)]
pub struct Surface {
    /// The atom as the spec reads it (`x - T`), for messages.
    pub label: String,
    /// An atom of some leaf's success/failure predicate.
    pub region: bool,
    /// An atom of the spec's `constraint`.
    pub constraint: bool,
}

struct ModeFields {
    field: Kernel,
    /// Each switching surface's g, specialised to the mode (so smooth).
    switches: Kernel,
    /// ∇g_s per surface s.
    switch_grads: Vec<Kernel>,
}

struct LeafFields {
    /// Raw g_s of every surface: decides the mode at a state.
    raw_switches: Kernel,
    switch_count: usize,
    specialised: bool,
    modes: Vec<ModeFields>,
}

/// Where the root is and which leaf runs, at one state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TreeState {
    pub active: usize,
    pub root: Status,
    /// The spec's constraint holds (true when there is none).
    pub in_constraint: bool,
}

/// The compiled design. Immutable and `Sync`: Monte Carlo workers share one
/// and each owns its [`Registers`].
pub struct System {
    pub(crate) n: usize,
    pub(crate) state_names: Vec<String>,
    pub(crate) leaf_names: Vec<String>,
    /// success_k, failure_k per leaf, then the constraint when there is one.
    status: Kernel,
    has_constraint: bool,
    tree: Tree,
    pub surfaces: Vec<Surface>,
    surface_values: Kernel,
    surface_grads: Vec<Kernel>,
    leaves: Vec<LeafFields>,
    pub(crate) domain: Vec<Option<(f64, f64)>>,
    pub(crate) periodic: Vec<bool>,
    max_slots: usize,
}

/// Per-thread scratch for evaluation: the registers of whichever kernel
/// runs, and the tree's status vectors.
pub struct Registers {
    regs: Vec<f64>,
    leaf_status: Vec<Status>,
    node_status: Vec<Status>,
}

impl System {
    /// Compiles `design` (adds specialised terms to its pool).
    pub fn new(design: &Design) -> System {
        let states = design.model.states.clone();
        let state_names: Vec<String> = design
            .model
            .state_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        let (status, has_constraint) = compile_status(design);
        let CompiledSurfaces {
            surfaces,
            values: surface_values,
            gradients: surface_grads,
        } = compile_surfaces(design, &states);
        let leaves: Vec<LeafFields> = (0..design.model.leaves.len())
            .map(|k| compile_leaf(design, k, &states))
            .collect();
        let mut max_slots = status.slots().max(surface_values.slots());
        max_slots = surface_grads
            .iter()
            .map(Kernel::slots)
            .fold(max_slots, usize::max);
        for l in &leaves {
            max_slots = max_slots.max(l.raw_switches.slots());
            for m in &l.modes {
                max_slots = max_slots.max(m.field.slots()).max(m.switches.slots());
                max_slots = m
                    .switch_grads
                    .iter()
                    .map(Kernel::slots)
                    .fold(max_slots, usize::max);
            }
        }
        System {
            n: states.len(),
            state_names,
            leaf_names: design.model.leaves.iter().map(|l| l.name.clone()).collect(),
            status,
            has_constraint,
            tree: design.tree.clone(),
            surfaces,
            surface_values,
            surface_grads,
            leaves,
            domain: design.model.domain.clone(),
            periodic: design.model.periodic.clone(),
            max_slots,
        }
    }

    /// Number of state variables.
    pub fn dim(&self) -> usize {
        self.n
    }

    pub fn state_names(&self) -> &[String] {
        &self.state_names
    }

    pub fn leaf_names(&self) -> &[String] {
        &self.leaf_names
    }

    /// Fresh registers for one thread.
    pub fn registers(&self) -> Registers {
        Registers {
            regs: vec![0.0; self.max_slots],
            leaf_status: vec![Status::Running; self.leaf_names.len()],
            node_status: vec![Status::Running; self.tree.len()],
        }
    }

    /// Runs `p` at `y` and copies its outputs into `out`.
    #[inline]
    fn run_into(&self, p: &Kernel, ws: &mut Registers, y: &[f64], out: &mut [f64]) {
        p.run(y, &mut ws.regs);
        for (k, o) in out.iter_mut().enumerate() {
            *o = p.output(&ws.regs, k);
        }
    }

    /// The closed-loop field of `d` (its mode's smooth extension) at `y`.
    #[inline]
    pub fn field(&self, ws: &mut Registers, d: Discrete, y: &[f64], out: &mut [f64]) {
        let p = &self.leaves[d.leaf].modes[self.mode_slot(d)].field;
        self.run_into(p, ws, y, out);
    }

    fn mode_slot(&self, d: Discrete) -> usize {
        if self.leaves[d.leaf].specialised {
            d.mode
        } else {
            0
        }
    }

    /// Whether `d`'s field is the smooth extension of its mode (else the
    /// raw, switching field).
    pub fn is_specialised(&self, leaf: usize) -> bool {
        self.leaves[leaf].specialised
    }

    pub fn switch_count(&self, leaf: usize) -> usize {
        self.leaves[leaf].switch_count
    }

    /// g_s of every switching surface of `d`'s leaf at `y`.
    pub fn switch_values(&self, ws: &mut Registers, d: Discrete, y: &[f64], out: &mut [f64]) {
        let p = &self.leaves[d.leaf].modes[self.mode_slot(d)].switches;
        self.run_into(p, ws, y, out);
    }

    pub fn switch_grad(
        &self,
        ws: &mut Registers,
        d: Discrete,
        s: usize,
        y: &[f64],
        out: &mut [f64],
    ) {
        let p = &self.leaves[d.leaf].modes[self.mode_slot(d)].switch_grads[s];
        self.run_into(p, ws, y, out);
    }

    /// g of every region and constraint surface at `y`.
    pub fn surface_values(&self, ws: &mut Registers, y: &[f64], out: &mut [f64]) {
        self.run_into(&self.surface_values, ws, y, out);
    }

    /// g of surface `a` alone at `y`.
    pub fn surface_value(&self, ws: &mut Registers, a: usize, y: &[f64]) -> f64 {
        self.surface_values.run(y, &mut ws.regs);
        self.surface_values.output(&ws.regs, a)
    }

    /// g_s of `d`'s switching surface `s` alone at `y`.
    pub fn switch_value(&self, ws: &mut Registers, d: Discrete, s: usize, y: &[f64]) -> f64 {
        let p = &self.leaves[d.leaf].modes[self.mode_slot(d)].switches;
        p.run(y, &mut ws.regs);
        p.output(&ws.regs, s)
    }

    pub fn surface_grad(&self, ws: &mut Registers, a: usize, y: &[f64], out: &mut [f64]) {
        self.run_into(&self.surface_grads[a], ws, y, out);
    }

    /// Statuses by direct execution of Definitions 3–4 (as
    /// [`crate::eval::PointEvaluator`] does, without the Ω formulas).
    pub fn tree_state(&self, ws: &mut Registers, y: &[f64]) -> TreeState {
        self.status.run(y, &mut ws.regs);
        for k in 0..self.leaf_names.len() {
            let holds = |j: usize| self.status.output(&ws.regs, j) != 0.0;
            ws.leaf_status[k] = if holds(2 * k) {
                Status::Success
            } else if holds(2 * k + 1) {
                Status::Failure
            } else {
                Status::Running
            };
        }
        let in_constraint =
            !self.has_constraint || self.status.output(&ws.regs, 2 * self.leaf_names.len()) != 0.0;
        self.tree.statuses(&ws.leaf_status, &mut ws.node_status);
        TreeState {
            active: self.tree.active_leaf(&ws.node_status),
            root: ws.node_status[0],
            in_constraint,
        }
    }

    /// The mode of `leaf` at `y`: the side of each raw surface (g ≥ 0 is +).
    pub fn mode_at(&self, ws: &mut Registers, leaf: usize, y: &[f64]) -> usize {
        let l = &self.leaves[leaf];
        if !l.specialised || l.switch_count == 0 {
            return 0;
        }
        l.raw_switches.run(y, &mut ws.regs);
        (0..l.switch_count)
            .filter(|&s| l.raw_switches.output(&ws.regs, s) >= 0.0)
            .fold(0, |m, s| m | 1 << s)
    }

    /// The discrete state the tree and the controllers select at `y`.
    pub fn discrete_at(&self, ws: &mut Registers, y: &[f64]) -> (Discrete, TreeState) {
        let ts = self.tree_state(ws, y);
        let mode = self.mode_at(ws, ts.active, y);
        (
            Discrete {
                leaf: ts.active,
                mode,
            },
            ts,
        )
    }

    /// Inside every non-periodic box bound (periodic ones wrap instead).
    pub fn in_box(&self, y: &[f64]) -> bool {
        y.iter()
            .zip(&self.domain)
            .zip(&self.periodic)
            .all(|((&x, b), &p)| match b {
                Some((lo, hi)) if !p => x >= *lo && x <= *hi,
                _ => x.is_finite(),
            })
    }

    /// Wraps periodic variables into [lo, hi).
    pub fn wrap(&self, y: &mut [f64]) {
        for (i, x) in y.iter_mut().enumerate() {
            if let (true, Some((lo, hi))) = (self.periodic[i], self.domain[i]) {
                let period = hi - lo;
                if period > 0.0 && (*x < lo || *x >= hi) {
                    *x = lo + (*x - lo).rem_euclid(period);
                }
            }
        }
    }
}

fn compile_status(design: &Design) -> (Kernel, bool) {
    let mut roots: Vec<ExprId> = design.model.leaf_predicates();
    let constraint = design.model.constraint;
    roots.extend(constraint);
    (
        Kernel::compile(&design.model.pool, &roots, &design.model.states),
        constraint.is_some(),
    )
}

/// The event surfaces g = 0 of the regions and the constraint, compiled.
struct CompiledSurfaces {
    surfaces: Vec<Surface>,
    /// Every surface's g, output k for surface k.
    values: Kernel,
    /// Per surface: ∇g.
    gradients: Vec<Kernel>,
}

/// Region atoms of the leaf predicates, then constraint atoms not already
/// among them; one event surface per distinct g.
fn compile_surfaces(design: &Design, states: &[VarId]) -> CompiledSurfaces {
    let region = crate::dynamics::design_atoms(design);
    let pool = &design.model.pool;
    let constraint = match design.model.constraint {
        Some(c) => region_atoms(pool, &[c]),
        None => Vec::new(),
    };
    let mut gs: Vec<ExprId> = Vec::new();
    let mut surfaces: Vec<Surface> = Vec::new();
    for (atom, is_region) in region
        .iter()
        .map(|a| (a, true))
        .chain(constraint.iter().map(|a| (a, false)))
    {
        match gs.iter().position(|&g| g == atom.g) {
            Some(k) => {
                surfaces[k].region |= is_region;
                surfaces[k].constraint |= !is_region;
            }
            None => {
                gs.push(atom.g);
                surfaces.push(Surface {
                    label: pool.display(atom.g),
                    region: is_region,
                    constraint: !is_region,
                });
            }
        }
    }
    let grads: Vec<Kernel> = gs
        .iter()
        .map(|&g| {
            let grad = gradient(pool, g, states);
            Kernel::compile(pool, &grad, states)
        })
        .collect();
    CompiledSurfaces {
        surfaces,
        values: Kernel::compile(pool, &gs, states),
        gradients: grads,
    }
}

fn compile_leaf(design: &Design, k: usize, states: &[VarId]) -> LeafFields {
    let (field, switches) = crate::dynamics::field_switches(design, k);
    let pool = &design.model.pool;
    let raw_gs: Vec<ExprId> = switches.iter().map(|s| s.g).collect();
    let specialised = switches.len() <= MAX_SPECIALISED_SWITCHES;
    let modes = if specialised {
        (0..1usize << switches.len())
            .map(|m| compile_mode(pool, &field, &switches, m, states))
            .collect()
    } else {
        vec![mode_fields(pool, &field, &raw_gs, states)]
    };
    LeafFields {
        raw_switches: Kernel::compile(pool, &raw_gs, states),
        switch_count: switches.len(),
        specialised,
        modes,
    }
}

fn compile_mode(
    pool: &crate::expr::ExprPool,
    field: &[ExprId],
    switches: &[Switch],
    mode: usize,
    states: &[VarId],
) -> ModeFields {
    let signs: Vec<i8> = (0..switches.len())
        .map(|s| if mode >> s & 1 == 1 { 1 } else { -1 })
        .collect();
    let raw_gs: Vec<ExprId> = switches.iter().map(|s| s.g).collect();
    let f = specialise(pool, field, switches, &signs);
    let gs = specialise(pool, &raw_gs, switches, &signs);
    mode_fields(pool, &f, &gs, states)
}

fn mode_fields(
    pool: &crate::expr::ExprPool,
    field: &[ExprId],
    gs: &[ExprId],
    states: &[VarId],
) -> ModeFields {
    let switch_grads = gs
        .iter()
        .map(|&g| {
            let grad = gradient(pool, g, states);
            Kernel::compile(pool, &grad, states)
        })
        .collect();
    ModeFields {
        field: Kernel::compile(pool, field, states),
        switches: Kernel::compile(pool, gs, states),
        switch_grads,
    }
}

/// ∇g for the event locator and sliding. Symbolic, under the derivative
/// size limit but not the run's deadline (what a seed gives must not
/// depend on timing). Past the limit, central differences of g, with one
/// warning per process: the simulator is evidence, never proof, and an
/// approximate gradient only shifts the sliding motions it computes.
fn gradient(pool: &ExprPool, g: ExprId, states: &[VarId]) -> Vec<ExprId> {
    let symbolic: Result<Vec<ExprId>, _> = states
        .iter()
        .map(|&x| pool.try_derivative(g, x, &|| false))
        .collect();
    symbolic.unwrap_or_else(|stop| {
        static WARNED: std::sync::Once = std::sync::Once::new();
        WARNED.call_once(|| {
            // A lost warning must not end the run (a closed standard error).
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr(), "warning: the simulator approximates a surface's gradient by central differences: {stop}");
        });
        states
            .iter()
            .map(|&x| central_difference(pool, g, x))
            .collect()
    })
}

/// (g(x + h) − g(x − h)) / 2h with h = 6e-6·(1 + |x|) (about the cube
/// root of the f64 epsilon, relative), as a term.
fn central_difference(pool: &ExprPool, g: ExprId, x: VarId) -> ExprId {
    let xe = pool.var_ref(x);
    let size = pool.binary(Op2::Add, pool.num(1.0), pool.unary(Op1::Abs, xe));
    let h = pool.binary(Op2::Mul, pool.num(6e-6), size);
    let shifted = |sign: Op2| {
        let moved = pool.binary(sign, xe, h);
        pool.substitute(g, &|v| (v == x).then_some(moved))
    };
    let rise = pool.binary(Op2::Sub, shifted(Op2::Add), shifted(Op2::Sub));
    let width = pool.binary(Op2::Mul, pool.num(2.0), h);
    pool.binary(Op2::Div, rise, width)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expr::{Program, VarKind};

    /// The fallback gradient is close to the symbolic one on a smooth term
    /// (relative 1e-6), so the sliding motions computed with it are close.
    #[test]
    fn central_differences_approximate_the_gradient() {
        let mut pool = ExprPool::new();
        let xv = pool.add_var("x", VarKind::State);
        let yv = pool.add_var("y", VarKind::State);
        let (x, y) = (pool.var_ref(xv), pool.var_ref(yv));
        let x2 = pool.binary(Op2::Mul, x, x);
        let x3 = pool.binary(Op2::Mul, x2, x);
        let xy = pool.binary(Op2::Mul, x, y);
        let wave = pool.unary(Op1::Sin, xy);
        let grow = pool.unary(Op1::Exp, y);
        let g = pool.binary(Op2::Sub, x3, wave);
        let g = pool.binary(Op2::Add, g, grow);
        let exact = [pool.derivative(g, xv), pool.derivative(g, yv)];
        let approx = [
            central_difference(&pool, g, xv),
            central_difference(&pool, g, yv),
        ];
        let program = Program::compile(&pool, &[exact[0], exact[1], approx[0], approx[1]]);
        for point in [[0.3, -1.2], [2.5, 0.7], [-40.0, 3.0]] {
            let v = program.eval(&point);
            for k in 0..2 {
                let err = (v[k] - v[k + 2]).abs() / v[k].abs().max(1.0);
                assert!(err < 1e-6, "at {point:?}: {} vs {}", v[k], v[k + 2]);
            }
        }
    }
}
