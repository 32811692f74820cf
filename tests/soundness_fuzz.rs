//! A differential soundness fuzzer for the prepares graph (issue 8, item 7).
//!
//! Random designs whose real leaf switches are known independently of the
//! abstraction are checked against the derived graph: every real switch
//! i → j must be an edge (the graph is a sound over-approximation).
//!
//! - 1-D (`x ∈ [0, 10]`): the active leaf is constant between thresholds,
//!   so the switches are found *exactly* from the signs of the fields at
//!   the thresholds (an interval oracle), and again by an event-driven
//!   simulation that lands on every threshold point (so a point owned by a
//!   third leaf is never skipped); both are checked against the graph, and
//!   the simulation against the oracle.
//! - 2-D (`(x, y) ∈ [-2, 2]²`): RK4 from sampled starts; a switch that
//!   passes through a line owned by a third leaf is located exactly on
//!   that line; a run stops at its first sliding chatter.
//! - A periodic angle with predicates outside sin/cos, simulated with
//!   wrap-around, by the 1-D machinery.
//! - Designs reported `proved` are simulated: the root reaches success
//!   within t′ and with at most N − 1 leaf switches.
//! - The soundness regression fixtures of tests/fixtures/soundness.
//!
//! The fast fixed-seed tests run in `cargo test`; `long_run` (ignored)
//! runs many more seeds: `cargo test --release --test soundness_fuzz -- --ignored --nocapture`.

mod common;

use common::random::Gen;
use ctbt::checks::{self, Analysis, Settings};
use ctbt::eval::{Point, PointEvaluator};
use ctbt::expr::Program;
use ctbt::Design;
use ctbt::Status;
use std::collections::BTreeSet;
use std::f64::consts::PI;
use std::time::Duration;

fn settings() -> Settings {
    Settings {
        timeout: Duration::from_secs(20),
        jobs: 1,
    }
}

fn from_text(text: &str) -> Design {
    Design::new(ctbt::spec::parse_str(text, "fuzz.json").unwrap_or_else(|e| panic!("{e}\n{text}")))
}

// ---------------------------------------------------------------------------
// Pointwise execution of a design (Definitions 3–4) and its fields.

struct Sys {
    eval: PointEvaluator,
    point: Point,
    fields: Vec<Program>,
    vars: Vec<f64>,
    idx: Vec<usize>,
    /// Points where the Ω formulas disagreed with direct execution.
    omega_mismatch: Vec<Vec<f64>>,
}

impl Sys {
    fn new(d: &Design) -> Sys {
        let fields = (0..d.model.leaves.len())
            .map(|k| {
                let f = d.closed_loop(k);
                Program::compile(&d.model.pool, &f)
            })
            .collect();
        Sys {
            eval: PointEvaluator::new(d),
            point: Point::new(d),
            fields,
            vars: ctbt::eval::parameter_values(d),
            idx: d.model.states.iter().map(|v| v.index()).collect(),
            omega_mismatch: Vec::new(),
        }
    }

    /// The active leaf at `x` by direct execution (and the root's status in
    /// `self.point`).
    fn at(&mut self, x: &[f64]) -> usize {
        self.eval.evaluate(x, &mut self.point);
        if self.point.operating != [self.point.active] && self.omega_mismatch.len() < 4 {
            self.omega_mismatch.push(x.to_vec());
        }
        self.point.active
    }

    fn root_succeeded(&self) -> bool {
        self.point.node_status[0] == Status::Success
    }

    fn field(&mut self, k: usize, x: &[f64]) -> Vec<f64> {
        for (i, v) in self.idx.iter().zip(x) {
            self.vars[*i] = *v;
        }
        self.fields[k].eval(&self.vars)
    }
}

type Edges = BTreeSet<(usize, usize)>;

fn edge_set(graph: &ctbt::Prepares) -> Edges {
    graph.edges.iter().map(|e| (e.from, e.to)).collect()
}

// ---------------------------------------------------------------------------
// Random trees over random leaves.

fn num(v: f64) -> String {
    format!("{v}")
}

/// A random tree with exactly `n` leaves; `leaf(g, name)` gives each
/// leaf's JSON body. Names are l0, l1, … in pre-order (the model order).
fn tree_of(
    g: &mut Gen,
    n: usize,
    leaves: &mut Vec<String>,
    leaf: &mut dyn FnMut(&mut Gen) -> String,
) -> String {
    let node = if n == 1 {
        let name = format!("l{}", leaves.len());
        let body = leaf(g);
        leaves.push(format!("\"{name}\": {body}"));
        format!("\"{name}\"")
    } else {
        let parts = (2 + g.below(2) as usize).min(n);
        let mut sizes = vec![n / parts; parts];
        for s in sizes.iter_mut().take(n % parts) {
            *s += 1;
        }
        let kind = if g.below(2) == 0 {
            "sequence"
        } else {
            "fallback"
        };
        let kids: Vec<String> = sizes.iter().map(|&k| tree_of(g, k, leaves, leaf)).collect();
        format!(r#"{{"{kind}": [{}]}}"#, kids.join(", "))
    };
    if g.below(7) == 0 {
        let kind = ["not", "force_success", "force_failure"][g.below(3) as usize];
        format!(r#"{{"{kind}": {node}}}"#)
    } else {
        node
    }
}

// ---------------------------------------------------------------------------
// 1-D designs (and the periodic angle).

#[derive(Clone, Copy, PartialEq)]
enum Op {
    Lt,
    Le,
    Gt,
    Ge,
}

impl Op {
    fn text(self) -> &'static str {
        match self {
            Op::Lt => "<",
            Op::Le => "<=",
            Op::Gt => ">",
            Op::Ge => ">=",
        }
    }
    /// a op b ⇔ b flip(op) a.
    fn flip(self) -> Op {
        match self {
            Op::Lt => Op::Gt,
            Op::Le => Op::Ge,
            Op::Gt => Op::Lt,
            Op::Ge => Op::Le,
        }
    }
    /// not (a op b) ⇔ a neg(op) b.
    fn neg(self) -> Op {
        match self {
            Op::Lt => Op::Ge,
            Op::Le => Op::Gt,
            Op::Gt => Op::Le,
            Op::Ge => Op::Lt,
        }
    }
    fn random(g: &mut Gen) -> Op {
        [Op::Lt, Op::Le, Op::Gt, Op::Ge][g.below(4) as usize]
    }
}

/// `v op c` written in one of the forms of the issue (all exact in f64 at
/// x = c, since c is a multiple of 0.5).
fn threshold(g: &mut Gen, v: &str, op: Op, c: f64) -> String {
    match g.below(6) {
        0 => format!("{v} {} {}", op.text(), num(c)),
        1 => format!("{} {} {v}", num(c), op.flip().text()),
        2 => format!("-{v} {} {}", op.flip().text(), num(-c)),
        3 => format!("2*{v} {} {}", op.text(), num(2.0 * c)),
        4 => format!("not ({v} {} {})", op.neg().text(), num(c)),
        _ if c < 0.0 => format!("{v} + {} {} 0", num(-c), op.text()),
        _ => format!("{v} - {} {} 0", num(c), op.text()),
    }
}

/// A design over one state with its thresholds.
struct OneD {
    text: String,
    cuts: Vec<f64>,
    lo: f64,
    hi: f64,
    periodic: bool,
}

/// A random 1-D design: x ∈ [0, 10] (or a periodic theta ∈ [-π, π] with
/// constant fields), 2–5 leaves, thresholds from a few shared cut values.
/// `thin`: some leaves own a single point of the grid (`x == c`), with a
/// field that is not zero there, so they hold the state at an instant.
fn one_d(seed: u64, periodic: bool, thin: bool) -> OneD {
    let mut g = Gen(seed);
    let (v, lo, hi) = if periodic {
        ("theta", -PI, PI)
    } else {
        ("x", 0.0, 10.0)
    };
    // Multiples of 0.5 strictly inside the box.
    let grid: Vec<f64> = if periodic {
        (-5..=5).map(|k| k as f64 * 0.5).collect()
    } else {
        (1..=19).map(|k| k as f64 * 0.5).collect()
    };
    let shared: Vec<f64> = (0..2 + g.below(3))
        .map(|_| grid[g.below(grid.len() as u64) as usize])
        .collect();
    let mut cuts: Vec<f64> = Vec::new();
    let n = 2 + g.below(4) as usize;
    let mut leaves = Vec::new();
    let mut leaf = |g: &mut Gen| {
        let pick = |g: &mut Gen| {
            let c = if g.below(4) == 0 {
                grid[g.below(grid.len() as u64) as usize]
            } else {
                shared[g.below(shared.len() as u64) as usize]
            };
            c
        };
        let op = Op::random(g);
        let c = pick(g);
        cuts.push(c);
        let mut success = threshold(g, v, op, c);
        if g.below(5) == 0 {
            let c2 = pick(g);
            cuts.push(c2);
            let join = if g.below(2) == 0 { "and" } else { "or" };
            let op2 = Op::random(g);
            let second = threshold(g, v, op2, c2);
            success = format!("({success}) {join} ({second})");
            if g.below(2) == 0 {
                return format!(r#"{{"condition": "{success}"}}"#);
            }
            let field = field_1d(g, v, &grid, periodic);
            return format!(
                r#"{{"control": {{"u": "{}"}}, "success": "{success}", "failure": "false"{}}}"#,
                field.0, field.1
            );
        }
        if g.below(5) == 0 {
            return format!(r#"{{"condition": "{success}"}}"#);
        }
        // A failure disjoint from success: the complement, shifted outward.
        let failure = match g.below(3) {
            0 => "false".to_string(),
            _ => {
                let delta = [0.0, 0.5, 1.0][g.below(3) as usize];
                let c2 = match op {
                    Op::Gt | Op::Ge => c - delta,
                    Op::Lt | Op::Le => c + delta,
                };
                if c2 <= lo || c2 >= hi {
                    "false".to_string()
                } else {
                    cuts.push(c2);
                    threshold(g, v, op.neg(), c2)
                }
            }
        };
        let field = field_1d(g, v, &grid, periodic);
        format!(
            r#"{{"control": {{"u": "{}"}}, "success": "{success}", "failure": "{failure}"{}}}"#,
            field.0, field.1
        )
    };
    let mut tree = tree_of(&mut g, n, &mut leaves, &mut leaf);
    if thin {
        // First in a fallback, so it holds its point: one of the others'
        // thresholds, where two of them meet.
        let inside: Vec<f64> = cuts.iter().copied().filter(|&c| c > lo && c < hi).collect();
        let c = inside[g.below(inside.len() as u64) as usize];
        let u = ["1", "-1", "2", "-0.5"][g.below(4) as usize];
        leaves.push(format!(
            r#""point": {{"control": {{"u": "{u}"}}, "success": "false", "failure": "not ({v} == {})", "exit_time": {{"assume": 1}}}}"#,
            num(c)
        ));
        tree = format!(r#"{{"fallback": ["point", {tree}]}}"#);
    }
    cuts.retain(|&c| c > lo && c < hi);
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let domain = if periodic {
        r#""domain": {"theta": [-3.141592653589793, 3.141592653589793]}, "periodic": ["theta"]"#
            .to_string()
    } else {
        r#""domain": {"x": [0, 10]}"#.to_string()
    };
    let text = format!(
        r#"{{"ctbt": 1, "name": "fuzz1d", "state": ["{v}"], "input": ["u"], "dynamics": {{"{v}": "u"}}, {domain}, "tree": {tree}, "leaves": {{{}}}}}"#,
        leaves.join(", ")
    );
    OneD {
        text,
        cuts,
        lo,
        hi,
        periodic,
    }
}

/// A field u and (sometimes) an exit-time certificate for it, as a JSON tail.
fn field_1d(g: &mut Gen, v: &str, grid: &[f64], periodic: bool) -> (String, String) {
    let kind = if periodic { g.below(3) } else { g.below(6) };
    let certificate = g.below(4) != 0;
    let (u, cert) = match kind {
        0 => (
            "1".to_string(),
            format!(
                r#"{{"progress": {{"V": "-{v}", "rate": {}}}}}"#,
                [1.0, 0.5, 2.0][g.below(3) as usize]
            ),
        ),
        1 => (
            "-1".to_string(),
            format!(
                r#"{{"progress": {{"V": "{v}", "rate": {}}}}}"#,
                [1.0, 0.5, 2.0][g.below(3) as usize]
            ),
        ),
        2 => ("0".to_string(), r#"{"assume": 1}"#.to_string()),
        3 | 4 => {
            let a = [0.5, 1.0, 2.0][g.below(3) as usize];
            let c = grid[g.below(grid.len() as u64) as usize];
            (
                format!("{} * ({} - {v})", num(a), num(c)),
                format!(
                    r#"{{"decay": {{"V": "({v} - {})^2", "rate": {}}}}}"#,
                    num(c),
                    num(2.0 * a)
                ),
            )
        }
        _ => {
            let c = grid[g.below(grid.len() as u64) as usize];
            (format!("{v} - {}", num(c)), r#"{"assume": 2}"#.to_string())
        }
    };
    let tail = if certificate {
        format!(r#", "exit_time": {cert}"#)
    } else {
        String::new()
    };
    (u, tail)
}

/// The exact geometry of a 1-D design: the active leaf on each open
/// interval between cuts and at each cut.
struct Geom {
    cuts: Vec<f64>,
    /// `interval[k]`: leaf on (cuts[k-1], cuts[k]) with cuts[-1] = lo,
    /// cuts[m] = hi.
    interval: Vec<usize>,
    /// Leaf owning each cut point.
    owner: Vec<usize>,
    lo: f64,
    hi: f64,
    periodic: bool,
}

impl Geom {
    /// Samples 4001 points and every cut c, c ± 1e-9; asserts that the
    /// active leaf is constant on each interval.
    fn new(sys: &mut Sys, s: &OneD) -> Geom {
        let (lo, hi) = (s.lo, s.hi);
        let cuts = s.cuts.clone();
        let m = cuts.len();
        let mut interval: Vec<Option<usize>> = vec![None; m + 1];
        let which = |x: f64| cuts.iter().filter(|&&c| c < x).count();
        let note =
            |k: usize, leaf: usize, x: f64, interval: &mut Vec<Option<usize>>| match interval[k] {
                None => interval[k] = Some(leaf),
                Some(l) => assert_eq!(
                    l, leaf,
                    "active leaf not constant on interval {k} (at x = {x}):\n{}",
                    s.text
                ),
            };
        for i in 0..=4000 {
            let x = lo + (hi - lo) * i as f64 / 4000.0;
            if cuts.contains(&x) {
                continue;
            }
            let leaf = sys.at(&[x]);
            note(which(x), leaf, x, &mut interval);
        }
        for &c in &cuts {
            for x in [c - 1e-9, c + 1e-9] {
                let leaf = sys.at(&[x]);
                note(which(x), leaf, x, &mut interval);
            }
        }
        let owner = cuts.iter().map(|&c| sys.at(&[c])).collect();
        Geom {
            interval: interval
                .into_iter()
                .map(|l| l.expect("every interval sampled"))
                .collect(),
            cuts,
            owner,
            lo,
            hi,
            periodic: s.periodic,
        }
    }

    /// The real switches, exactly: arriving at a cut point under an
    /// interval's field (strictly toward it), leaving a cut point into an
    /// interval whose own field strictly points away from it, and (periodic)
    /// the wrap.
    fn oracle(
        &self,
        sys: &mut Sys,
        zero: &mut Edges,
        instant: &mut Edges,
        through: &mut Edges,
    ) -> Edges {
        let mut out = Edges::new();
        let f = |sys: &mut Sys, k: usize, x: f64| sys.field(k, &[x])[0];
        for (k, &c) in self.cuts.iter().enumerate() {
            let (left, right, owner) = (self.interval[k], self.interval[k + 1], self.owner[k]);
            if left != owner && f(sys, left, c) > 0.0 {
                out.insert((left, owner));
            }
            if right != owner && f(sys, right, c) < 0.0 {
                out.insert((right, owner));
            }
            // Leaving the point into a side whose own field points away.
            // Required when the owner's field points that way too, or
            // when the other side cannot be entered (the only solution).
            // A departure from an equilibrium of the owner is the known
            // bug of `known_bug_departure_from_owner_equilibrium`
            // (`zero`); a departure against the owner's field while the
            // other side repels as well happens only at the start instant
            // (`instant`): neither is asserted.
            let own = f(sys, owner, c);
            // Passing the point held by a third leaf whose field is not
            // zero there: it holds the state for an instant only and never
            // acts, so the switch is between the sides.
            for (from, to, dir) in [(left, right, 1.0), (right, left, -1.0)] {
                let third = from != to && from != owner && to != owner;
                if third && own != 0.0 && f(sys, from, c) * dir > 0.0 && f(sys, to, c) * dir > 0.0 {
                    out.insert((from, to));
                    through.insert((from, to));
                }
            }
            for (side, other, dir) in [(left, right, -1.0), (right, left, 1.0)] {
                if side == owner || f(sys, side, c) * dir <= 0.0 {
                    continue;
                }
                let set = if own * dir > 0.0 || f(sys, other, c) * -dir <= 0.0 && own != 0.0 {
                    &mut out
                } else if own == 0.0 {
                    &mut *zero
                } else {
                    &mut *instant
                };
                set.insert((owner, side));
            }
        }
        if self.periodic {
            let (bottom, top) = (self.interval[0], *self.interval.last().unwrap());
            if top != bottom && f(sys, top, self.hi) > 0.0 {
                out.insert((top, bottom));
            }
            if top != bottom && f(sys, bottom, self.lo) < 0.0 {
                out.insert((bottom, top));
            }
        }
        out
    }
}

/// One simulated run.
#[derive(Default, Debug)]
struct Run {
    switches: Vec<(usize, usize)>,
    /// First time the root's status is success.
    success: Option<f64>,
    /// Switches before `success`.
    switches_before_success: usize,
    /// The run ended by leaving the box.
    left_box: bool,
    /// The run stopped on a cut point whose owner pushes into a side whose
    /// own field vanishes there (the known bug of
    /// `known_bug_stalled_handover_is_proved`).
    stalled_neutral: bool,
}

/// Event-driven Euler in 1-D: every step that would cross a cut lands on
/// it, and a cut point is left only into a side whose own field points
/// away (a classical solution); otherwise the state stays (equilibrium or
/// sliding on the point, with its owner active).
fn sim_1d(
    sys: &mut Sys,
    geom: &Geom,
    x0: f64,
    dt: f64,
    steps: usize,
    stop_at_success: bool,
) -> Run {
    let mut run = Run::default();
    let mut x = x0;
    let mut t = 0.0;
    let mut leaf = sys.at(&[x]);
    let f = |sys: &mut Sys, k: usize, x: f64| sys.field(k, &[x])[0];
    let period = geom.hi - geom.lo;
    for _ in 0..steps {
        if sys.root_succeeded() && run.success.is_none() {
            run.success = Some(t);
            run.switches_before_success = run.switches.len();
            if stop_at_success {
                break;
            }
        }
        let (from, v) = match geom.cuts.iter().position(|&c| c == x) {
            Some(k) => {
                let (left, right) = (geom.interval[k], geom.interval[k + 1]);
                let (fl, fr) = (f(sys, left, x), f(sys, right, x));
                let own = f(sys, leaf, x);
                let (go_right, go_left) = (fr > 0.0, fl < 0.0);
                let next = if own == 0.0 {
                    break; // an equilibrium of the owner: stays
                } else if go_right && (own > 0.0 || !go_left) {
                    right
                } else if go_left {
                    left
                } else {
                    // Stuck on the point, its owner active: sliding, or a
                    // hand-over into a side whose field vanishes there.
                    run.stalled_neutral = (if own > 0.0 { fr } else { fl }) == 0.0;
                    break;
                };
                if next != leaf {
                    run.switches.push((leaf, next));
                    leaf = next;
                }
                (x, if next == right { fr } else { fl })
            }
            None => {
                let v = f(sys, leaf, x);
                if v.abs() < 1e-6 {
                    break; // (near) an equilibrium inside an interval
                }
                (x, v)
            }
        };
        let mut xn = from + dt * v;
        // Land on the first cut strictly beyond `from` (at most one: cuts
        // are 0.5 apart and |dt v| ≤ 0.2).
        let hit = geom
            .cuts
            .iter()
            .copied()
            .filter(|&c| {
                if v > 0.0 {
                    c > from && c <= xn
                } else {
                    c < from && c >= xn
                }
            })
            .min_by(|a, b| (a - from).abs().total_cmp(&(b - from).abs()));
        match hit {
            Some(c) => {
                t += dt * (c - from) / (xn - from);
                xn = c;
            }
            None => t += dt,
        }
        if geom.periodic {
            if xn >= geom.hi {
                xn -= period;
            } else if xn < geom.lo {
                xn += period;
            }
        } else if xn > geom.hi || xn < geom.lo {
            run.left_box = true;
            break;
        }
        x = xn;
        let next = sys.at(&[x]);
        if next != leaf {
            run.switches.push((leaf, next));
            leaf = next;
        }
    }
    if sys.root_succeeded() && run.success.is_none() {
        run.success = Some(t);
        run.switches_before_success = run.switches.len();
    }
    run
}

fn starts_1d(g: &mut Gen, geom: &Geom, random: usize) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for &c in &geom.cuts {
        out.extend([c, c - 1e-9, c + 1e-9, c - 0.25, c + 0.25]);
    }
    for _ in 0..random {
        out.push(geom.lo + (geom.hi - geom.lo) * g.below(100_001) as f64 / 100_000.0);
    }
    out.retain(|&x| x >= geom.lo && x <= geom.hi && !(geom.periodic && x >= geom.hi));
    out
}

// ---------------------------------------------------------------------------
// Counters and the per-design checks.

#[derive(Default, Debug)]
struct Tally {
    designs: usize,
    /// Designs skipped: Theorem 2 refuted (no graph) or an incomplete
    /// abstraction.
    skipped: usize,
    oracle_transitions: usize,
    simulated_transitions: usize,
    runs: usize,
    proved: usize,
    proved_runs: usize,
    third_leaf_lines: usize,
    /// Runs through a line held by a third leaf for an instant (the
    /// switch is between the leaves before and after; asserted).
    pass_throughs: usize,
    /// Departures from a point whose owner's field vanishes there (real,
    /// non-unique solutions; not asserted: a known bug), and how many of
    /// them the graph misses.
    zero_owner_departures: usize,
    zero_owner_departures_missing: usize,
    /// Departures at the start instant only (against the owner's field,
    /// both sides repelling): not asserted, counted.
    instant_departures: usize,
    instant_departures_missing: usize,
    /// Runs of proved designs stuck on a point where the next leaf's field
    /// vanishes (known bug; not asserted), with examples.
    sliding_stops: usize,
}

fn graph_of(a: &Analysis) -> Option<Edges> {
    if a.abstraction_incomplete.is_some() {
        return None;
    }
    a.prepares.as_ref().map(|p| edge_set(&p.graph))
}

fn names(d: &Design, e: &Edges) -> Vec<String> {
    e.iter()
        .map(|&(i, j)| format!("{} -> {}", d.model.leaves[i].name, d.model.leaves[j].name))
        .collect()
}

/// Whether the analysis proves the design (every error check proved).
fn proved(d: &Design, a: &Analysis) -> bool {
    ctbt::Report::new(d, a, Default::default()).verdict == "proved"
}

/// Checks a proved design's convergence claim on one run.
fn check_convergence(d: &Design, a: &Analysis, run: &Run, start: &[f64], dt: f64, text: &str) {
    let b = a.bounds.as_ref().expect("a proved design has bounds");
    let t_prime = b.t_prime.expect("a proved design has t'");
    let t = run.success.unwrap_or_else(|| {
        panic!(
            "proved design never reached S_0 from {start:?} (t' = {t_prime}, run {run:?}):\n{text}"
        )
    });
    assert!(
        t <= t_prime + 0.01 + dt,
        "proved design reached S_0 at t = {t} > t' = {t_prime} from {start:?}:\n{text}"
    );
    assert!(
        run.switches_before_success < b.n.max(1),
        "proved design switched {} times (N = {}) from {start:?}: {:?}\n{text}",
        run.switches_before_success,
        b.n,
        run.switches
    );
    let _ = d;
}

/// One 1-D (or periodic) design: oracle ⊆ graph, simulation ⊆ oracle ⊆
/// graph, and convergence when proved.
fn check_one_d(seed: u64, periodic: bool, dt: f64, random_starts: usize, tally: &mut Tally) {
    check_one_d_of(one_d(seed, periodic, false), seed, dt, random_starts, tally)
}

fn check_one_d_of(s: OneD, seed: u64, dt: f64, random_starts: usize, tally: &mut Tally) {
    let d = from_text(&s.text);
    let a = checks::analyse(&d, &settings());
    tally.designs += 1;
    let mut sys = Sys::new(&d);
    let geom = Geom::new(&mut sys, &s);
    let (mut zero, mut instant, mut through) = (Edges::new(), Edges::new(), Edges::new());
    let oracle = geom.oracle(&mut sys, &mut zero, &mut instant, &mut through);
    tally.pass_throughs += through.len();
    assert!(
        sys.omega_mismatch.is_empty(),
        "seed {seed}: Ω formulas disagree with direct execution at {:?}:\n{}",
        sys.omega_mismatch,
        s.text
    );
    let Some(edges) = graph_of(&a) else {
        tally.skipped += 1;
        return;
    };
    let missing: Edges = oracle.difference(&edges).copied().collect();
    assert!(
        missing.is_empty(),
        "seed {seed}: real switches {:?} are not edges of the prepares graph {:?}:\n{}",
        names(&d, &missing),
        names(&d, &edges),
        s.text
    );
    tally.oracle_transitions += oracle.len();
    tally.zero_owner_departures += zero.len();
    tally.zero_owner_departures_missing += zero.difference(&edges).count();
    assert!(
        zero.is_subset(&edges),
        "seed {seed}: a departure from a boundary equilibrium is missing: {:?} not in {:?}:\n{}",
        names(&d, &zero),
        names(&d, &edges),
        s.text
    );
    tally.instant_departures += instant.len();
    tally.instant_departures_missing += instant.difference(&edges).count();
    let is_proved = proved(&d, &a);
    if is_proved {
        tally.proved += 1;
    }
    let mut g = Gen(seed ^ 0x5eed);
    let steps = (20.0 / dt) as usize;
    for x0 in starts_1d(&mut g, &geom, random_starts) {
        let run = sim_1d(&mut sys, &geom, x0, dt, steps, false);
        tally.runs += 1;
        for &(i, j) in &run.switches {
            tally.simulated_transitions += 1;
            assert!(
                oracle.contains(&(i, j)),
                "seed {seed}: simulated switch {} -> {} from x = {x0} is not in the exact oracle {:?} (a bug of the fuzzer):\n{}",
                d.model.leaves[i].name,
                d.model.leaves[j].name,
                names(&d, &oracle),
                s.text
            );
            assert!(
                edges.contains(&(i, j)),
                "seed {seed}: simulated switch {i} -> {j} from x = {x0} not an edge:\n{}",
                s.text
            );
        }
        // A proved design that stalls on a hand-over surface was a soundness
        // bug (sliding with a vanishing neighbour field): never again.
        assert!(
            !(is_proved && run.success.is_none() && run.stalled_neutral),
            "seed {seed}: proved design stalls on a hand-over from x = {x0}:\n{}",
            s.text
        );
        if is_proved {
            tally.proved_runs += 1;
            assert!(
                !run.left_box,
                "seed {seed}: proved design (domain invariant) left the box from {x0}:\n{}",
                s.text
            );
            check_convergence(&d, &a, &run, &[x0], dt, &s.text);
        }
    }
}

// ---------------------------------------------------------------------------
// 2-D designs.

/// A line a x + b y = c with power-of-two (or zero) coefficients, so a
/// point can be put exactly on it in f64.
#[derive(Clone, Copy, Debug)]
struct Line {
    a: f64,
    b: f64,
    c: f64,
}

impl Line {
    fn value(&self, p: [f64; 2]) -> f64 {
        self.a * p[0] + self.b * p[1] - self.c
    }
    fn same(&self, o: &Line) -> bool {
        // Proportional (coefficients are ± powers of two or zero).
        let k = if self.a != 0.0 {
            o.a / self.a
        } else {
            o.b / self.b
        };
        k != 0.0 && o.a == k * self.a && o.b == k * self.b && o.c == k * self.c
    }
    /// A point of the segment p → q on the line, exactly (a·x + b·y == c in f64).
    fn snap(&self, p: [f64; 2], q: [f64; 2]) -> Option<[f64; 2]> {
        let (s, e) = (self.value(p), self.value(q));
        let t = if s == e { 0.0 } else { s / (s - e) };
        let x = p[0] + t * (q[0] - p[0]);
        let y = p[1] + t * (q[1] - p[1]);
        let round = |v: f64| (v * 1048576.0).round() / 1048576.0;
        let pt = if self.b != 0.0 {
            let x = round(x);
            [x, (self.c - self.a * x) / self.b]
        } else {
            let y = round(y);
            [self.c / self.a, y]
        };
        (self.a * pt[0] + self.b * pt[1] == self.c).then_some(pt)
    }
}

struct TwoD {
    text: String,
    lines: Vec<Line>,
}

fn two_d(seed: u64) -> TwoD {
    let mut g = Gen(seed);
    let coefs = [0.0, 0.5, 1.0, 2.0, -0.5, -1.0, -2.0];
    let offsets: Vec<f64> = (-3..=3).map(|k| k as f64 * 0.5).collect();
    let mut lines: Vec<Line> = Vec::new();
    let mut atom = |g: &mut Gen, line: Option<Line>, op: Op| -> (String, Line) {
        let l = line.unwrap_or_else(|| loop {
            let (a, b) = (coefs[g.below(7) as usize], coefs[g.below(7) as usize]);
            if a != 0.0 || b != 0.0 {
                break Line {
                    a,
                    b,
                    c: offsets[g.below(7) as usize],
                };
            }
        });
        lines.push(l);
        let lhs = match (l.a, l.b) {
            (a, 0.0) => format!("{}*x", num(a)),
            (0.0, b) => format!("{}*y", num(b)),
            (a, b) => format!("{}*x + {}*y", num(a), num(b)),
        };
        let text = match g.below(3) {
            0 => format!("{lhs} {} {}", op.text(), num(l.c)),
            1 => format!("not ({lhs} {} {})", op.neg().text(), num(l.c)),
            _ => format!("{lhs} - {} {} 0", num(l.c), op.text()),
        };
        (text, l)
    };
    let n = 2 + g.below(3) as usize;
    let mut leaves = Vec::new();
    let mut leaf = |g: &mut Gen| {
        let op = Op::random(g);
        let (success, line) = atom(g, None, op);
        if g.below(6) == 0 {
            return format!(r#"{{"condition": "{success}"}}"#);
        }
        let failure = if g.below(2) == 0 {
            "false".to_string()
        } else {
            let delta = [0.0, 0.5][g.below(2) as usize];
            let shifted = Line {
                c: match op {
                    Op::Gt | Op::Ge => line.c - delta,
                    _ => line.c + delta,
                },
                ..line
            };
            atom(g, Some(shifted), op.neg()).0
        };
        let c = || ["0", "0.5", "-0.5", "1", "-1"];
        let lin = |g: &mut Gen| {
            if g.below(2) == 0 {
                c()[g.below(5) as usize].to_string()
            } else {
                format!(
                    "{} + {}*x + {}*y",
                    c()[g.below(5) as usize],
                    c()[g.below(5) as usize],
                    c()[g.below(5) as usize]
                )
            }
        };
        let (vx, vy) = (lin(g), lin(g));
        format!(
            r#"{{"control": {{"vx": "{vx}", "vy": "{vy}"}}, "success": "{success}", "failure": "{failure}", "exit_time": {{"assume": 3}}}}"#
        )
    };
    let tree = tree_of(&mut g, n, &mut leaves, &mut leaf);
    let text = format!(
        r#"{{"ctbt": 1, "name": "fuzz2d", "state": ["x", "y"], "input": ["vx", "vy"], "dynamics": {{"x": "vx", "y": "vy"}},
            "domain": {{"x": [-2, 2], "y": [-2, 2]}}, "tree": {tree}, "leaves": {{{}}}}}"#,
        leaves.join(", ")
    );
    TwoD { text, lines }
}

/// An observed switch: from, to, and the leaf owning the crossed line at
/// the crossing (when one line is crossed).
type Observed = (usize, usize, Option<usize>);

/// Whether a run that meets line `l` at `p` under leaf `from` (on one
/// side), held there by `owner`, goes on into `to` on the other side (at
/// `beyond`) at once: both fields cross the line strictly toward `to`'s
/// side, and the owner holds the line on both sides of p with a field
/// that leaves it, so near p it can hold the state at an instant only
/// (its field never acts). The switch is then from → to.
fn passes_through(
    sys: &mut Sys,
    l: &Line,
    p: [f64; 2],
    (from, owner, to): (usize, usize, usize),
    beyond: [f64; 2],
) -> bool {
    let side = l.value(beyond).signum();
    let rate = |sys: &mut Sys, k: usize| {
        let v = sys.field(k, &p);
        l.a * v[0] + l.b * v[1]
    };
    let along = [-l.b, l.a];
    let near = |s: f64| [p[0] + s * along[0], p[1] + s * along[1]];
    let strict = 1e-6;
    // A power-of-two step keeps the points exactly on the line.
    let step = 1.0 / 1024.0;
    rate(sys, from) * side > strict
        && rate(sys, to) * side > strict
        && rate(sys, owner).abs() > strict
        && [near(step), near(-step)]
            .iter()
            .all(|q| l.a * q[0] + l.b * q[1] == l.c && sys.at(q) == owner)
}

/// RK4 from `start` until the box is left, an equilibrium, `steps`, or the
/// first sliding chatter (a switch straight back).
fn sim_2d(
    sys: &mut Sys,
    lines: &[Line],
    start: [f64; 2],
    dt: f64,
    steps: usize,
    tally: &mut Tally,
) -> (Vec<Observed>, Run) {
    let mut obs = Vec::new();
    let mut run = Run::default();
    let mut x = start;
    let mut leaf = sys.at(&x);
    let mut t = 0.0;
    let mut last_switch = usize::MAX;
    for step in 0..steps {
        if sys.root_succeeded() && run.success.is_none() {
            run.success = Some(t);
            run.switches_before_success = run.switches.len();
        }
        let mut f = |p: [f64; 2]| {
            let v = sys.field(leaf, &p);
            [v[0], v[1]]
        };
        let ax = |p: [f64; 2], k: [f64; 2], h: f64| [p[0] + h * k[0], p[1] + h * k[1]];
        let k1 = f(x);
        if k1[0].abs() + k1[1].abs() < 1e-9 {
            break;
        }
        let k2 = f(ax(x, k1, dt / 2.0));
        let k3 = f(ax(x, k2, dt / 2.0));
        let k4 = f(ax(x, k3, dt));
        let xn = [
            x[0] + dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            x[1] + dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        ];
        if xn.iter().any(|v| v.abs() > 2.0) {
            run.left_box = true;
            break;
        }
        t += dt;
        let next = sys.at(&xn);
        if next != leaf {
            let sign = |v: f64| {
                if v > 0.0 {
                    1
                } else if v < 0.0 {
                    -1
                } else {
                    0
                }
            };
            let crossed: Vec<&Line> = lines
                .iter()
                .filter(|l| sign(l.value(x)) != sign(l.value(xn)))
                .collect();
            let line = match crossed.first() {
                Some(l) if crossed.iter().all(|o| l.same(o)) => l.snap(x, xn).map(|p| (**l, p)),
                _ => None,
            };
            let owner = line.map(|(_, p)| sys.at(&p));
            obs.push((leaf, next, owner));
            let back = run.switches.last() == Some(&(next, leaf));
            if owner.is_some_and(|k| k != leaf && k != next) {
                let (l, p) = line.expect("an owner is found on a line");
                if !passes_through(sys, &l, p, (leaf, owner.unwrap_or(leaf), next), xn) {
                    tally.third_leaf_lines += 1;
                    break; // the run would have stopped on the line first
                }
                // The owner holds the crossing for an instant only: no
                // switch into it, the switch is leaf → next.
                tally.pass_throughs += 1;
                obs.push((leaf, next, None));
            }
            run.switches.push((leaf, next));
            if back && step - last_switch < 50 {
                tally.sliding_stops += 1;
                break;
            }
            last_switch = step;
            leaf = next;
            sys.at(&xn);
        }
        x = xn;
    }
    if sys.root_succeeded() && run.success.is_none() {
        run.success = Some(t);
        run.switches_before_success = run.switches.len();
    }
    (obs, run)
}

fn check_two_d(seed: u64, dt: f64, starts: usize, tally: &mut Tally) {
    let s = two_d(seed);
    let d = from_text(&s.text);
    let a = checks::analyse(&d, &settings());
    tally.designs += 1;
    let mut sys = Sys::new(&d);
    let Some(edges) = graph_of(&a) else {
        tally.skipped += 1;
        return;
    };
    let is_proved = proved(&d, &a);
    if is_proved {
        tally.proved += 1;
    }
    let mut g = Gen(seed ^ 0x2d);
    let steps = (20.0 / dt) as usize;
    for _ in 0..starts {
        let mut c = || {
            if g.below(3) == 0 {
                (g.below(17) as f64 - 8.0) / 4.0
            } else {
                (g.below(4001) as f64 - 2000.0) / 1000.0
            }
        };
        let start = [c(), c()];
        let (obs, run) = sim_2d(&mut sys, &s.lines, start, dt, steps, tally);
        tally.runs += 1;
        for (i, j, owner) in obs {
            tally.simulated_transitions += 1;
            let ok = match owner {
                Some(k) if k != i && k != j => edges.contains(&(i, k)),
                _ => edges.contains(&(i, j)),
            };
            assert!(
                ok,
                "seed {seed}: observed {} -> {} (line owner {:?}) from {start:?}, edges {:?}:\n{}",
                d.model.leaves[i].name,
                d.model.leaves[j].name,
                owner.map(|k| &d.model.leaves[k].name),
                names(&d, &edges),
                s.text
            );
        }
        if is_proved {
            tally.proved_runs += 1;
            check_convergence(&d, &a, &run, &start, dt, &s.text);
        }
    }
    assert!(
        sys.omega_mismatch.is_empty(),
        "seed {seed}: Ω disagrees with execution at {:?}:\n{}",
        sys.omega_mismatch,
        s.text
    );
}

// ---------------------------------------------------------------------------
// The tests.

#[test]
fn one_d_switches_are_edges() {
    let mut tally = Tally::default();
    for seed in 0..40 {
        check_one_d(1000 + seed, false, 1e-2, 12, &mut tally);
    }
    eprintln!("1-D: {tally:?}");
    assert!(tally.oracle_transitions > 15, "{tally:?}");
    assert!(tally.simulated_transitions > 40, "{tally:?}");
    assert!(tally.skipped < tally.designs / 4, "{tally:?}");
}

/// Points held by a leaf for an instant (`x == c` with a field that is
/// not zero there): the switch between the leaves before and after it is
/// an edge (src/dynamics/abstraction.rs, "A switch is a change of the leaf
/// that acts").
#[test]
fn switches_around_an_instant_are_edges() {
    let mut tally = Tally::default();
    for seed in 0..40 {
        let periodic = seed % 4 == 3;
        check_one_d_of(
            one_d(3000 + seed, periodic, true),
            3000 + seed,
            1e-2,
            12,
            &mut tally,
        );
    }
    eprintln!("thin: {tally:?}");
    assert!(
        tally.pass_throughs >= 3,
        "too few passes through an instant to test: {tally:?}"
    );
}

#[test]
fn periodic_switches_are_edges() {
    let mut tally = Tally::default();
    for seed in 0..16 {
        check_one_d(5000 + seed, true, 1e-2, 12, &mut tally);
    }
    eprintln!("periodic: {tally:?}");
    assert!(tally.oracle_transitions > 10, "{tally:?}");
    assert!(tally.simulated_transitions > 10, "{tally:?}");
}

#[test]
fn two_d_switches_are_edges() {
    let mut tally = Tally::default();
    for seed in 0..16 {
        check_two_d(9000 + seed, 1e-2, 12, &mut tally);
    }
    eprintln!("2-D: {tally:?}");
    assert!(tally.simulated_transitions > 20, "{tally:?}");
}

#[test]
#[ignore = "long run: cargo test --release --test soundness_fuzz -- --ignored --nocapture"]
fn long_run() {
    let mut one = Tally::default();
    for seed in 0..600 {
        check_one_d(100_000 + seed, false, 1e-3, 30, &mut one);
    }
    eprintln!("1-D: {one:?}");
    let mut per = Tally::default();
    for seed in 0..200 {
        check_one_d(200_000 + seed, true, 1e-3, 30, &mut per);
    }
    eprintln!("periodic: {per:?}");
    let mut two = Tally::default();
    for seed in 0..200 {
        check_two_d(300_000 + seed, 1e-3, 30, &mut two);
    }
    eprintln!("2-D: {two:?}");
    let mut thin = Tally::default();
    for seed in 0..400 {
        let seed = 400_000 + seed;
        check_one_d_of(one_d(seed, seed % 4 == 3, true), seed, 1e-3, 30, &mut thin);
    }
    eprintln!("thin: {thin:?}");
    assert!(
        one.oracle_transitions > 0 && per.oracle_transitions > 0 && two.simulated_transitions > 0
    );
    assert!(thin.pass_throughs > 20, "{thin:?}");
}

/// Item 4 on its own: enough random 1-D designs are `proved` that their
/// convergence claim (S_0 within t′, at most N − 1 switches) is simulated.
#[test]
fn proved_designs_converge_in_simulation() {
    let mut tally = Tally::default();
    for seed in 0..40 {
        check_one_d(7000 + seed, false, 1e-2, 20, &mut tally);
    }
    eprintln!("proved: {tally:?}");
    assert!(
        tally.proved >= 2,
        "too few proved designs to test: {tally:?}"
    );
    assert!(tally.proved_runs > 20, "{tally:?}");
}

// ---------------------------------------------------------------------------
// The regression fixtures (tests/fixtures/soundness).

fn fixture(name: &str) -> (Design, Analysis) {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/soundness")
        .join(name);
    let d = Design::new(ctbt::spec::load(&path).unwrap_or_else(|e| panic!("{e}")));
    let a = checks::analyse(&d, &settings());
    (d, a)
}

fn verdicts<'a>(a: &'a Analysis, name: &str) -> Vec<&'a checks::Check> {
    let found: Vec<_> = a.checks.iter().filter(|c| c.name == name).collect();
    assert!(!found.is_empty(), "no {name} check: {:#?}", a.checks);
    found
}

#[test]
fn regression_fixtures_keep_their_verdicts() {
    for name in [
        "thermostat-strict.json",
        "sliding-2d.json",
        "periodic-certificate.json",
        "periodic-wrap.json",
    ] {
        let (d, a) = fixture(name);
        let verdict = ctbt::Report::new(&d, &a, Default::default()).verdict;
        assert!(
            verdict == "refuted" || verdict == "unknown",
            "{name} must never be proved, got {verdict}"
        );
    }
    for name in ["door.json", "door-07.json"] {
        let (_, a) = fixture(name);
        for c in verdicts(&a, "theorem4.exit_time") {
            assert_eq!(c.verdict, checks::Verdict::Proved, "{name}: {c:#?}");
        }
    }
    let (_, a) = fixture("conserved.json");
    for c in verdicts(&a, "domain.invariance") {
        assert_ne!(
            c.verdict,
            checks::Verdict::Refuted,
            "conserved.json: {c:#?}"
        );
    }
    let (_, a) = fixture("undefined-sqrt.json");
    assert!(
        verdicts(&a, "domain.defined")
            .iter()
            .any(|c| c.verdict == checks::Verdict::Refuted),
        "undefined-sqrt.json: domain.defined must be refuted"
    );
}

// ---------------------------------------------------------------------------
// Known bugs found by the fuzzer (reproducers; ignored until fixed).

/// `hold` (u = 0) owns x ≥ 5, `down` (u = −1) runs on x < 5. The solution
/// that rests at x = 5 (an equilibrium of `hold`) and then leaves left
/// under `down` is a Filippov (and Carathéodory) solution: `hold` is
/// active on an interval before t*, `down` after, the case "before = 0"
/// of the completeness argument in src/dynamics/abstraction.rs. The graph
/// has no edge hold → down (it has no edges at all).
#[test]
fn regression_departure_from_owner_equilibrium() {
    let text = r#"{"ctbt": 1, "name": "point-leave", "state": ["x"], "input": ["u"], "dynamics": {"x": "u"}, "domain": {"x": [0, 10]},
      "tree": {"fallback": ["hold", "down"]},
      "leaves": {"hold": {"control": {"u": "0"}, "success": "false", "failure": "x < 5", "exit_time": {"assume": 1}},
                 "down": {"control": {"u": "-1"}, "success": "false", "failure": "false", "exit_time": {"assume": 1}}}}"#;
    let d = from_text(text);
    let a = checks::analyse(&d, &settings());
    let edges = edge_set(&a.prepares.as_ref().unwrap().graph);
    assert!(
        edges.contains(&(0, 1)),
        "hold -> down missing: {:?}",
        names(&d, &edges)
    );
}

/// `l1` (u = 1) runs on [0, 1] (its success `1 >= x` owns x = 1, where the
/// root fails); `l3` (u = 0) runs on (1, 3.5], which is S_0. From x = 0.5
/// the state reaches x = 1 at t = 0.5 and stays there for ever: on x > 1
/// the field is 0, so the unique Filippov solution cannot enter S_0
/// (ẋ = 0 a.e. wherever x > 1). Yet the verdict is `proved` with
/// t′ = 1.28, N = 2: `theorem3.surface` calls x = 1 a crossing and H2 of
/// l1 (V = −x, rate 1) is proved under l1's own field. (`ctbt simulate
/// --from x=0.5` also ends at x = 1 and reports success at t = 0.5.)
#[test]
fn regression_stalled_handover_is_not_proved() {
    let text = r#"{"ctbt": 1, "name": "stuck-at-handover", "state": ["x"], "input": ["u"], "dynamics": {"x": "u"}, "domain": {"x": [0, 10]},
      "tree": {"sequence": [{"not": {"fallback": ["l0", "l1"]}}, "l2", {"force_success": "l3"}]},
      "leaves": {"l0": {"control": {"u": "1 * (1 - x)"}, "success": "-x < -3.5", "failure": "3.5 >= x", "exit_time": {"decay": {"V": "(x - 1)^2", "rate": 2}}},
                 "l1": {"control": {"u": "1"}, "success": "1 >= x", "failure": "-x < -1", "exit_time": {"progress": {"V": "-x", "rate": 1}}},
                 "l2": {"control": {"u": "0"}, "success": "-x > -4.5", "failure": "5 <= x", "exit_time": {"assume": 1}},
                 "l3": {"control": {"u": "0"}, "success": "x - 0.5 >= 0", "failure": "false", "exit_time": {"assume": 1}}}}"#;
    let d = from_text(text);
    let a = checks::analyse(&d, &settings());
    // The exact execution: at x = 1 the root fails and the state stalls.
    let mut sys = Sys::new(&d);
    assert_eq!(sys.at(&[1.0]), 1, "l1 owns x = 1");
    assert!(!sys.root_succeeded(), "x = 1 is outside S_0");
    assert_eq!(
        sys.field(3, &[1.0 + 1e-9])[0],
        0.0,
        "l3's field vanishes next to x = 1"
    );
    let verdict = ctbt::Report::new(&d, &a, Default::default()).verdict;
    assert_ne!(verdict, "proved", "the run from x = 0.5 never reaches S_0");
}
