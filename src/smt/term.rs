//! Translated terms: a numeric term is a z3 value plus a definedness
//! condition, and these helpers combine them. A comparison with an
//! undefined operand is false (as IEEE comparisons with NaN are), `!=` is
//! the negation of `==`.

use z3::ast::{Bool, Real};

use crate::expr::Op2;

/// A translated numeric term.
#[derive(Clone)]
pub(crate) struct NumT {
    pub v: Real,
    /// None: defined wherever its variables are.
    pub def: Option<Bool>,
}

#[derive(Clone)]
pub(crate) enum Term {
    Num(NumT),
    Bool(Bool),
}

pub(crate) fn num_term(v: Real) -> Term {
    Term::Num(NumT { v, def: None })
}

/// f64 `min`/`max` semantics on defined values (ties pick either: equal).
pub(crate) fn min(a: &Real, b: &Real) -> Real {
    a.le(b).ite(a, b)
}

pub(crate) fn max(a: &Real, b: &Real) -> Real {
    a.ge(b).ite(a, b)
}

pub(crate) fn compare(op: Op2, x: &NumT, y: &NumT) -> Bool {
    let c = match op {
        Op2::Lt => x.v.lt(&y.v),
        Op2::Le => x.v.le(&y.v),
        Op2::Gt => x.v.gt(&y.v),
        Op2::Ge => x.v.ge(&y.v),
        _ => x.v.eq(&y.v),
    };
    let c = guard_and(&and_defs(&[&x.def, &y.def]), c);
    if op == Op2::Ne {
        c.not()
    } else {
        c
    }
}

/// The conjunction of the present conditions (None if all are absent).
pub(crate) fn and_defs(ds: &[&Option<Bool>]) -> Option<Bool> {
    let present: Vec<&Bool> = ds.iter().filter_map(|d| d.as_ref()).collect();
    match present.len() {
        0 => None,
        1 => Some(present[0].clone()),
        _ => Some(Bool::and(&present)),
    }
}

/// def ∧ b.
pub(crate) fn guard_and(def: &Option<Bool>, b: Bool) -> Bool {
    match def {
        None => b,
        Some(d) => Bool::and(&[d, &b]),
    }
}

/// def → fact: facts that rely on an argument's enclosure only hold where
/// the argument is defined (elsewhere its z3 value is arbitrary).
pub(crate) fn guard_implies(def: &Option<Bool>, fact: Bool) -> Bool {
    match def {
        None => fact,
        Some(d) => d.implies(&fact),
    }
}

pub(crate) fn ite_def(c: &Bool, a: &Option<Bool>, b: &Option<Bool>) -> Option<Bool> {
    if a.is_none() && b.is_none() {
        return None;
    }
    let t = Bool::from_bool(true);
    Some(c.ite(a.as_ref().unwrap_or(&t), b.as_ref().unwrap_or(&t)))
}
