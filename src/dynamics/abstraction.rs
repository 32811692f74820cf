//! The finite abstraction (DESIGN.md §2): cells are the realisable truth
//! vectors of the atoms, found one at a time by asking the solver for a
//! state outside every cell found so far (never all 2^K). A move from a
//! cell across one atom is kept unless the solver proves that no state on
//! that surface lets the cell's field cross it (see [`crossing`]).

use super::atoms::{Atom, AtomKind, AtomTable, Switch};
use super::lie::lie_series;
use super::modes::{all_modes, mode_closure, specialise, Mode};
use super::solve::{surface_query, Answer, Query, Solved, Solver, SolverSettings};
use crate::design::Design;
use crate::expr::{ExprId, ExprPool, Op2, Program};
use crate::tree::Status;

/// Most cells enumerated before the abstraction gives up (as unknown).
pub const MAX_CELLS: usize = 1024;
/// Most switching surfaces per field that are split into modes.
pub const MAX_SWITCHES: usize = 8;
/// Order of the Lie derivatives used at tangencies.
pub const LIE_ORDER: usize = 3;

#[derive(Clone, Debug)]
pub struct Cell {
    /// Per atom of the table.
    pub truth: Vec<bool>,
    /// The model leaf active in the cell.
    pub leaf: usize,
    /// The root's status in the cell (S_0, F_0, or running).
    pub root: Status,
    /// A state in the cell (validated).
    pub example: Vec<f64>,
}

/// Where a move goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    Cell(usize),
    /// Out of the analysed space through a constraint atom.
    Constraint(usize),
    /// Out through a face of the box: state index, upper face.
    Face(usize, bool),
}

/// A possible move (the solver could not rule it out).
#[derive(Clone, Debug)]
pub struct Move {
    pub from: usize,
    pub target: Target,
    /// The atom (or box face) whose surface is crossed.
    pub crossed: Atom,
    /// Witnessed (with a crossing state) or only not excluded.
    pub answer: Answer,
}

/// One leaf's closed-loop field split into smooth modes.
#[derive(Clone, Debug)]
pub struct LeafField {
    pub field: Vec<ExprId>,
    pub switches: Vec<Switch>,
    /// Realisable open modes: (mode, its closure, the smooth field there).
    pub modes: Vec<(Mode, ExprId, Vec<ExprId>)>,
}

#[derive(Clone, Debug)]
pub struct Abstraction {
    pub table: AtomTable,
    /// Per atom: comes from the `constraint` (crossing it leaves the space).
    pub constraint_atom: Vec<bool>,
    pub cells: Vec<Cell>,
    pub moves: Vec<Move>,
    pub fields: Vec<LeafField>,
    /// Why the abstraction may be missing cells or moves (then nothing
    /// that relies on it may be called proved).
    pub incomplete: Option<String>,
    pub queries: usize,
    pub millis: u64,
}

impl Abstraction {
    pub fn build(design: &mut Design, settings: SolverSettings) -> Abstraction {
        let mut roots: Vec<ExprId> = design.model.leaf_predicates();
        let mut table = AtomTable::new(&mut design.model.pool, &roots);
        let region_atoms = table.atoms.len();
        if let Some(c) = design.model.constraint {
            table.extend(&mut design.model.pool, &[c]);
            roots.push(c);
        }
        let constraint_atom = (0..table.atoms.len()).map(|k| k >= region_atoms).collect();
        let mut abs = Abstraction {
            table,
            constraint_atom,
            cells: vec![],
            moves: vec![],
            fields: vec![],
            incomplete: None,
            queries: 0,
            millis: 0,
        };
        abs.incomplete = periodic_atoms(design, &abs.table.atoms);
        abs.enumerate_cells(design, settings);
        abs.fields = (0..design.model.leaves.len())
            .map(|k| abs.leaf_field(design, k, settings))
            .collect();
        abs.find_moves(design, settings);
        abs
    }

    fn note(&mut self, solved: &[Solved]) {
        self.queries += solved.iter().map(|s| s.calls).sum::<usize>();
        self.millis += solved.iter().map(|s| s.millis).sum::<u64>();
    }

    fn mark_incomplete(&mut self, why: String) {
        self.incomplete.get_or_insert(why);
    }

    /// The cell formula: every atom on its side.
    pub fn cell_formula(&self, pool: &mut ExprPool, truth: &[bool]) -> ExprId {
        let parts: Vec<ExprId> = self
            .table
            .atoms
            .iter()
            .zip(truth)
            .map(|(a, &t)| {
                let h = a.holds(pool);
                if t {
                    h
                } else {
                    pool.not(h)
                }
            })
            .collect();
        pool.and(parts)
    }

    /// The closure of a cell (every atom relaxed to its closed side).
    pub fn cell_closure(&self, pool: &mut ExprPool, truth: &[bool]) -> ExprId {
        let parts: Vec<ExprId> = self
            .table
            .atoms
            .iter()
            .zip(truth)
            .map(|(a, &t)| a.closure(pool, t))
            .collect();
        pool.and(parts)
    }

    fn enumerate_cells(&mut self, design: &mut Design, settings: SolverSettings) {
        let holds: Vec<ExprId> = self
            .table
            .atoms
            .clone()
            .iter()
            .map(|a| a.holds(&mut design.model.pool))
            .collect();
        let program = Program::compile(&design.model.pool, &holds);
        let mut found = Vec::new();
        loop {
            if self.cells.len() >= MAX_CELLS {
                self.mark_incomplete(format!("more than {MAX_CELLS} cells"));
                return;
            }
            let pool = &mut design.model.pool;
            let any = pool.or(found.clone());
            let outside = pool.not(any);
            let solved = Solver::new(&design.model, settings).ask(Query {
                exact: outside,
                band: None,
            });
            self.note(std::slice::from_ref(&solved));
            match solved.answer {
                Answer::No => return,
                Answer::Maybe(why) => {
                    self.mark_incomplete(format!("cell enumeration stopped: {why}"));
                    return;
                }
                Answer::Yes(state) => {
                    let vars = state_vars(design, &state);
                    let truth: Vec<bool> = program.eval(&vars).iter().map(|&v| v != 0.0).collect();
                    found.push(self.cell_formula(&mut design.model.pool, &truth));
                    let cell = self.make_cell(design, truth, state);
                    self.cells.push(cell);
                }
            }
        }
    }

    fn make_cell(&self, design: &Design, truth: Vec<bool>, example: Vec<f64>) -> Cell {
        let pool = &design.model.pool;
        let leaf_status: Vec<Status> = design
            .model
            .leaves
            .iter()
            .map(|l| {
                match (
                    self.table.eval(pool, l.success, &truth),
                    self.table.eval(pool, l.failure, &truth),
                ) {
                    (Some(true), _) => Status::Success,
                    (_, Some(true)) => Status::Failure,
                    _ => Status::Running,
                }
            })
            .collect();
        let mut node_status = vec![Status::Running; design.tree.len()];
        design.tree.statuses(&leaf_status, &mut node_status);
        Cell {
            leaf: design.tree.active_leaf(&node_status),
            root: node_status[0],
            truth,
            example,
        }
    }

    fn leaf_field(&mut self, design: &mut Design, k: usize, settings: SolverSettings) -> LeafField {
        let (field, switches) = super::field_switches(design, k);
        if switches.len() > MAX_SWITCHES {
            self.mark_incomplete(format!(
                "the field of `{}` has {} switching surfaces (limit {MAX_SWITCHES})",
                design.model.leaves[k].name,
                switches.len()
            ));
            return LeafField {
                field: field.clone(),
                switches: vec![],
                modes: vec![(vec![], design.model.pool.bool(true), field)],
            };
        }
        let pool = &mut design.model.pool;
        let candidates: Vec<(Mode, ExprId, Vec<ExprId>)> = all_modes(switches.len())
            .into_iter()
            .map(|m| {
                let closure = mode_closure(pool, &switches, &m);
                let smooth = specialise(pool, &field, &switches, &m);
                (m, closure, smooth)
            })
            .collect();
        let queries: Vec<Query> = candidates
            .iter()
            .map(|(_, c, _)| Query {
                exact: *c,
                band: None,
            })
            .collect();
        let solved = Solver::new(&design.model, settings).ask_all(&queries);
        self.note(&solved);
        let modes = candidates
            .into_iter()
            .zip(&solved)
            .filter(|(_, s)| s.answer.possible())
            .map(|(m, _)| m)
            .collect();
        LeafField {
            field,
            switches,
            modes,
        }
    }

    fn find_moves(&mut self, design: &mut Design, settings: SolverSettings) {
        let quick = SolverSettings {
            timeout: settings.timeout / QUICK_DIVISOR,
            ..settings
        };
        // 1. A strict first-order crossing: its witness is a real transition.
        let candidates = self.candidates(design);
        let first: Vec<Query> = candidates
            .iter()
            .map(|c| first_order_query(design, c))
            .collect();
        let solved = Solver::new(&design.model, quick).ask_all(&first);
        self.note(&solved);
        let mut survivors = Vec::new();
        for (c, s) in candidates.into_iter().zip(solved) {
            match s.answer {
                Answer::Yes(w) => self.moves.push(Move {
                    from: c.from,
                    target: c.target,
                    crossed: c.atom,
                    answer: Answer::Yes(w),
                }),
                _ => survivors.push(c),
            }
        }
        // 2. Barrier certificates rule the rest out: the pure band argument
        // (K = 0) first, quickly, as nlsat decides it fast where it holds;
        // then the Grönwall form (K > 0, needed for Darboux surfaces).
        for (rate, limits) in [(0.0, quick), (BARRIER_RATE, settings)] {
            let states = design.model.states.clone();
            let barriers: Vec<Query> = survivors
                .iter()
                .map(|c| barrier_query(&mut design.model.pool, c, &states, rate))
                .collect();
            let solved = Solver::new(&design.model, limits).ask_all(&barriers);
            self.note(&solved);
            survivors = survivors
                .into_iter()
                .zip(solved)
                .filter(|(_, s)| s.answer.possible())
                .map(|(c, _)| c)
                .collect();
        }
        // 3. What is left can only cross at a tangency: the full condition.
        let mut queries = Vec::new();
        let mut kept = Vec::new();
        for c in survivors {
            let states = design.model.states.clone();
            let pool = &mut design.model.pool;
            let Some(cross) = crossing(pool, &c.atom, c.to_value, &c.field, &states) else {
                continue;
            };
            queries.push(surface_query(
                pool,
                c.atom.g,
                &[c.closure, c.mode_closure, cross],
            ));
            kept.push(c);
        }
        let solved = Solver::new(&design.model, settings).ask_all(&queries);
        self.note(&solved);
        for (c, s) in kept.into_iter().zip(solved) {
            let answer = match s.answer {
                Answer::No => continue,
                Answer::Yes(w) => Answer::Maybe(format!("only a tangency (higher-order or truncated Lie derivatives) allows the crossing near {w:?}")),
                other => other,
            };
            self.moves.push(Move {
                from: c.from,
                target: c.target,
                crossed: c.atom,
                answer,
            });
        }
    }

    /// Every (cell, neighbour, mode of the cell's field) to be decided.
    fn candidates(&self, design: &mut Design) -> Vec<Candidate> {
        let mut out = Vec::new();
        for from in 0..self.cells.len() {
            let truth = self.cells[from].truth.clone();
            let closure = self.cell_closure(&mut design.model.pool, &truth);
            let leaf = self.cells[from].leaf;
            for (target, atom, to_value) in self.neighbours(design, from) {
                for (_, mode_closure, field) in &self.fields[leaf].modes {
                    out.push(Candidate {
                        from,
                        target,
                        atom,
                        to_value,
                        closure,
                        mode_closure: *mode_closure,
                        field: field.clone(),
                    });
                }
            }
        }
        out
    }

    /// The neighbours of cell `c`: (target, the atom crossed, its truth on
    /// the far side). Box faces come as atoms `x − lo ≥ 0` / `hi − x ≥ 0`.
    fn neighbours(&self, design: &mut Design, c: usize) -> Vec<(Target, Atom, bool)> {
        let mut out = Vec::new();
        let truth = &self.cells[c].truth;
        for (k, atom) in self.table.atoms.iter().enumerate() {
            let mut flipped = truth.clone();
            flipped[k] = !flipped[k];
            let target = match design
                .model
                .constraint
                .map(|e| self.table.eval(&design.model.pool, e, &flipped))
            {
                Some(Some(false)) => Target::Constraint(k),
                _ => match self.cells.iter().position(|o| o.truth == flipped) {
                    Some(d) => Target::Cell(d),
                    None => continue,
                },
            };
            out.push((target, *atom, flipped[k]));
        }
        for (j, bounds) in design.model.domain.clone().into_iter().enumerate() {
            let (Some((lo, hi)), false) = (bounds, design.model.periodic[j]) else {
                continue;
            };
            let pool = &mut design.model.pool;
            let x = pool.var_ref(design.model.states[j]);
            let (lo, hi) = (pool.num(lo), pool.num(hi));
            let above_lo = pool.binary(Op2::Sub, x, lo);
            let below_hi = pool.binary(Op2::Sub, hi, x);
            for (g, upper) in [(above_lo, false), (below_hi, true)] {
                out.push((
                    Target::Face(j, upper),
                    Atom {
                        g,
                        kind: AtomKind::Closed,
                        term: g,
                    },
                    false,
                ));
            }
        }
        out
    }

    /// Pairs of cells that differ in exactly one atom: (c, d, atom index).
    pub fn adjacent_pairs(&self) -> Vec<(usize, usize, usize)> {
        let mut out = Vec::new();
        for c in 0..self.cells.len() {
            for d in c + 1..self.cells.len() {
                let diff: Vec<usize> = (0..self.table.atoms.len())
                    .filter(|&k| self.cells[c].truth[k] != self.cells[d].truth[k])
                    .collect();
                if let [k] = diff[..] {
                    out.push((c, d, k));
                }
            }
        }
        out
    }

    /// Moves out of cell `c`.
    pub fn moves_from(&self, c: usize) -> impl Iterator<Item = &Move> {
        self.moves.iter().filter(move |m| m.from == c)
    }
}

/// One possible move under one smooth mode of the source cell's field.
#[derive(Clone, Debug)]
struct Candidate {
    from: usize,
    target: Target,
    atom: Atom,
    /// The atom's truth on the far side.
    to_value: bool,
    closure: ExprId,
    mode_closure: ExprId,
    field: Vec<ExprId>,
}

/// Width of the band next to a surface on which barrier certificates are checked.
pub const BARRIER_BAND: f64 = 1e-3;
/// Decay rate allowed by barrier certificates (Grönwall: h' ≥ −K h keeps h > 0).
pub const BARRIER_RATE: f64 = 1000.0;
/// The quick attempts (first-order crossing, pure band) get this fraction
/// of the per-query time limit.
pub const QUICK_DIVISOR: u32 = 5;

/// "Some state in the band 0 ≤ h ≤ ε on the source side has L_X h + K·h < 0",
/// where h ≥ 0 on the source side. Unsat proves the move impossible: while
/// in the source cell, h(t) ≥ h(0)·e^(−Kt), so h never changes sign. This
/// covers Darboux surfaces (ġ = λ g), bands where L_X g ≥ 0, and tangency.
fn barrier_query(
    pool: &mut ExprPool,
    c: &Candidate,
    states: &[crate::expr::VarId],
    rate: f64,
) -> Query {
    if c.atom.kind == AtomKind::Equal {
        return Query {
            exact: pool.bool(true),
            band: None,
        };
    }
    let h = if c.to_value {
        pool.unary(crate::expr::Op1::Neg, c.atom.g)
    } else {
        c.atom.g
    };
    let lh = super::lie::lie(pool, h, &c.field, states);
    let (zero, eps, rate) = (pool.num(0.0), pool.num(BARRIER_BAND), pool.num(rate));
    let kh = pool.binary(Op2::Mul, rate, h);
    let growth = pool.binary(Op2::Add, lh, kh);
    let parts = [
        pool.binary(Op2::Ge, h, zero),
        pool.binary(Op2::Le, h, eps),
        c.closure,
        c.mode_closure,
        pool.binary(Op2::Lt, growth, zero),
    ];
    Query {
        exact: pool.and(parts),
        band: None,
    }
}

/// The surface query "the field strictly points across here": a witness
/// of it is a state from which the move really happens.
fn first_order_query(design: &mut Design, c: &Candidate) -> Query {
    let states = design.model.states.clone();
    let pool = &mut design.model.pool;
    let l1 = super::lie::lie(pool, c.atom.g, &c.field, &states);
    let zero = pool.num(0.0);
    let across = pool.binary(if c.to_value { Op2::Gt } else { Op2::Lt }, l1, zero);
    surface_query(pool, c.atom.g, &[c.closure, c.mode_closure, across])
}

/// The condition, at a point of the surface g = 0, under which a field can
/// take the state from the side where the atom has truth `!to_value` to the
/// side where it has `to_value`; `None` if g is conserved (L_X g ≡ 0).
///
/// With g(t) ≈ L_m t^m / m! for the first non-zero Lie derivative L_m:
/// entering a side that contains the surface needs L_m of the side's sign
/// σ for odd m and of −σ for even m (arriving from the other side);
/// leaving the surface into an open side needs σ·L_m > 0. When L_1..L_3 all
/// vanish at a point that is not an equilibrium the move is kept.
pub fn crossing(
    pool: &mut ExprPool,
    atom: &Atom,
    to_value: bool,
    field: &[ExprId],
    states: &[crate::expr::VarId],
) -> Option<ExprId> {
    let series = lie_series(pool, atom.g, field, states, LIE_ORDER);
    let zero = pool.num(0.0);
    let literal_zero = |pool: &ExprPool, e: ExprId| pool.as_num(e) == Some(0.0);
    if literal_zero(pool, series[0]) {
        return None;
    }
    if atom.kind == AtomKind::Equal {
        return Some(pool.bool(true));
    }
    let toward = if to_value { Op2::Gt } else { Op2::Lt };
    let away = if to_value { Op2::Lt } else { Op2::Gt };
    let closed_target = atom.surface_is_on(to_value);
    let mut options = vec![pool.binary(toward, series[0], zero)];
    let mut vanished = vec![pool.binary(Op2::Eq, series[0], zero)];
    for (m, &l) in series.iter().enumerate().skip(1) {
        if literal_zero(pool, l) {
            // The expansion is exact: g(t) is a polynomial of degree m.
            return Some(pool.or(options));
        }
        let odd = (m + 1) % 2 == 1;
        let sign = if odd || !closed_target { toward } else { away };
        let here = pool.binary(sign, l, zero);
        options.push(pool.and(vanished.iter().copied().chain([here])));
        vanished.push(pool.binary(Op2::Eq, l, zero));
    }
    let moving: Vec<ExprId> = field
        .iter()
        .map(|&f| pool.binary(Op2::Ne, f, zero))
        .collect();
    let moving = pool.or(moving);
    options.push(pool.and(vanished.into_iter().chain([moving])));
    Some(pool.or(options))
}

/// A variable vector (pool order) with parameters and `state` filled in.
pub fn state_vars(design: &Design, state: &[f64]) -> Vec<f64> {
    let mut vars = crate::eval::parameter_values(design);
    for (v, x) in design.model.states.iter().zip(state) {
        vars[v.index()] = *x;
    }
    vars
}

/// Wrap-around of a periodic variable changes an atom's truth only if the
/// atom mentions the variable outside sin/cos; such moves are not modelled.
fn periodic_atoms(design: &Design, atoms: &[Atom]) -> Option<String> {
    let pool = &design.model.pool;
    for (j, &v) in design.model.states.iter().enumerate() {
        if !design.model.periodic[j] {
            continue;
        }
        for a in atoms {
            if super::occurs_outside_trig(pool, a.g, v) {
                return Some(format!("periodic `{}` occurs outside sin/cos in `{}`; wrap-around moves are not modelled", pool.var(v).name, pool.display(a.term)));
            }
        }
    }
    None
}
