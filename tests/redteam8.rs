//! Red-team of three recent changes:
//!
//! 1. `SurfaceTable::at_sign_with` skips the subterms that hold no
//!    comparison on the surface (per-term surface sets in `SignMemo`).
//!    Checked semantically, independently of the implementation: at sample
//!    points where g_k has sign s, `at_sign(e, k, s)` evaluates (by a plain
//!    evaluator written here, cross-checked with `Program`) to what `e`
//!    evaluates to; one shared memo answers as a fresh one; a formula with
//!    no comparison on k comes back as the very same id.
//! 2. `Node::And/Or` hold `Arc<[ExprId]>` and the pool counts
//!    `junction_terms()`: hash-consing still dedups, clones keep the count,
//!    the count grows by the width of new junctions only (also from two
//!    threads at once).
//! 3. The `engine` of each check names what decided it: invariants over
//!    `ctbt check --format json` on the shipped specs and fixtures, and on
//!    designs whose every query is 1-D or on-a-line affine.

mod common;

use common::random::Gen;
use common::reference::{reference_all, same};
use common::space::Names;
use ctbt::expr::{parse, ExprId, ExprPool, Node, Op3, Program, Type, VarId, VarKind};
use ctbt::internals::dynamics::{Sign, SignMemo, SurfaceTable};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

// ===========================================================================
// Part 1: sign substitution, differentially.

/// States x, y and a parameter T = 3 in one pool.
struct Lab {
    pool: ExprPool,
    names: HashMap<String, VarId>,
    states: [VarId; 2],
}

impl Lab {
    fn new() -> Lab {
        let mut pool = ExprPool::new();
        let x = pool.add_var("x", VarKind::State);
        let y = pool.add_var("y", VarKind::State);
        let t = pool.add_var("T", VarKind::Param(3.0));
        let names = [("x", x), ("y", y), ("T", t)]
            .into_iter()
            .map(|(n, v)| (n.to_string(), v))
            .collect();
        Lab {
            pool,
            names,
            states: [x, y],
        }
    }

    fn f(&self, src: &str) -> ExprId {
        parse(src, &self.pool, &Names(&self.names), Type::Boolean)
            .unwrap_or_else(|e| panic!("`{src}`: {e}"))
    }
}

/// The variables of `pool` at state `p` (parameters at their values).
fn vars_at(pool: &ExprPool, states: &[VarId], p: &[f64]) -> Vec<f64> {
    let mut vars: Vec<f64> = pool
        .vars()
        .iter()
        .map(|v| match v.kind {
            VarKind::Param(c) => c,
            _ => f64::NAN,
        })
        .collect();
    for (v, x) in states.iter().zip(p) {
        vars[v.index()] = *x;
    }
    vars
}

/// One surface written many ways, and which other families' comparisons
/// its forms hold inside (a numeric `if`).
struct Family {
    forms: &'static [&'static str],
    inside: &'static [usize],
}

/// Dyadic coefficients only, so that every polynomial form evaluates
/// exactly in f64 at dyadic points and its sign is the real sign.
const FAMILIES: &[Family] = &[
    // 0: x = 3 (T = 3)
    Family {
        forms: &[
            "x < 3",
            "3 > x",
            "2*x <= 6",
            "not (x >= 3)",
            "x - T < 0",
            "x >= T",
            "-x >= -3",
            "0.5*x + 0.5*x > 3",
            "(x - 3)/4 >= 0",
            "x == 3",
            "x != T",
            "T <= x",
        ],
        inside: &[],
    },
    // 1: x + 2y = 4
    Family {
        forms: &[
            "x + 2*y < 4",
            "4 - 2*y > x",
            "0.5*x + y >= 2",
            "not (2*y + x > 4)",
            "x + y + y == 4",
            "-(x + 2*y) <= -4",
        ],
        inside: &[],
    },
    // 2: y = 1.5
    Family {
        forms: &[
            "y > 1.5",
            "2*y <= 3",
            "1.5 >= y",
            "not (y < 1.5)",
            "y - 1.5 != 0",
        ],
        inside: &[],
    },
    // 3: x = y
    Family {
        forms: &[
            "x < y",
            "y > x",
            "x - y >= 0",
            "not (y - x > 0)",
            "2*x == 2*y",
        ],
        inside: &[],
    },
    // 4: xy = 2
    Family {
        forms: &["x*y < 2", "2 > y*x", "x*y*0.5 <= 1", "not (x*y >= 2)"],
        inside: &[],
    },
    // 5: x² + y² = 25, also through a square root
    Family {
        forms: &[
            "x*x + y*y < 25",
            "sqrt(x*x + y*y) <= 5",
            "x^2 + y^2 >= 25",
            "25 > y*y + x*x",
        ],
        inside: &[],
    },
    // 6: sin(x) = 0.5 (opaque, never exactly zero at a dyadic point)
    Family {
        forms: &[
            "sin(x) < 0.5",
            "0.5 <= sin(x)",
            "2*sin(x) > 1",
            "not (sin(x) >= 0.5)",
        ],
        inside: &[],
    },
    // 7: a numeric `if` holding a comparison of family 0
    Family {
        forms: &["if(x < 3, y, 2*y) > 2", "2 < if(x < 3, y, 2*y)"],
        inside: &[0],
    },
    // 8: |x − y| = 1
    Family {
        forms: &[
            "abs(x - y) < 1",
            "not (abs(x - y) >= 1)",
            "2*abs(x - y) <= 2",
        ],
        inside: &[],
    },
    // 9: max(x, y) = 4
    Family {
        forms: &["max(x, y) < 4", "4 <= max(x, y)", "not (max(x, y) > 4)"],
        inside: &[],
    },
    // 10: (x − 1)(x − 2)(x − 3) = 0, expanded or not
    Family {
        forms: &[
            "x^3 - 6*x*x + 11*x - 6 > 0",
            "(x - 1)*(x - 2)*(x - 3) <= 0",
            "0 < (x - 1)*(x - 2)*(x - 3)",
        ],
        inside: &[],
    },
    // 11: numeric ifs holding comparisons of families 4 and 2
    Family {
        forms: &[
            "if(x*y < 2, x, y) + if(y > 1.5, 1, 0) >= 3",
            "3 > if(x*y < 2, x, y) + if(y > 1.5, 1, 0)",
        ],
        inside: &[4, 2],
    },
    // 12: a comparison inside a numeric if that no boolean structure
    // reaches (not in the table), next to a surface of its own
    Family {
        forms: &["if(y > 5.5, x, y) < 1", "1 > if(y > 5.5, x, y)"],
        inside: &[],
    },
    // 13: family 7's surface as `a - b <= 0`: a surface of its own, since
    // g's polynomial form gives up on a boolean inside an opaque term (the
    // documented "cannot tell that two surfaces coincide", sound)
    Family {
        forms: &["if(x < 3, y, 2*y) - 2 <= 0", "0 >= if(x < 3, y, 2*y) - 2"],
        inside: &[0],
    },
    // 14: a junction inside a numeric if
    Family {
        forms: &[
            "if(x < 3 and y > 1.5, x, y) < 2",
            "2 > if(x < 3 and y > 1.5, x, y)",
        ],
        inside: &[0, 2],
    },
    // 15: substituting x < 3 inside gives back x < 3 itself (family 0)
    Family {
        forms: &["if(x < 3, x, 0) < 3", "3 > if(x < 3, x, 0)"],
        inside: &[0],
    },
    // 16 and 17: a comparison inside a comparison inside a numeric if
    Family {
        forms: &["if(x < 3, y, x) > 2", "2 < if(x < 3, y, x)"],
        inside: &[0],
    },
    Family {
        forms: &[
            "if(if(x < 3, y, x) > 2, x, y) >= 1",
            "1 <= if(if(x < 3, y, x) > 2, x, y)",
        ],
        inside: &[0, 16],
    },
];

/// Points exactly on the families' zero sets (and on several at once),
/// and dyadic points of [0, 6]².
fn sample_points(g: &mut Gen, random: usize) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = vec![
        // x = 3
        [3.0, 0.0],
        [3.0, 1.25],
        [3.0, 5.0],
        // x + 2y = 4 (and x = 3 at y = 0.5)
        [4.0, 0.0],
        [3.0, 0.5],
        [2.0, 1.0],
        [1.0, 1.5],
        [0.0, 2.0],
        // y = 1.5 (and x = 3)
        [3.0, 1.5],
        [5.25, 1.5],
        // x = y
        [0.5, 0.5],
        [3.0, 3.0],
        [4.25, 4.25],
        // xy = 2
        [0.5, 4.0],
        [1.0, 2.0],
        [4.0, 0.5],
        // x² + y² = 25
        [3.0, 4.0],
        [4.0, 3.0],
        [5.0, 0.0],
        [0.0, 5.0],
        // if(x < 3, y, 2y) = 2
        [2.5, 2.0],
        [4.0, 1.0],
        [5.5, 1.0],
        // |x − y| = 1
        [3.5, 4.5],
        [1.0, 0.0],
        // max(x, y) = 4
        [4.0, 4.0],
        [2.0, 4.0],
        [4.0, 1.75],
        // the cubic's roots
        [1.0, 3.0],
        [2.0, 5.5],
        // if(xy < 2, x, y) + [y > 1.5] = 3
        [3.0, 2.0],
        [5.0, 2.0],
        // if(y > 5.5, x, y) = 1
        [1.0, 5.75],
        [2.0, 1.0],
        // the nested ifs
        [2.0, 3.0],
        [4.0, 2.0],
        [1.0, 1.0],
    ];
    for _ in 0..random {
        pts.push([g.below(97) as f64 / 16.0, g.below(97) as f64 / 16.0]);
    }
    pts
}

/// Counts of the differential comparisons.
#[derive(Default, Debug)]
struct Tally {
    /// Points compared, per sign.
    points: [usize; 3],
    /// Substitutions that changed the formula.
    changed: usize,
    substitutions: usize,
}

fn sign_index(s: Sign) -> usize {
    match s {
        Sign::Neg => 0,
        Sign::Zero => 1,
        Sign::Pos => 2,
    }
}

/// The sign of g at a point, if it is clear: exactly zero, or at least a
/// hair away from it (dyadic polynomial forms are exact; `sin` is not).
fn sign_of(g: f64) -> Option<Sign> {
    if g == 0.0 {
        Some(Sign::Zero)
    } else if g < -1e-9 {
        Some(Sign::Neg)
    } else if g > 1e-9 {
        Some(Sign::Pos)
    } else {
        None
    }
}

fn short(pool: &ExprPool, e: ExprId) -> String {
    let s = pool.display(e);
    if s.len() > 300 {
        format!("{}… ({} chars)", &s[..300], s.len())
    } else {
        s
    }
}

/// The substitution the slow way, written here: every term rebuilt
/// bottom-up through the pool's constructors, each comparison the table
/// puts on surface k (`surfaces_of` of a comparison is its own surface)
/// replaced by its truth at s. No skipping, so a substitution that skips
/// too much (leaves a comparison on k in place) differs from it.
fn slow_at_sign(pool: &ExprPool, table: &SurfaceTable, e: ExprId, k: usize, s: Sign) -> ExprId {
    let mut map: HashMap<ExprId, ExprId> = HashMap::new();
    for t in pool.topological(&[e]) {
        let node = pool.node(t).clone();
        let on_k = matches!(node, Node::Binary(op, _, _) if op.is_comparison())
            && table.surfaces_of(pool, t) == [k];
        let r = if on_k {
            let truth = table.at_sign(pool, t, k, s);
            assert!(
                pool.as_bool(truth).is_some(),
                "a comparison on {k} is a literal"
            );
            truth
        } else {
            let m = |c: &ExprId| map[c];
            let kids = pool.children(t);
            if kids.iter().all(|c| map[c] == *c) {
                t
            } else {
                match &node {
                    Node::Num(_) | Node::Bool(_) | Node::Var(_) => t,
                    Node::Unary(op, a) => pool.unary(*op, m(a)),
                    Node::Binary(op, a, b) => pool.binary(*op, m(a), m(b)),
                    Node::Ternary(op, a, b, c) => pool.ternary(*op, m(a), m(b), m(c)),
                    Node::And(ts) => pool.and(ts.iter().map(m).collect::<Vec<_>>()),
                    Node::Or(ts) => pool.or(ts.iter().map(m).collect::<Vec<_>>()),
                }
            }
        };
        map.insert(t, r);
    }
    map[&e]
}

/// For every root, surface and sign: `at_sign` (fresh) equals
/// `at_sign_with` (the shared `memo`), and at every point where g_k has
/// that sign the substituted formula has the original's value.
#[allow(clippy::needless_range_loop)] // k indexes surfaces, signs and values alike
fn differential(
    pool: &ExprPool,
    states: &[VarId],
    table: &SurfaceTable,
    roots: &[ExprId],
    points: &[[f64; 2]],
    memo: &mut SignMemo,
    tally: &mut Tally,
) {
    let k_count = table.surfaces.len();
    let gs: Vec<ExprId> = table.surfaces.iter().map(|s| s.g).collect();
    let gprog = Program::compile(pool, &gs);
    let vars: Vec<Vec<f64>> = points.iter().map(|p| vars_at(pool, states, p)).collect();
    let gvals: Vec<Vec<f64>> = vars.iter().map(|v| gprog.eval(v)).collect();
    // The surfaces' g by the plain evaluator, at a few points.
    for (v, gv) in vars.iter().zip(&gvals).take(6) {
        let plain = reference_all(pool, &gs, v);
        for k in 0..k_count {
            assert!(same(plain[k], gv[k]), "g_{k} differs between evaluators");
        }
    }
    for &root in roots {
        let mut subs = vec![root];
        for k in 0..k_count {
            for s in Sign::ALL {
                let fresh = table.at_sign(pool, root, k, s);
                let shared = table.at_sign_with(pool, root, k, s, memo);
                assert_eq!(
                    fresh,
                    shared,
                    "shared memo differs on surface {k} {s:?} of `{}`",
                    short(pool, root)
                );
                assert_eq!(
                    fresh,
                    slow_at_sign(pool, table, root, k, s),
                    "surface {k} {s:?} of `{}`: `{}` differs from the slow substitution",
                    short(pool, root),
                    short(pool, fresh)
                );
                tally.substitutions += 1;
                tally.changed += usize::from(fresh != root);
                subs.push(fresh);
            }
        }
        let prog = Program::compile(pool, &subs);
        for (pi, (p, v)) in points.iter().zip(&vars).enumerate() {
            let got = prog.eval(v);
            if pi % 16 == 0 {
                let plain = reference_all(pool, &subs, v);
                for (i, (a, b)) in got.iter().zip(&plain).enumerate() {
                    assert!(
                        same(*a, *b),
                        "Program and the plain evaluator differ on `{}` at {p:?}",
                        short(pool, subs[i])
                    );
                }
            }
            for k in 0..k_count {
                let Some(sign) = sign_of(gvals[pi][k]) else {
                    continue;
                };
                let i = 1 + 3 * k + sign_index(sign);
                tally.points[sign_index(sign)] += 1;
                assert!(
                    same(got[0], got[i]),
                    "at {p:?} (g_{k} = {} so sign {sign:?}, surface of `{}`): `{}` is {} but at_sign gave `{}` = {}",
                    gvals[pi][k],
                    pool.display(table.surfaces[k].term),
                    short(pool, root),
                    got[0],
                    short(pool, subs[i]),
                    got[i]
                );
            }
        }
    }
}

/// A random boolean formula over the atoms of `allowed` families: and/or
/// of 2–5 terms, not, boolean `if`, and reuse of earlier subformulas from
/// `bank` (shared subterms).
fn formula(
    g: &mut Gen,
    lab: &Lab,
    allowed: &[usize],
    depth: u32,
    bank: &mut Vec<ExprId>,
) -> ExprId {
    let pool = &lab.pool;
    let atom = |g: &mut Gen| {
        let fam = &FAMILIES[allowed[g.below(allowed.len() as u64) as usize]];
        lab.f(fam.forms[g.below(fam.forms.len() as u64) as usize])
    };
    let e = if depth == 0 || g.below(6) == 0 {
        atom(g)
    } else {
        match g.below(8) {
            0..=1 => {
                let n = 2 + g.below(4);
                let ts: Vec<ExprId> = (0..n)
                    .map(|_| formula(g, lab, allowed, depth - 1, bank))
                    .collect();
                pool.and(ts)
            }
            2..=3 => {
                let n = 2 + g.below(4);
                let ts: Vec<ExprId> = (0..n)
                    .map(|_| formula(g, lab, allowed, depth - 1, bank))
                    .collect();
                pool.or(ts)
            }
            4 => pool.not(formula(g, lab, allowed, depth - 1, bank)),
            5 => {
                let c = formula(g, lab, allowed, depth - 1, bank);
                let a = formula(g, lab, allowed, depth - 1, bank);
                let b = formula(g, lab, allowed, depth - 1, bank);
                pool.ternary(Op3::If, c, a, b)
            }
            _ if !bank.is_empty() => bank[g.below(bank.len() as u64) as usize],
            _ => atom(g),
        }
    };
    bank.push(e);
    e
}

/// Every form of every family, as parsed terms.
fn all_forms(lab: &Lab) -> Vec<Vec<ExprId>> {
    FAMILIES
        .iter()
        .map(|f| f.forms.iter().map(|s| lab.f(s)).collect())
        .collect()
}

/// The table index of each family's surface (every form on one surface).
fn family_surfaces(lab: &Lab, table: &SurfaceTable, forms: &[Vec<ExprId>]) -> Vec<usize> {
    forms
        .iter()
        .enumerate()
        .map(|(f, terms)| {
            let own: Vec<usize> = terms
                .iter()
                .map(|&t| {
                    // A form's own surface: the first the table lists for it
                    // (comparisons inside numeric ifs are not reached).
                    let ks = table.surfaces_of(&lab.pool, t);
                    assert_eq!(ks.len(), 1, "`{}` lies on {ks:?}", lab.pool.display(t));
                    ks[0]
                })
                .collect();
            assert!(
                own.iter().all(|&k| k == own[0]),
                "family {f}: its forms lie on surfaces {own:?}"
            );
            own[0]
        })
        .collect()
}

#[test]
fn substitution_preserves_the_value_wherever_the_surface_has_that_sign() {
    let lab = Lab::new();
    let mut g = Gen(0x5eed_0008);
    let forms = all_forms(&lab);
    let mut roots: Vec<ExprId> = forms.iter().flatten().copied().collect();
    let every: Vec<usize> = (0..FAMILIES.len()).collect();
    let mut bank = Vec::new();
    for i in 0..90 {
        roots.push(formula(&mut g, &lab, &every, 1 + (i % 5) as u32, &mut bank));
    }
    let mut table = SurfaceTable::default();
    table.extend(&lab.pool, &roots);
    let fam = family_surfaces(&lab, &table, &forms);
    let mut distinct = fam.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), FAMILIES.len(), "families {fam:?}");
    let points = sample_points(&mut g, 60);
    let mut tally = Tally::default();
    let mut memo = SignMemo::default();
    differential(
        &lab.pool,
        &lab.states,
        &table,
        &roots,
        &points,
        &mut memo,
        &mut tally,
    );
    eprintln!(
        "{tally:?} over {} roots, {} surfaces",
        roots.len(),
        table.surfaces.len()
    );
    assert!(tally.points.iter().all(|&n| n > 2_000), "{tally:?}");
    assert!(tally.changed * 4 > tally.substitutions, "{tally:?}");
}

/// Chained substitutions (a result substituted again, on other surfaces),
/// as the abstraction does: still the original's value at every point
/// with both signs.
#[test]
fn chained_substitutions_preserve_the_value_on_both_sides() {
    let lab = Lab::new();
    let pool = &lab.pool;
    let mut g = Gen(0xc4a1);
    let forms = all_forms(&lab);
    let mut roots: Vec<ExprId> = forms.iter().flatten().copied().collect();
    let every: Vec<usize> = (0..FAMILIES.len()).collect();
    let mut bank = Vec::new();
    let firsts: Vec<ExprId> = (0..60)
        .map(|i| formula(&mut g, &lab, &every, 2 + i % 3, &mut bank))
        .collect();
    roots.extend(&firsts);
    let mut table = SurfaceTable::default();
    table.extend(pool, &roots);
    let k_count = table.surfaces.len();
    let points = sample_points(&mut g, 40);
    let gs: Vec<ExprId> = table.surfaces.iter().map(|s| s.g).collect();
    let gprog = Program::compile(pool, &gs);
    let mut memo = SignMemo::default();
    let mut compared = 0;
    for &root in &firsts {
        let (k1, k2) = (
            g.below(k_count as u64) as usize,
            g.below(k_count as u64) as usize,
        );
        let (s1, s2) = (
            Sign::ALL[g.below(3) as usize],
            Sign::ALL[g.below(3) as usize],
        );
        let once = table.at_sign_with(pool, root, k1, s1, &mut memo);
        let twice = table.at_sign_with(pool, once, k2, s2, &mut memo);
        assert_eq!(twice, table.at_sign(pool, once, k2, s2));
        let prog = Program::compile(pool, &[root, twice]);
        for p in &points {
            let v = vars_at(pool, &lab.states, p);
            let gv = gprog.eval(&v);
            if sign_of(gv[k1]) != Some(s1) || sign_of(gv[k2]) != Some(s2) {
                continue;
            }
            let got = prog.eval(&v);
            assert!(
                same(got[0], got[1]),
                "at {p:?}: `{}` = {} but [{k1}:{s1:?}][{k2}:{s2:?}] gave `{}` = {}",
                short(pool, root),
                got[0],
                short(pool, twice),
                got[1]
            );
            compared += 1;
        }
    }
    assert!(compared > 300, "{compared} comparisons");
}

/// Wide junctions (more than the 64 terms a junction splices), more than
/// 64 surfaces (a surface set of several words), and a deep alternating
/// chain of and/or.
#[test]
fn wide_deep_and_many_surface_formulas_substitute_exactly() {
    let lab = Lab::new();
    let pool = &lab.pool;
    let mut g = Gen(0x6464);
    // Surface i: x − (i/16)·y = i/8, written as < or >=.
    let many: Vec<ExprId> = (1..=80)
        .map(|i| {
            let (a, c) = (i as f64 / 16.0, i as f64 / 8.0);
            if i % 2 == 0 {
                lab.f(&format!("x - {a}*y < {c}"))
            } else {
                lab.f(&format!("{c} <= x - {a}*y"))
            }
        })
        .collect();
    let wide_or = pool.or(many.clone());
    let wide_and = pool.and(many.iter().rev().copied());
    assert!(
        matches!(pool.node(wide_or), Node::Or(ts) if ts.len() == 80),
        "one flat 80-term or"
    );
    // Blocks: wide junctions kept whole inside others, alternating kinds.
    let halves: Vec<ExprId> = many
        .chunks(20)
        .map(|c| pool.or(c.iter().copied()))
        .collect();
    let blocks = pool.and([
        wide_or,
        pool.not(wide_and),
        pool.or(halves.clone()),
        pool.and(halves),
    ]);
    // A deep chain: e ← (e ∨ a_i) ∧ b_i.
    let mut deep = many[0];
    for i in 0..300 {
        let a = many[(7 * i + 3) % many.len()];
        let b = pool.not(many[(11 * i + 5) % many.len()]);
        deep = pool.and([pool.or([deep, a]), pool.or([b, lab.f("x < 3")])]);
    }
    // Thresholds that bound subsumption folds (x < i/8, i ≤ 70).
    let bounds = pool.or((1..=70).map(|i| lab.f(&format!("x < {}", i as f64 / 8.0))));
    assert_eq!(pool.display(bounds), "x < 8.75", "one bound decides the or");
    let roots = vec![wide_or, wide_and, blocks, deep, bounds];
    let mut table = SurfaceTable::default();
    table.extend(pool, &roots);
    assert!(
        table.surfaces.len() > 80,
        "{} surfaces",
        table.surfaces.len()
    );
    // Points on each surface (y = 0: x = i/8; y = 2: x = i/4) and between.
    let mut points: Vec<[f64; 2]> = (1..=80)
        .flat_map(|i| [[i as f64 / 8.0, 0.0], [i as f64 / 4.0, 2.0]])
        .step_by(3)
        .collect();
    for _ in 0..30 {
        points.push([g.below(200) as f64 / 16.0, g.below(64) as f64 / 16.0]);
    }
    let mut tally = Tally::default();
    let mut memo = SignMemo::default();
    differential(
        pool,
        &lab.states,
        &table,
        &roots,
        &points,
        &mut memo,
        &mut tally,
    );
    eprintln!("{tally:?}");
    assert!(tally.points[1] > 50, "{tally:?}");
    assert!(tally.changed > 400, "{tally:?}");
}

/// One shared memo, asked in random interleaved order over many roots,
/// their substitutions, surfaces and signs, while the pool grows, answers
/// exactly as a fresh memo per call.
#[test]
fn one_shared_memo_in_random_order_answers_as_fresh_ones() {
    let lab = Lab::new();
    let pool = &lab.pool;
    let mut g = Gen(0x3e30);
    let forms = all_forms(&lab);
    let mut roots: Vec<ExprId> = forms.iter().flatten().copied().collect();
    let every: Vec<usize> = (0..FAMILIES.len()).collect();
    let mut bank = Vec::new();
    for i in 0..60 {
        roots.push(formula(&mut g, &lab, &every, 1 + i % 5, &mut bank));
    }
    let wide = pool.or(bank.iter().rev().take(70).copied());
    roots.push(wide);
    let mut table = SurfaceTable::default();
    table.extend(pool, &roots);
    let k_count = table.surfaces.len() as u64;
    let mut memos = [SignMemo::default(), SignMemo::default()];
    let mut candidates = roots.clone();
    let mut changed = 0;
    for step in 0..4_000 {
        // New terms in the pool between calls.
        if step % 97 == 0 {
            let e = formula(&mut g, &lab, &every, 3, &mut bank);
            candidates.push(e);
        }
        let e = candidates[g.below(candidates.len() as u64) as usize];
        let k = g.below(k_count) as usize;
        let s = Sign::ALL[g.below(3) as usize];
        let m = (step % 2) as usize;
        let shared = table.at_sign_with(pool, e, k, s, &mut memos[m]);
        let fresh = table.at_sign(pool, e, k, s);
        assert_eq!(
            shared,
            fresh,
            "step {step}: surface {k} {s:?} of `{}`",
            short(pool, e)
        );
        // Asked again: the memo's stored answer.
        assert_eq!(table.at_sign_with(pool, e, k, s, &mut memos[1 - m]), fresh);
        if shared != e {
            changed += 1;
            if g.below(3) == 0 {
                candidates.push(shared);
            }
        }
    }
    assert!(
        changed > 1_000,
        "{changed} of 4000 substitutions changed a term"
    );
}

/// A formula with no comparison on surface k comes back as the very same
/// id, for every sign, from a fresh and from a used memo, and interns
/// nothing.
#[test]
fn a_formula_without_a_comparison_on_k_is_returned_as_it_is() {
    let lab = Lab::new();
    let pool = &lab.pool;
    let mut g = Gen(0x1d);
    let forms = all_forms(&lab);
    let mut roots: Vec<ExprId> = forms.iter().flatten().copied().collect();
    let every: Vec<usize> = (0..FAMILIES.len()).collect();
    let mut bank = Vec::new();
    for _ in 0..20 {
        roots.push(formula(&mut g, &lab, &every, 3, &mut bank));
    }
    let mut table = SurfaceTable::default();
    table.extend(pool, &roots);
    let fam = family_surfaces(&lab, &table, &forms);
    let mut memo = SignMemo::default();
    // Use the memo on everything first.
    for &r in &roots {
        for k in 0..table.surfaces.len() {
            table.at_sign_with(pool, r, k, Sign::Pos, &mut memo);
        }
    }
    let mut same_ids = 0;
    for (f, &k) in fam.iter().enumerate() {
        // Families whose forms hold no comparison on family f's surface.
        let allowed: Vec<usize> = (0..FAMILIES.len())
            .filter(|&h| h != f && !FAMILIES[h].inside.contains(&f))
            .collect();
        for depth in [0, 2, 4] {
            let mut bank = Vec::new();
            let e = formula(&mut g, &lab, &allowed, depth, &mut bank);
            let before = pool.len();
            for s in Sign::ALL {
                assert_eq!(
                    table.at_sign(pool, e, k, s),
                    e,
                    "`{}` on {k}",
                    short(pool, e)
                );
                assert_eq!(table.at_sign_with(pool, e, k, s, &mut memo), e);
                same_ids += 2;
            }
            assert_eq!(
                pool.len(),
                before,
                "nothing interned for `{}`",
                short(pool, e)
            );
        }
        // And one that does hold one changes (for a strict form, at some sign).
        let with = pool.and([forms[f][0], bank[0]]);
        assert!(
            Sign::ALL
                .iter()
                .any(|&s| table.at_sign(pool, with, k, s) != with),
            "family {f}"
        );
    }
    assert!(same_ids >= FAMILIES.len() * 18);
}

/// Through a design, as the abstraction builds its table: random
/// conditions of a flat fallback (their printed forms), substituted over
/// the leaf predicates, compared at points of the domain.
#[test]
fn design_leaf_predicates_substitute_soundly() {
    let lab = Lab::new();
    let mut g = Gen(0xde5);
    let every: Vec<usize> = (0..FAMILIES.len()).collect();
    let mut conditions: Vec<String> = Vec::new();
    for i in 0..14 {
        let mut bank = Vec::new();
        let e = formula(&mut g, &lab, &every, 1 + i % 3, &mut bank);
        conditions.push(lab.pool.display(e));
    }
    // The forms of x = 3 in conditions of their own.
    for f in FAMILIES[0].forms {
        conditions.push(f.to_string());
    }
    let names: Vec<String> = (0..conditions.len()).map(|k| format!("\"c{k}\"")).collect();
    let leaves: Vec<String> = conditions
        .iter()
        .enumerate()
        .map(|(k, f)| format!(r#""c{k}": {{"condition": "{f}"}}"#))
        .collect();
    let text = format!(
        r#"{{"ctbt": 1, "name": "signs", "state": ["x", "y"], "input": ["u"], "params": {{"T": 3}},
            "dynamics": {{"x": "u", "y": "u"}}, "domain": {{"x": [0, 6], "y": [0, 6]}},
            "tree": {{"fallback": [{}]}}, "leaves": {{{}}}}}"#,
        names.join(", "),
        leaves.join(", ")
    );
    let d = ctbt::Design::new(
        ctbt::spec::parse_str(&text, "rt8.json").unwrap_or_else(|e| panic!("{e}\n{text}")),
    );
    let pool = &d.model.pool;
    let roots = d.model.leaf_predicates();
    let mut table = SurfaceTable::default();
    table.extend(pool, &roots);
    assert!(
        table.surfaces.len() >= 8,
        "{} surfaces",
        table.surfaces.len()
    );
    let points = sample_points(&mut g, 50);
    let mut tally = Tally::default();
    let mut memo = SignMemo::default();
    differential(
        pool,
        &d.model.states,
        &table,
        &roots,
        &points,
        &mut memo,
        &mut tally,
    );
    eprintln!("{tally:?}");
    assert!(tally.points.iter().all(|&n| n > 500), "{tally:?}");
}

/// The memo's surface sets are taken from the table when a term is first
/// seen; a table extended afterwards (a comparison reached only inside a
/// numeric `if` becomes a surface) must not be answered from them. Found
/// as an API hazard (no caller extends a table after substituting: the
/// abstraction builds its table once); the memo now starts over when the
/// table has grown.
#[test]
fn a_used_memo_sees_surfaces_added_to_the_table_later() {
    let lab = Lab::new();
    let pool = &lab.pool;
    let e = lab.f("if(x < 3, y, -y) > 1");
    let mut table = SurfaceTable::default();
    table.extend(pool, &[e]);
    assert_eq!(table.surfaces.len(), 1, "the inner x < 3 is not reached");
    let mut memo = SignMemo::default();
    table.at_sign_with(pool, e, 0, Sign::Neg, &mut memo);
    // Now x < 3 is a surface, of its own.
    table.extend(pool, &[lab.f("x < 3")]);
    assert_eq!(table.surfaces.len(), 2);
    let fresh = table.at_sign(pool, e, 1, Sign::Neg);
    // g_1 = 3 − x: negative where x > 3, so the if takes its else branch.
    assert_eq!(pool.display(fresh), "-y > 1");
    let used = table.at_sign_with(pool, e, 1, Sign::Neg, &mut memo);
    assert_eq!(
        pool.display(used),
        pool.display(fresh),
        "the used memo left `{}` as it was",
        pool.display(e)
    );
}

// ===========================================================================
// Part 2: junctions in the pool.

#[test]
fn junctions_dedup_and_count_their_terms_once() {
    let lab = Lab::new();
    let pool = &lab.pool;
    let a = lab.f("x < 1");
    let b = lab.f("y > 2");
    let c = lab.f("x + y == 4");
    let d = lab.f("x*y != 2");
    let n0 = pool.junction_terms();
    let abc = pool.and([a, b, c]);
    assert_eq!(pool.junction_terms(), n0 + 3);
    // The same junction again: the same id, nothing counted.
    assert_eq!(pool.and([a, b, c]), abc);
    assert_eq!(pool.and(vec![a, b, c, a, b]), abc, "duplicates dropped");
    assert_eq!(pool.and([a, pool.bool(true), b, c]), abc, "true absorbed");
    assert_eq!(pool.junction_terms(), n0 + 3);
    // Flattening builds the same node: and(and(a, b), c) = and(a, b, c);
    // only the new inner and(a, b) counts.
    let ab = pool.and([a, b]);
    assert_eq!(pool.junction_terms(), n0 + 5);
    assert_eq!(pool.and([ab, c]), abc);
    assert_eq!(pool.junction_terms(), n0 + 5);
    // Other order, other kind: new junctions, counted by width.
    let bac = pool.and([b, a, c]);
    assert_ne!(bac, abc);
    assert_eq!(pool.junction_terms(), n0 + 8);
    let or = pool.or([a, b, c, d]);
    assert_eq!(pool.junction_terms(), n0 + 12);
    assert_eq!(pool.or([or, a]), or);
    assert_eq!(pool.junction_terms(), n0 + 12);
    // No junction at all: one term, a literal, a subsumed bound.
    assert_eq!(pool.and([a]), a);
    assert_eq!(pool.or([a, pool.bool(true)]), pool.bool(true));
    assert_eq!(pool.and([a, lab.f("x < 2")]), a, "x < 1 decides");
    assert_eq!(pool.junction_terms(), n0 + 12);
    // A wide junction (over 64 terms) is kept whole inside another: the
    // outer one has 2 terms.
    let wide: Vec<ExprId> = (0..100)
        .map(|i| lab.f(&format!("x + {i}*y > {}", i + 1)))
        .collect();
    let w = pool.or(wide.clone());
    assert_eq!(pool.junction_terms(), n0 + 112);
    let outer = pool.or([w, d]);
    assert_eq!(pool.junction_terms(), n0 + 114);
    assert!(matches!(pool.node(outer), Node::Or(ts) if ts.len() == 2));
    assert_eq!(pool.or(wide), w);
    assert_eq!(pool.junction_terms(), n0 + 114);
    // Substituting through a junction that comes back equal counts nothing.
    let before = pool.junction_terms();
    assert_eq!(pool.substitute(outer, &|_| None), outer);
    assert_eq!(pool.junction_terms(), before);
    assert_eq!(ctbt::expr::MAX_JUNCTION_TERMS, 1 << 29);
}

#[test]
fn clones_keep_the_count_and_grow_apart() {
    let lab = Lab::new();
    let pool = &lab.pool;
    let terms: Vec<ExprId> = (0..10).map(|i| lab.f(&format!("x < {i}*y"))).collect();
    let j = pool.and(terms.clone());
    let n = pool.junction_terms();
    let copy = pool.clone();
    assert_eq!(copy.junction_terms(), n);
    assert_eq!(copy.and(terms.clone()), j, "the clone knows the junction");
    assert_eq!(copy.junction_terms(), n);
    // Growth in the clone is its own.
    let k = copy.or(terms[..5].iter().copied());
    assert_eq!(copy.junction_terms(), n + 5);
    assert_eq!(pool.junction_terms(), n);
    // The original builds it too (possibly another id), counted once there.
    pool.or(terms[..5].iter().copied());
    pool.or(terms[..5].iter().copied());
    assert_eq!(pool.junction_terms(), n + 5);
    assert!(matches!(copy.node(k), Node::Or(ts) if ts.len() == 5));
    // A clone of a clone.
    let copy2 = copy.clone();
    assert_eq!(copy2.junction_terms(), n + 5);
    assert_eq!(copy2.node(j), pool.node(j));
}

/// Two threads interning the same junctions at once: each junction has
/// one id and its terms are counted once.
#[test]
fn junctions_built_from_two_threads_count_once() {
    let lab = Lab::new();
    let pool = &lab.pool;
    let atoms: Vec<ExprId> = (0..40)
        .map(|i| lab.f(&format!("x - {i}*y > {}", i % 7)))
        .collect();
    let n0 = pool.junction_terms();
    let widths: Vec<usize> = (0..300).map(|i| 2 + i % 38).collect();
    let build = |rev: bool| {
        let mut ids = Vec::new();
        let order: Vec<usize> = if rev {
            (0..widths.len()).rev().collect()
        } else {
            (0..widths.len()).collect()
        };
        for i in order {
            let ts = (0..widths[i]).map(|t| atoms[(i + 3 * t) % atoms.len()]);
            ids.push((
                i,
                if i % 2 == 0 {
                    pool.and(ts)
                } else {
                    pool.or(ts)
                },
            ));
        }
        ids.sort();
        ids
    };
    let (a, b) = std::thread::scope(|s| {
        let h1 = s.spawn(|| build(false));
        let h2 = s.spawn(|| build(true));
        (h1.join().unwrap(), h2.join().unwrap())
    });
    assert_eq!(a, b, "one id per junction");
    let mut distinct: Vec<ExprId> = a.iter().map(|p| p.1).collect();
    distinct.sort();
    distinct.dedup();
    let expected: u64 = distinct
        .iter()
        .map(|&e| match pool.node(e) {
            Node::And(ts) | Node::Or(ts) => ts.len() as u64,
            _ => 0,
        })
        .sum();
    assert_eq!(pool.junction_terms() - n0, expected);
    assert!(expected > 3_000);
}

// ===========================================================================
// Part 3: engines in the report.

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The engine names of the report schema.
fn schema_engines() -> Vec<String> {
    let text = std::fs::read_to_string(root().join("specs/schema/report.schema.json")).unwrap();
    let schema: serde_json::Value = serde_json::from_str(&text).unwrap();
    let e = &schema["$defs"]["Engine"];
    let names: Vec<String> = e["enum"]
        .as_array()
        .or_else(|| e["oneOf"].as_array())
        .expect("an enum of engines")
        .iter()
        .map(|v| {
            v.as_str()
                .or_else(|| v["const"].as_str())
                .or_else(|| v["enum"][0].as_str())
                .expect("a name")
                .to_string()
        })
        .collect();
    assert!(names.len() >= 7, "{names:?}");
    names
}

/// `ctbt check --format json` with `args`: the report, or `None` when the
/// spec is refused (exit 2, nothing on standard output).
fn check_json(path: &Path, args: &[&str]) -> Option<serde_json::Value> {
    let out = common::ctbt()
        .arg("check")
        .arg("--format")
        .arg("json")
        .arg("--jobs")
        .arg("2")
        .args(args)
        .arg(path)
        .output()
        .unwrap();
    let code = out.status.code();
    if code == Some(2) {
        assert!(
            out.stdout.iter().all(|b| b.is_ascii_whitespace()) || out.stdout.starts_with(b"[]"),
            "{}: refused but wrote a report",
            path.display()
        );
        return None;
    }
    assert!(
        matches!(code, Some(0 | 1)),
        "{}: exit {code:?}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    Some(serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!("{}: not JSON: {e}", path.display());
    }))
}

fn shipped() -> Vec<PathBuf> {
    let mut out = Vec::new();
    for dir in ["specs", "tests/fixtures/verdicts"] {
        let mut files: Vec<PathBuf> = std::fs::read_dir(root().join(dir))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        files.sort();
        out.extend(files);
    }
    out
}

struct Row {
    file: String,
    check: String,
    subject: String,
    verdict: String,
    engine: String,
    detail: String,
    millis: u64,
}

fn rows(file: &str, report: &serde_json::Value) -> Vec<Row> {
    report["checks"]
        .as_array()
        .expect("checks")
        .iter()
        .map(|c| Row {
            file: file.to_string(),
            check: c["check"].as_str().unwrap().to_string(),
            subject: c["subject"].to_string(),
            verdict: c["verdict"].as_str().unwrap().to_string(),
            engine: c["engine"].as_str().unwrap().to_string(),
            detail: c["detail"].as_str().unwrap().to_string(),
            millis: c["millis"].as_u64().unwrap(),
        })
        .collect()
}

impl std::fmt::Display for Row {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{}: {} {} {} engine {} ({} ms): {}",
            self.file,
            self.check,
            self.subject,
            self.verdict,
            self.engine,
            self.millis,
            self.detail
        )
    }
}

/// Invariants every check's engine keeps, whatever the design. Returns
/// the violations (empty when all hold).
fn engine_violations(all: &[Row], engines: &[String]) -> Vec<String> {
    let mut bad = Vec::new();
    for r in all {
        let mut no = |why: &str| bad.push(format!("{why}: {r}"));
        if !engines.contains(&r.engine) {
            no("an engine outside the schema");
        }
        if r.check == "theorem4.exit_time" && r.verdict == "assumed" && r.engine != "spec" {
            no("an assumed exit time not named `spec`");
        }
        if r.detail.contains("no exit-time certificate or assumption") && r.engine != "spec" {
            no("an unstated exit time not named `spec`");
        }
        if r.engine == "spec" && r.check != "theorem4.exit_time" {
            no("`spec` outside exit times");
        }
        if r.engine == "graph" && r.check != "theorem4.acyclic" {
            no("`graph` outside acyclicity");
        }
        if r.detail.contains("timeout after") && r.engine != "z3" {
            no("a z3 timeout not named `z3`");
        }
        if r.engine == "syntax" && r.millis > 0 {
            no("`syntax` (no query) with solver time");
        }
    }
    bad
}

#[test]
fn engines_of_the_shipped_specs_and_fixtures_keep_their_invariants() {
    let engines = schema_engines();
    let mut all = Vec::new();
    let mut reports = 0;
    for path in shipped() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        if let Some(r) = check_json(&path, &[]) {
            reports += 1;
            all.extend(rows(&name, &r));
        }
    }
    assert!(reports >= 12, "{reports} reports");
    let bad = engine_violations(&all, &engines);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    // Each engine but simulation occurs somewhere.
    for e in ["z3", "intervals", "exact", "graph", "syntax", "spec"] {
        assert!(all.iter().any(|r| r.engine == e), "no check named `{e}`");
    }
}

/// `--timeout 0.001`: the checks left unknown by a z3 timeout name z3.
#[test]
fn a_timeout_of_z3_names_z3() {
    let engines = schema_engines();
    let mut all = Vec::new();
    for name in ["specs/pendulum-published.json", "specs/kitchen.json"] {
        let r = check_json(&root().join(name), &["--timeout", "0.001"]).expect("a report");
        all.extend(rows(name, &r));
    }
    let bad = engine_violations(&all, &engines);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    let timeouts: Vec<&Row> = all
        .iter()
        .filter(|r| r.verdict == "unknown" && r.detail.contains("timeout after"))
        .collect();
    assert!(timeouts.len() >= 3, "{} timeouts", timeouts.len());
    assert!(timeouts.iter().all(|r| r.engine == "z3"));
}

/// One-state designs with affine predicates and affine (or piecewise
/// constant) controls: every query is 1-D affine, decided by intervals or
/// the exact sweep, so no check may name z3.
fn one_state_affine(g: &mut Gen) -> String {
    let t = 2.0 + g.below(13) as f64 / 2.0; // 2 .. 8
    let (a, b) = (0.5 + g.below(4) as f64 / 2.0, 0.5 + g.below(4) as f64 / 2.0);
    let forms = [
        format!("x <= {t}"),
        format!("{t} >= x"),
        format!("2*x <= {}", 2.0 * t),
        format!("not (x > {t})"),
    ];
    let below = &forms[g.below(4) as usize];
    let heat = match g.below(3) {
        0 => format!("{a}"),
        1 => format!("if(x < {}, {a}, {b})", t / 2.0),
        _ => format!("{} - 0.5*x + {a}", t / 2.0),
    };
    let exit = if g.below(2) == 0 {
        r#""exit_time": {"assume": 20}"#.to_string()
    } else {
        format!(
            r#""exit_time": {{"progress": {{"V": "{t} - x", "rate": {}}}}}"#,
            a.min(b) / 4.0
        )
    };
    format!(
        r#"{{"ctbt": 1, "name": "one", "state": ["x"], "input": ["u"],
            "dynamics": {{"x": "u"}}, "domain": {{"x": [0, 10]}},
            "tree": {{"fallback": [{{"sequence": ["low", "heat"]}}, "cool"]}},
            "leaves": {{"low": {{"condition": "{below}"}},
                       "heat": {{"control": {{"u": "{heat}"}}, "success": "x >= {t}", {exit}}},
                       "cool": {{"control": {{"u": "-{b}"}}, "success": "{below}", "exit_time": {{"assume": 20}}}}}}}}"#
    )
}

#[test]
fn one_state_affine_designs_never_name_z3() {
    let engines = schema_engines();
    let mut g = Gen(0xaff1);
    let mut all = Vec::new();
    let mut theorem3_proved = 0;
    for i in 0..6 {
        let text = one_state_affine(&mut g);
        let (_dir, path) = common::temp_spec(&text);
        let r = check_json(&path, &[]).expect("a report");
        let rs = rows(&format!("design {i}"), &r);
        theorem3_proved += rs
            .iter()
            .filter(|r| r.check.starts_with("theorem3") && r.verdict == "proved")
            .count();
        for row in &rs {
            assert_ne!(row.engine, "z3", "{row}\n{text}");
        }
        all.extend(rs);
    }
    assert!(
        theorem3_proved >= 6,
        "{theorem3_proved} proved theorem3 checks"
    );
    let bad = engine_violations(&all, &engines);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// Planar designs with linear predicates and constant fields: every
/// Theorem 3 query lies on a switching line, decided without z3.
#[test]
fn theorem3_on_lines_of_a_planar_linear_design_is_not_z3() {
    let text = r#"{"ctbt": 1, "name": "lin2", "state": ["x", "y"], "input": ["u", "v"],
     "dynamics": {"x": "u", "y": "v"}, "domain": {"x": [0, 4], "y": [0, 4]},
     "tree": {"fallback": [{"sequence": ["low", "up"]}, "down"]},
     "leaves": {"low": {"condition": "x + y <= 3"},
                "up": {"control": {"u": "1", "v": "0.5"}, "success": "x + 2*y >= 5", "exit_time": {"assume": 5}},
                "down": {"control": {"u": "-1", "v": "-1"}, "success": "x - y <= 1", "exit_time": {"assume": 5}}}}"#;
    let (_dir, path) = common::temp_spec(text);
    let r = check_json(&path, &[]).expect("a report");
    let rs = rows("lin2", &r);
    let t3: Vec<&Row> = rs
        .iter()
        .filter(|r| r.check.starts_with("theorem3"))
        .collect();
    assert!(t3.len() >= 4, "{} theorem3 checks", t3.len());
    for row in t3 {
        assert_eq!(row.verdict, "proved", "{row}");
        assert_ne!(row.engine, "z3", "{row}");
    }
}

/// With the whole run's time limit already passed, no query reaches z3
/// (each is unknown at once), so no check may name z3.
#[test]
fn past_the_run_limit_nothing_names_z3() {
    let mut bad = Vec::new();
    for name in ["specs/thermostat.json", "specs/pendulum-published.json"] {
        let r = check_json(&root().join(name), &["--time-limit", "0.000001"]).expect("a report");
        for row in rows(name, &r) {
            if row.engine == "z3" {
                bad.push(row.to_string());
            }
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

/// The abstraction stops before building moves (too many switching
/// surfaces): the facts over the moves name the moves' engine, and the
/// acyclicity check, unknown for the same reason, should not name z3
/// while they do not.
#[test]
fn an_incomplete_abstraction_leaves_acyclicity_without_z3() {
    let path = root().join("tests/fixtures/verdicts/too-many-switches.json");
    let r = check_json(&path, &[]).expect("a report");
    let rs = rows("too-many-switches.json", &r);
    let moves: Vec<&Row> = rs
        .iter()
        .filter(|r| r.check == "theorem4.sinks" || r.check == "theorem4.invariance")
        .collect();
    assert!(!moves.is_empty());
    assert!(
        moves.iter().all(|r| r.engine != "z3"),
        "the moves reached no z3"
    );
    let acyclic = rs.iter().find(|r| r.check == "theorem4.acyclic").unwrap();
    assert!(
        acyclic.detail.contains("the abstraction is incomplete"),
        "{acyclic}"
    );
    assert_ne!(acyclic.engine, "z3", "{acyclic}");
}

/// `domain.defined` over partial operations whose conditions are 1-D
/// affine (`x + 1 < 0` on [1, 4]): decided without z3, yet named z3.
#[test]
fn domain_defined_names_what_decided_it() {
    use common::space::{limits, Space};
    use ctbt::internals::smt::check_sat_with_stats;
    // The query the check asks: sqrt's argument negative somewhere.
    let mut space = Space::new().state("x", Some((1.0, 4.0)));
    let f = space.f("x + 1 < 0");
    let (outcome, stats) = check_sat_with_stats(&space.problem(None), f, &limits(10));
    assert_eq!(outcome, ctbt::internals::smt::SatOutcome::Unsat);
    assert_eq!(stats.checks, 0, "no z3 check for the query itself");
    let text = r#"{"ctbt": 1, "name": "defined", "state": ["x"], "input": ["u"],
     "dynamics": {"x": "u"}, "domain": {"x": [1, 4]},
     "tree": {"fallback": [{"sequence": ["low", "up"]}, "down"]},
     "leaves": {"low": {"condition": "sqrt(x + 1) <= 1.5"},
                "up": {"control": {"u": "1"}, "success": "x >= 1.25", "exit_time": {"assume": 5}},
                "down": {"control": {"u": "-1"}, "success": "x <= 1.25", "exit_time": {"assume": 5}}}}"#;
    let (_dir, path) = common::temp_spec(text);
    let r = check_json(&path, &[]).expect("a report");
    let rs = rows("defined", &r);
    let defined: Vec<&Row> = rs
        .iter()
        .filter(|r| r.check == "domain.defined" && r.detail.contains("every partial operation"))
        .collect();
    assert!(!defined.is_empty(), "a domain.defined over the sqrt");
    for row in defined {
        assert_eq!(row.verdict, "proved", "{row}");
        assert_ne!(row.engine, "z3", "{row}");
    }
}

/// Only the terms above a replaced comparison are rebuilt: one surface of
/// an 80-term or inside blocks interns a handful of terms and one
/// junction's worth of junction terms per level, not a copy of the rest.
#[test]
fn a_substitution_interns_only_the_path_to_its_comparison() {
    let lab = Lab::new();
    let pool = &lab.pool;
    let many: Vec<ExprId> = (1..=80)
        .map(|i| lab.f(&format!("x - {}*y < {}", i as f64 / 16.0, i as f64 / 8.0)))
        .collect();
    let wide_or = pool.or(many.clone());
    let halves: Vec<ExprId> = many
        .chunks(20)
        .map(|c| pool.and(c.iter().copied()))
        .collect();
    let blocks = pool.and([wide_or, pool.or(halves)]);
    let mut table = SurfaceTable::default();
    table.extend(pool, &[blocks]);
    assert_eq!(table.surfaces.len(), 80);
    let mut memo = SignMemo::default();
    let mut changed = 0;
    for k in 0..80 {
        // Zero makes the strict comparison false: the or loses a term,
        // a quarter's and becomes false.
        let (terms, junctions) = (pool.len(), pool.junction_terms());
        let r = table.at_sign_with(pool, blocks, k, Sign::Zero, &mut memo);
        assert_ne!(r, blocks);
        changed += 1;
        let new_terms = pool.len() - terms;
        let new_junction_terms = pool.junction_terms() - junctions;
        assert!(new_terms <= 4, "surface {k}: {new_terms} new terms");
        assert!(
            new_junction_terms <= 79 + 3 + 2,
            "surface {k}: {new_junction_terms} new junction terms"
        );
    }
    assert_eq!(changed, 80);
}
