//! From a z3 model back to a state. The lifted formula over-approximates,
//! so a model proves nothing by itself: `certify.rs` decides whether the
//! state is a witness over the reals.

use std::f64::consts::TAU;

use z3::Model;

use super::num::to_f64;
use super::translate::StateEnc;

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

/// The model's exact point: one rational per state, if every state is a
/// real (not a circle point) whose value is a rational numeral.
pub(crate) fn read_exact(
    model: &Model,
    states: &[StateEnc],
) -> Option<Vec<num_rational::BigRational>> {
    states
        .iter()
        .map(|enc| match enc {
            StateEnc::Real(x) => super::exact::parse_numeral(&model.eval(x, true)?.to_string()),
            StateEnc::Angle { .. } => None,
        })
        .collect()
}

/// Per state: the model's circle point (sin, cos) of an angle when both are
/// rationals that f64 represents exactly (0, ±1, ±1/2, …), else None.
pub(crate) fn exact_circle(model: &Model, states: &[StateEnc]) -> Vec<Option<(f64, f64)>> {
    let exact = |r: &z3::ast::Real| {
        let v = model.eval(r, true)?;
        let (n, d) = v.as_rational()?;
        let pow2 = d > 0 && (d & (d - 1)) == 0;
        (pow2 && n.unsigned_abs() < (1u64 << 53) && (d as u64) < (1u64 << 53))
            .then(|| n as f64 / d as f64)
    };
    states
        .iter()
        .map(|enc| match enc {
            StateEnc::Real(_) => None,
            StateEnc::Angle { s, c } => Some((exact(s)?, exact(c)?)),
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
