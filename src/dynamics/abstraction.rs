//! The local abstraction: the moves between *parts* (a leaf's operating
//! region Ω_i split by the root's status: running, in S_0, in F_0), found
//! leaf by leaf from cl(Ω_i) and its neighbours — there is no global cell
//! enumeration, so the work grows with the number of adjacent parts.
//!
//! # Why every real move is found (completeness)
//! Let a trajectory have part p (leaf i) active on (t* − ε, t*) and part
//! q ≠ p at t* or on (t*, t* + ε). Each part is a boolean function of the
//! signs of its surfaces S(p) (see `surface.rs`). Signs of the analytic
//! g_s(x(t)) are constant on small enough one-sided intervals, so each s
//! has a sign *before* and *after* t* (after = at t* when q is active
//! there). The trajectory is in p before and outside p after, so some
//! s ∈ S(p) changes sign, and g_s(x*) = 0 at x* = x(t*). Then
//! x* ∈ cl(p ∩ {sign_s = before}) ⊆ relax(p[s := before]) and
//! x* ∈ cl(q ∩ {sign_s = after}) ⊆ relax(q[s := after]), where p[s := σ] is
//! p with every comparison on s replaced by its truth at sign σ and
//! `relax` over-approximates the closure (`closure.rs`). This holds whether
//! or not q's formula mentions s, through faces, corners and
//! lower-dimensional parts alike, so a move from p to q is considered
//! wherever their closures meet on a surface of p. It is dropped only when
//! the solver proves the query unsat:
//!
//!   g_s = 0 ∧ relax(p[s := before]) ∧ relax(q[s := after]) ∧ cross,
//!
//! where `cross` is a necessary condition on the fields at x*:
//! - arriving at s from an open side (before = ∓) under leaf i's field:
//!   the first non-vanishing Lie derivative L_k g has the sign that makes
//!   g(t) approach 0 from that side (L_1..L_3, plus "all vanish and the
//!   state moves"); on an internal switching surface of i's controller,
//!   where i may slide between its own modes (a convex combination), the
//!   weaker first-order L_1 g ≷ 0 of some mode;
//! - leaving s (before = 0: the state moved along s) into a side: some
//!   mode of i or of the target leaf has L_1 g ≷ 0 there (non-strict).
//!
//! Barrier certificates (L h + K h ≥ 0 in a band on the source side) rule
//! arrivals out as well.
//!
//! Sliding between two *different* leaves (Filippov combinations of their
//! fields) is not followed by these conditions, but it cannot hide: it
//! needs both fields to push toward the shared surface, which gives the
//! moves i → j and j → i, a 2-cycle, so acyclicity, H1 and the bounds are
//! never proved over it. Box faces and the constraint's surfaces are exits
//! (targets outside the analysed space); a periodic state's wrap is a
//! surface where parts mentioning the angle outside sin/cos may change.
//!
//! # A switch is a change of the leaf that acts
//! The argument above needs p active on an interval before t*. A leaf can
//! also hold the state at an isolated instant only: a trajectory in q'
//! before t*, at a point of p at t*, in q after (p a segment met at its
//! end point, or p's closed boundary grazed from outside). Its field acts
//! on a null set of times, so it does not change the solution
//! (Carathéodory): the leaf never *acts*, and the visit is not a switch.
//! The switches of a run are the changes of the leaf that acts on a time
//! interval, and the graph holds every one of them: the argument above,
//! applied to q' (active before) and q (active after), finds the move
//! q' → q whatever holds the state at t*. It also finds q' → p (p holds
//! x* at t*), so a run that meets S_0 or F_0 at an instant is seen. The
//! move p → q may be missing: `stayed_on` applies p's own field, which
//! never acted there.
//!
//! A run that *starts* at such a point begins with the leaf that acts
//! first, a neighbour: a point where the start leaf's field pushes into
//! its own region while the neighbour's carries the state away (solutions
//! from there are not unique; Theorem 3 checks every face two running
//! leaves share, `meeting_adjacencies`), or a lower-dimensional region
//! that its leaf's field leaves at once. The per-start bounds are for the
//! leaf that acts first; the global N and t′ cover every run
//! (docs/verdicts.md). Pinned by `tests/redteam7.rs`
//! (`a_pass_through_an_instant_is_no_switch`,
//! `the_leaves_acting_around_an_instant_are_an_edge`).
//!
//! # Certain moves
//! A move is *certain* (Answer::Yes) only when a box B around a crossing
//! state is certified by outward-rounded intervals: p[s := before] and the
//! target's formula hold on all of B, i's field crosses s strictly on B,
//! g_s changes sign in B, and either the target owns the surface points or
//! its field crosses too (a transversal crossing). Only certain moves may
//! refute (cycles, H1, domain exits).

use super::closure::Closures;
use super::lie::{lie, lie_series};
use super::modes::{all_modes, mode_closure, specialise, Mode};
use super::solve::{
    surface_query, Answer, Certificate, Query, Reason, Solved, Solver, SolverSettings, Witness,
};
use super::surface::{Sign, SignMemo, SurfaceTable};
use crate::design::Design;
use crate::expr::{DerivativeStop, ExprId, ExprPool, Op1, Op2, VarId, MAX_JUNCTION_TERMS};
use crate::knob::Knob;
use crate::tree::Status;
use rustc_hash::{FxHashMap, FxHashSet};
use std::cell::RefCell;
use std::collections::HashMap;

/// Most switching surfaces per field that are split into modes.
pub const MAX_SWITCHES: usize = 8;
/// Order of the Lie derivatives used at tangencies.
pub const LIE_ORDER: usize = 3;
/// Width of the band next to a surface on which barrier certificates are checked.
pub const BARRIER_BAND: f64 = 1e-3;
/// Decay rate allowed by barrier certificates (Grönwall: h' ≥ −K h keeps h > 0).
pub const BARRIER_RATE: f64 = 1000.0;
/// Corners where at most this many other surfaces vanish are analysed with
/// their signs chosen jointly (3^k × 3^k sign pairs); more fall back to one
/// conjunct per surface (sound, coarser).
pub const JOINT_CORNERS: usize = 3;
/// Why the moves stop being built when the run's deadline passes (the
/// queries after it would all be unknown; the formulas for them can take
/// seconds on huge terms, outside any query's limit).
/// The boxes (relative half-widths) on which `certify_move` certified a
/// crossing: under the closed loop (a certain move) and under the source
/// leaf's own field (an escape).
#[derive(Clone, Copy, Debug, Default)]
struct Certified {
    closed_loop: Option<f64>,
    own: Option<f64>,
}

/// A crossing state certified on the box of relative half-width `delta`
/// around it: a real crossing lies in that box.
fn on_box(state: &[f64], delta: f64) -> Witness {
    Witness {
        state: state.to_vec(),
        certificate: Certificate::Box(delta),
    }
}

/// Why building the moves must stop now, if it must: the run's deadline
/// passed, or the formulas outgrew the pool's junction limit.
fn stop_building(design: &Design) -> Option<String> {
    if crate::deadline::run_deadline_passed() {
        return Some(run_over());
    }
    let terms = design.model.pool.junction_terms();
    (terms > MAX_JUNCTION_TERMS).then(|| {
        format!(
            "the moves' formulas passed {MAX_JUNCTION_TERMS} junction terms (the formula memory limit, docs/limits.md) while being built; nest wide composites (a fallback of K children as a fallback of fallbacks)"
        )
    })
}

fn run_over() -> String {
    format!(
        "the run's time limit ({}) passed while the moves were being built; raise {0}",
        Knob::TimeLimit
    )
}

/// The quick attempts get this fraction of the per-query time limit.
pub const QUICK_DIVISOR: u32 = 5;

/// A leaf's operating region restricted to one status of the root.
#[derive(Clone, Debug)]
pub struct Part {
    pub leaf: usize,
    /// The root's status in this part (S_0, F_0, or running).
    pub root: Status,
    /// The part as a state predicate.
    pub formula: ExprId,
    /// The surfaces its formula mentions.
    pub surfaces: Vec<usize>,
}

/// Where a move goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    Part(usize),
    /// Out of the analysed space through the `constraint` (surface index).
    Constraint(usize),
    /// Out through a face of the box: state index, upper face.
    Face(usize, bool),
}

/// The surface a move crosses, for messages and rates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Crossed {
    pub g: ExprId,
    /// A comparison the user wrote on it (or the face's bound).
    pub term: ExprId,
}

/// A possible move (the solver could not rule it out).
#[derive(Clone, Debug)]
pub struct Move {
    /// Source part.
    pub from: usize,
    pub target: Target,
    pub crossed: Crossed,
    /// Certain (with a certified crossing state of the closed loop) or
    /// only not excluded.
    pub answer: Answer,
    /// A certified state from which the source leaf's *own* field carries
    /// the state across (what H1 and domain invariance are about, even
    /// where the closed loop would slide instead).
    pub escape: Option<Witness>,
}

/// One leaf's closed-loop field split into smooth modes.
#[derive(Clone, Debug)]
pub(crate) struct LeafField {
    pub field: Vec<ExprId>,
    pub switches: Vec<super::atoms::Switch>,
    /// Realisable open modes: (mode, its closure, the smooth field there).
    pub modes: Vec<(Mode, ExprId, Vec<ExprId>)>,
    /// Per mode: the open mode (strict sides), where the smooth field is
    /// the leaf's field.
    pub open: Vec<ExprId>,
    /// Where the leaf may slide between its own modes: a point of a switch
    /// surface where the fields of the two modes on either side both point
    /// toward it (attractive), a superset.
    pub sliding: ExprId,
}

/// Which two leaves an adjacency is between, across which surface, and
/// on which side the lower-numbered leaf lies: the same pair of leaves
/// can meet on one surface both ways round (a checkerboard), and each
/// way is a meeting set of its own.
type AdjacencyKey = (usize, usize, Crossed, bool);

impl Adjacency {
    /// Leaf i lies on the g < 0 side when `toward_positive`, leaf j beyond.
    fn key_of(i: usize, j: usize, crossed: Crossed, toward_positive: bool) -> AdjacencyKey {
        let low_on_negative = (i <= j) == toward_positive;
        (i.min(j), i.max(j), crossed, low_on_negative)
    }

    fn key(&self) -> AdjacencyKey {
        Adjacency::key_of(
            self.from_leaf,
            self.to_leaf,
            self.crossed,
            self.toward_positive,
        )
    }
}

/// A surface where two leaves' regions meet (for Theorem 3).
#[derive(Clone, Debug)]
pub(crate) struct Adjacency {
    pub from_leaf: usize,
    pub to_leaf: usize,
    pub crossed: Crossed,
    /// Where on the surface they meet (a superset).
    pub context: ExprId,
    /// The `to` side is g > 0.
    pub toward_positive: bool,
    /// Across a periodic state's wrap: the `to` side's field and modes are
    /// those at the other end of the seam (this state at this value).
    pub wrap: Option<(VarId, f64)>,
}

#[derive(Clone, Debug)]
pub struct Abstraction {
    pub surfaces: SurfaceTable,
    pub parts: Vec<Part>,
    pub moves: Vec<Move>,
    /// Per leaf: its field in smooth modes (internal: the modes' tuples
    /// are the abstraction's working form, not an API).
    pub(crate) fields: Vec<LeafField>,
    pub(crate) adjacencies: Vec<Adjacency>,
    /// Per part: an outer box of its closure (`None`: empty).
    pub boxes: Vec<Option<Vec<(f64, f64)>>>,
    /// Per leaf: its field mentions a periodic state outside sin/cos, so it
    /// may jump at the wrap (sliding there is not analysed).
    pub(crate) wrap_discontinuous: Vec<bool>,
    /// Why the abstraction may be missing moves (then nothing that relies
    /// on it may be called proved).
    pub incomplete: Option<String>,
    /// Per leaf: its parts are in this abstraction.
    pub(crate) built_for: Vec<bool>,
    pub queries: usize,
    pub millis: u64,
    /// z3 checks behind the moves (0: none reached z3).
    pub z3_checks: u64,
    /// Queries the exact line sweep decided.
    pub swept: u64,
    memo: Memo,
    /// Surfaces g across which a derivative stopped while a formula was
    /// built: that formula excluded nothing (see [`Self::name_stops`]).
    derivative_stops: RefCell<FxHashMap<ExprId, DerivativeStop>>,
    /// Per leaf its parts, per part its moves (indices), built once the
    /// moves are: the checks ask per leaf and per part, and a scan of all
    /// parts or moves each time made them quadratic on a K-sequence.
    index: Index,
}

#[derive(Clone, Debug, Default)]
struct Index {
    parts_of_leaf: Vec<Vec<usize>>,
    moves_of_part: Vec<Vec<usize>>,
}

/// Pure rewrites of part formulas, each done once: the corner conditions
/// ask for the same (formula, surface, sign) substitutions and closures
/// for every candidate move.
#[derive(Default)]
struct Memo {
    at_sign: RefCell<SignMemo>,
    closure: RefCell<Closures>,
}

impl Clone for Memo {
    fn clone(&self) -> Memo {
        Memo::default()
    }
}

impl std::fmt::Debug for Memo {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Memo")
    }
}

/// How the sign of g_s changes at a move.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Transition {
    /// From g < 0 (or g > 0 when `up` is false) to g = 0 or beyond.
    Arrive { up: bool },
    /// From g = 0 (moving along s) into g > 0 (or g < 0).
    Leave { up: bool },
}

impl Transition {
    const ALL: [Transition; 4] = [
        Transition::Arrive { up: true },
        Transition::Arrive { up: false },
        Transition::Leave { up: true },
        Transition::Leave { up: false },
    ];

    fn before(self) -> Sign {
        match self {
            Transition::Arrive { up: true } => Sign::Neg,
            Transition::Arrive { up: false } => Sign::Pos,
            Transition::Leave { .. } => Sign::Zero,
        }
    }

    fn after(self) -> Vec<Sign> {
        match self {
            Transition::Arrive { up: true } => vec![Sign::Zero, Sign::Pos],
            Transition::Arrive { up: false } => vec![Sign::Zero, Sign::Neg],
            Transition::Leave { up: true } => vec![Sign::Pos],
            Transition::Leave { up: false } => vec![Sign::Neg],
        }
    }

    fn up(self) -> bool {
        match self {
            Transition::Arrive { up } | Transition::Leave { up } => up,
        }
    }
}

/// A possible move from an exit into a part, before the solver has seen it.
///
/// Its corner conjuncts are built only when a query without them cannot
/// settle it: they only add conjuncts, so an unsat answer without them
/// stands, and a crossing certified on a box is a move whatever they say.
struct Candidate {
    from: usize,
    to: usize,
    surface: usize,
    transition: Transition,
    /// Index of the exit (in the open exits) the move continues.
    exit: usize,
    /// The two parts' formulas folded near the exit, for the corners.
    ends: (ExprId, ExprId),
    /// A box holding every meeting point: the exit's box ∩ the target
    /// part's outer box.
    meeting_box: Vec<(f64, f64)>,
    /// The meeting points of the two closures on the surface (∧ corners
    /// once `cornered`).
    meet: ExprId,
    /// A strict first-order crossing (arrivals only).
    strict: Option<ExprId>,
    /// The full crossing condition.
    cross: ExprId,
    cornered: bool,
}

impl Candidate {
    /// meet ∧ a strict first-order crossing (arrivals only).
    fn first_order(&self, pool: &ExprPool) -> Option<ExprId> {
        self.strict.map(|c| pool.and([self.meet, c]))
    }

    /// meet ∧ the full crossing condition.
    fn full(&self, pool: &ExprPool) -> ExprId {
        pool.and([self.meet, self.cross])
    }

    /// The first query asked: the strict first-order crossing, or the
    /// full condition for a departure.
    fn first(&self, pool: &ExprPool) -> ExprId {
        self.first_order(pool).unwrap_or_else(|| self.full(pool))
    }
}

/// A possible exit of a part out of the analysed space (a box face or
/// the constraint's surface), with the query that decides it.
struct SpaceExit {
    from: usize,
    target: Target,
    crossed: Crossed,
    g: ExprId,
    query: ExprId,
}

/// One (part, surface, transition) whose exit the solver could not rule out.
struct Exit {
    part: usize,
    surface: usize,
    transition: Transition,
    /// g_s = 0 ∧ relax(p[s := before]).
    source: ExprId,
}

impl Abstraction {
    /// The abstraction over every leaf of the model.
    pub fn build(design: &Design, settings: SolverSettings) -> Abstraction {
        let all: Vec<usize> = (0..design.model.leaves.len()).collect();
        Abstraction::build_for(design, &all, settings)
    }

    /// The abstraction over the parts of `leaves` (P of Theorem 2).
    pub fn build_for(design: &Design, leaves: &[usize], settings: SolverSettings) -> Abstraction {
        let mut abs = Abstraction {
            surfaces: SurfaceTable::default(),
            parts: vec![],
            moves: vec![],
            fields: vec![],
            adjacencies: vec![],
            boxes: vec![],
            wrap_discontinuous: vec![false; design.model.leaves.len()],
            incomplete: None,
            built_for: (0..design.model.leaves.len())
                .map(|k| leaves.contains(&k))
                .collect(),
            queries: 0,
            millis: 0,
            z3_checks: 0,
            swept: 0,
            memo: Memo::default(),
            derivative_stops: Default::default(),
            index: Index::default(),
        };
        abs.make_parts(design, leaves);
        abs.localise_parts(design, settings);
        abs.drop_empty_parts(design, settings);
        abs.fields = (0..design.model.leaves.len())
            .map(|k| abs.leaf_field(design, k, leaves.contains(&k), settings))
            .collect();
        abs.find_wrap_discontinuities(design, leaves);
        abs.find_moves(design, settings);
        abs.name_stops();
        abs.index = abs.make_index(design.model.leaves.len());
        abs
    }

    fn make_index(&self, leaves: usize) -> Index {
        let mut index = Index {
            parts_of_leaf: vec![Vec::new(); leaves],
            moves_of_part: vec![Vec::new(); self.parts.len()],
        };
        for (p, part) in self.parts.iter().enumerate() {
            index.parts_of_leaf[part.leaf].push(p);
        }
        for (m, mv) in self.moves.iter().enumerate() {
            index.moves_of_part[mv.from].push(m);
        }
        index
    }

    /// A derivative across surface g, or `None` after recording why it
    /// stopped: the caller then excludes nothing and certifies nothing
    /// with it, so every move across g stays possible.
    fn derived<T>(&self, g: ExprId, built: Result<T, DerivativeStop>) -> Option<T> {
        built
            .map_err(|stop| {
                self.derivative_stops.borrow_mut().entry(g).or_insert(stop);
            })
            .ok()
    }

    /// The moves across a surface where a derivative stopped were kept
    /// because of it: their reason says so, naming the limit. A stop at the
    /// run's deadline makes the abstraction incomplete, as the deadline
    /// does where it stops building the moves.
    fn name_stops(&mut self) {
        let stops = self.derivative_stops.take();
        if stops.values().any(|&s| s == DerivativeStop::RunDeadline) {
            self.mark_incomplete(DerivativeStop::RunDeadline.to_string());
        }
        for m in &mut self.moves {
            if let (Answer::Maybe(_), Some(stop)) = (&m.answer, stops.get(&m.crossed.g)) {
                let why = format!("the move could not be excluded: {stop}");
                m.answer = Answer::Maybe(Reason::Uncertain(why));
            }
        }
    }

    fn note(&mut self, solved: &[Solved]) {
        self.queries += solved.iter().map(|s| s.calls).sum::<usize>();
        self.millis += solved.iter().map(|s| s.millis).sum::<u64>();
        self.z3_checks += solved.iter().map(|s| u64::from(s.z3_checks)).sum::<u64>();
        self.swept += solved.iter().filter(|s| s.swept).count() as u64;
    }

    /// `SurfaceTable::at_sign`, memoised.
    fn at_sign(&self, pool: &ExprPool, e: ExprId, s: usize, sign: Sign) -> ExprId {
        let mut memo = self.memo.at_sign.borrow_mut();
        self.surfaces.at_sign_with(pool, e, s, sign, &mut memo)
    }

    /// `closure::closure`, memoised.
    fn closed(&self, pool: &ExprPool, e: ExprId) -> ExprId {
        self.memo.closure.borrow_mut().closure(pool, e)
    }

    fn mark_incomplete(&mut self, why: String) {
        self.incomplete.get_or_insert(why);
    }

    fn make_parts(&mut self, design: &Design, leaves: &[usize]) {
        let meta = design.regions.metadata[0];
        let nodes: Vec<ExprId> = leaves
            .iter()
            .map(|&k| design.regions.operating[design.tree.leaf_node(k)])
            .collect();
        let mut roots = vec![meta.success, meta.failure];
        roots.extend(nodes);
        let lowered = design.regions.lower_all(&design.model.pool, &roots);
        let (s0, f0) = (lowered[0], lowered[1]);
        let pool = &design.model.pool;
        let (not_s0, not_f0) = (pool.not(s0), pool.not(f0));
        for (&leaf, &omega) in leaves.iter().zip(&lowered[2..]) {
            let classes = [
                (Status::Running, pool.and([omega, not_s0, not_f0])),
                (Status::Success, pool.and([omega, s0])),
                (Status::Failure, pool.and([omega, f0, not_s0])),
            ];
            for (root, formula) in classes {
                if pool.as_bool(formula) == Some(false) {
                    continue;
                }
                self.parts.push(Part {
                    leaf,
                    root,
                    formula,
                    surfaces: vec![],
                });
            }
        }
        let mut roots: Vec<ExprId> = self.parts.iter().map(|p| p.formula).collect();
        roots.extend(design.model.constraint);
        self.surfaces.extend(pool, &roots);
        for p in &mut self.parts {
            p.surfaces = self.surfaces.surfaces_of(pool, p.formula);
        }
    }

    /// Parts the solver shows empty take no part in moves (their relaxed
    /// closures need not be empty: `x < 9 ∧ x ≥ 9` relaxes to `x = 9`).
    fn drop_empty_parts(&mut self, design: &Design, settings: SolverSettings) {
        let queries: Vec<Query> = self.parts.iter().map(|p| Query::from(p.formula)).collect();
        let solved = Solver::new(&design.model, settings).ask_all(&queries);
        self.note(&solved);
        let keep: Vec<bool> = solved
            .iter()
            .zip(&self.boxes)
            .map(|(s, b)| b.is_some() && s.answer.possible())
            .collect();
        let mut k = keep.iter();
        self.parts.retain(|_| *k.next().unwrap_or(&true));
        let mut k = keep.iter();
        self.boxes.retain(|_| *k.next().unwrap_or(&true));
    }

    /// Shrinks each part's formula to what matters near it, exactly. An
    /// outer box B of the part's closure (interval propagation) is computed
    /// from the whole formula once; every surface that keeps one strict
    /// sign on a box slightly wider than B is constant on the part, so its
    /// comparisons become literals, and B itself (a hair wider) is
    /// conjoined. The result defines the same set as the part: outside B
    /// the part is empty and so is the conjunction, inside it the folded
    /// comparisons have the truth they replaced. The i-th leaf of a
    /// K-sequence mentions i surfaces, of which two can vanish on it, so
    /// every later query is small and the analysis linear in K.
    fn localise_parts(&mut self, design: &Design, settings: SolverSettings) {
        let quick = SolverSettings {
            timeout: settings.timeout / QUICK_DIVISOR,
            ..settings
        };
        let closure = design
            .model
            .constraint
            .map(|c| super::closure::closure(&design.model.pool, c));
        let relaxed: Vec<ExprId> = (0..self.parts.len())
            .map(|p| super::closure::closure(&design.model.pool, self.parts[p].formula))
            .collect();
        self.boxes = {
            let solver = Self::solver(design, quick, closure);
            relaxed.iter().map(|&r| solver.enclosing_box(r)).collect()
        };
        for p in 0..self.parts.len() {
            let Some(bx) = self.boxes[p].clone() else {
                self.parts[p].formula = design.model.pool.bool(false);
                self.parts[p].surfaces.clear();
                continue;
            };
            let local = local_box(design, &bx);
            let signs: HashMap<usize, Sign> = {
                let solver = Self::solver(design, quick, closure);
                self.parts[p]
                    .surfaces
                    .iter()
                    .filter_map(|&s| {
                        solver
                            .sign_on(&local.signs_on, self.surfaces.surfaces[s].g)
                            .map(|sign| (s, sign))
                    })
                    .collect()
            };
            let pool = &design.model.pool;
            let folded = self.surfaces.at_signs(pool, self.parts[p].formula, &signs);
            let mut conjuncts = vec![folded];
            conjuncts.extend(local.bounds(pool, &design.model.states));
            let part = &mut self.parts[p];
            part.formula = pool.and(conjuncts);
            part.surfaces.retain(|s| !signs.contains_key(s));
        }
    }

    fn leaf_field(
        &mut self,
        design: &Design,
        k: usize,
        used: bool,
        settings: SolverSettings,
    ) -> LeafField {
        let (field, switches) = super::field_switches(design, k);
        let single = |design: &Design, field: Vec<ExprId>| LeafField {
            field: field.clone(),
            switches: vec![],
            modes: vec![(vec![], design.model.pool.bool(true), field)],
            open: vec![design.model.pool.bool(true)],
            sliding: design.model.pool.bool(false),
        };
        if switches.is_empty() || !used {
            return single(design, field);
        }
        if switches.len() > MAX_SWITCHES {
            self.mark_incomplete(format!(
                "the field of `{}` has {} switching surfaces (limit {MAX_SWITCHES})",
                design.model.leaves[k].name,
                switches.len()
            ));
            return single(design, field);
        }
        let pool = &design.model.pool;
        let candidates: Vec<(Mode, ExprId, Vec<ExprId>)> = all_modes(switches.len())
            .into_iter()
            .map(|m| {
                let closure = mode_closure(pool, &switches, &m);
                let smooth = specialise(pool, &field, &switches, &m);
                (m, closure, smooth)
            })
            .collect();
        let queries: Vec<Query> = candidates.iter().map(|(_, c, _)| Query::from(*c)).collect();
        let solved = Solver::new(&design.model, settings).ask_all(&queries);
        self.note(&solved);
        let modes: Vec<(Mode, ExprId, Vec<ExprId>)> = candidates
            .into_iter()
            .zip(&solved)
            .filter(|(_, s)| s.answer.possible())
            .map(|(m, _)| m)
            .collect();
        let open = modes
            .iter()
            .map(|(m, _, _)| super::modes::mode_open(&design.model.pool, &switches, m))
            .collect();
        let sliding = sliding_region(design, &switches, &modes).unwrap_or_else(|stop| {
            // Sliding may then be anywhere, for every surface the leaf meets.
            self.mark_incomplete(format!("some moves could not be excluded: {stop}"));
            design.model.pool.bool(true)
        });
        LeafField {
            field,
            switches,
            modes,
            open,
            sliding,
        }
    }

    fn find_wrap_discontinuities(&mut self, design: &Design, leaves: &[usize]) {
        let pool = &design.model.pool;
        for &k in leaves {
            let lf = &self.fields[k];
            self.wrap_discontinuous[k] = periodic_states(design).any(|(_, v)| {
                lf.field
                    .iter()
                    .any(|&f| super::occurs_outside_trig(pool, f, v))
            });
        }
    }

    /// A solver whose constraint is relaxed to its closure: moves happen on
    /// the boundary of the analysed space too.
    fn solver(design: &Design, settings: SolverSettings, closure: Option<ExprId>) -> Solver<'_> {
        Solver::over(&design.model, settings, closure)
    }

    fn find_moves(&mut self, design: &Design, settings: SolverSettings) {
        let quick = SolverSettings {
            timeout: settings.timeout / QUICK_DIVISOR,
            ..settings
        };
        let closure = design
            .model
            .constraint
            .map(|c| super::closure::closure(&design.model.pool, c));
        // 1. Which (part, surface, transition) can be left at all: only
        // across surfaces that touch the part's closure.
        let mut exits = Vec::new();
        let mut queries = Vec::new();
        let touching = self.touching(design, quick, closure);
        for &(p, s) in &touching {
            if let Some(why) = stop_building(design) {
                self.mark_incomplete(why);
                break;
            }
            {
                for t in Transition::ALL {
                    let (exit, query) = self.exit_query(design, p, s, t);
                    exits.push(exit);
                    queries.push(query);
                }
            }
        }
        let solved = Self::solver(design, quick, closure).ask_all(&queries);
        self.note(&solved);
        let mut open: Vec<Exit> = exits
            .into_iter()
            .zip(&solved)
            .filter(|(_, s)| s.answer.possible())
            .map(|(e, _)| e)
            .collect();
        // 2. Barrier certificates rule arrivals out (pure band first, then Grönwall).
        for (rate, limits) in [(0.0, quick), (BARRIER_RATE, settings)] {
            let queries: Vec<Query> = open
                .iter()
                .map(|e| self.barrier_query(design, e, rate))
                .collect();
            let solved = Self::solver(design, limits, closure).ask_all(&queries);
            self.note(&solved);
            open = open
                .into_iter()
                .zip(&solved)
                .filter(|(_, s)| s.answer.possible())
                .map(|(e, _)| e)
                .collect();
        }
        // 3. Per target part, then out of the space.
        self.part_moves(design, &open, settings, closure);
        self.space_exits(design, settings, closure);
        self.wrap_moves(design, settings, closure);
        // 4. Surfaces between leaves that no move crosses, for Theorem 3.
        self.meeting_adjacencies(design, &touching, quick, closure);
        self.wrap_adjacencies(design, quick, closure);
    }

    /// The wrap of a periodic state as a switching surface for Theorem 3,
    /// like any other: where a running part at the upper end of the seam
    /// meets one at the lower end (another leaf's, or its own when its
    /// field may jump at the wrap). The two sides' fields are compared at
    /// their own ends of the seam.
    fn wrap_adjacencies(
        &mut self,
        design: &Design,
        settings: SolverSettings,
        closure: Option<ExprId>,
    ) {
        let pool = &design.model.pool;
        let mut found = Vec::new();
        let mut queries = Vec::new();
        for (j, v) in periodic_states(design).collect::<Vec<_>>() {
            let Some((lo, hi)) = design.model.domain[j] else {
                continue;
            };
            let x = pool.var_ref(v);
            let (hi_e, lo_e) = (pool.num(hi), pool.num(lo));
            let g = pool.binary(Op2::Sub, x, hi_e);
            let crossed = Crossed {
                g,
                term: pool.binary(Op2::Eq, x, hi_e),
            };
            let running: Vec<usize> = (0..self.parts.len())
                .filter(|&p| self.parts[p].root == Status::Running)
                .collect();
            // Parts differ across the seam only where some part mentions
            // the state outside sin/cos (as for the wrap's moves).
            let mentions = self
                .parts
                .iter()
                .any(|p| super::occurs_outside_trig(pool, p.formula, v));
            let at_lo = |e: ExprId| pool.substitute_all(&[e], &|w| (w == v).then_some(lo_e))[0];
            for &p in &running {
                for &q in &running {
                    let (i, k) = (self.parts[p].leaf, self.parts[q].leaf);
                    let same = i == k && p == q && self.wrap_discontinuous[i];
                    if !(same || (i != k && mentions))
                        || !self.boxes_meet_at_seam(p, q, j, (lo, hi))
                    {
                        continue;
                    }
                    let src = self.closed(pool, self.parts[p].formula);
                    let moved = at_lo(self.parts[q].formula);
                    let context = pool.and([src, self.closed(pool, moved)]);
                    if pool.as_bool(context) == Some(false) {
                        continue;
                    }
                    let off = self.off_at_seam(pool, (p, q), g, &at_lo);
                    queries.push(surface_query(pool, g, &[context, off]));
                    found.push(Adjacency {
                        from_leaf: i,
                        to_leaf: k,
                        crossed,
                        context,
                        toward_positive: true,
                        wrap: Some((v, lo)),
                    });
                }
            }
        }
        let solved = Self::solver(design, settings, closure).ask_all(&queries);
        self.note(&solved);
        let possible = found
            .into_iter()
            .zip(&solved)
            .filter(|(_, s)| s.answer.possible());
        self.adjacencies.extend(possible.map(|(a, _)| a));
    }

    /// On a face of the seam g = 0, not where p (at its upper end) and q
    /// (at its lower end, `at_lo`) only touch along another surface of
    /// theirs: every other surface non-zero.
    fn off_at_seam(
        &self,
        pool: &ExprPool,
        (p, q): (usize, usize),
        g: ExprId,
        at_lo: &dyn Fn(ExprId) -> ExprId,
    ) -> ExprId {
        let zero = pool.num(0.0);
        let off: Vec<ExprId> = self.parts[p]
            .surfaces
            .iter()
            .map(|&r| self.surfaces.surfaces[r].g)
            .chain(
                self.parts[q]
                    .surfaces
                    .iter()
                    .map(|&r| at_lo(self.surfaces.surfaces[r].g)),
            )
            .filter(|&h| h != g)
            .map(|h| pool.binary(Op2::Ne, h, zero))
            .collect();
        pool.and(off)
    }

    /// Whether part p's outer box reaches the upper end of state j's seam
    /// and q's the lower end, overlapping in every other state: otherwise
    /// they cannot meet across the wrap (without this, every pair of the
    /// running parts would be asked).
    fn boxes_meet_at_seam(&self, p: usize, q: usize, j: usize, (lo, hi): (f64, f64)) -> bool {
        let (Some(bp), Some(bq)) = (self.boxes[p].as_deref(), self.boxes[q].as_deref()) else {
            return false;
        };
        bp[j].1 >= hi
            && bq[j].0 <= lo
            && bp
                .iter()
                .zip(bq)
                .enumerate()
                .all(|(d, (a, b))| d == j || (a.0 <= b.1 && b.0 <= a.1))
    }

    /// Adjacencies where two running parts of different leaves share a
    /// face of a surface that no move crosses (both fields push away from
    /// it, or along it): Theorem 3 must see them too, since solutions that
    /// start on a repulsive surface are not unique, and there a run may
    /// begin with the neighbour (module docs). The moves' adjacencies come
    /// from arrivals only (`push_move`). Faces of S_0 and F_0 are left to
    /// those: once the root has succeeded or failed, nothing is claimed.
    fn meeting_adjacencies(
        &mut self,
        design: &Design,
        touching: &[(usize, usize)],
        settings: SolverSettings,
        closure: Option<ExprId>,
    ) {
        let pool = &design.model.pool;
        let mut known: FxHashSet<AdjacencyKey> =
            self.adjacencies.iter().map(Adjacency::key).collect();
        let mut mentioning: Vec<Vec<usize>> = vec![Vec::new(); self.surfaces.surfaces.len()];
        for (q, part) in self.parts.iter().enumerate() {
            for &s in &part.surfaces {
                mentioning[s].push(q);
            }
        }
        let mut found = Vec::new();
        let mut queries = Vec::new();
        let boxes = Self::solver(design, settings_for_certificates(), closure);
        for &(p, s) in touching {
            let i = self.parts[p].leaf;
            let crossed = self.crossed(s);
            for &q in &mentioning[s] {
                let j = self.parts[q].leaf;
                let Some(bp) = self.boxes[p].as_deref() else {
                    continue;
                };
                let running = |k: usize| self.parts[k].root == Status::Running;
                if i == j || !running(p) || !running(q) || !boxes_meet(bp, self.boxes[q].as_deref())
                {
                    continue;
                }
                for up in [true, false] {
                    if known.contains(&Adjacency::key_of(i, j, crossed, up)) {
                        continue;
                    }
                    if let Some(face) = self.face_context(pool, &boxes, (p, q), s, up) {
                        let g = self.surfaces.surfaces[s].g;
                        queries.push(surface_query(pool, g, &[face]));
                        // Checked on all of the meeting set, corners too,
                        // as the moves' adjacencies are.
                        let t = Transition::Arrive { up };
                        found.push((i, j, s, self.meeting(pool, p, q, s, t), up));
                    }
                }
            }
        }
        let solved = Self::solver(design, settings, closure).ask_all(&queries);
        self.note(&solved);
        for ((i, j, s, context, up), answer) in found.into_iter().zip(&solved) {
            let crossed = self.crossed(s);
            if !answer.answer.possible() || !known.insert(Adjacency::key_of(i, j, crossed, up)) {
                continue;
            }
            self.adjacencies.push(Adjacency {
                from_leaf: i,
                to_leaf: j,
                crossed,
                context,
                toward_positive: up,
                wrap: None,
            });
        }
    }

    /// Where part p (on the − side of s when `up`, else the + side) and
    /// part q (on s or beyond) may meet on a face of s: off every other
    /// surface of the two, so not only at a corner where they touch (a
    /// corner is no switching surface of the two; its moves are the
    /// moves'). `None` when literally empty.
    fn face_context(
        &self,
        pool: &ExprPool,
        boxes: &Solver,
        (p, q): (usize, usize),
        s: usize,
        up: bool,
    ) -> Option<ExprId> {
        // q on the open other side: a part that lies on s (a segment on a
        // line) is no side of it, and its field never acts there.
        let t = Transition::Arrive { up };
        let other = if up { Sign::Pos } else { Sign::Neg };
        let src = self.at_sign(pool, self.parts[p].formula, s, t.before());
        let dst = self.at_sign(pool, self.parts[q].formula, s, other);
        let meeting = pool.and([self.closed(pool, src), self.closed(pool, dst)]);
        // Only the surfaces that may vanish where the two outer boxes meet:
        // the others are non-zero on the whole meeting set already.
        let bx = intersection(self.boxes[p].as_deref()?, self.boxes[q].as_deref()?)?;
        let zero = pool.num(0.0);
        let off: Vec<ExprId> = self.parts[p]
            .surfaces
            .iter()
            .chain(&self.parts[q].surfaces)
            .map(|&r| self.surfaces.surfaces[r].g)
            .filter(|&g| g != self.surfaces.surfaces[s].g && boxes.may_vanish(&bx, g))
            .map(|g| pool.binary(Op2::Ne, g, zero))
            .collect();
        let context = pool.and([meeting, pool.and(off)]);
        (pool.as_bool(context) != Some(false)).then_some(context)
    }

    /// Where the closures of part p (before transition t across s) and of
    /// part q (after it) meet, a superset: relax(p[s := before]) ∧
    /// relax(q[s := after]).
    fn meeting(&self, pool: &ExprPool, p: usize, q: usize, s: usize, t: Transition) -> ExprId {
        let src = self.at_sign(pool, self.parts[p].formula, s, t.before());
        let src = self.closed(pool, src);
        let whole: Vec<ExprId> = t
            .after()
            .into_iter()
            .map(|a| {
                let f = self.at_sign(pool, self.parts[q].formula, s, a);
                self.closed(pool, f)
            })
            .collect();
        pool.and([src, pool.or(whole)])
    }

    fn crossed(&self, s: usize) -> Crossed {
        let sf = &self.surfaces.surfaces[s];
        Crossed {
            g: sf.g,
            term: sf.term,
        }
    }

    /// The (part, surface) pairs where the surface may meet the part's
    /// closure: g_s = 0 ∧ relax(p) is satisfiable. A move out of p across
    /// s happens at a state x* of cl(p) with g_s(x*) = 0 (module docs), and
    /// relax over-approximates the closure, so the others have no exits.
    fn touching(
        &mut self,
        design: &Design,
        settings: SolverSettings,
        closure: Option<ExprId>,
    ) -> Vec<(usize, usize)> {
        let mut pairs = Vec::new();
        let mut queries = Vec::new();
        for p in 0..self.parts.len() {
            let pool = &design.model.pool;
            let relaxed = self.closed(pool, self.parts[p].formula);
            for &s in &self.parts[p].surfaces {
                let g = self.surfaces.surfaces[s].g;
                pairs.push((p, s));
                queries.push(surface_query(pool, g, &[relaxed]));
            }
        }
        let solved = Self::solver(design, settings, closure).ask_all(&queries);
        self.note(&solved);
        pairs
            .into_iter()
            .zip(&solved)
            .filter(|(_, s)| s.answer.possible())
            .map(|(pair, _)| pair)
            .collect()
    }

    /// g_s = 0 ∧ relax(p[s := before]) ∧ relax(¬p[s := after]) ∧ cross.
    fn exit_query(&self, design: &Design, p: usize, s: usize, t: Transition) -> (Exit, Query) {
        let part = &self.parts[p];
        let g = self.surfaces.surfaces[s].g;
        let pool = &design.model.pool;
        let src = self.at_sign(pool, part.formula, s, t.before());
        let src = self.closed(pool, src);
        let source = surface_query(pool, g, &[src]).exact;
        let outside: Vec<ExprId> = t
            .after()
            .into_iter()
            .map(|a| {
                let f = self.at_sign(pool, part.formula, s, a);
                let not = pool.not(f);
                self.closed(pool, not)
            })
            .collect();
        let outside = pool.or(outside);
        // A cheap necessary condition first: every arrival condition implies
        // the first-order L_1 g ≷ 0 of some mode (also under sliding).
        let cross = match t {
            Transition::Arrive { up } => self.weak(design, part.leaf, g, up),
            // The target's field acts after the state leaves s; here only
            // whether it could have stayed on s.
            Transition::Leave { .. } => self.stayed_on(design, p, s),
        };
        let exact = design.model.pool.and([source, outside, cross]);
        (
            Exit {
                part: p,
                surface: s,
                transition: t,
                source,
            },
            Query::from(exact),
        )
    }

    /// The necessary condition for leaf `leaf`'s field to bring g to 0 from
    /// below (`up`) or above, at a point of g = 0.
    fn arrival(&self, design: &Design, leaf: usize, g: ExprId, up: bool) -> ExprId {
        self.field_condition(design, leaf, g, up, arrive_series)
    }

    /// Per mode: a Lie-series condition (arrival or crossing), or, on an
    /// internal switching surface of the controller (where the leaf may
    /// slide between its own modes, a convex combination), the weaker
    /// first-order L_1 g ≷ 0 of some mode.
    fn field_condition(
        &self,
        design: &Design,
        leaf: usize,
        g: ExprId,
        up: bool,
        series: Series,
    ) -> ExprId {
        let states = design.model.states.clone();
        let lf = &self.fields[leaf];
        let pool = &design.model.pool;
        let options: Vec<ExprId> = lf
            .modes
            .iter()
            .map(|(_, closure, field)| {
                let Some(condition) = self.derived(g, series(pool, g, field, &states, up)) else {
                    return pool.bool(true);
                };
                let Some(l1) = self.derived(g, lie(pool, g, field, &states)) else {
                    return pool.bool(true);
                };
                let zero = pool.num(0.0);
                let weak = pool.binary(if up { Op2::Ge } else { Op2::Le }, l1, zero);
                let sliding = pool.and([lf.sliding, weak]);
                let cond = pool.or([condition, sliding]);
                pool.and([*closure, cond])
            })
            .collect();
        pool.or(options)
    }

    /// Leaving s = {g = 0} into its `up` side, into part q, after moving
    /// along s inside part p: right after, the state is in q's region on
    /// that side, under q's field, so q's field does not push it back
    /// (first order, weakly). See also [`Self::stayed_on`].
    fn leave_condition(&self, design: &Design, p: usize, q: usize, s: usize, up: bool) -> ExprId {
        let g = self.surfaces.surfaces[s].g;
        let into_q = self.weak(design, self.parts[q].leaf, g, up);
        let stayed = self.stayed_on(design, p, s);
        design.model.pool.and([into_q, stayed])
    }

    /// The state moved along s inside part p before leaving it: if p lies
    /// on one side σ of s only and x* touches that side, p's field there
    /// must not push the state strictly into p's interior (it could not
    /// have stayed on s). Independent of the target, so exits are pruned
    /// by it before any target is tried.
    fn stayed_on(&self, design: &Design, p: usize, s: usize) -> ExprId {
        let g = self.surfaces.surfaces[s].g;
        let formula = self.parts[p].formula;
        let pool = &design.model.pool;
        let on_pos = self.at_sign(pool, formula, s, Sign::Pos);
        let on_neg = self.at_sign(pool, formula, s, Sign::Neg);
        let side = match (
            pool.as_bool(on_pos) == Some(false),
            pool.as_bool(on_neg) == Some(false),
        ) {
            (false, true) => Some((true, on_pos)),
            (true, false) => Some((false, on_neg)),
            _ => None,
        };
        let Some((p_up, region)) = side else {
            return pool.bool(true);
        };
        let touches = self.closed(pool, region);
        let away = pool.not(touches);
        // p's side is up (g > 0): p's field must have L_1 g ≤ 0 there.
        let stays = self.not_pushing(design, self.parts[p].leaf, g, !p_up);
        design.model.pool.or([away, stays])
    }

    /// Some mode of `leaf` has L_1 g ≥ 0 (`up`) or ≤ 0 at the point,
    /// conserved modes (L_1 g ≡ 0) included: "does not push the other way".
    fn not_pushing(&self, design: &Design, leaf: usize, g: ExprId, up: bool) -> ExprId {
        let op = if up { Op2::Ge } else { Op2::Le };
        self.first_order(design, leaf, g, op, false)
    }

    /// Some mode of `leaf` has L_1 g ≥ 0 (`up`) or ≤ 0 at the point; modes
    /// that conserve g (L_1 g ≡ 0) never cross it and are left out.
    fn weak(&self, design: &Design, leaf: usize, g: ExprId, up: bool) -> ExprId {
        let op = if up { Op2::Ge } else { Op2::Le };
        self.first_order(design, leaf, g, op, true)
    }

    /// OR over the modes of `leaf`: the mode's closure ∧ L_1 g `op` 0,
    /// without the modes where L_1 g is literally 0 when `skip_conserved`.
    fn first_order(
        &self,
        design: &Design,
        leaf: usize,
        g: ExprId,
        op: Op2,
        skip_conserved: bool,
    ) -> ExprId {
        let states = design.model.states.clone();
        let pool = &design.model.pool;
        let options: Vec<ExprId> = self.fields[leaf]
            .modes
            .iter()
            .filter_map(|(_, closure, field)| {
                let Some(l1) = self.derived(g, lie(pool, g, field, &states)) else {
                    return Some(pool.bool(true));
                };
                if skip_conserved && pool.as_num(l1) == Some(0.0) {
                    return None;
                }
                let zero = pool.num(0.0);
                let c = pool.binary(op, l1, zero);
                Some(pool.and([*closure, c]))
            })
            .collect();
        pool.or(options)
    }

    /// "Some state in the band 0 ≤ h ≤ ε on the source side has
    /// L_X h + K·h < 0", h ≥ 0 on the source side (h = ∓g). Unsat proves
    /// the arrival impossible: while on the source side, h(t) ≥ h(0)·e^(−Kt),
    /// so h never reaches 0. Convex combinations of the leaf's modes obey
    /// the same inequality, so sliding among them is covered.
    fn barrier_query(&self, design: &Design, e: &Exit, rate: f64) -> Query {
        let Transition::Arrive { up } = e.transition else {
            return Query::from(design.model.pool.bool(true));
        };
        let part = &self.parts[e.part];
        let g = self.surfaces.surfaces[e.surface].g;
        let states = design.model.states.clone();
        let pool = &design.model.pool;
        let h = if up { pool.unary(Op1::Neg, g) } else { g };
        let src = self.at_sign(pool, part.formula, e.surface, e.transition.before());
        let src = self.closed(pool, src);
        let (zero, eps, k) = (pool.num(0.0), pool.num(BARRIER_BAND), pool.num(rate));
        let options: Vec<ExprId> = self.fields[part.leaf]
            .modes
            .iter()
            .map(|(_, closure, field)| {
                let Some(lh) = self.derived(g, lie(pool, h, field, &states)) else {
                    return pool.bool(true);
                };
                let kh = pool.binary(Op2::Mul, k, h);
                let growth = pool.binary(Op2::Add, lh, kh);
                let falls = pool.binary(Op2::Lt, growth, zero);
                pool.and([*closure, falls])
            })
            .collect();
        let falls = pool.or(options);
        let parts = [
            pool.binary(Op2::Ge, h, zero),
            pool.binary(Op2::Le, h, eps),
            src,
            falls,
        ];
        Query::from(pool.and(parts))
    }

    /// Moves from each open exit to every other part it may enter: a
    /// strict first-order crossing certified on a box is a certain move;
    /// what the full crossing condition does not rule out is possible.
    fn part_moves(
        &mut self,
        design: &Design,
        open: &[Exit],
        settings: SolverSettings,
        closure: Option<ExprId>,
    ) {
        let mut candidates = Vec::new();
        for (exit, e) in open.iter().enumerate() {
            if let Some(why) = stop_building(design) {
                self.mark_incomplete(why);
                break;
            }
            let here =
                Self::solver(design, settings_for_certificates(), closure).enclosing_box(e.source);
            let Some(here) = here else { continue };
            let mut near = Near::new(design, &here);
            for q in 0..self.parts.len() {
                if q == e.part || !boxes_meet(&here, self.boxes[q].as_deref()) {
                    continue;
                }
                candidates.extend(self.candidate(design, (exit, e), q, &here, &mut near));
            }
        }
        let rest = self.first_order_moves(design, open, candidates, settings, closure);
        self.possible_moves(design, open, rest, settings, closure);
    }

    /// The move from exit e into part q, unless its formulas are literally
    /// false: the first-order and full crossing conditions at the meeting
    /// points of the two closures (corners added later, where needed).
    fn candidate(
        &self,
        design: &Design,
        (exit, e): (usize, &Exit),
        q: usize,
        here: &[(f64, f64)],
        near: &mut Near,
    ) -> Option<Candidate> {
        let g = self.surfaces.surfaces[e.surface].g;
        let from_leaf = self.parts[e.part].leaf;
        let q_near = near.formula(self, design, q);
        let pool = &design.model.pool;
        let target: Vec<ExprId> = e
            .transition
            .after()
            .into_iter()
            .map(|a| {
                let f = self.at_sign(pool, q_near, e.surface, a);
                self.closed(pool, f)
            })
            .collect();
        let target = pool.or(target);
        let meet = pool.and([e.source, target]);
        if pool.as_bool(meet) == Some(false) {
            return None;
        }
        let (strict, cross) = match e.transition {
            Transition::Arrive { up } => (
                Some(self.strict_first_order(design, from_leaf, g, up)),
                self.arrival(design, from_leaf, g, up),
            ),
            Transition::Leave { up } => (None, self.weak(design, self.parts[q].leaf, g, up)),
        };
        Some(Candidate {
            from: e.part,
            to: q,
            surface: e.surface,
            transition: e.transition,
            exit,
            ends: (near.formula(self, design, e.part), q_near),
            meeting_box: intersection(here, self.boxes[q].as_deref()?)?,
            meet,
            strict,
            cross,
            cornered: false,
        })
    }

    /// The candidate with its corner conjuncts, unless they make it
    /// literally false.
    fn with_corners(
        &self,
        design: &Design,
        open: &[Exit],
        mut c: Candidate,
        closure: Option<ExprId>,
    ) -> Option<Candidate> {
        let corners = self.corners(design, &open[c.exit], c.to, c.ends, &c.meeting_box, closure);
        let pool = &design.model.pool;
        c.meet = pool.and([c.meet, corners]);
        c.cornered = true;
        (pool.as_bool(c.meet) != Some(false)).then_some(c)
    }

    /// Asks each candidate's query (`which`), noting the answers.
    fn ask_each(
        &mut self,
        design: &Design,
        candidates: Vec<Candidate>,
        which: fn(&Candidate, &ExprPool) -> ExprId,
        settings: SolverSettings,
        closure: Option<ExprId>,
    ) -> Vec<(Candidate, Answer)> {
        let pool = &design.model.pool;
        let queries: Vec<Query> = candidates
            .iter()
            .map(|c| Query::from(which(c, pool)))
            .collect();
        let solved = Self::solver(design, settings, closure).ask_all(&queries);
        self.note(&solved);
        candidates
            .into_iter()
            .zip(solved)
            .map(|(c, s)| (c, s.answer))
            .collect()
    }

    /// Pushes the move of an arrival whose strict first-order crossing
    /// holds at `w`: certain if `certified` (from `certify_move`).
    fn push_crossing(&mut self, design: &Design, c: &Candidate, w: &[f64], certified: Certified) {
        let answer = if let Some(delta) = certified.closed_loop {
            Answer::Yes(on_box(w, delta))
        } else {
            Answer::Maybe(Reason::Uncertain(format!(
                "a crossing state was found near {} but the crossing could not be certified on a box around it",
                crate::expr::decimal::tuple(w)
            )))
        };
        self.push_move(
            design,
            c.from,
            Target::Part(c.to),
            c.surface,
            answer,
            c.transition,
        );
        if let (Some(delta), Some(m)) = (certified.own, self.moves.last_mut()) {
            m.escape = Some(on_box(w, delta));
        }
    }

    /// Pushes the candidates whose strict first-order crossing is
    /// satisfiable (certain where a box certifies it); returns the rest.
    /// First without corner conjuncts: a "no" there stands (for a
    /// departure, whose first query is the full condition, it drops the
    /// move), and a certified crossing is pushed as it is.
    fn first_order_moves(
        &mut self,
        design: &Design,
        open: &[Exit],
        candidates: Vec<Candidate>,
        settings: SolverSettings,
        closure: Option<ExprId>,
    ) -> Vec<Candidate> {
        let quick = SolverSettings {
            timeout: settings.timeout / QUICK_DIVISOR,
            ..settings
        };
        let mut rest = Vec::new();
        let mut unsettled = Vec::new();
        for (c, answer) in self.ask_each(design, candidates, Candidate::first, quick, closure) {
            match answer {
                Answer::No if c.strict.is_none() => {}
                Answer::No => rest.push(c),
                Answer::Yes(w) if c.strict.is_some() => {
                    let certified =
                        self.certify_move(design, c.from, c.to, c.surface, c.transition, &w.state);
                    if certified.closed_loop.is_some() {
                        self.push_crossing(design, &c, &w.state, certified);
                    } else {
                        unsettled.push(c);
                    }
                }
                _ => unsettled.push(c),
            }
        }
        let cornered: Vec<Candidate> = unsettled
            .into_iter()
            .filter_map(|c| self.with_corners(design, open, c, closure))
            .collect();
        for (c, answer) in self.ask_each(design, cornered, Candidate::first, quick, closure) {
            match answer {
                Answer::Yes(w) if c.strict.is_some() => {
                    let certified =
                        self.certify_move(design, c.from, c.to, c.surface, c.transition, &w.state);
                    self.push_crossing(design, &c, &w.state, certified);
                }
                _ => rest.push(c),
            }
        }
        rest
    }

    /// Pushes every candidate the full crossing condition does not rule
    /// out, as a possible (never certain) move.
    fn possible_moves(
        &mut self,
        design: &Design,
        open: &[Exit],
        rest: Vec<Candidate>,
        settings: SolverSettings,
        closure: Option<ExprId>,
    ) {
        // Those still without corners: a "no" without them stands.
        let (mut cornered, bare): (Vec<Candidate>, Vec<Candidate>) =
            rest.into_iter().partition(|c| c.cornered);
        for (c, answer) in self.ask_each(design, bare, Candidate::full, settings, closure) {
            if answer != Answer::No {
                cornered.extend(self.with_corners(design, open, c, closure));
            }
        }
        for (c, answer) in self.ask_each(design, cornered, Candidate::full, settings, closure) {
            let answer = match answer {
                Answer::No => continue,
                Answer::Yes(w) => match c.transition {
                    Transition::Arrive { .. } => Answer::Maybe(Reason::Tangency(w.state)),
                    Transition::Leave { .. } => Answer::Maybe(Reason::Uncertain(format!(
                        "the state may leave the surface after moving along it near {}",
                        crate::expr::decimal::tuple(&w.state)
                    ))),
                },
                other => other,
            };
            self.push_move(
                design,
                c.from,
                Target::Part(c.to),
                c.surface,
                answer,
                c.transition,
            );
        }
    }

    /// At a crossing point x* of surface s, each other surface r of the
    /// two parts is either non-zero at x* or vanishes there too (a corner):
    /// then r's one-sided signs before and after must be consistent with
    /// both parts and, if they differ, with the fields — the trajectory
    /// crosses r as well. One conjunct per r. Without this, parts that
    /// touch only at a corner would be neighbours. Every real move is kept:
    /// at a real crossing, each r's actual one-sided signs satisfy its
    /// conjunct (the closure argument of the module docs, per surface).
    fn corners(
        &self,
        design: &Design,
        e: &Exit,
        q: usize,
        ends: (ExprId, ExprId),
        bx: &[(f64, f64)],
        closure: Option<ExprId>,
    ) -> ExprId {
        let vanishing = self.vanishing(design, e, q, bx, closure);
        if vanishing.is_empty() {
            return design.model.pool.bool(true);
        }
        if vanishing.len() <= JOINT_CORNERS {
            return self.joint_corners(design, e, q, ends, &vanishing);
        }
        let each: Vec<ExprId> = vanishing
            .iter()
            .map(|&r| self.corner(design, e, q, ends, r))
            .collect();
        design.model.pool.and(each)
    }

    /// The surfaces of the two parts other than s that may vanish at a
    /// meeting point: bx holds every meeting point, and r vanishes at one
    /// only where it meets s = 0 in the box (on a long diagonal stretch of
    /// s, most surfaces that cross the box miss the stretch itself).
    fn vanishing(
        &self,
        design: &Design,
        e: &Exit,
        q: usize,
        bx: &[(f64, f64)],
        closure: Option<ExprId>,
    ) -> Vec<usize> {
        let (p, s) = (e.part, e.surface);
        let mut others: Vec<usize> = self.parts[p].surfaces.clone();
        for &r in &self.parts[q].surfaces {
            if !others.contains(&r) {
                others.push(r);
            }
        }
        others.retain(|&r| r != s);
        let solver = Self::solver(design, settings_for_certificates(), closure);
        let pool = &design.model.pool;
        let zero = pool.num(0.0);
        let on_s = pool.binary(Op2::Eq, self.surfaces.surfaces[s].g, zero);
        others
            .into_iter()
            .filter(|&r| {
                let g = self.surfaces.surfaces[r].g;
                solver.may_vanish(bx, g) && {
                    let on_r = pool.binary(Op2::Eq, g, zero);
                    solver.may_hold_on(bx, pool.and([on_s, on_r]))
                }
            })
            .collect()
    }

    /// Surface r's corner conjunct: r ≠ 0 at x*, or r = 0 there with
    /// one-sided signs before (consistent with p) and after (consistent
    /// with q) that, where they differ, the source field crosses.
    fn corner(
        &self,
        design: &Design,
        e: &Exit,
        q: usize,
        (p_near, q_near): (ExprId, ExprId),
        r: usize,
    ) -> ExprId {
        let (p, s) = (e.part, e.surface);
        let from_leaf = self.parts[p].leaf;
        let pool = &design.model.pool;
        let g = self.surfaces.surfaces[r].g;
        let source = self.at_sign(pool, p_near, s, e.transition.before());
        let targets: Vec<ExprId> = e
            .transition
            .after()
            .into_iter()
            .map(|a| self.at_sign(pool, q_near, s, a))
            .collect();
        let mut sides = Vec::new();
        for before in Sign::ALL {
            let src = self.at_sign(pool, source, r, before);
            let src = self.closed(pool, src);
            if pool.as_bool(src) == Some(false) {
                continue;
            }
            for after in Sign::ALL {
                let tgt: Vec<ExprId> = targets
                    .iter()
                    .map(|&f| {
                        let f = self.at_sign(pool, f, r, after);
                        self.closed(pool, f)
                    })
                    .collect();
                let tgt = pool.or(tgt);
                if pool.as_bool(tgt) == Some(false) {
                    continue;
                }
                let cross = match (before, after) {
                    _ if before == after => pool.bool(true),
                    // First order only at corners: every arrival or
                    // departure condition implies it, and it keeps the
                    // queries small.
                    (Sign::Neg, _) => self.weak(design, from_leaf, g, true),
                    (Sign::Pos, _) => self.weak(design, from_leaf, g, false),
                    (Sign::Zero, a) => self.leave_condition(design, p, q, r, a == Sign::Pos),
                };
                sides.push(pool.and([src, tgt, cross]));
            }
        }
        let zero = pool.num(0.0);
        let off = pool.binary(Op2::Ne, g, zero);
        let on = pool.binary(Op2::Eq, g, zero);
        let sides = pool.or(sides);
        let corner = pool.and([on, sides]);
        pool.or([off, corner])
    }

    /// The corner condition with the signs of all vanishing surfaces chosen
    /// together: some sign vector before (consistent with p) and after
    /// (consistent with q) such that every surface whose sign differs is
    /// zero at x* and crossed by a field. Exact where the per-surface
    /// conjunction is not (two surfaces that must not both be relaxed).
    fn joint_corners(
        &self,
        design: &Design,
        e: &Exit,
        q: usize,
        (p_near, q_near): (ExprId, ExprId),
        vanishing: &[usize],
    ) -> ExprId {
        let (p, s) = (e.part, e.surface);
        let (from_leaf, _to_leaf) = (self.parts[p].leaf, self.parts[q].leaf);
        let vectors = sign_vectors(vanishing.len());
        let mut befores = Vec::new();
        let mut afters = Vec::new();
        for v in &vectors {
            let pool = &design.model.pool;
            let mut src = self.at_sign(pool, p_near, s, e.transition.before());
            for (&r, &sign) in vanishing.iter().zip(v) {
                src = self.at_sign(pool, src, r, sign);
            }
            let src = self.closed(pool, src);
            if pool.as_bool(src) != Some(false) {
                befores.push((v.clone(), src));
            }
            let tgt: Vec<ExprId> = e
                .transition
                .after()
                .into_iter()
                .map(|a| {
                    let mut f = self.at_sign(pool, q_near, s, a);
                    for (&r, &sign) in vanishing.iter().zip(v) {
                        f = self.at_sign(pool, f, r, sign);
                    }
                    self.closed(pool, f)
                })
                .collect();
            let tgt = pool.or(tgt);
            if pool.as_bool(tgt) != Some(false) {
                afters.push((v.clone(), tgt));
            }
        }
        let zero = design.model.pool.num(0.0);
        let mut options = Vec::new();
        for (vb, src) in &befores {
            for (va, tgt) in &afters {
                let mut parts = vec![*src, *tgt];
                for (k, &r) in vanishing.iter().enumerate() {
                    let g = self.surfaces.surfaces[r].g;
                    let (b, a) = (vb[k], va[k]);
                    if b == a && b != Sign::Zero {
                        continue;
                    }
                    parts.push(design.model.pool.binary(Op2::Eq, g, zero));
                    let cross = match (b, a) {
                        _ if b == a => continue,
                        // First order only at corners: every arrival or
                        // departure condition implies it, and it keeps the
                        // queries small.
                        (Sign::Neg, _) => self.weak(design, from_leaf, g, true),
                        (Sign::Pos, _) => self.weak(design, from_leaf, g, false),
                        (Sign::Zero, a) => self.leave_condition(design, p, q, r, a == Sign::Pos),
                    };
                    parts.push(cross);
                }
                let option = design.model.pool.and(parts);
                if design.model.pool.as_bool(option) != Some(false) {
                    options.push(option);
                }
            }
        }
        design.model.pool.or(options)
    }

    /// Some mode of `leaf` strictly crosses (L_1 g > 0 for `up`) at the point.
    fn strict_first_order(&self, design: &Design, leaf: usize, g: ExprId, up: bool) -> ExprId {
        let op = if up { Op2::Gt } else { Op2::Lt };
        self.first_order(design, leaf, g, op, false)
    }

    /// A box around `w` on which the move from part p to part q across s
    /// certainly happens (see the module docs).
    fn certify_move(
        &self,
        design: &Design,
        p: usize,
        q: usize,
        s: usize,
        t: Transition,
        w: &[f64],
    ) -> Certified {
        let Transition::Arrive { up } = t else {
            return Certified::default();
        };
        let g = self.surfaces.surfaces[s].g;
        let (from_leaf, to_leaf) = (self.parts[p].leaf, self.parts[q].leaf);
        let states = design.model.states.clone();
        // Per mode: (the open mode, its field crosses s strictly). On a box
        // inside one open mode the field is that smooth field.
        let strict = |design: &Design, leaf: usize| -> Vec<[ExprId; 2]> {
            let lf = &self.fields[leaf];
            let pool = &design.model.pool;
            lf.modes
                .iter()
                .zip(&lf.open)
                .map(|((_, _, field), &open)| {
                    let Some(l1) = self.derived(g, lie(pool, g, field, &states)) else {
                        return [open, pool.bool(false)];
                    };
                    let zero = pool.num(0.0);
                    [
                        open,
                        pool.binary(if up { Op2::Gt } else { Op2::Lt }, l1, zero),
                    ]
                })
                .collect()
        };
        let from_modes = strict(design, from_leaf);
        let to_modes = strict(design, to_leaf);
        let pool = &design.model.pool;
        let before = self.at_sign(pool, self.parts[p].formula, s, t.before());
        let far = if up { Sign::Pos } else { Sign::Neg };
        let owns = self.at_sign(pool, self.parts[q].formula, s, Sign::Zero);
        let beyond = self.at_sign(pool, self.parts[q].formula, s, far);
        let solver = Solver::new(&design.model, settings_for_certificates());
        let deltas = [1e-9, 1e-7, 1e-5, 1e-3];
        let closed_loop = deltas.into_iter().find(|&delta| {
            from_modes.iter().any(|[open, push]| {
                let arrive = [before, *open, *push, owns];
                if solver.certain_on_box(w, delta, &arrive, g) {
                    return true;
                }
                to_modes.iter().any(|[open_to, push_to]| {
                    let through = [before, *open, *push, beyond, *open_to, *push_to];
                    solver.certain_on_box(w, delta, &through, g)
                })
            })
        });
        // The source leaf's own flow (whatever the target's field does).
        let own = closed_loop.or_else(|| {
            deltas.into_iter().find(|&delta| {
                from_modes.iter().any(|[open, push]| {
                    let across = [before, *open, *push, beyond];
                    solver.certain_on_box(w, delta, &across, g)
                })
            })
        });
        Certified { closed_loop, own }
    }

    #[allow(clippy::too_many_arguments)]
    fn push_move(
        &mut self,
        design: &Design,
        from: usize,
        target: Target,
        surface: usize,
        answer: Answer,
        t: Transition,
    ) {
        let sf = &self.surfaces.surfaces[surface];
        let crossed = Crossed {
            g: sf.g,
            term: sf.term,
        };
        if let Target::Part(q) = target {
            let (i, j) = (self.parts[from].leaf, self.parts[q].leaf);
            let key = Adjacency::key_of(i, j, crossed, t.up());
            let known = self.adjacencies.iter().any(|a| a.key() == key);
            if i != j && !known && matches!(t, Transition::Arrive { .. }) {
                // The whole target part, not the exit's neighbourhood of it:
                // the context must cover every place the two leaves meet.
                let context = self.meeting(&design.model.pool, from, q, surface, t);
                self.adjacencies.push(Adjacency {
                    from_leaf: i,
                    to_leaf: j,
                    crossed,
                    context,
                    toward_positive: t.up(),
                    wrap: None,
                });
            }
        }
        let escape = match &answer {
            Answer::Yes(w) => Some(w.clone()),
            _ => None,
        };
        self.moves.push(Move {
            from,
            target,
            crossed,
            answer,
            escape,
        });
    }

    /// Exits through box faces and the constraint's surfaces.
    fn space_exits(&mut self, design: &Design, settings: SolverSettings, closure: Option<ExprId>) {
        let mut candidates = Vec::new();
        for p in 0..self.parts.len() {
            candidates.extend(self.face_exits(design, p));
            candidates.extend(self.constraint_exits(design, p));
        }
        // Barrier certificates first (pure band, then Grönwall), as for
        // moves between parts: the inside side is g ≥ 0 for faces.
        let quick = SolverSettings {
            timeout: settings.timeout / QUICK_DIVISOR,
            ..settings
        };
        for (rate, limits) in [(0.0, quick), (BARRIER_RATE, settings)] {
            let queries: Vec<Query> = candidates
                .iter()
                .map(|c| self.exit_barrier(design, c.from, c.target, c.g, rate))
                .collect();
            let solved = Self::solver(design, limits, closure).ask_all(&queries);
            self.note(&solved);
            candidates = candidates
                .into_iter()
                .zip(&solved)
                .filter(|(_, s)| s.answer.possible())
                .map(|(c, _)| c)
                .collect();
        }
        let queries: Vec<Query> = candidates.iter().map(|c| Query::from(c.query)).collect();
        let solved = Self::solver(design, settings, closure).ask_all(&queries);
        self.note(&solved);
        for (c, s) in candidates.into_iter().zip(solved) {
            self.push_space_exit(design, c, s.answer);
        }
    }

    /// Part p's exits across the box faces of non-periodic states:
    /// g = x − lo (or hi − x) ≥ 0 inside.
    fn face_exits(&self, design: &Design, p: usize) -> Vec<SpaceExit> {
        let states = &design.model.states;
        let leaf = self.parts[p].leaf;
        let pool = &design.model.pool;
        let region = super::closure::closure(pool, self.parts[p].formula);
        let mut exits = Vec::new();
        for (j, &bounds) in design.model.domain.iter().enumerate() {
            let (Some((lo, hi)), false) = (bounds, design.model.periodic[j]) else {
                continue;
            };
            let x = pool.var_ref(states[j]);
            let (lo_e, hi_e) = (pool.num(lo), pool.num(hi));
            let above_lo = pool.binary(Op2::Sub, x, lo_e);
            let below_hi = pool.binary(Op2::Sub, hi_e, x);
            for (g, upper, bound) in [(above_lo, false, lo_e), (below_hi, true, hi_e)] {
                let cross = self.leaving(design, leaf, g);
                let query = surface_query(pool, g, &[region, cross]).exact;
                let term = pool.binary(if upper { Op2::Le } else { Op2::Ge }, x, bound);
                exits.push(SpaceExit {
                    from: p,
                    target: Target::Face(j, upper),
                    crossed: Crossed { g, term },
                    g,
                    query,
                });
            }
        }
        exits
    }

    /// Part p's exits across the constraint's surfaces: from inside
    /// (closure) to outside, both directions.
    fn constraint_exits(&self, design: &Design, p: usize) -> Vec<SpaceExit> {
        let Some(c) = design.model.constraint else {
            return Vec::new();
        };
        let leaf = self.parts[p].leaf;
        let pool = &design.model.pool;
        let mut exits = Vec::new();
        for s in self.surfaces.surfaces_of(pool, c) {
            let g = self.surfaces.surfaces[s].g;
            for up in [true, false] {
                let before = if up { Sign::Neg } else { Sign::Pos };
                let inside = self.at_sign(pool, c, s, before);
                let inside = self.closed(pool, inside);
                let outs: Vec<ExprId> = [Sign::Zero, if up { Sign::Pos } else { Sign::Neg }]
                    .into_iter()
                    .map(|a| {
                        let f = self.at_sign(pool, c, s, a);
                        let not = pool.not(f);
                        self.closed(pool, not)
                    })
                    .collect();
                let out = pool.or(outs);
                let src = self.at_sign(pool, self.parts[p].formula, s, before);
                let src = self.closed(pool, src);
                // A closed constraint keeps its surface: leaving means
                // crossing to the far side, not touching it.
                let surface_inside = self.surfaces.same_truth(pool, c, s, Sign::Zero, before);
                let cross = if surface_inside {
                    self.crossing(design, leaf, g, up)
                } else {
                    self.arrival(design, leaf, g, up)
                };
                let query = surface_query(pool, g, &[src, inside, out, cross]).exact;
                exits.push(SpaceExit {
                    from: p,
                    target: Target::Constraint(s),
                    crossed: Crossed {
                        g,
                        term: self.surfaces.surfaces[s].term,
                    },
                    g,
                    query,
                });
            }
        }
        exits
    }

    /// Pushes the exit out of the space unless the solver ruled it out:
    /// certain where a box around the witness certifies it.
    fn push_space_exit(&mut self, design: &Design, c: SpaceExit, answer: Answer) {
        let answer = match answer {
            Answer::No => return,
            Answer::Yes(w) => match self.certify_exit(design, c.from, c.target, c.g, &w.state) {
                Some(delta) => Answer::Yes(on_box(&w.state, delta)),
                None => Answer::Maybe(Reason::Uncertain(format!(
                    "an exit state was found near {} but the exit could not be certified on a box around it",
                    crate::expr::decimal::tuple(&w.state)
                ))),
            },
            other => other,
        };
        let escape = match &answer {
            Answer::Yes(w) => Some(w.clone()),
            _ => None,
        };
        self.moves.push(Move {
            from: c.from,
            target: c.target,
            crossed: c.crossed,
            answer,
            escape,
        });
    }

    /// The barrier query for an exit: "some state of the part within the
    /// band 0 ≤ h ≤ ε inside the space has L_X h + K·h < 0", h ≥ 0 inside
    /// (a face's g; for the constraint, the surface's g oriented inward —
    /// both orientations are tried, so this only prunes when both hold).
    fn exit_barrier(
        &self,
        design: &Design,
        p: usize,
        target: Target,
        g: ExprId,
        rate: f64,
    ) -> Query {
        let part = &self.parts[p];
        let states = design.model.states.clone();
        let pool = &design.model.pool;
        let hs: Vec<ExprId> = match target {
            Target::Face(..) => vec![g],
            _ => return Query::from(pool.bool(true)),
        };
        let region = self.closed(pool, part.formula);
        let (zero, eps, k) = (pool.num(0.0), pool.num(BARRIER_BAND), pool.num(rate));
        let mut options = Vec::new();
        for h in hs {
            for (_, closure, field) in &self.fields[part.leaf].modes {
                let Some(lh) = self.derived(g, lie(pool, h, field, &states)) else {
                    return Query::from(pool.bool(true));
                };
                let kh = pool.binary(Op2::Mul, k, h);
                let growth = pool.binary(Op2::Add, lh, kh);
                let falls = pool.binary(Op2::Lt, growth, zero);
                let parts = [
                    pool.binary(Op2::Ge, h, zero),
                    pool.binary(Op2::Le, h, eps),
                    region,
                    *closure,
                    falls,
                ];
                options.push(pool.and(parts));
            }
        }
        Query::from(pool.or(options))
    }

    /// Leaving through g = 0 into g < 0 (a box face): the first
    /// non-vanishing Lie derivative is negative.
    fn leaving(&self, design: &Design, leaf: usize, g: ExprId) -> ExprId {
        self.crossing(design, leaf, g, false)
    }

    /// Crossing g = 0 from one open side to the other under `leaf`'s field
    /// ([`cross_series`] per mode), or first order on the leaf's own
    /// sliding set (convex combinations of its modes).
    fn crossing(&self, design: &Design, leaf: usize, g: ExprId, up: bool) -> ExprId {
        self.field_condition(design, leaf, g, up, cross_series)
    }

    /// An exit certified on a box: through a box face, a box touching the
    /// face from inside on which the part holds and the (single-mode) field
    /// strictly decreases g — every state of it close enough to the face
    /// reaches the face and leaves; through the constraint, a box
    /// straddling the surface with the part on the inside side, the
    /// outside beyond, and a strict crossing on all of it.
    fn certify_exit(
        &self,
        design: &Design,
        p: usize,
        target: Target,
        g: ExprId,
        w: &[f64],
    ) -> Option<f64> {
        let leaf = self.parts[p].leaf;
        let lf = &self.fields[leaf];
        let (_, _, field) = lf.modes.first().filter(|_| lf.switches.is_empty())?;
        let field = field.clone();
        let states = design.model.states.clone();
        let pool = &design.model.pool;
        let l1 = self.derived(g, lie(pool, g, &field, &states))?;
        let zero = pool.num(0.0);
        let part = self.parts[p].formula;
        match target {
            Target::Face(j, upper) => {
                let falls = pool.binary(Op2::Lt, l1, zero);
                let solver = Solver::new(&design.model, settings_for_certificates());
                let (lo, hi) = design.model.domain[j]?;
                [1e-9, 1e-7, 1e-5, 1e-3].into_iter().find(|&delta| {
                    let bx: Vec<(f64, f64)> = w
                        .iter()
                        .enumerate()
                        .map(|(k, &v)| {
                            let r = delta * v.abs().max(1.0);
                            if k != j {
                                (v - r, v + r)
                            } else if upper {
                                (hi - r, hi)
                            } else {
                                (lo, lo + r)
                            }
                        })
                        .collect();
                    solver.certain_over(&bx, &[part, falls])
                })
            }
            Target::Constraint(s) => {
                let c = design.model.constraint?;
                // Which side is inside: the witness came from an arrival query.
                let sides: Vec<[ExprId; 4]> =
                    [(true, Sign::Neg, Sign::Pos), (false, Sign::Pos, Sign::Neg)]
                        .into_iter()
                        .map(|(up, before, far)| {
                            let pool = &design.model.pool;
                            let src = self.at_sign(pool, part, s, before);
                            let inside = self.at_sign(pool, c, s, before);
                            let beyond = self.at_sign(pool, c, s, far);
                            let beyond = pool.not(beyond);
                            let zero = pool.num(0.0);
                            let cross = pool.binary(if up { Op2::Gt } else { Op2::Lt }, l1, zero);
                            [src, inside, beyond, cross]
                        })
                        .collect();
                let solver = Solver::over(&design.model, settings_for_certificates(), None);
                [1e-9, 1e-7, 1e-5, 1e-3].into_iter().find(|&delta| {
                    sides
                        .iter()
                        .any(|formulas| solver.certain_on_box(w, delta, formulas, g))
                })
            }
            Target::Part(_) => None,
        }
    }

    /// Moves through the wrap of a periodic state that some part mentions
    /// outside sin/cos (elsewhere the wrap changes nothing).
    fn wrap_moves(&mut self, design: &Design, settings: SolverSettings, closure: Option<ExprId>) {
        let periodic: Vec<(usize, VarId)> = periodic_states(design).collect();
        let mut candidates = Vec::new();
        for (j, v) in periodic {
            let Some((lo, hi)) = design.model.domain[j] else {
                continue;
            };
            let mentions = self
                .parts
                .iter()
                .any(|p| super::occurs_outside_trig(&design.model.pool, p.formula, v));
            if !mentions {
                continue;
            }
            for p in 0..self.parts.len() {
                let leaf = self.parts[p].leaf;
                for (at, to, up) in [(hi, lo, true), (lo, hi, false)] {
                    let pool = &design.model.pool;
                    let x = pool.var_ref(v);
                    let at_e = pool.num(at);
                    let to_e = pool.num(to);
                    let g = pool.binary(Op2::Sub, x, at_e);
                    let src = self.closed(pool, self.parts[p].formula);
                    let weak = self.weak(design, leaf, g, up);
                    for q in 0..self.parts.len() {
                        if q == p {
                            continue;
                        }
                        let pool = &design.model.pool;
                        let moved = pool.substitute_all(&[self.parts[q].formula], &|w| {
                            (w == v).then_some(to_e)
                        })[0];
                        let tgt = self.closed(pool, moved);
                        let query = surface_query(pool, g, &[src, tgt, weak]).exact;
                        let term = pool.binary(Op2::Eq, x, at_e);
                        candidates.push((p, q, Crossed { g, term }, query));
                    }
                }
            }
        }
        let queries: Vec<Query> = candidates.iter().map(|c| Query::from(c.3)).collect();
        let solved = Self::solver(design, settings, closure).ask_all(&queries);
        self.note(&solved);
        for ((p, q, crossed, _), s) in candidates.into_iter().zip(solved) {
            let answer = match s.answer {
                Answer::No => continue,
                Answer::Yes(w) => Answer::Maybe(Reason::Uncertain(format!(
                    "the state may wrap around near {}",
                    crate::expr::decimal::tuple(&w.state)
                ))),
                other => other,
            };
            self.moves.push(Move {
                from: p,
                target: Target::Part(q),
                crossed,
                answer,
                escape: None,
            });
        }
    }

    /// Ω_i \\ S_0 of leaf `leaf` as the union of its non-success parts
    /// (the same set, in their small local formulas); `None` when the
    /// abstraction was not built for that leaf.
    pub fn outside_success(&self, design: &Design, leaf: usize) -> Option<ExprId> {
        if !self.built_for.get(leaf).copied().unwrap_or(false) {
            return None;
        }
        let parts: Vec<ExprId> = self
            .parts_of(leaf)
            .filter(|(_, p)| p.root != Status::Success)
            .map(|(_, p)| p.formula)
            .collect();
        Some(design.model.pool.or(parts))
    }

    /// Moves out of part `p`.
    pub fn moves_from(&self, p: usize) -> impl Iterator<Item = &Move> {
        let of_part = self.index.moves_of_part.get(p).map_or(&[][..], |m| &m[..]);
        of_part.iter().map(|&m| &self.moves[m])
    }

    /// Moves out of the parts of leaf `leaf`.
    pub fn moves_from_leaf(&self, leaf: usize) -> impl Iterator<Item = &Move> {
        self.parts_of(leaf).flat_map(|(p, _)| self.moves_from(p))
    }

    /// The parts of a leaf.
    pub fn parts_of(&self, leaf: usize) -> impl Iterator<Item = (usize, &Part)> {
        let of_leaf = self
            .index
            .parts_of_leaf
            .get(leaf)
            .map_or(&[][..], |p| &p[..]);
        of_leaf.iter().map(|&p| (p, &self.parts[p]))
    }
}

/// Where a leaf may slide between its own modes: on switch k, between two
/// realisable modes that differ only there, both smooth fields point toward
/// the surface (L g ≤ 0 on its + side, ≥ 0 on its − side).
fn sliding_region(
    design: &Design,
    switches: &[super::atoms::Switch],
    modes: &[(Mode, ExprId, Vec<ExprId>)],
) -> Result<ExprId, DerivativeStop> {
    let states = design.model.states.clone();
    let pool = &design.model.pool;
    let zero = pool.num(0.0);
    let mut options = Vec::new();
    for (k, sw) in switches.iter().enumerate() {
        for (m, closure, field) in modes.iter().filter(|(m, _, _)| m[k] > 0) {
            let mut other = m.clone();
            other[k] = -1;
            let Some((_, closure2, field2)) = modes.iter().find(|(n, _, _)| *n == other) else {
                continue;
            };
            let g = specialise(pool, &[sw.g], switches, m)[0];
            let on = pool.binary(Op2::Eq, g, zero);
            let l_plus = lie(pool, g, field, &states)?;
            let l_minus = lie(pool, g, field2, &states)?;
            let toward_from_plus = pool.binary(Op2::Le, l_plus, zero);
            let toward_from_minus = pool.binary(Op2::Ge, l_minus, zero);
            options.push(pool.and([on, *closure, *closure2, toward_from_plus, toward_from_minus]));
        }
    }
    Ok(pool.or(options))
}

/// Whether two outer boxes may intersect (closed intervals; no box: empty).
/// a ∩ b, if they meet.
fn intersection(a: &[(f64, f64)], b: &[(f64, f64)]) -> Option<Vec<(f64, f64)>> {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let (lo, hi) = (x.0.max(y.0), x.1.min(y.1));
            (lo <= hi).then_some((lo, hi))
        })
        .collect()
}

fn boxes_meet(a: &[(f64, f64)], b: Option<&[(f64, f64)]>) -> bool {
    b.is_some_and(|b| a.iter().zip(b).all(|(x, y)| x.0 <= y.1 && y.0 <= x.1))
}

/// Every vector of k signs.
/// How much wider (relative, at least absolute) than a part's outer box
/// the neighbourhood is on which its formula is folded: twice the widest
/// box `certify_move` and witness certification put around a state of the
/// part's closure, so those boxes see the folded formula exactly.
const LOCAL_MARGIN: f64 = 2e-3;

/// A neighbourhood W of a part's outer box as the solver sees it: the
/// bounds conjoined to its formula (a hair wider than W, since literals
/// are read as decimals that may lie just inside the f64 values) and the
/// box on which folded surfaces must keep their sign (wider still, so that
/// it contains every point the bounds admit).
struct LocalBox {
    /// Per state: the bounds conjoined (none where the box is no tighter
    /// than the domain, which every query keeps anyway, and never on a
    /// periodic state, which must occur only inside sin/cos).
    bounds: Vec<(Option<f64>, Option<f64>)>,
    signs_on: Vec<(f64, f64)>,
}

impl LocalBox {
    fn bounds(&self, pool: &ExprPool, states: &[VarId]) -> Vec<ExprId> {
        let mut out = Vec::new();
        for (&(lo, hi), &v) in self.bounds.iter().zip(states) {
            let x = pool.var_ref(v);
            if let Some(lo) = lo {
                let l = pool.num(lo);
                out.push(pool.binary(Op2::Ge, x, l));
            }
            if let Some(hi) = hi {
                let h = pool.num(hi);
                out.push(pool.binary(Op2::Le, x, h));
            }
        }
        out
    }
}

/// The parts' formulas near one exit. Each is folded on a neighbourhood W
/// of the exit's outer box (every surface with one strict sign on W
/// becomes a literal) and conjoined with W's bounds, as `localise_parts`
/// does per part: equal to the part on W, empty outside. Every query of
/// the exit is conjoined with its source, whose states lie in the outer
/// box, and the boxes certification puts around a witness stay in W
/// (`LOCAL_MARGIN`), so no answer changes; but a part of a large tree
/// mentions many surfaces that cross nowhere near this exit, and the
/// corner conditions rebuild its formula once per sign choice.
struct Near {
    local: LocalBox,
    signs: HashMap<usize, Option<Sign>>,
    formulas: FxHashMap<usize, ExprId>,
}

impl Near {
    fn new(design: &Design, here: &[(f64, f64)]) -> Near {
        Near {
            local: local_box(design, here),
            signs: HashMap::new(),
            formulas: FxHashMap::default(),
        }
    }

    /// Part q's formula near the exit (memoised).
    fn formula(&mut self, abs: &Abstraction, design: &Design, q: usize) -> ExprId {
        if let Some(&f) = self.formulas.get(&q) {
            return f;
        }
        let solver = Solver::new(&design.model, settings_for_certificates());
        let mut fixed = HashMap::new();
        for &r in &abs.parts[q].surfaces {
            let sign = *self.signs.entry(r).or_insert_with(|| {
                solver.sign_on(&self.local.signs_on, abs.surfaces.surfaces[r].g)
            });
            if let Some(sign) = sign {
                fixed.insert(r, sign);
            }
        }
        let pool = &design.model.pool;
        let folded = abs.surfaces.at_signs(pool, abs.parts[q].formula, &fixed);
        let f = if fixed.is_empty() {
            folded
        } else {
            let mut conjuncts = vec![folded];
            conjuncts.extend(self.local.bounds(pool, &design.model.states));
            pool.and(conjuncts)
        };
        self.formulas.insert(q, f);
        f
    }
}

fn local_box(design: &Design, bx: &[(f64, f64)]) -> LocalBox {
    use crate::smt::{above, below};
    let mut bounds = Vec::new();
    let mut signs_on = Vec::new();
    for (k, &(lo, hi)) in bx.iter().enumerate() {
        let dom = design.model.domain[k];
        let whole = dom.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
        let (lo, hi) = if design.model.periodic[k] {
            whole
        } else {
            (
                lo - LOCAL_MARGIN * lo.abs().max(1.0),
                hi + LOCAL_MARGIN * hi.abs().max(1.0),
            )
        };
        let tighter = |b: f64, d: f64, low: bool| {
            b.is_finite() && !design.model.periodic[k] && if low { b > d } else { b < d }
        };
        let l = tighter(lo, whole.0, true).then(|| below(lo));
        let h = tighter(hi, whole.1, false).then(|| above(hi));
        bounds.push((l, h));
        signs_on.push((below(below(lo)), above(above(hi))));
    }
    LocalBox { bounds, signs_on }
}

fn sign_vectors(k: usize) -> Vec<Vec<Sign>> {
    let mut out = vec![vec![]];
    for _ in 0..k {
        out = out
            .into_iter()
            .flat_map(|v: Vec<Sign>| {
                Sign::ALL.into_iter().map(move |s| {
                    let mut w = v.clone();
                    w.push(s);
                    w
                })
            })
            .collect();
    }
    out
}

/// Certificates are interval evaluations; the solver settings are unused.
fn settings_for_certificates() -> SolverSettings {
    SolverSettings {
        timeout: std::time::Duration::from_secs(1),
        jobs: 1,
    }
}

fn periodic_states(design: &Design) -> impl Iterator<Item = (usize, VarId)> + '_ {
    design
        .model
        .states
        .iter()
        .enumerate()
        .filter(|(j, _)| design.model.periodic[*j])
        .map(|(j, v)| (j, *v))
}

/// A Lie-series condition at a point of g = 0 for one smooth field.
type Series = fn(&ExprPool, ExprId, &[ExprId], &[VarId], bool) -> Result<ExprId, DerivativeStop>;

/// At a point of g = 0, the field can bring g to 0 from below (`up`) or
/// above: with g(t* − τ) ≈ L_k (−τ)^k / k! for the first non-zero Lie
/// derivative L_k, odd k needs L_k of the arrival direction's sign and even
/// k the opposite. When L_1..L_3 vanish at a point that is not an
/// equilibrium the arrival is kept.
fn arrive_series(
    pool: &ExprPool,
    g: ExprId,
    field: &[ExprId],
    states: &[VarId],
    up: bool,
) -> Result<ExprId, DerivativeStop> {
    series(pool, g, field, states, |k| (k % 2 == 1) == up, |_| true)
}

/// Crossing g = 0 upward (`up`) or downward — from one open side to the
/// other: the first non-zero Lie derivative has odd order and that sign
/// (an even order only touches the surface and turns back).
fn cross_series(
    pool: &ExprPool,
    g: ExprId,
    field: &[ExprId],
    states: &[VarId],
    up: bool,
) -> Result<ExprId, DerivativeStop> {
    series(pool, g, field, states, |_| up, |k| k % 2 == 1)
}

/// "The first non-vanishing L_k is positive iff `positive(k)`", over
/// L_1..L_LIE_ORDER, or all vanish while the state moves.
fn series(
    pool: &ExprPool,
    g: ExprId,
    field: &[ExprId],
    states: &[VarId],
    positive: impl Fn(usize) -> bool,
    allowed: impl Fn(usize) -> bool,
) -> Result<ExprId, DerivativeStop> {
    let ls = lie_series(pool, g, field, states, LIE_ORDER)?;
    let zero = pool.num(0.0);
    let mut options = Vec::new();
    let mut vanished: Vec<ExprId> = Vec::new();
    for (m, &l) in ls.iter().enumerate() {
        if pool.as_num(l) == Some(0.0) {
            // g(t) is a polynomial of degree m along the flow: exact.
            return Ok(pool.or(options));
        }
        let k = m + 1;
        if allowed(k) {
            let op = if positive(k) { Op2::Gt } else { Op2::Lt };
            let here = pool.binary(op, l, zero);
            options.push(pool.and(vanished.iter().copied().chain([here])));
        }
        vanished.push(pool.binary(Op2::Eq, l, zero));
    }
    let moving: Vec<ExprId> = field
        .iter()
        .map(|&f| pool.binary(Op2::Ne, f, zero))
        .collect();
    let moving = pool.or(moving);
    options.push(pool.and(vanished.into_iter().chain([moving])));
    Ok(pool.or(options))
}

/// A variable vector (pool order) with parameters and `state` filled in.
pub fn state_vars(design: &Design, state: &[f64]) -> Vec<f64> {
    let mut vars = crate::eval::parameter_values(design);
    for (v, x) in design.model.states.iter().zip(state) {
        vars[v.index()] = *x;
    }
    vars
}
