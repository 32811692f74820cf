//! `domain.defined`: every field, predicate and certificate of a leaf is
//! defined (finite over the reals) on the analysed space. The solver reads
//! a comparison with an undefined operand as false, so an undefined field
//! would otherwise silently drop states from every query (and a proof over
//! the rest says nothing about them).
//!
//! The partial operations and the condition each needs: sqrt(e): e ≥ 0;
//! log(e): e > 0; a / b: b ≠ 0; tan(e): cos(e) ≠ 0; x^p: x ≠ 0 for a
//! negative integer p, x ≥ 0 for a fractional p > 0, x > 0 for a
//! fractional p < 0 or a non-constant p. Conditions are *guarded*: inside
//! `if(c, a, b)` the branch a needs them only where c holds; in `a and b`
//! (`a or b`), b is evaluated only where a holds (fails).

use super::{format_state, Check, CheckKind, Engine, Verdict};
use crate::design::Design;
use crate::dynamics::solve::{Answer, Query, Solved, Solver, SolverSettings};
use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3, Type};
use crate::spec::ExitTime;
use rustc_hash::FxHashSet as HashSet;

/// Terms checked together as one `domain.defined` check: its subject, the
/// JSON path it names, and each term with what it is (`d/dt x`, `V`).
struct Group {
    subject: Vec<String>,
    path: String,
    terms: Vec<(ExprId, String)>,
}

/// One check per leaf of P (its field, its predicates, its certificate),
/// and one for the constraint and the other leaves' predicates.
pub(super) fn analyse(design: &Design, active: &[usize], settings: SolverSettings) -> Vec<Check> {
    let mut groups: Vec<Group> = Vec::new();
    for &k in active {
        let leaf = &design.model.leaves[k];
        let field = design.closed_loop(k);
        let mut terms: Vec<(ExprId, String)> = field
            .iter()
            .zip(design.model.state_names())
            .map(|(&f, x)| (f, format!("d/dt {x}")))
            .collect();
        terms.push((leaf.success, "success".into()));
        terms.push((leaf.failure, "failure".into()));
        if let Some(r) = leaf.running {
            terms.push((r, "running".into()));
        }
        if let Some(ExitTime::Progress(c) | ExitTime::Decay(c)) = &leaf.exit_time {
            terms.push((c.v, "V".into()));
        }
        groups.push(Group {
            subject: vec![leaf.name.clone()],
            path: leaf.path.clone(),
            terms,
        });
    }
    let mut rest: Vec<(ExprId, String)> = Vec::new();
    if let Some(c) = design.model.constraint {
        rest.push((c, "constraint".into()));
    }
    for (k, leaf) in design.model.leaves.iter().enumerate() {
        if !active.contains(&k) {
            rest.push((leaf.success, format!("{}.success", leaf.name)));
            rest.push((leaf.failure, format!("{}.failure", leaf.name)));
        }
    }
    if !rest.is_empty() {
        groups.push(Group {
            subject: vec![],
            path: "constraint".into(),
            terms: rest,
        });
    }
    let mut checks = Vec::new();
    for Group {
        subject,
        path,
        terms,
    } in groups
    {
        checks.push(check_group(design, subject, path, &terms, settings));
    }
    checks
}

fn check_group(
    design: &Design,
    subject: Vec<String>,
    path: String,
    terms: &[(ExprId, String)],
    settings: SolverSettings,
) -> Check {
    let mut conditions: Vec<(ExprId, String)> = Vec::new();
    for (t, what) in terms {
        let pool = &design.model.pool;
        let truth = pool.bool(true);
        let mut found = Vec::new();
        undefined_where(pool, *t, truth, &mut found);
        conditions.extend(
            found
                .into_iter()
                .map(|(c, op)| (c, format!("{op} in {what}"))),
        );
    }
    let check = |verdict, witness, detail: String| {
        Check::new(
            CheckKind::DomainDefined,
            subject.clone(),
            verdict,
            detail,
            path.clone(),
        )
        .witnessed(witness)
    };
    if conditions.is_empty() {
        return check(Verdict::Proved, None, "no partial operation (sqrt, log, division, tan, powers) occurs: every term is defined everywhere".into()).engine(Engine::Syntax);
    }
    let queries: Vec<Query> = conditions.iter().map(|(c, _)| Query::from(*c)).collect();
    let solved = Solver::new(&design.model, settings).ask_all(&queries);
    let answers: Vec<&Solved> = solved.iter().collect();
    let engine = super::engine_of(&answers);
    let check = |verdict, witness, detail| check(verdict, witness, detail).engine(engine);
    let mut open = None;
    for ((_, what), s) in conditions.iter().zip(&solved) {
        match &s.answer {
            Answer::No => {}
            Answer::Yes(w) => {
                return check(
                    Verdict::Refuted,
                    Some(w.clone()),
                    format!(
                        "at {}: {what} is undefined there (the analysed space must keep every field, predicate and certificate finite; restrict the domain or the constraint, or guard the term with if(...))",
                        format_state(design, &w.state)
                    ),
                )
            }
            Answer::Maybe(why) => {
                open.get_or_insert(format!("could not rule out that {what} is undefined somewhere: {why}"));
            }
        }
    }
    match open {
        Some(detail) => check(Verdict::Unknown, None, detail),
        None => check(
            Verdict::Proved,
            None,
            format!(
                "every partial operation ({}) is defined on the analysed space",
                conditions.len()
            ),
        ),
    }
}

/// What is left to do for one term: visit it under a guard, or continue
/// where the recursive definition would after a child returns.
enum Task {
    Visit(ExprId, ExprId),
    /// All children of `e` are done: its own condition, under `guard`.
    Own(ExprId, ExprId),
    /// The condition of `if(c, a, b)` is done: the branches next.
    Branches(ExprId, ExprId, ExprId, ExprId),
    /// Terms `..i` of a junction are done; `g` guards term `i`.
    Junction(ExprId, usize, ExprId),
}

/// Pushes (guard ∧ "the operation is undefined", the operation's name) for
/// every partial operation inside `e`, evaluated where `guard` holds.
/// An explicit stack (terms can be deep: a define chain, a long sum) and
/// each (term, guard) pair once (terms are DAGs: `d1 = d0 + d0`, … would
/// otherwise be visited 2^k times); terms are built in the order the plain
/// recursion builds them, so ids and queries are unchanged.
fn undefined_where(
    pool: &ExprPool,
    e: ExprId,
    guard: ExprId,
    out: &mut Vec<(ExprId, &'static str)>,
) {
    let zero = pool.num(0.0);
    let mut seen: HashSet<(ExprId, ExprId)> = HashSet::default();
    let mut stack = vec![Task::Visit(e, guard)];
    while let Some(task) = stack.pop() {
        match task {
            Task::Visit(e, guard) => {
                if seen.insert((e, guard)) {
                    visit(pool, e, guard, &mut stack);
                }
            }
            Task::Own(e, guard) => {
                if let Some((cond, what)) = own_condition(pool, e, zero) {
                    if pool.ty(cond) == Type::Boolean && pool.as_bool(cond) != Some(false) {
                        out.push((pool.and([guard, cond]), what));
                    }
                }
            }
            Task::Branches(c, a, b, guard) => {
                let yes = pool.and([guard, c]);
                let not_c = pool.not(c);
                let no = pool.and([guard, not_c]);
                stack.push(Task::Visit(b, no));
                stack.push(Task::Visit(a, yes));
            }
            Task::Junction(e, i, g) => {
                // (is it an and, term i − 1, term i): no copy of the terms.
                let (is_and, prev, next) = match pool.node(e) {
                    Node::And(ts) => (true, i.checked_sub(1).map(|k| ts[k]), ts.get(i).copied()),
                    Node::Or(ts) => (false, i.checked_sub(1).map(|k| ts[k]), ts.get(i).copied()),
                    _ => unreachable!("a junction task is made for junctions only"),
                };
                // Term i − 1 is done: the next is evaluated only where it
                // holds (and) or fails (or).
                let g = match prev {
                    Some(t) => {
                        let pass = if is_and { t } else { pool.not(t) };
                        pool.and([g, pass])
                    }
                    None => g,
                };
                if let Some(t) = next {
                    stack.push(Task::Junction(e, i + 1, g));
                    stack.push(Task::Visit(t, g));
                }
            }
        }
    }
}

/// The tasks of visiting `e` under `guard`, in the recursion's order.
fn visit(pool: &ExprPool, e: ExprId, guard: ExprId, stack: &mut Vec<Task>) {
    match pool.node(e) {
        Node::Num(_) | Node::Bool(_) | Node::Var(_) => {}
        &Node::Ternary(Op3::If, c, a, b) => {
            stack.push(Task::Branches(c, a, b, guard));
            stack.push(Task::Visit(c, guard));
        }
        Node::And(_) | Node::Or(_) => stack.push(Task::Junction(e, 0, guard)),
        _ => {
            stack.push(Task::Own(e, guard));
            let children = pool.children(e);
            stack.extend(children.into_iter().rev().map(|c| Task::Visit(c, guard)));
        }
    }
}

/// The condition under which the operation at the top of `e` is undefined.
fn own_condition(pool: &ExprPool, e: ExprId, zero: ExprId) -> Option<(ExprId, &'static str)> {
    match pool.node(e).clone() {
        Node::Unary(Op1::Sqrt, a) => {
            Some((pool.binary(Op2::Lt, a, zero), "sqrt of a negative number"))
        }
        Node::Unary(Op1::Log, a) => Some((
            pool.binary(Op2::Le, a, zero),
            "log of a non-positive number",
        )),
        Node::Unary(Op1::Tan, a) => {
            let c = pool.unary(Op1::Cos, a);
            Some((pool.binary(Op2::Eq, c, zero), "tan where cos = 0"))
        }
        Node::Binary(Op2::Div, _, b) => Some((pool.binary(Op2::Eq, b, zero), "division by zero")),
        Node::Binary(Op2::Pow, x, p) => power_condition(pool, x, p, zero),
        _ => None,
    }
}

fn power_condition(
    pool: &ExprPool,
    x: ExprId,
    p: ExprId,
    zero: ExprId,
) -> Option<(ExprId, &'static str)> {
    let value = match pool.node(p) {
        Node::Var(v) => match pool.var(*v).kind {
            crate::expr::VarKind::Param(k) => Some(k),
            _ => None,
        },
        _ => pool.as_num(p),
    };
    match value {
        Some(n) if n.fract() == 0.0 && n >= 0.0 => None,
        Some(n) if n.fract() == 0.0 => {
            Some((pool.binary(Op2::Eq, x, zero), "a negative power of zero"))
        }
        Some(n) if n > 0.0 => Some((
            pool.binary(Op2::Lt, x, zero),
            "a fractional power of a negative number",
        )),
        _ => Some((
            pool.binary(Op2::Le, x, zero),
            "a fractional or variable power of a non-positive number",
        )),
    }
}
