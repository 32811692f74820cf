//! Locality without loss (issue 8, items 5–6): what keeps per-leaf work
//! small must not change any set.
//!
//! - Bound subsumption in conjunctions and disjunctions (`x ≥ 1 ∧ x ≥ 2`
//!   is `x ≥ 2`) against the atoms evaluated one by one, at states on,
//!   between and beyond the literals, at ±0, ±∞ and NaN.
//! - The abstraction's local part formulas (folded on a neighbourhood of
//!   each part's box, with the box conjoined) against direct execution of
//!   Definitions 3–4: Ω_i \ S_0 from the parts is exactly the states where
//!   leaf i is active and the root has not succeeded.

mod common;

use ctbt::eval::{Point, PointEvaluator};
use ctbt::expr::{ExprId, ExprPool, Node, Op1, Op2, Program, VarKind};
use ctbt::internals::dynamics::state_vars;
use ctbt::Abstraction;
use ctbt::Design;
use ctbt::SolverSettings;
use ctbt::Status;
use proptest::prelude::*;
use std::time::Duration;

const LITERALS: [f64; 7] = [-1.0, -0.0, 0.0, 0.5, 1.0, 1.0000000000000002, 3.0];
const OPS: [Op2; 4] = [Op2::Lt, Op2::Le, Op2::Gt, Op2::Ge];

/// One atom: (term, operator, literal on the left, negated, literal).
type Atom = (usize, usize, bool, bool, usize);

struct Bounds {
    pool: ExprPool,
    terms: Vec<ExprId>,
}

fn bounds() -> Bounds {
    let mut pool = ExprPool::new();
    let x = pool.add_var("x", VarKind::State);
    let y = pool.add_var("y", VarKind::State);
    let (xr, yr) = (pool.var_ref(x), pool.var_ref(y));
    let two = pool.num(2.0);
    let sum = pool.binary(Op2::Add, xr, yr);
    let twice = pool.binary(Op2::Mul, two, xr);
    Bounds {
        pool,
        terms: vec![xr, sum, twice],
    }
}

impl Bounds {
    fn atom(&mut self, &(t, op, left, negated, c): &Atom) -> ExprId {
        let lit = self.pool.num(LITERALS[c]);
        let term = self.terms[t];
        let cmp = if left {
            self.pool.binary(OPS[op], lit, term)
        } else {
            self.pool.binary(OPS[op], term, lit)
        };
        if negated {
            self.pool.not(cmp)
        } else {
            cmp
        }
    }
}

fn truth(pool: &ExprPool, e: ExprId, vars: &[f64]) -> bool {
    Program::compile(pool, &[e]).eval(vars)[0] != 0.0
}

fn points() -> Vec<[f64; 2]> {
    let mut xs: Vec<f64> = LITERALS.to_vec();
    xs.extend([0.25, 0.5000000000000001, 2.0, 1e300, f64::INFINITY]);
    xs.extend(xs.clone().iter().map(|v| -v));
    xs.push(f64::NAN);
    let mut out = Vec::new();
    for &x in &xs {
        for y in [0.0, 0.5, -1.0, f64::NAN] {
            out.push([x, y]);
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn bound_subsumption_is_exact(
        atoms in prop::collection::vec((0..3usize, 0..4usize, any::<bool>(), any::<bool>(), 0..7usize), 1..7),
        is_and in any::<bool>(),
    ) {
        let mut b = bounds();
        let es: Vec<ExprId> = atoms.iter().map(|a| b.atom(a)).collect();
        let junction = if is_and { b.pool.and(es.clone()) } else { b.pool.or(es.clone()) };
        for p in points() {
            let vars = [p[0], p[1]];
            let each: Vec<bool> = es.iter().map(|&e| truth(&b.pool, e, &vars)).collect();
            let want = if is_and { each.iter().all(|&t| t) } else { each.iter().any(|&t| t) };
            prop_assert_eq!(
                truth(&b.pool, junction, &vars), want,
                "{} at {:?}", b.pool.display(junction), p
            );
        }
    }
}

#[test]
fn subsumption_keeps_the_deciding_bound() {
    let b = bounds();
    let x = b.terms[0];
    let lits: Vec<ExprId> = [1.0, 3.0, 2.0].iter().map(|&c| b.pool.num(c)).collect();
    let ge: Vec<ExprId> = lits.iter().map(|&l| b.pool.binary(Op2::Ge, x, l)).collect();
    let and = b.pool.and(ge.clone());
    assert_eq!(b.pool.display(and).to_string(), "x >= 3");
    let or = b.pool.or(ge.clone());
    assert_eq!(b.pool.display(or).to_string(), "x >= 1");
    // Negated bounds: ¬(x ≥ 1) ∧ ¬(x ≥ 3) is ¬(x ≥ 1).
    let not: Vec<ExprId> = ge.iter().map(|&g| b.pool.not(g)).collect();
    let and_not = b.pool.and(not);
    assert_eq!(b.pool.display(and_not).to_string(), "not x >= 1");
    // A strict bound wins a tie in a conjunction, a non-strict one in a
    // disjunction; the written form (`3 < x`) is kept.
    let three = lits[1];
    let gt = b.pool.binary(Op2::Lt, three, x);
    let tie = b.pool.and([ge[1], gt]);
    assert_eq!(b.pool.display(tie).to_string(), "3 < x");
    let tie = b.pool.or([ge[1], gt]);
    assert_eq!(b.pool.display(tie).to_string(), "x >= 3");
    // Different sides, terms or a mix of plain and negated: kept apart.
    let le = b.pool.binary(Op2::Le, x, three);
    let band = b.pool.and([ge[0], le]);
    assert!(matches!(b.pool.node(band), Node::And(ts) if ts.len() == 2));
    let lt = b.pool.binary(Op2::Lt, x, three);
    let mixed = b.pool.and([lt, and_not]);
    assert!(matches!(b.pool.node(mixed), Node::And(ts) if ts.len() == 2));
    assert!(matches!(b.pool.node(and_not), Node::Unary(Op1::Not, _)));
}

// ---------------------------------------------------------------------------
// Local part formulas against direct execution.

fn settings() -> SolverSettings {
    SolverSettings {
        timeout: Duration::from_secs(10),
        jobs: 1,
    }
}

/// States where `outside_success` and direct execution disagree.
fn disagreements(design: &Design, samples: &[Vec<f64>]) -> Vec<String> {
    let abs = Abstraction::build(design, settings());
    let leaves = design.model.leaves.len();
    let sets: Vec<Option<ExprId>> = (0..leaves)
        .map(|k| abs.outside_success(design, k))
        .collect();
    let programs: Vec<Option<Program>> = sets
        .iter()
        .map(|s| s.map(|e| Program::compile(&design.model.pool, &[e])))
        .collect();
    let margins = comparison_margins(design);
    let mut eval = PointEvaluator::new(design);
    let mut point = Point::new(design);
    let mut out = Vec::new();
    for x in samples {
        let vars = state_vars(design, x);
        if within_rounding(&margins, &vars) {
            continue;
        }
        eval.evaluate(x, &mut point);
        let running = point.node_status[0] != Status::Success;
        for (k, p) in programs.iter().enumerate() {
            let Some(p) = p else { continue };
            let local = p.eval(&vars)[0] != 0.0;
            let direct = running && point.active == k && point.operating == [k];
            if local != direct {
                if std::env::var("LOCALITY_DEBUG").is_ok() {
                    let omega = design.leaf_operating_predicates()[k];
                    eprintln!("Ω = {}", design.model.pool.display(omega));
                    for (_, part) in abs.parts_of(k) {
                        eprintln!(
                            "part {:?}: {}",
                            part.root,
                            design.model.pool.display(part.formula)
                        );
                    }
                    for (p, part) in abs.parts.iter().enumerate() {
                        if part.leaf == k {
                            eprintln!("box {:?}", abs.boxes[p]);
                        }
                    }
                }
                out.push(format!(
                    "leaf {} at {x:?}: parts say {local}, execution {direct}",
                    design.model.leaves[k].name
                ));
            }
        }
    }
    out
}

/// Per comparison of the spec's predicates: its two operands.
fn comparison_margins(design: &Design) -> Program {
    let pool = &design.model.pool;
    let roots = design.model.leaf_predicates();
    let operands: Vec<ExprId> = pool
        .topological(&roots)
        .into_iter()
        .filter_map(|e| match *pool.node(e) {
            Node::Binary(op, a, b) if op.is_comparison() => Some([a, b]),
            _ => None,
        })
        .flatten()
        .collect();
    Program::compile(pool, &operands)
}

/// Direct execution evaluates predicates in f64; the sets are over the
/// reals. Where some comparison's operands are within rounding of each
/// other (or undefined), the two may differ without either being wrong,
/// so such states are not compared.
fn within_rounding(margins: &Program, vars: &[f64]) -> bool {
    let v = margins.eval(vars);
    v.chunks(2).any(|ab| {
        let (a, b) = (ab[0], ab[1]);
        !(a - b).is_finite() || (a - b).abs() <= 1e-9 * (1.0 + a.abs() + b.abs())
    })
}

/// A grid over the domain plus every literal of the spec's predicates and
/// states just beside it (where folding could go wrong).
fn samples(design: &Design, per_axis: usize) -> Vec<Vec<f64>> {
    let axes: Vec<Vec<f64>> = design
        .model
        .domain
        .iter()
        .map(|d| {
            let (lo, hi) = d.unwrap_or((-10.0, 10.0));
            let mut v: Vec<f64> = (0..=per_axis)
                .map(|i| lo + (hi - lo) * i as f64 / per_axis as f64)
                .collect();
            for c in literals(design) {
                if c >= lo && c <= hi {
                    let d = 1e-7 * c.abs().max(1.0);
                    v.extend([c, c - d, c + d]);
                }
            }
            v
        })
        .collect();
    let mut out = vec![vec![]];
    for axis in &axes {
        out = out
            .into_iter()
            .flat_map(|p: Vec<f64>| {
                axis.iter().map(move |&v| {
                    let mut q = p.clone();
                    q.push(v);
                    q
                })
            })
            .collect();
        if out.len() > 20_000 {
            out.truncate(20_000);
        }
    }
    out
}

fn literals(design: &Design) -> Vec<f64> {
    let pool = &design.model.pool;
    let roots = design.model.leaf_predicates();
    pool.topological(&roots)
        .into_iter()
        .filter_map(|e| match pool.node(e) {
            Node::Num(n) if n.0.is_finite() && n.0.abs() < 1e6 => Some(n.0),
            _ => None,
        })
        .collect()
}

fn load(path: &str) -> Design {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    Design::new(ctbt::spec::load(&p).unwrap_or_else(|e| panic!("{path}: {e}")))
}

#[test]
fn shipped_specs_parts_match_direct_execution() {
    for spec in [
        "specs/kitchen.json",
        "specs/thermostat.json",
        "specs/pendulum-published.json",
        "specs/pendulum-repaired.json",
        "tests/fixtures/soundness/thermostat-strict.json",
        "tests/fixtures/soundness/sliding-2d.json",
        "tests/fixtures/soundness/door.json",
        "tests/fixtures/locality/fold-outside-box.json",
    ] {
        let d = load(spec);
        let per_axis = match d.model.states.len() {
            1 => 400,
            2 => 60,
            3 => 16,
            _ => 6,
        };
        let s = samples(&d, per_axis);
        let bad = disagreements(&d, &s);
        assert!(
            bad.is_empty(),
            "{spec}: {} disagreements, e.g. {:?}",
            bad.len(),
            &bad[..bad.len().min(3)]
        );
    }
}

#[test]
fn random_trees_parts_match_direct_execution() {
    for seed in 0..4 {
        let d = common::random::design_with_leaves(seed, 8);
        let s = samples(&d, 40);
        let bad = disagreements(&d, &s);
        assert!(
            bad.is_empty(),
            "seed {seed}: {} disagreements, e.g. {:?}",
            bad.len(),
            &bad[..bad.len().min(3)]
        );
    }
}

/// The i-th leaf of a K-sequence: every earlier threshold is subsumed or
/// folded away, so each part's formula stays small however long the chain.
#[test]
fn chain_parts_stay_small() {
    let k = 60;
    let names: Vec<String> = (0..k).map(|i| format!("\"w{i}\"")).collect();
    let leaves: Vec<String> = (0..k)
        .map(|i| {
            format!(
                r#""w{i}": {{"control": {{"u": "1"}}, "success": "x >= {}"}}"#,
                i + 1
            )
        })
        .collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "chain", "state": ["x"], "input": ["u"], "dynamics": {{"x": "u"}}, "domain": {{"x": [0, {}]}},
            "tree": {{"sequence": [{}]}}, "leaves": {{{}}}}}"#,
        k + 1,
        names.join(", "),
        leaves.join(", ")
    );
    let d = Design::new(ctbt::spec::parse_str(&text, "chain.json").expect("valid spec"));
    let abs = Abstraction::build(&d, settings());
    for p in &abs.parts {
        let size = d.model.pool.topological(&[p.formula]).len();
        assert!(size <= 16, "part of leaf {} has {size} terms", p.leaf);
        assert!(
            p.surfaces.len() <= 3,
            "part of leaf {} keeps {} surfaces",
            p.leaf,
            p.surfaces.len()
        );
    }
    let s = samples(&d, 600);
    assert!(disagreements(&d, &s).is_empty());
}
