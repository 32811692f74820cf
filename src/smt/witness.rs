//! From a z3 model back to a state, and the f64 check that decides whether
//! that state is a witness. The lifted formula over-approximates, so a model
//! proves nothing by itself: only a state that satisfies the ORIGINAL
//! formula, box and constraint in f64 is returned as Sat.

use std::f64::consts::TAU;

use z3::Model;

use super::num::{next_down, next_up, to_f64};
use super::translate::StateEnc;
use super::Problem;
use crate::expr::{ExprId, Program, VarKind};

/// The state a model stands for: kept states by value, dropped angles as
/// atan2(s, c) wrapped into their box.
pub(crate) fn read(
    model: &Model,
    states: &[StateEnc],
    domain: &[Option<(f64, f64)>],
) -> Result<Vec<f64>, String> {
    let value = |r| {
        model
            .eval(r, true)
            .as_ref()
            .and_then(to_f64)
            .ok_or("z3 model value could not be read as a number")
    };
    states
        .iter()
        .zip(domain)
        .map(|(enc, dom)| match enc {
            StateEnc::Real(x) => value(x).map_err(String::from),
            StateEnc::Angle { s, c } => Ok(wrap(value(s)?.atan2(value(c)?), *dom)),
        })
        .collect()
}

/// θ + 2πk inside [lo, hi] if some k fits; else the nearer box end (the arc
/// is a hair looser than the box, so θ may sit just outside it).
fn wrap(theta: f64, dom: Option<(f64, f64)>) -> f64 {
    let Some((lo, hi)) = dom else { return theta };
    let k = ((lo - theta) / TAU).ceil();
    let shifted = theta + k * TAU;
    if (lo..=hi).contains(&shifted) {
        return shifted;
    }
    let below = shifted - TAU; // the turn just below lo
    if (lo - below) <= (shifted - hi) {
        lo
    } else {
        hi
    }
}

/// The original formula and constraint compiled for f64 evaluation.
pub(crate) struct Validator<'a> {
    problem: &'a Problem<'a>,
    program: Program,
    /// Values by VarId: parameters set, everything else NaN.
    template: Vec<f64>,
}

impl<'a> Validator<'a> {
    pub fn new(problem: &'a Problem<'a>, formula: ExprId) -> Self {
        let mut roots = vec![formula];
        roots.extend(problem.constraint);
        let program = Program::compile(problem.pool, &roots);
        let template = problem
            .pool
            .vars()
            .iter()
            .map(|v| match v.kind {
                VarKind::Param(p) => p,
                _ => f64::NAN,
            })
            .collect();
        Validator {
            problem,
            program,
            template,
        }
    }

    /// None if `x` is in the box and satisfies formula and constraint in f64;
    /// otherwise what fails.
    pub fn failure(&self, x: &[f64]) -> Option<&'static str> {
        for (v, dom) in x.iter().zip(&self.problem.domain) {
            if !v.is_finite() {
                return Some("a coordinate is not finite");
            }
            if dom.is_some_and(|(lo, hi)| !(lo <= *v && *v <= hi)) {
                return Some("it lies outside the domain box");
            }
        }
        let mut vars = self.template.clone();
        for (v, value) in self.problem.states.iter().zip(x) {
            vars[v.index()] = *value;
        }
        let out = self.program.eval(&vars);
        if out.first() != Some(&1.0) {
            return Some("the formula is false there in f64");
        }
        if out.len() > 1 && out[1] != 1.0 {
            return Some("the constraint is false there in f64");
        }
        None
    }

    /// `x` itself if it validates, else the first validating state among
    /// small per-coordinate nudges (model values are rounded to f64, which
    /// can break equalities and boundary cases).
    pub fn validate(&self, x: Vec<f64>) -> Result<Vec<f64>, String> {
        let Some(first) = self.failure(&x) else {
            return Ok(x);
        };
        for i in 0..x.len() {
            for v in nudges(x[i]) {
                let mut y = x.clone();
                y[i] = match self.problem.domain[i] {
                    Some((lo, hi)) => v.max(lo).min(hi),
                    None => v,
                };
                if self.failure(&y).is_none() {
                    return Ok(y);
                }
            }
        }
        Err(format!(
            "the lifted model maps to {}, but {first} (nor do nearby f64 states validate)",
            self.show(&x)
        ))
    }

    fn show(&self, x: &[f64]) -> String {
        let parts: Vec<String> = self
            .problem
            .states
            .iter()
            .zip(x)
            .take(8)
            .map(|(v, value)| format!("{} = {value:?}", self.problem.pool.var(*v).name))
            .collect();
        let more = if x.len() > 8 { ", ..." } else { "" };
        format!("({}{more})", parts.join(", "))
    }
}

fn nudges(v: f64) -> [f64; 8] {
    let scale = v.abs().max(f64::MIN_POSITIVE);
    [
        next_up(v),
        next_down(v),
        next_up(next_up(v)),
        next_down(next_down(v)),
        v + scale * 1e-12,
        v - scale * 1e-12,
        v + scale * 1e-9,
        v - scale * 1e-9,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn angles_wrap_into_their_box() {
        assert_eq!(wrap(1.0, None), 1.0);
        assert!((wrap(-PI + 0.1, Some((0.0, TAU))) - (PI + 0.1)).abs() < 1e-12);
        assert!((wrap(0.5, Some((100.0, 107.0))) - (0.5 + 16.0 * TAU)).abs() < 1e-9);
        // Just outside [0, 0.5] (arc margin): the nearer end.
        assert_eq!(wrap(0.5 + 1e-15, Some((0.0, 0.5))), 0.5);
        assert_eq!(wrap(-1e-15, Some((0.0, 0.5))), 0.0);
    }
}
