//! The expression DAG → z3, bottom-up with a memo (one z3 term per DAG
//! node, so shared subterms are translated once; no recursion, so deep
//! terms cannot overflow the stack).
//!
//! A numeric term becomes a value and a *definedness* condition (`None` =
//! always defined). Partial operations (sqrt, log, division, tan, some
//! powers) are undefined outside their real domain; a comparison with an
//! undefined operand is false, as IEEE comparisons with NaN are (`!=` is
//! the negation of `==`, so it is true there). Encoding definedness instead
//! of asserting "the argument is in the domain" keeps guarded uses sound:
//! `x < 0 or sqrt(x) > 5` keeps its models with x < 0.

use std::collections::{HashMap, HashSet};

use z3::ast::{Bool, Real};

use super::interval::{constant, enclose, Iv};
use super::term::{and_defs, compare, ite_def, max, min, num_term, NumT, Term};
use super::{funcs, lift, num, Problem};
use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3, VarId, VarKind};

/// How a state variable is represented in z3 (and read back).
pub(crate) enum StateEnc {
    Real(Real),
    /// An angle that occurs only as sin/cos/tan argument: only the point
    /// (c, s) = (cos θ, sin θ) on the unit circle exists in z3.
    Angle {
        s: Real,
        c: Real,
    },
}

/// Everything asserted for one query.
pub(crate) struct Lifted {
    /// formula ∧ constraint ∧ box ∧ the lifting facts.
    pub assertions: Vec<Bool>,
    /// Sound but costlier enclosures, by level: level k is asserted only
    /// after k + 1 spurious witnesses. Empty levels are dropped.
    pub refinements: Vec<Vec<Bool>>,
    pub states: Vec<StateEnc>,
}

/// Refinement levels the lifting rules fill (see `lift::trig_pair`).
const REFINEMENT_LEVELS: usize = 2;

pub(crate) fn lift(problem: &Problem, formula: ExprId) -> Result<Lifted, String> {
    let mut roots = vec![formula];
    roots.extend(problem.constraint);
    let order = problem.pool.topological(&roots);
    let mut tr = Translator::new(problem, &order)?;
    for &e in &order {
        let iv = tr.enclosure(e);
        tr.ivs.insert(e, iv);
        if let Some(t) = tr.node(e)? {
            tr.memo.insert(e, t);
        }
    }
    for r in roots {
        let b = tr.boolean(r)?.clone();
        tr.facts.push(b);
    }
    Ok(Lifted {
        assertions: tr.facts,
        refinements: tr
            .refinements
            .into_iter()
            .filter(|l| !l.is_empty())
            .collect(),
        states: tr.states,
    })
}

pub(crate) struct Translator<'p> {
    pub pool: &'p ExprPool,
    problem: &'p Problem<'p>,
    /// Position of each state variable in `problem.states`.
    index: HashMap<VarId, usize>,
    angles: HashSet<VarId>,
    memo: HashMap<ExprId, Term>,
    ivs: HashMap<ExprId, Iv>,
    /// (sin, cos) per distinct trig argument term.
    trig: HashMap<ExprId, (Real, Real)>,
    states: Vec<StateEnc>,
    pub facts: Vec<Bool>,
    pub refinements: Vec<Vec<Bool>>,
}

impl<'p> Translator<'p> {
    fn new(problem: &'p Problem<'p>, order: &[ExprId]) -> Result<Self, String> {
        let pool = problem.pool;
        let index = problem
            .states
            .iter()
            .enumerate()
            .map(|(i, v)| (*v, i))
            .collect();
        let angles = lift::trig_only_states(pool, order, &problem.states);
        let mut tr = Translator {
            pool,
            problem,
            index,
            angles,
            memo: HashMap::new(),
            ivs: HashMap::new(),
            trig: HashMap::new(),
            states: Vec::new(),
            facts: Vec::new(),
            refinements: vec![Vec::new(); REFINEMENT_LEVELS],
        };
        tr.declare_states(order)?;
        Ok(tr)
    }

    /// One z3 variable per kept state (with its box), one circle point per
    /// dropped angle (with its arc).
    fn declare_states(&mut self, order: &[ExprId]) -> Result<(), String> {
        let var_terms: HashMap<VarId, ExprId> = order
            .iter()
            .filter_map(|&e| match self.pool.node(e) {
                Node::Var(v) => Some((*v, e)),
                _ => None,
            })
            .collect();
        for (i, &v) in self.problem.states.iter().enumerate() {
            let name = &symbol(&self.pool.var(v).name);
            let dom = self.problem.domain[i];
            let iv = dom.map_or(Iv::FULL, |(lo, hi)| {
                super::interval::literal(lo).hull(super::interval::literal(hi))
            });
            let enc = match var_terms.get(&v) {
                Some(&e) if self.angles.contains(&v) => {
                    let (s, c) = lift::circle_point(&mut self.facts, name, iv);
                    self.trig.insert(e, (s.clone(), c.clone()));
                    StateEnc::Angle { s, c }
                }
                _ => {
                    let x = Real::fresh_const(name);
                    if let Some((lo, hi)) = dom {
                        let (lo, hi) = (exact(lo)?, exact(hi)?);
                        self.facts.push(x.ge(&lo));
                        self.facts.push(x.le(&hi));
                    }
                    StateEnc::Real(x)
                }
            };
            self.states.push(enc);
        }
        Ok(())
    }

    fn enclosure(&self, e: ExprId) -> Iv {
        let of = |c: ExprId| self.ivs.get(&c).copied().unwrap_or(Iv::FULL);
        let var = |v: VarId| match self.pool.var(v).kind {
            VarKind::Param(p) => super::interval::literal(p),
            _ => self
                .index
                .get(&v)
                .and_then(|&i| self.problem.domain[i])
                .map_or(Iv::FULL, |(lo, hi)| {
                    super::interval::literal(lo).hull(super::interval::literal(hi))
                }),
        };
        enclose(self.pool, e, &of, &var)
    }

    pub fn iv(&self, e: ExprId) -> Iv {
        self.ivs.get(&e).copied().unwrap_or(Iv::FULL)
    }

    /// A term for messages, cut short (terms can be huge).
    fn show(&self, e: ExprId) -> String {
        let text = self.pool.display(e);
        match text.char_indices().nth(60) {
            Some((i, _)) => format!("{}...", &text[..i]),
            None => text,
        }
    }

    pub fn num(&self, e: ExprId) -> Result<&NumT, String> {
        match self.memo.get(&e) {
            Some(Term::Num(n)) => Ok(n),
            Some(Term::Bool(_)) => Err(format!(
                "ill-typed term: `{}` is a boolean used as a number",
                self.show(e)
            )),
            None => Err(format!(
                "internal: `{}` was not translated before its parent",
                self.show(e)
            )),
        }
    }

    fn boolean(&self, e: ExprId) -> Result<&Bool, String> {
        match self.memo.get(&e) {
            Some(Term::Bool(b)) => Ok(b),
            Some(Term::Num(_)) => Err(format!(
                "ill-typed term: `{}` is a number used as a condition",
                self.show(e)
            )),
            None => Err(format!(
                "internal: `{}` was not translated before its parent",
                self.show(e)
            )),
        }
    }

    /// The z3 form of one node; None for a dropped angle variable (only its
    /// trig parents refer to it, through the circle point).
    fn node(&mut self, e: ExprId) -> Result<Option<Term>, String> {
        let t = match self.pool.node(e).clone() {
            Node::Num(n) => num_term(exact(n.0)?),
            Node::Bool(b) => Term::Bool(Bool::from_bool(b)),
            Node::Var(v) => return self.var(v),
            Node::Unary(op, a) => self.unary(op, a)?,
            Node::Binary(op, a, b) => self.binary(op, a, b)?,
            Node::Ternary(op, a, b, c) => self.ternary(op, a, b, c)?,
            Node::And(ts) | Node::Or(ts) => {
                let bs: Vec<&Bool> = ts
                    .iter()
                    .map(|t| self.boolean(*t))
                    .collect::<Result<_, _>>()?;
                let is_and = matches!(self.pool.node(e), Node::And(_));
                Term::Bool(if is_and {
                    Bool::and(&bs)
                } else {
                    Bool::or(&bs)
                })
            }
        };
        Ok(Some(t))
    }

    fn var(&self, v: VarId) -> Result<Option<Term>, String> {
        let info = self.pool.var(v);
        match info.kind {
            VarKind::Param(p) => Ok(Some(num_term(exact(p).map_err(|_| format!("parameter `{}` is {p}, not a finite number", info.name))?))),
            VarKind::Flag => Err(format!(
                "region placeholder `{}` appears in the formula; substitute the regions before querying",
                info.name
            )),
            VarKind::Input => Err(format!(
                "input `{}` appears in the formula; substitute the leaf's controller before querying",
                info.name
            )),
            VarKind::State => match self.index.get(&v).map(|&i| &self.states[i]) {
                Some(StateEnc::Real(x)) => Ok(Some(num_term(x.clone()))),
                Some(StateEnc::Angle { .. }) => Ok(None),
                None => Err(format!("state `{}` is not among the problem's state variables", info.name)),
            },
        }
    }

    fn unary(&mut self, op: Op1, a: ExprId) -> Result<Term, String> {
        if op == Op1::Not {
            return Ok(Term::Bool(self.boolean(a)?.not()));
        }
        if matches!(op, Op1::Sin | Op1::Cos | Op1::Tan) {
            return self.trig(op, a).map(Term::Num);
        }
        let x = self.num(a)?.clone();
        let iv = self.iv(a);
        let out = match op {
            Op1::Neg => NumT {
                v: x.v.unary_minus(),
                def: x.def,
            },
            Op1::Abs => NumT {
                v: x.v.ge(num::int(0)).ite(&x.v, &x.v.unary_minus()),
                def: x.def,
            },
            Op1::Sgn => {
                let neg = x.v.lt(num::int(0)).ite(&num::int(-1), &num::int(0));
                NumT {
                    v: x.v.gt(num::int(0)).ite(&num::int(1), &neg),
                    def: x.def,
                }
            }
            Op1::Exp => funcs::exp(&mut self.facts, &x, iv)?,
            Op1::Log => funcs::log(&mut self.facts, &x, iv)?,
            Op1::Sqrt => funcs::sqrt(&mut self.facts, &x),
            Op1::Not | Op1::Sin | Op1::Cos | Op1::Tan => {
                return Err(format!("internal: {op:?} reached the arithmetic rules"))
            }
        };
        Ok(Term::Num(out))
    }

    /// sin/cos/tan of `a` through the circle point shared by all trig terms
    /// of the same argument.
    fn trig(&mut self, op: Op1, a: ExprId) -> Result<NumT, String> {
        let def = match self.memo.get(&a) {
            Some(Term::Num(x)) => x.def.clone(),
            _ => None, // a dropped angle: a state, always defined
        };
        let (s, c) = match self.trig.get(&a) {
            Some(p) => p.clone(),
            None => {
                let (x, iv) = (self.num(a)?.clone(), self.iv(a));
                let p = lift::trig_pair(&mut self.facts, &mut self.refinements, &x, iv);
                self.trig.insert(a, p.clone());
                p
            }
        };
        Ok(match op {
            Op1::Sin => NumT { v: s, def },
            Op1::Cos => NumT { v: c, def },
            _ => funcs::quotient(
                &mut self.facts,
                &NumT { v: s, def },
                &NumT { v: c, def: None },
            ),
        })
    }

    fn binary(&mut self, op: Op2, a: ExprId, b: ExprId) -> Result<Term, String> {
        let (x, y) = (self.num(a)?.clone(), self.num(b)?.clone());
        if op.is_comparison() {
            return Ok(Term::Bool(compare(op, &x, &y)));
        }
        let def = and_defs(&[&x.def, &y.def]);
        let b_const = constant(self.pool, b);
        let v = match op {
            Op2::Add => Real::add(&[&x.v, &y.v]),
            Op2::Sub => Real::sub(&[&x.v, &y.v]),
            Op2::Mul => Real::mul(&[&x.v, &y.v]),
            Op2::Min => min(&x.v, &y.v),
            Op2::Max => max(&x.v, &y.v),
            Op2::Sat => min(&max(&x.v, &y.v.unary_minus()), &y.v),
            Op2::Div => return Ok(Term::Num(funcs::divide(&mut self.facts, &x, &y, b_const))),
            Op2::Pow => return funcs::power(&mut self.facts, &x, &y, b_const).map(Term::Num),
            Op2::Atan2 => return funcs::atan2(&mut self.facts, &x, &y).map(Term::Num),
            _ => return Err(format!("internal: {op:?} reached the arithmetic rules")),
        };
        Ok(Term::Num(NumT { v, def }))
    }

    fn ternary(&mut self, op: Op3, a: ExprId, b: ExprId, c: ExprId) -> Result<Term, String> {
        if op == Op3::If {
            let cond = self.boolean(a)?.clone();
            return Ok(match (&self.memo.get(&b), &self.memo.get(&c)) {
                (Some(Term::Bool(x)), Some(Term::Bool(y))) => Term::Bool(cond.ite(x, y)),
                _ => {
                    let (x, y) = (self.num(b)?, self.num(c)?);
                    Term::Num(NumT {
                        v: cond.ite(&x.v, &y.v),
                        def: ite_def(&cond, &x.def, &y.def),
                    })
                }
            });
        }
        let (x, lo, hi) = (self.num(a)?, self.num(b)?, self.num(c)?);
        let v = min(&max(&x.v, &lo.v), &hi.v);
        Ok(Term::Num(NumT {
            v,
            def: and_defs(&[&x.def, &lo.def, &hi.def]),
        }))
    }
}

/// A z3 symbol prefix for a user's name: z3's API takes C strings, so a
/// NUL byte (or anything unusual) must not reach it.
fn symbol(name: &str) -> String {
    let clean: String = name
        .chars()
        .take(32)
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if clean.is_empty() {
        "x".into()
    } else {
        clean
    }
}

/// A literal, parameter or box bound as z3 sees it: the shortest decimal
/// that rounds to the f64 (`0.9` is 9/10, what the user wrote), not the
/// f64's binary value (see the module docs of `smt`).
fn exact(v: f64) -> Result<Real, String> {
    num::decimal_literal(v).ok_or_else(|| format!("the literal {v} is not a finite number"))
}
