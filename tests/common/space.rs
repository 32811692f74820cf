//! A state space under construction for the SMT layer's tests, and
//! queries over it (tests/smt.rs, tests/redteam4.rs): variables declared by
//! name, formulas parsed against them, `check_sat` over the space, and the
//! f64 value of a formula at a state.

use std::collections::HashMap;
use std::time::Duration;

use ctbt::expr::{parse, ExprId, ExprPool, Program, Resolve, Resolved, Type, VarId, VarKind};
use ctbt::internals::smt::{check_sat, Limits, Problem, SatOutcome};

/// Names resolved to a pool's variables.
pub struct Names<'a>(pub &'a HashMap<String, VarId>);

impl Resolve for Names<'_> {
    fn resolve(&self, name: &str) -> Resolved {
        self.0
            .get(name)
            .map_or(Resolved::Unknown, |v| Resolved::Var(*v))
    }
    fn candidates(&self) -> Vec<String> {
        self.0.keys().cloned().collect()
    }
}

/// The states (with their domain box and periodicity), parameters and
/// inputs of a query, in one pool.
#[derive(Default)]
pub struct Space {
    pub pool: ExprPool,
    names: HashMap<String, VarId>,
    pub states: Vec<VarId>,
    domain: Vec<Option<(f64, f64)>>,
    periodic: Vec<bool>,
}

/// A query's time limit.
pub fn limits(secs: u64) -> Limits {
    Limits {
        timeout: Duration::from_secs(secs),
    }
}

impl Space {
    pub fn new() -> Self {
        Space::default()
    }

    /// A state, bounded by `dom` (or not).
    pub fn state(mut self, name: &str, dom: Option<(f64, f64)>) -> Self {
        let v = self.declare(name, VarKind::State);
        self.states.push(v);
        self.domain.push(dom);
        self.periodic.push(false);
        self
    }

    /// A periodic state over [lo, hi].
    pub fn angle(mut self, name: &str, lo: f64, hi: f64) -> Self {
        self = self.state(name, Some((lo, hi)));
        *self.periodic.last_mut().expect("just pushed") = true;
        self
    }

    pub fn param(mut self, name: &str, v: f64) -> Self {
        self.declare(name, VarKind::Param(v));
        self
    }

    pub fn input(mut self, name: &str) -> Self {
        self.declare(name, VarKind::Input);
        self
    }

    fn declare(&mut self, name: &str, kind: VarKind) -> VarId {
        let v = self.pool.add_var(name, kind);
        self.names.insert(name.to_string(), v);
        v
    }

    /// `src` parsed as a boolean formula over the space.
    pub fn f(&mut self, src: &str) -> ExprId {
        parse(src, &self.pool, &Names(&self.names), Type::Boolean)
            .unwrap_or_else(|e| panic!("`{src}`: {e}"))
    }

    /// The query's problem: the space, under `constraint` if given.
    pub fn problem(&self, constraint: Option<ExprId>) -> Problem<'_> {
        Problem {
            pool: &self.pool,
            states: self.states.clone(),
            domain: self.domain.clone(),
            periodic: self.periodic.clone(),
            constraint,
        }
    }

    /// Whether `src` holds somewhere in the space ∩ `constraint`, within
    /// `secs` seconds.
    pub fn check_with(&mut self, src: &str, constraint: Option<&str>, secs: u64) -> SatOutcome {
        let f = self.f(src);
        let c = constraint.map(|c| self.f(c));
        check_sat(&self.problem(c), f, &limits(secs))
    }

    /// [`Space::check_with`] without a constraint, in 10 s.
    pub fn check(&mut self, src: &str) -> SatOutcome {
        self.check_with(src, None, 10)
    }

    pub fn unsat(&mut self, src: &str) {
        let out = self.check(src);
        assert_eq!(out, SatOutcome::Unsat, "`{src}` should be unsat");
    }

    /// Asserts Sat and that the witness really satisfies `src` in f64.
    pub fn sat(&mut self, src: &str) -> Vec<f64> {
        let f = self.f(src);
        match check_sat(&self.problem(None), f, &limits(10)) {
            SatOutcome::Sat(w) => {
                assert_eq!(
                    self.eval(f, &w.state),
                    1.0,
                    "`{src}`: witness {:?} does not satisfy it",
                    w.state
                );
                w.state
            }
            other => panic!("`{src}` should be sat, got {other:?}"),
        }
    }

    /// The f64 value of `f` at `state` (parameters at their values, inputs NaN).
    pub fn eval(&self, f: ExprId, state: &[f64]) -> f64 {
        let mut vars: Vec<f64> = self
            .pool
            .vars()
            .iter()
            .map(|v| match v.kind {
                VarKind::Param(p) => p,
                _ => f64::NAN,
            })
            .collect();
        for (v, x) in self.states.iter().zip(state) {
            vars[v.index()] = *x;
        }
        Program::compile(&self.pool, &[f]).eval(&vars)[0]
    }
}
