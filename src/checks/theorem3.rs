//! Theorem 3 (unique Filippov solutions), per switching surface between
//! neighbouring operating regions and per switching surface inside a
//! controller: `theorem3.manifold` (∇g ≠ 0 on the surface) and
//! `theorem3.surface` (no point where neither field points across, i.e.
//! no repulsive sliding). Warnings: Theorem 3 is sufficient, and a
//! repulsive point only makes solutions that start exactly there non-unique.

use super::{format_state, Check, CheckKind, Verdict};
use crate::design::Design;
use crate::dynamics::abstraction::Abstraction;
use crate::dynamics::lie::{gradient, lie};
use crate::dynamics::modes::{mode_closure, specialise};
use crate::dynamics::solve::{surface_query, Answer, Solved, Solver, SolverSettings, Witness};
use crate::expr::{ExprId, Op2};

/// One surface between two smooth fields: D1 is the side g·σ < 0.
struct Surface {
    subject: Vec<String>,
    /// The surface g = 0 (the same for every pair of a region surface;
    /// specialised per mode pair for nested controller switches).
    /// Restricts the surface to where the two fields meet.
    context: ExprId,
    /// +1 if D2 is the side g > 0.
    toward_d2: bool,
    /// (closure of the mode, smooth field) on each side, every combination.
    fields: Vec<(ExprId, [ExprId; 2], [Vec<ExprId>; 2])>,
    path: String,
}

pub(super) fn analyse(
    design: &Design,
    abs: &Abstraction,
    settings: SolverSettings,
) -> (Vec<Check>, usize) {
    let mut surfaces = region_surfaces(design, abs);
    surfaces.extend(controller_surfaces(design, abs));
    let mut checks = Vec::new();
    let mut queries = 0;
    for s in surfaces {
        let (manifold, q1) = manifold(design, &s, settings);
        let (surface, q2) = repulsion(design, &s, settings);
        checks.extend([manifold, surface]);
        queries += q1 + q2;
    }
    checks.extend(missing_surfaces(design, abs));
    (checks, queries)
}

/// The surfaces between leaves are the abstraction's adjacencies: when it
/// is incomplete some may be missing from the checks above, which must not
/// pass for all of them.
fn missing_surfaces(design: &Design, abs: &Abstraction) -> Option<Check> {
    let why = abs.incomplete.as_ref()?;
    let subject: Vec<String> = (0..design.model.leaves.len())
        .filter(|&k| abs.built_for[k])
        .map(|k| design.model.leaves[k].name.clone())
        .collect();
    let detail = format!(
        "the abstraction is incomplete ({why}): switching surfaces (between leaves, or inside a controller) may be missing from the Theorem 3 checks, so solutions are not shown unique on them"
    );
    Some(
        Check::new(
            CheckKind::Theorem3Surface,
            subject,
            Verdict::Unknown,
            detail,
            "tree".into(),
        )
        .engine(super::decided_by(abs.z3_checks, abs.swept)),
    )
}

fn region_surfaces(design: &Design, abs: &Abstraction) -> Vec<Surface> {
    let mut out = Vec::new();
    for a in &abs.adjacencies {
        let (i, j) = (a.from_leaf, a.to_leaf);
        let pool = &design.model.pool;
        // Across the wrap, j's side is the other end of the seam.
        let there = |e: &[ExprId]| -> Vec<ExprId> {
            match a.wrap {
                Some((v, at)) => {
                    let at = pool.num(at);
                    pool.substitute_all(e, &|w| (w == v).then_some(at))
                }
                None => e.to_vec(),
            }
        };
        let mut fields = Vec::new();
        for (_, mi, fi) in &abs.fields[i].modes {
            for (_, mj, fj) in &abs.fields[j].modes {
                let mj = there(&[*mj])[0];
                fields.push((a.crossed.g, [*mi, mj], [fi.clone(), there(fj)]));
            }
        }
        let (x, y) = (&design.model.leaves[i].name, &design.model.leaves[j].name);
        out.push(Surface {
            subject: vec![x.clone(), y.clone(), design.model.show(a.crossed.term)],
            context: a.context,
            toward_d2: a.toward_positive,
            fields,
            path: design.model.leaves[j].path.clone(),
        });
    }
    out
}

/// Surfaces inside a controller: neighbouring modes of one leaf's field,
/// inside that leaf's operating region.
fn controller_surfaces(design: &Design, abs: &Abstraction) -> Vec<Surface> {
    let mut out = Vec::new();
    for (leaf, lf) in abs.fields.iter().enumerate() {
        // A smooth controller has no surface inside it: skip it before
        // lowering its region (on a K-sequence that is O(K) per leaf).
        if lf.switches.is_empty()
            || (!design.tree.is_empty() && abs.parts_of(leaf).next().is_none())
        {
            continue;
        }
        let omega = design.regions.operating[design.tree.leaf_node(leaf)];
        let omega = design.regions.lower(&design.model.pool, omega);
        let region = crate::dynamics::closure::closure(&design.model.pool, omega);
        for (s, switch) in lf.switches.iter().enumerate() {
            let mut fields = Vec::new();
            for (mode, _, _) in lf.modes.iter().filter(|(m, _, _)| m[s] < 0) {
                let mut other = mode.clone();
                other[s] = 1;
                if !lf.modes.iter().any(|(m, _, _)| *m == other) {
                    continue;
                }
                let pool = &design.model.pool;
                let closures = [
                    mode_closure(pool, &lf.switches, mode),
                    mode_closure(pool, &lf.switches, &other),
                ];
                let smooth = [
                    specialise(pool, &lf.field, &lf.switches, mode),
                    specialise(pool, &lf.field, &lf.switches, &other),
                ];
                let g = specialise(pool, &[switch.g], &lf.switches, mode)[0];
                fields.push((g, closures, smooth));
            }
            if fields.is_empty() {
                continue;
            }
            let name = design.model.leaves[leaf].name.clone();

            out.push(Surface {
                subject: vec![name, format!("switch {} = 0", design.model.show(switch.g))],
                context: region,
                toward_d2: true,
                fields,
                path: format!("{}.control", design.model.leaves[leaf].path),
            });
        }
    }
    out
}

fn manifold(design: &Design, s: &Surface, settings: SolverSettings) -> (Check, usize) {
    let states = &design.model.states;
    let mut queries = Vec::new();
    for (g, _, _) in &s.fields {
        let pool = &design.model.pool;
        let grad = match gradient(pool, *g, states) {
            Ok(grad) => grad,
            Err(stop) => {
                return check(
                    CheckKind::Theorem3Manifold,
                    s,
                    Verdict::Unknown,
                    None,
                    format!("could not decide whether ∇g vanishes on the surface: {stop}"),
                    &[],
                )
            }
        };
        let zero = pool.num(0.0);
        let flat: Vec<ExprId> = grad
            .iter()
            .map(|&d| pool.binary(Op2::Eq, d, zero))
            .collect();
        let flat = pool.and(flat);
        queries.push(surface_query(pool, *g, &[s.context, flat]));
    }
    let solved = Solver::new(&design.model, settings).ask_all(&queries);
    let (verdict, witness, detail) = match first_decisive(&solved) {
        None => (
            Verdict::Proved,
            None,
            "∇g ≠ 0 on the surface: it is a C² manifold there".to_string(),
        ),
        Some(Answer::Yes(w)) => (
            Verdict::Refuted,
            Some(w.clone()),
            format!(
                "at {}: ∇g vanishes on the surface, which is not a manifold there",
                format_state(design, &w.state)
            ),
        ),
        Some(other) => (
            Verdict::Unknown,
            None,
            format!(
                "could not decide whether ∇g vanishes on the surface: {}",
                reason(&other)
            ),
        ),
    };
    check(
        CheckKind::Theorem3Manifold,
        s,
        verdict,
        witness,
        detail,
        &solved,
    )
}

/// Repulsive points: X_1 does not point into D2 and X_2 does not point into D1.
fn repulsion(design: &Design, s: &Surface, settings: SolverSettings) -> (Check, usize) {
    let states = &design.model.states;
    let mut queries = Vec::new();
    for (g, closures, fields) in &s.fields {
        let pool = &design.model.pool;
        let (l1, l2) = match (
            lie(pool, *g, &fields[0], states),
            lie(pool, *g, &fields[1], states),
        ) {
            (Ok(l1), Ok(l2)) => (l1, l2),
            (Err(stop), _) | (_, Err(stop)) => {
                return check(
                    CheckKind::Theorem3Surface,
                    s,
                    Verdict::Unknown,
                    None,
                    format!("could not rule out repulsive points: {stop}"),
                    &[],
                )
            }
        };
        let zero = pool.num(0.0);
        // σ·L_1 ≤ 0 and σ·L_2 ≥ 0, with σ = +1 when D2 is the side g > 0.
        let (not_into_d2, not_into_d1) = if s.toward_d2 {
            (Op2::Le, Op2::Ge)
        } else {
            (Op2::Ge, Op2::Le)
        };
        let a = pool.binary(not_into_d2, l1, zero);
        let b = pool.binary(not_into_d1, l2, zero);
        queries.push(surface_query(
            pool,
            *g,
            &[s.context, closures[0], closures[1], a, b],
        ));
    }
    let solved = Solver::new(&design.model, settings).ask_all(&queries);
    let (verdict, witness, detail) = match first_decisive(&solved) {
        None => (Verdict::Proved, None, "at every surface point one field points across (crossing or attractive sliding): unique Filippov solutions".to_string()),
        Some(Answer::Yes(w)) => (Verdict::Refuted, Some(w.clone()), format!("at {}: neither field points across the surface (repulsive or tangent), so solutions starting there need not be unique", format_state(design, &w.state))),
        Some(other) => (Verdict::Unknown, None, format!("could not rule out repulsive points: {}", reason(&other))),
    };
    check(
        CheckKind::Theorem3Surface,
        s,
        verdict,
        witness,
        detail,
        &solved,
    )
}

/// A witness if any query has one, else the first undecided answer; `None`
/// when every query is unsat.
fn first_decisive(solved: &[Solved]) -> Option<Answer> {
    let answers = || solved.iter().map(|x| &x.answer);
    answers()
        .find(|a| matches!(a, Answer::Yes(_)))
        .or_else(|| answers().find(|a| matches!(a, Answer::Maybe(_))))
        .cloned()
}

fn reason(a: &Answer) -> String {
    match a {
        Answer::Maybe(why) => why.to_string(),
        _ => String::new(),
    }
}

fn check(
    kind: CheckKind,
    s: &Surface,
    verdict: Verdict,
    witness: Option<Witness>,
    detail: String,
    solved: &[Solved],
) -> (Check, usize) {
    let millis = solved.iter().map(|x| x.millis).sum();
    let calls = solved.iter().map(|x| x.calls).sum();
    let answers: Vec<&Solved> = solved.iter().collect();
    (
        Check::new(kind, s.subject.clone(), verdict, detail, s.path.clone())
            .witnessed(witness)
            .millis(millis)
            .engine(super::engine_of(&answers)),
        calls,
    )
}
