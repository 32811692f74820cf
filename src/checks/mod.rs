//! The proof obligations of a design and their verdicts.
//!
//! This version decides the Theorem 2 obligations: leaf partitions,
//! non-empty operating regions (the set P), and that the operating regions
//! partition the state space, checked per composite node (Lemma 3) so the
//! number of solver queries is linear in the tree size.
//!
//! Invariants: a verdict is `Proved` only from an unsat answer or a
//! validated witness (the solver layer validates every witness in f64);
//! everything else is `Unknown` with the reason.

mod defined;
mod domain;
mod exit_time;
mod preflight;
mod theorem2;
mod theorem3;
mod theorem4;
pub(crate) mod upward;

use crate::design::Design;
use crate::dynamics;
use crate::dynamics::solve::Witness;
use crate::expr::{ExprId, ExprPool, Program};

pub use preflight::{analyse_checked, apply_evidence, claimed_order, preflight};
pub(crate) use theorem4::Chains;
pub use theorem4::{claimed_cycle, Bounds, LeafChains, OrderSource, PreparesResult};
pub use upward::{upper_add, upper_div, upper_ln, upper_sub};

/// Limits for one analysis run: the solver's (per-query timeout, threads).
/// One type for every stage that asks the solver.
pub type Settings = dynamics::solve::SolverSettings;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Proved,
    Refuted,
    Unknown,
    /// Taken from the spec (exit times only).
    Assumed,
}

impl Verdict {
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Proved => "proved",
            Verdict::Refuted => "refuted",
            Verdict::Unknown => "unknown",
            Verdict::Assumed => "assumed",
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    /// Fails the gate when refuted or unknown.
    Error,
    /// Reported; fails the gate only with `--strict`.
    Warning,
}

impl Severity {
    pub const ALL: [Severity; 2] = [Severity::Error, Severity::Warning];

    pub fn name(self) -> &'static str {
        match self {
            Severity::Error => "error",
            Severity::Warning => "warning",
        }
    }
}

/// Every proof obligation ctbt decides: its contract name (the id reports
/// print), severity and rule text. The one list of check ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CheckKind {
    LeafPartition,
    OperatingNonempty,
    OperatingDisjoint,
    OperatingCover,
    DomainNonempty,
    DomainDefined,
    DomainInvariance,
    Theorem3Manifold,
    Theorem3Surface,
    Theorem4Acyclic,
    Theorem4Sinks,
    Theorem4Invariance,
    Theorem4ExitTime,
}

impl CheckKind {
    /// Every kind, in the order docs/verdicts.md lists them.
    pub const ALL: [CheckKind; 13] = [
        CheckKind::LeafPartition,
        CheckKind::OperatingNonempty,
        CheckKind::OperatingDisjoint,
        CheckKind::OperatingCover,
        CheckKind::DomainNonempty,
        CheckKind::DomainDefined,
        CheckKind::DomainInvariance,
        CheckKind::Theorem3Manifold,
        CheckKind::Theorem3Surface,
        CheckKind::Theorem4Acyclic,
        CheckKind::Theorem4Sinks,
        CheckKind::Theorem4Invariance,
        CheckKind::Theorem4ExitTime,
    ];

    /// The contract name, e.g. `theorem4.exit_time` (a compatibility
    /// promise: reports and SARIF rule ids print it).
    pub fn name(self) -> &'static str {
        match self {
            CheckKind::LeafPartition => "leaf.partition",
            CheckKind::OperatingNonempty => "operating.nonempty",
            CheckKind::OperatingDisjoint => "operating.disjoint",
            CheckKind::OperatingCover => "operating.cover",
            CheckKind::DomainNonempty => "domain.nonempty",
            CheckKind::DomainDefined => "domain.defined",
            CheckKind::DomainInvariance => "domain.invariance",
            CheckKind::Theorem3Manifold => "theorem3.manifold",
            CheckKind::Theorem3Surface => "theorem3.surface",
            CheckKind::Theorem4Acyclic => "theorem4.acyclic",
            CheckKind::Theorem4Sinks => "theorem4.sinks",
            CheckKind::Theorem4Invariance => "theorem4.invariance",
            CheckKind::Theorem4ExitTime => "theorem4.exit_time",
        }
    }

    /// `Warning` for the sufficient conditions that do not void a proof
    /// (a dead leaf, Theorem 3's uniqueness conditions); `Error` otherwise.
    pub fn severity(self) -> Severity {
        match self {
            CheckKind::OperatingNonempty
            | CheckKind::Theorem3Manifold
            | CheckKind::Theorem3Surface => Severity::Warning,
            _ => Severity::Error,
        }
    }

    /// The rule: one sentence, then a longer explanation (SARIF's short and
    /// full descriptions).
    pub fn rule(self) -> (&'static str, &'static str) {
        match self {
            CheckKind::LeafPartition => (
                "A leaf's running, success and failure regions must partition the state space.",
                "The running, success and failure regions given for the leaf overlap or leave a gap; a status is then not a function of the state.",
            ),
            CheckKind::OperatingNonempty => (
                "A leaf's operating region should be non-empty.",
                "The operating region Ω of the leaf is empty: its controller never acts (a dead leaf).",
            ),
            CheckKind::OperatingDisjoint => (
                "Operating regions must be disjoint.",
                "Two leaves are active at the same state, so the closed loop is not defined by the tree (Theorem 2).",
            ),
            CheckKind::OperatingCover => (
                "Operating regions must cover the state space.",
                "Some state has no active leaf, so no controller acts there (Theorem 2).",
            ),
            CheckKind::DomainNonempty => (
                "The analysed state space must be non-empty.",
                "No leaf's operating region has a state: the domain box ∩ constraint is empty, so every proof over it would be vacuous.",
            ),
            CheckKind::DomainDefined => (
                "Every term must be defined on the analysed state space.",
                "A partial operation (sqrt, log, division, tan, a power) is applied outside its domain somewhere in the analysed space.",
            ),
            CheckKind::Theorem3Surface => (
                "Switching surfaces should not be repulsive.",
                "At a point of a switching surface both vector fields point away from it; solutions that start there are not unique (Theorem 3, a sufficient condition).",
            ),
            CheckKind::Theorem3Manifold => (
                "Switching surfaces should be smooth manifolds.",
                "The switching surface is not a smooth manifold where the flows meet (Theorem 3, a sufficient condition).",
            ),
            CheckKind::Theorem4Invariance => (
                "A leaf's region of attraction must be invariant.",
                "A trajectory under the leaf's controller can leave the region it is claimed to stay in before succeeding (Theorem 4).",
            ),
            CheckKind::Theorem4ExitTime => (
                "A leaf must leave its operating region in finite time.",
                "No finite exit time τ is shown (or an assumed one is contradicted) for the leaf (Theorem 4).",
            ),
            CheckKind::Theorem4Acyclic => (
                "The prepares graph must be acyclic.",
                "Leaves can hand over control in a cycle, so the tree need not reach success (Theorem 4).",
            ),
            CheckKind::Theorem4Sinks => (
                "The sinks of the prepares graph must lie in the success region.",
                "A leaf without successor does not end in the tree's success region (Theorem 4).",
            ),
            CheckKind::DomainInvariance => (
                "The analysed state space must be invariant under the closed loop.",
                "A trajectory can leave the domain box ∩ constraint, which voids the other results.",
            ),
        }
    }

    /// The kind of a contract name.
    pub fn from_name(name: &str) -> Option<CheckKind> {
        CheckKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// True if the contract name starts with `prefix` (e.g. `theorem4.`).
    pub fn starts_with(self, prefix: &str) -> bool {
        self.name().starts_with(prefix)
    }
}

impl std::fmt::Display for CheckKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// Library users compare kinds with contract names (`c.name == "theorem4.acyclic"`).
impl PartialEq<&str> for CheckKind {
    fn eq(&self, other: &&str) -> bool {
        self.name() == *other
    }
}

impl PartialEq<str> for CheckKind {
    fn eq(&self, other: &str) -> bool {
        self.name() == other
    }
}

/// What decided a verdict.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// A z3 query (after interval propagation), or a fact built from z3
    /// answers (the moves of the abstraction).
    Z3,
    /// Interval propagation and certification alone, before z3 was asked.
    Intervals,
    /// Exact rational arithmetic alone: the line sweep decided every
    /// query that intervals did not (`smt/sweep.rs`).
    Exact,
    /// A search of the prepares graph (cycles), whose edges are the
    /// abstraction's moves.
    Graph,
    /// Inspection of the terms: nothing needed a query.
    Syntax,
    /// The spec's own statement (an assumed exit time).
    Spec,
    /// Monte Carlo evidence that refuted an assumption.
    Simulation,
}

impl Engine {
    /// Every engine a report can name.
    pub const ALL: [Engine; 7] = [
        Engine::Z3,
        Engine::Intervals,
        Engine::Exact,
        Engine::Graph,
        Engine::Syntax,
        Engine::Spec,
        Engine::Simulation,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Engine::Z3 => crate::smt::engine_name(),
            Engine::Intervals => "intervals",
            Engine::Exact => "exact",
            Engine::Graph => "graph",
            Engine::Syntax => "syntax",
            Engine::Spec => "spec",
            Engine::Simulation => "simulation",
        }
    }
}

/// One decided obligation.
#[derive(Clone, Debug)]
pub struct Check {
    /// The obligation, e.g. `operating.disjoint`.
    pub name: CheckKind,
    /// Node or leaf names the check is about.
    pub subject: Vec<String>,
    pub verdict: Verdict,
    /// A state (model order) showing the refutation.
    pub witness: Option<Vec<f64>>,
    /// How the witness is certified over the reals (none for simulation
    /// evidence, which certifies nothing).
    pub provenance: Option<Provenance>,
    pub detail: String,
    pub engine: Engine,
    pub millis: u64,
    /// JSON path of the spec element responsible.
    pub path: String,
}

impl Check {
    /// A check in no measured time, without a witness, its engine z3 until
    /// [`Check::engine`] says what decided it; the builders below set the
    /// rest.
    pub fn new(
        kind: CheckKind,
        subject: Vec<String>,
        verdict: Verdict,
        detail: String,
        path: String,
    ) -> Check {
        Check {
            name: kind,
            subject,
            verdict,
            witness: None,
            provenance: None,
            detail,
            engine: Engine::Z3,
            millis: 0,
            path,
        }
    }

    /// Error or warning: the kind's (one source, so the two cannot differ).
    pub fn severity(&self) -> Severity {
        self.name.severity()
    }

    /// The state that shows the verdict, uncertified (simulation
    /// evidence).
    pub fn witness(mut self, witness: Option<Vec<f64>>) -> Check {
        self.witness = witness;
        self
    }

    /// The certified state that shows the verdict, with its provenance.
    pub(crate) fn witnessed(mut self, witness: Option<Witness>) -> Check {
        self.provenance = witness.as_ref().map(|w| w.certificate.into());
        self.witness = witness.map(|w| w.state);
        self
    }

    /// What decided the verdict.
    pub fn engine(mut self, engine: Engine) -> Check {
        self.engine = engine;
        self
    }

    /// Wall-clock time spent on the check.
    pub fn millis(mut self, millis: u64) -> Check {
        self.millis = millis;
        self
    }
}

/// The result of [`analyse`].
#[derive(Clone, Debug)]
pub struct Analysis {
    pub checks: Vec<Check>,
    /// P of Theorem 2: leaves whose Ω is non-empty or not shown empty.
    pub active_leaves: Vec<usize>,
    /// Solver queries made.
    pub queries: usize,
    /// Wall-clock time spent in the solver, summed over queries (ms).
    pub solver_millis: u64,
    /// The derived prepares graph and the order ≤_f (absent when only
    /// Theorem 2 was run).
    pub prepares: Option<PreparesResult>,
    /// Per model leaf: τ and how it is known.
    pub tau: Vec<(Option<f64>, Verdict)>,
    pub bounds: Option<Bounds>,
    /// Contract checks not run, with the reason (e.g. Theorem 4 when
    /// Theorem 2 is refuted: its premises failed).
    pub not_run: Vec<(CheckKind, String)>,
    /// Why the abstraction may be missing cells or moves (then the derived
    /// prepares edges are only those found so far); `None` when complete
    /// or not built.
    pub abstraction_incomplete: Option<String>,
}

/// The checks that need Theorem 2's partition (and the abstraction).
const DOWNSTREAM: [CheckKind; 8] = [
    CheckKind::DomainDefined,
    CheckKind::Theorem4Acyclic,
    CheckKind::Theorem4Sinks,
    CheckKind::Theorem4Invariance,
    CheckKind::Theorem4ExitTime,
    CheckKind::DomainInvariance,
    CheckKind::Theorem3Manifold,
    CheckKind::Theorem3Surface,
];

/// The Theorem 2 obligations whose refutation voids everything after them.
const PARTITION: [CheckKind; 3] = [
    CheckKind::LeafPartition,
    CheckKind::OperatingDisjoint,
    CheckKind::OperatingCover,
];

/// Runs every obligation: Theorem 2, then the abstraction and Theorems 3
/// and 4 and the domain's invariance.
///
/// Theorem 3, Theorem 4 and `domain.invariance` rest on Theorem 2: when a
/// partition obligation is refuted, or P is empty, they are listed in
/// `not_run` with the reason instead of being run. (An empty P also adds a
/// refuted `domain.nonempty`: nothing proved about an empty space counts;
/// the CLI refuses such specs with exit code 2 before, see
/// [`analyse_checked`].)
pub fn analyse(design: &Design, settings: &Settings) -> Analysis {
    let mut analysis = theorem2::analyse(design, settings);
    if let Some((reason, check)) = premise_failure(design, &analysis) {
        analysis.checks.extend(check);
        analysis.not_run = DOWNSTREAM.iter().map(|c| (*c, reason.clone())).collect();
        return analysis;
    }
    let solver = *settings;
    let abs =
        dynamics::abstraction::Abstraction::build_for(design, &analysis.active_leaves, solver);
    analysis.queries += abs.queries;
    analysis.solver_millis += abs.millis;
    analysis.abstraction_incomplete = abs.incomplete.clone();
    let active = analysis.active_leaves.clone();
    let (graph_checks, mut prepares) = theorem4::graph_checks(design, &abs, &active, solver);
    analysis.checks.extend(graph_checks);
    // A claim "holds" only over the complete set of moves; a graph whose
    // acyclicity is unknown cannot have been shown to follow it either.
    if (abs.incomplete.is_some() || prepares.acyclic.is_none())
        && prepares.claimed_order_holds == Some(true)
    {
        prepares.claimed_order_holds = None;
    }
    let mut tau = vec![(None, Verdict::Unknown); design.model.leaves.len()];
    for &leaf in &active {
        let exit_time::LeafExitTime {
            mut check,
            tau: value,
            queries,
        } = exit_time::exit_time(design, &abs, leaf, solver);
        let value = finite_tau(&mut check, value);
        tau[leaf] = (value, check.verdict);
        analysis.queries += queries;
        analysis.checks.push(check);
    }
    analysis
        .checks
        .extend(domain::analyse(design, &abs, &active));
    // Facts over the abstraction's moves name what decided the moves (or,
    // when unknown, what was deciding them).
    let moves_engine = decided_by(abs.z3_checks, abs.swept);
    for c in &mut analysis.checks {
        let over_moves = matches!(
            c.name,
            CheckKind::Theorem4Sinks | CheckKind::Theorem4Invariance | CheckKind::DomainInvariance
        );
        if over_moves {
            c.engine = moves_engine;
        }
    }
    analysis
        .checks
        .extend(defined::analyse(design, &active, solver));
    let (t3, queries) = theorem3::analyse(design, &abs, solver);
    analysis.checks.extend(t3);
    analysis.queries += queries;
    analysis.solver_millis += analysis
        .checks
        .iter()
        .filter(|c| {
            // Their queries are their own, not the abstraction's or Theorem 2's.
            matches!(
                c.name,
                CheckKind::Theorem3Manifold
                    | CheckKind::Theorem3Surface
                    | CheckKind::Theorem4ExitTime
            )
        })
        .map(|c| c.millis)
        .sum::<u64>();
    analysis.tau = tau;
    analysis.prepares = Some(prepares);
    recompute_bounds(&mut analysis);
    analysis
}

/// Why Theorems 3 and 4 cannot be run: P empty (then also a refuted
/// `domain.nonempty` check), or a refuted partition obligation.
fn premise_failure(design: &Design, analysis: &Analysis) -> Option<(String, Option<Check>)> {
    if analysis.active_leaves.is_empty() {
        let reason = "P is empty: no leaf's operating region is non-empty, so the analysed space (domain box ∩ constraint) has no state".to_string();
        let path = if design.model.constraint.is_some() {
            "constraint"
        } else {
            "domain"
        };
        // Decided by the `operating.nonempty` queries: their engine.
        let engine = analysis
            .checks
            .iter()
            .find(|c| c.name == CheckKind::OperatingNonempty)
            .map_or(Engine::Z3, |c| c.engine);
        let check = Check::new(
            CheckKind::DomainNonempty,
            vec![design.model.name.clone()],
            Verdict::Refuted,
            format!("{reason}; every proof over it would be vacuous"),
            path.into(),
        )
        .engine(engine);
        return Some((reason, Some(check)));
    }
    let failed = analysis
        .checks
        .iter()
        .find(|c| PARTITION.contains(&c.name) && c.verdict == Verdict::Refuted)?;
    let reason = format!(
        "Theorem 2 is refuted ({} of {}): the operating regions do not partition the space, so Theorems 3 and 4 have no premise",
        failed.name,
        failed.subject.join(", ")
    );
    Some((reason, None))
}

/// A τ that is proved or assumed must be a finite number; otherwise the
/// check is unknown (e.g. a progress rate of 5e-324 gives τ = ∞).
fn finite_tau(check: &mut Check, value: Option<f64>) -> Option<f64> {
    if !matches!(check.verdict, Verdict::Proved | Verdict::Assumed) {
        return value.and_then(upward::finite);
    }
    match value.and_then(upward::finite) {
        Some(t) => Some(t),
        None => {
            check.verdict = Verdict::Unknown;
            check.witness = None;
            check.detail += &format!(
                "; but τ = {} is not a finite number, so no exit time is known (a rate too small or bounds too wide for f64)",
                value.map_or("none".to_string(), crate::expr::decimal::shortest)
            );
            None
        }
    }
}

/// The premises of t′: every error-severity obligation other than the exit
/// times (which enter through τ) proved — Theorem 2, H1, acyclicity,
/// sinks, domain invariance.
fn premises_hold(checks: &[Check]) -> bool {
    checks
        .iter()
        .filter(|c| c.severity() == Severity::Error && c.name != CheckKind::Theorem4ExitTime)
        .all(|c| c.verdict == Verdict::Proved)
}

/// N and t′ from the analysis' order, τ and checks.
fn recompute_bounds(analysis: &mut Analysis) {
    let Some(p) = &analysis.prepares else {
        return;
    };
    let premises = premises_hold(&analysis.checks);
    analysis.bounds = Some(theorem4::bounds(
        &p.order,
        &analysis.active_leaves,
        &analysis.tau,
        premises,
    ));
}

/// Only the Theorem 2 obligations (partitions, P, Lemma 3 per node).
pub fn analyse_theorem2(design: &Design, settings: &Settings) -> Analysis {
    theorem2::analyse(design, settings)
}

/// P of Theorem 2 alone: the leaves whose Ω is not shown empty.
pub fn active_leaves(design: &Design, settings: &Settings) -> Vec<usize> {
    let omegas = design.leaf_operating_predicates();
    let answers = solve_all(design, &omegas, settings);
    (0..omegas.len())
        .filter(|&k| answers[k].answer != dynamics::solve::Answer::No)
        .collect()
}

/// Whether a solver answer proves, refutes or leaves a query open.
#[derive(Clone, Copy)]
enum Polarity {
    /// The obligation holds iff the query is unsat.
    UnsatProves,
    /// The obligation holds iff the query is sat (a region is non-empty).
    SatProves,
}

/// One query's answer through the one runner (`dynamics::solve`).
type Answer = dynamics::solve::Solved;

/// What decided an obligation from its queries (or, for an unknown, what
/// was working when it stopped): z3 if any query reached it, else exact
/// arithmetic if the sweep decided any, else interval propagation; the
/// terms alone when no query was asked (a stopped derivative).
fn engine_of(answers: &[&Answer]) -> Engine {
    if answers.is_empty() {
        return Engine::Syntax;
    }
    let z3_checks = answers.iter().map(|a| u64::from(a.z3_checks)).sum();
    let swept = answers.iter().filter(|a| a.swept).count() as u64;
    decided_by(z3_checks, swept)
}

/// What decided a fact built from many queries (the abstraction's moves,
/// an exit-time argument): z3 if any query reached it, else exact
/// arithmetic if the sweep decided any, else intervals.
pub(crate) fn decided_by(z3_checks: u64, swept: u64) -> Engine {
    if z3_checks > 0 {
        Engine::Z3
    } else if swept > 0 {
        Engine::Exact
    } else {
        Engine::Intervals
    }
}

/// Decides `formulas` in parallel on `settings.jobs` threads.
fn solve_all(design: &Design, formulas: &[ExprId], settings: &Settings) -> Vec<Answer> {
    let queries: Vec<dynamics::solve::Query> = formulas.iter().map(|&f| f.into()).collect();
    dynamics::solve::Solver::new(&design.model, *settings).ask_all(&queries)
}

/// How a witness was certified over the reals: its provenance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Provenance {
    /// The condition holds at the printed state itself (outward-rounded
    /// intervals).
    Point,
    /// A real state where it holds lies within this distance of the
    /// printed one (per coordinate, relative to max(1, |x|)).
    Box(f64),
    /// Exact rational arithmetic at the printed state.
    Exact,
}

impl From<dynamics::solve::Certificate> for Provenance {
    fn from(c: dynamics::solve::Certificate) -> Provenance {
        use dynamics::solve::Certificate as C;
        match c {
            C::Point => Provenance::Point,
            C::Box(delta) => Provenance::Box(delta),
            C::Exact => Provenance::Exact,
        }
    }
}

/// An obligation's verdict from its queries' answers.
struct Combined {
    verdict: Verdict,
    /// A refuting state (a sat query of an unsat-proves obligation), or an
    /// example of a proved non-emptiness.
    witness: Option<Witness>,
    /// Why the verdict is unknown.
    unknown: Option<String>,
}

impl Combined {
    fn new(verdict: Verdict, witness: Option<Witness>, unknown: Option<String>) -> Combined {
        Combined {
            verdict,
            witness,
            unknown,
        }
    }
}

/// Combines the answers of one obligation's queries into a verdict.
fn combine(polarity: Polarity, answers: &[&Answer]) -> Combined {
    let mut unknown = None;
    use dynamics::solve::Answer as A;
    for a in answers {
        match (&a.answer, polarity) {
            (A::Yes(w), Polarity::UnsatProves) => {
                return Combined::new(Verdict::Refuted, Some(w.clone()), None)
            }
            (A::No, Polarity::SatProves) => return Combined::new(Verdict::Refuted, None, None),
            (A::Maybe(why), _) => unknown = unknown.or(Some(why.clone())),
            _ => {}
        }
    }
    match (unknown, polarity) {
        (Some(why), _) => Combined::new(Verdict::Unknown, None, Some(why.to_string())),
        (None, Polarity::SatProves) => {
            let example = answers.iter().find_map(|a| match &a.answer {
                A::Yes(w) => Some(w.clone()),
                _ => None,
            });
            Combined::new(Verdict::Proved, example, None)
        }
        (None, Polarity::UnsatProves) => Combined::new(Verdict::Proved, None, None),
    }
}

/// True if boolean term `e` holds at `state` in f64.
fn holds(pool: &ExprPool, design: &Design, e: ExprId, state: &[f64]) -> bool {
    let mut vars = crate::eval::parameter_values(design);
    for (v, x) in design.model.states.iter().zip(state) {
        vars[v.index()] = *x;
    }
    Program::compile(pool, &[e]).eval(&vars)[0] != 0.0
}

/// `x = 1, y = 2` for a state, each coordinate in its shortest round-trip
/// form (`-3.5762786843029915e-8`, not 26 characters of zeros).
pub fn format_state(design: &Design, state: &[f64]) -> String {
    let names = design.model.state_names();
    crate::expr::decimal::point(names.into_iter().zip(state.iter().copied()))
}
