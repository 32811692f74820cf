//! The f64 meaning of every operation of the expression language, defined
//! once. Every f64 evaluator uses these functions: the compiled
//! [`super::Program`] (its run loops and its constant folder), the parser's
//! folding of literal calls, and the simulator's kernel (a lowering of a
//! `Program`). So two evaluators cannot drift apart: what differs between
//! them is only where operands come from, never what an operation computes.
//!
//! Booleans are 1.0 (true) and 0.0 (false); a value holds when it is not
//! 0.0, so NaN holds (`not NaN` is false). Comparisons are IEEE: false when
//! an operand is NaN (and `!=` true).
//!
//! The functions are `#[inline(always)]`: called with a constant operator
//! (as the evaluators' per-operator loops do), the `match` folds away and
//! the loop body is the bare operation.

use super::{Op1, Op2, Op3};

/// 1.0 for true, 0.0 for false.
#[inline(always)]
pub fn truth(b: bool) -> f64 {
    f64::from(u8::from(b))
}

/// Whether a boolean-valued register holds: anything but ±0.0 (NaN holds).
#[inline(always)]
pub fn holds(x: f64) -> bool {
    x != 0.0
}

/// A one-argument operation.
#[inline(always)]
pub fn apply_unary(op: Op1, a: f64) -> f64 {
    match op {
        Op1::Neg => -a,
        Op1::Not => truth(!holds(a)),
        Op1::Sin => a.sin(),
        Op1::Cos => a.cos(),
        Op1::Tan => a.tan(),
        Op1::Exp => a.exp(),
        Op1::Log => a.ln(),
        Op1::Sqrt => a.sqrt(),
        Op1::Abs => a.abs(),
        Op1::Sgn => sgn(a),
    }
}

/// A two-argument operation. `a < b` and `b > a` are the same operation in
/// IEEE arithmetic (NaN included), as are `a <= b` and `b >= a`; the
/// compiler relies on it.
#[inline(always)]
pub fn apply_binary(op: Op2, a: f64, b: f64) -> f64 {
    match op {
        Op2::Add => a + b,
        Op2::Sub => a - b,
        Op2::Mul => a * b,
        Op2::Div => a / b,
        Op2::Pow => pow(a, b),
        Op2::Min => a.min(b),
        Op2::Max => a.max(b),
        Op2::Atan2 => a.atan2(b),
        Op2::Sat => clamp(a, -b, b),
        Op2::Lt => truth(a < b),
        Op2::Le => truth(a <= b),
        Op2::Gt => truth(a > b),
        Op2::Ge => truth(a >= b),
        Op2::Eq => truth(a == b),
        Op2::Ne => truth(a != b),
    }
}

/// A three-argument operation. `if` selects without evaluating anything
/// (both branches were computed already: evaluation has no short circuit).
#[inline(always)]
pub fn apply_ternary(op: Op3, a: f64, b: f64, c: f64) -> f64 {
    match op {
        Op3::Clamp => clamp(a, b, c),
        Op3::If => {
            if holds(a) {
                b
            } else {
                c
            }
        }
    }
}

/// A conjunction (`and == true`) or disjunction of `n` operands of which
/// `trues` hold. Counting (rather than folding with `&&`) lets a loop over
/// the operands run without a data-dependent branch; the empty conjunction
/// is true and the empty disjunction false.
#[inline(always)]
pub fn junction(and: bool, trues: usize, n: usize) -> f64 {
    truth(if and { trues == n } else { trues != 0 })
}

/// A conjunction of two operands: `junction(true, ·, 2)`, in the form
/// that compiles to the tighter loop (the evaluators' most common junction).
#[inline(always)]
pub fn and2(a: f64, b: f64) -> f64 {
    truth(holds(a) && holds(b))
}

/// A disjunction of two operands: `junction(false, ·, 2)` (see [`and2`]).
#[inline(always)]
pub fn or2(a: f64, b: f64) -> f64 {
    truth(holds(a) || holds(b))
}

/// `a · a`, which is `apply_binary(Op2::Pow, a, 2.0)` bit for bit: `powi`
/// computes by repeated squaring, and for the exponent 2 that is one
/// product (1·(a·a)). The kernel lowers `x^2` to it.
#[inline(always)]
pub fn square(a: f64) -> f64 {
    a * a
}

/// sgn with sgn(±0) = ±0 and NaN for NaN.
#[inline(always)]
pub fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x * 0.0
    }
}

/// Integer exponents up to 64 in magnitude by `powi` (repeated squaring,
/// so `x^2` is `x·x` and `(-8)^3` is exact); `powf` otherwise (x^1e9 is a
/// finite, correctly rounded or infinite value, never an overflowing loop).
#[inline(always)]
fn pow(a: f64, b: f64) -> f64 {
    if b.fract() == 0.0 && b.abs() <= 64.0 {
        a.powi(b as i32)
    } else {
        a.powf(b)
    }
}

/// clamp(x, lo, hi) = min(max(x, lo), hi); never panics (unlike
/// `f64::clamp` when lo > hi or a bound is NaN).
#[inline(always)]
fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}

/// Every one-argument operator, for tests that must cover them all (the
/// `match` in [`unary_ordinal`] fails to compile when one is added, and a
/// test checks the list against it).
pub const UNARY: [Op1; 10] = [
    Op1::Neg,
    Op1::Not,
    Op1::Sin,
    Op1::Cos,
    Op1::Tan,
    Op1::Exp,
    Op1::Log,
    Op1::Sqrt,
    Op1::Abs,
    Op1::Sgn,
];

/// Every two-argument operator (see [`UNARY`]).
pub const BINARY: [Op2; 15] = [
    Op2::Add,
    Op2::Sub,
    Op2::Mul,
    Op2::Div,
    Op2::Pow,
    Op2::Min,
    Op2::Max,
    Op2::Atan2,
    Op2::Sat,
    Op2::Lt,
    Op2::Le,
    Op2::Gt,
    Op2::Ge,
    Op2::Eq,
    Op2::Ne,
];

/// Every three-argument operator (see [`UNARY`]).
pub const TERNARY: [Op3; 2] = [Op3::Clamp, Op3::If];

/// The position of `op` in [`UNARY`]; exhaustive, so a new operator must
/// be given a place.
pub fn unary_ordinal(op: Op1) -> usize {
    match op {
        Op1::Neg => 0,
        Op1::Not => 1,
        Op1::Sin => 2,
        Op1::Cos => 3,
        Op1::Tan => 4,
        Op1::Exp => 5,
        Op1::Log => 6,
        Op1::Sqrt => 7,
        Op1::Abs => 8,
        Op1::Sgn => 9,
    }
}

/// The position of `op` in [`BINARY`] (see [`unary_ordinal`]).
pub fn binary_ordinal(op: Op2) -> usize {
    match op {
        Op2::Add => 0,
        Op2::Sub => 1,
        Op2::Mul => 2,
        Op2::Div => 3,
        Op2::Pow => 4,
        Op2::Min => 5,
        Op2::Max => 6,
        Op2::Atan2 => 7,
        Op2::Sat => 8,
        Op2::Lt => 9,
        Op2::Le => 10,
        Op2::Gt => 11,
        Op2::Ge => 12,
        Op2::Eq => 13,
        Op2::Ne => 14,
    }
}

/// The position of `op` in [`TERNARY`] (see [`unary_ordinal`]).
pub fn ternary_ordinal(op: Op3) -> usize {
    match op {
        Op3::Clamp => 0,
        Op3::If => 1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_operator_lists_are_complete_and_in_order() {
        // A new variant needs an ordinal (the matches are exhaustive); an
        // ordinal past the end of its list fails here.
        for (i, &op) in UNARY.iter().enumerate() {
            assert_eq!(unary_ordinal(op), i);
        }
        for (i, &op) in BINARY.iter().enumerate() {
            assert_eq!(binary_ordinal(op), i);
        }
        for (i, &op) in TERNARY.iter().enumerate() {
            assert_eq!(ternary_ordinal(op), i);
        }
    }

    #[test]
    fn square_is_the_power_two() {
        for x in [
            0.1,
            -3.7,
            1e200,
            -1e-200,
            f64::MIN_POSITIVE,
            0.0,
            -0.0,
            f64::INFINITY,
            1.0 / 3.0,
        ] {
            assert_eq!(
                square(x).to_bits(),
                apply_binary(Op2::Pow, x, 2.0).to_bits(),
                "{x}"
            );
        }
        assert!(square(f64::NAN).is_nan() && apply_binary(Op2::Pow, f64::NAN, 2.0).is_nan());
    }

    #[test]
    fn two_operand_junctions_are_junctions() {
        for a in [0.0, -0.0, 1.0, -2.0, f64::NAN, f64::INFINITY] {
            for b in [0.0, -0.0, 1.0, f64::NAN] {
                let trues = usize::from(holds(a)) + usize::from(holds(b));
                assert_eq!(and2(a, b), junction(true, trues, 2), "{a} and {b}");
                assert_eq!(or2(a, b), junction(false, trues, 2), "{a} or {b}");
            }
        }
    }

    #[test]
    fn edge_semantics() {
        assert_eq!(sgn(-0.0).to_bits(), (-0.0f64).to_bits());
        assert!(sgn(f64::NAN).is_nan());
        assert_eq!(apply_unary(Op1::Not, f64::NAN), 0.0);
        assert_eq!(apply_ternary(Op3::If, f64::NAN, 1.0, 2.0), 1.0);
        // min/max ignore a NaN operand (IEEE minNum/maxNum).
        assert_eq!(apply_binary(Op2::Min, f64::NAN, 1.0), 1.0);
        // clamp with crossed bounds does not panic: the upper bound wins.
        assert_eq!(apply_ternary(Op3::Clamp, 5.0, 3.0, 1.0), 1.0);
        assert_eq!(apply_binary(Op2::Pow, -8.0, 3.0), -512.0);
        assert_eq!(apply_binary(Op2::Pow, 2.0, 1e9), f64::INFINITY);
        assert_eq!(junction(true, 0, 0), 1.0);
        assert_eq!(junction(false, 0, 0), 0.0);
    }
}
