//! Certifying a witness by exact rational arithmetic. z3's models of linear
//! (and many polynomial) queries are rationals, and the interesting ones
//! sit exactly on surfaces: a corner x + 0.4·y = 0.56, 0.2·x − 0.6·y = 0
//! at (2/5, 4/15), or a non-strict bound met with equality. Rounded to f64
//! such a point is not on the surface, and outward-rounded intervals can
//! never show an equality (or a tight `>=`) true there. Evaluating the
//! ORIGINAL formula, box and constraint over ℚ at the model's exact point
//! decides them: a `true` is a witness over the reals, whatever the lifting
//! did.
//!
//! Only the exact fragment is evaluated: literals and parameters (read as
//! their shortest decimals, as z3 reads them), + − ×, division by a
//! non-zero value, integer powers up to 64, abs, sgn, min, max, sat, clamp,
//! if, comparisons and the boolean connectives. Anything else (sin, sqrt,
//! exp, …), an undefined operation, or a state the model keeps on the
//! circle is *not known*, and three-valued logic carries it: `false ∧ ?` is
//! false, `true ∨ ?` is true, and a formula that is not known to be true
//! is not certified here (the interval certificate may still apply).

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{Signed, ToPrimitive, Zero};
use rustc_hash::FxHashMap as HashMap;

use super::num::decimal_parts;
use super::Problem;
use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3, VarKind};

/// Largest exact value kept, in bits of numerator plus denominator: past
/// it a term is *not known*. Exact arithmetic runs on the solver thread,
/// outside z3's interrupt, so its cost must be bounded: a tower of powers
/// with a variable exponent, (((x^n)^n)^n)^n at n = 64, would otherwise
/// compute a rational of 10⁸ digits past the query's time limit.
const MAX_BITS: u64 = 1 << 14;

/// Most bits of exact values one evaluation may produce in all (with
/// MAX_BITS per value, about a second of arithmetic at worst).
const WORK_BITS: u64 = 1 << 26;

fn small(v: BigRational) -> Option<BigRational> {
    (v.numer().bits() + v.denom().bits() <= MAX_BITS).then_some(v)
}

/// A term's exact value, if the fragment knows it.
#[derive(Clone, Debug, PartialEq)]
enum Value {
    Num(Option<BigRational>),
    Bool(Option<bool>),
}

/// True if every formula, the box and the constraint certainly hold at the
/// exact point (one rational per state of the problem).
pub(crate) fn holds_at(problem: &Problem, formulas: &[ExprId], point: &[BigRational]) -> bool {
    if point.len() != problem.states.len() || !in_box(problem, point) {
        return false;
    }
    let mut roots = formulas.to_vec();
    roots.extend(problem.constraint);
    let values = evaluate(problem, &roots, point);
    roots
        .iter()
        .all(|r| values.get(r) == Some(&Value::Bool(Some(true))))
}

/// The nearest f64 of each coordinate (for reports; the witness is exact).
pub(crate) fn to_f64s(point: &[BigRational]) -> Option<Vec<f64>> {
    point
        .iter()
        .map(|v| v.to_f64().filter(|f| f.is_finite()))
        .collect()
}

/// A z3 numeral as printed (`4.0`, `(- 4.0)`, `(/ 4.0 15.0)`,
/// `(- (/ 4.0 15.0))`) as an exact rational; None for anything else (an
/// algebraic number `(root-obj …)` of nlsat, say).
pub(crate) fn parse_numeral(text: &str) -> Option<BigRational> {
    let text = text.trim();
    if let Some(inner) = strip_call(text, "-") {
        return parse_numeral(inner).map(|v| -v);
    }
    if let Some(inner) = strip_call(text, "/") {
        let (n, d) = inner.trim().split_once(' ')?;
        let (n, d) = (parse_numeral(n)?, parse_numeral(d)?);
        return (!d.is_zero()).then(|| n / d);
    }
    parse_decimal(text)
}

/// `(op body)` → body.
fn strip_call<'a>(text: &'a str, op: &str) -> Option<&'a str> {
    text.strip_prefix('(')?
        .strip_suffix(')')?
        .strip_prefix(op)?
        .strip_prefix(' ')
}

/// Digits with an optional fractional part: `15`, `15.0`, `0.25`.
fn parse_decimal(text: &str) -> Option<BigRational> {
    let (int, frac) = text.split_once('.').unwrap_or((text, ""));
    let digits_only = |s: &str| s.bytes().all(|b| b.is_ascii_digit());
    if int.is_empty() || !digits_only(int) || !digits_only(frac) {
        return None;
    }
    let num: BigInt = format!("{int}{frac}").parse().ok()?;
    let den = num_traits::pow(BigInt::from(10), frac.len());
    Some(BigRational::new(num, den))
}

/// The shortest decimal of a finite f64, exactly (how literals read).
pub(crate) fn decimal(v: f64) -> Option<BigRational> {
    let (num, den) = decimal_parts(v)?;
    Some(BigRational::new(num.parse().ok()?, den.parse().ok()?))
}

fn in_box(problem: &Problem, point: &[BigRational]) -> bool {
    point.iter().zip(&problem.domain).all(|(v, dom)| match dom {
        None => true,
        Some((lo, hi)) => match (decimal(*lo), decimal(*hi)) {
            (Some(lo), Some(hi)) => lo <= *v && *v <= hi,
            _ => false,
        },
    })
}

/// Every term reachable from `roots`, children first.
fn evaluate(problem: &Problem, roots: &[ExprId], point: &[BigRational]) -> HashMap<ExprId, Value> {
    let pool = problem.pool;
    let mut values: HashMap<ExprId, Value> = HashMap::default();
    let mut spent: u64 = 0;
    for e in pool.topological(roots) {
        let v = value_of(problem, pool, e, point, &values);
        if let Value::Num(Some(x)) = &v {
            spent += x.numer().bits() + x.denom().bits();
        }
        values.insert(e, v);
        if spent > WORK_BITS {
            // Unevaluated roots are not known: no certificate, bounded time.
            break;
        }
    }
    values
}

fn value_of(
    problem: &Problem,
    pool: &ExprPool,
    e: ExprId,
    point: &[BigRational],
    values: &HashMap<ExprId, Value>,
) -> Value {
    let num = |t: &ExprId| match values.get(t) {
        Some(Value::Num(v)) => v.clone(),
        _ => None,
    };
    let truth = |t: &ExprId| match values.get(t) {
        Some(Value::Bool(b)) => *b,
        _ => None,
    };
    match pool.node(e) {
        Node::Num(n) => Value::Num(decimal(n.0)),
        Node::Bool(b) => Value::Bool(Some(*b)),
        Node::Var(v) => Value::Num(variable(problem, pool, *v, point)),
        Node::Unary(Op1::Not, a) => Value::Bool(truth(a).map(|b| !b)),
        Node::Unary(op, a) => Value::Num(num(a).and_then(|a| unary(*op, a)).and_then(small)),
        Node::Binary(op, a, b) if comparison(*op) => {
            Value::Bool(num(a).zip(num(b)).map(|(a, b)| compare(*op, &a, &b)))
        }
        Node::Binary(op, a, b) => Value::Num(
            num(a)
                .zip(num(b))
                .and_then(|(a, b)| binary(*op, a, b))
                .and_then(small),
        ),
        Node::Ternary(Op3::If, c, a, b) => match truth(c) {
            Some(true) => values.get(a).cloned().unwrap_or(Value::Num(None)),
            Some(false) => values.get(b).cloned().unwrap_or(Value::Num(None)),
            None => Value::Num(None),
        },
        Node::Ternary(Op3::Clamp, x, lo, hi) => Value::Num(
            num(x)
                .zip(num(lo))
                .zip(num(hi))
                .map(|((x, lo), hi)| x.max(lo).min(hi)),
        ),
        Node::And(ts) => Value::Bool(junction(ts.iter().map(truth), true)),
        Node::Or(ts) => Value::Bool(junction(ts.iter().map(truth), false)),
    }
}

fn variable(
    problem: &Problem,
    pool: &ExprPool,
    v: crate::expr::VarId,
    point: &[BigRational],
) -> Option<BigRational> {
    if let Some(i) = problem.states.iter().position(|s| *s == v) {
        return Some(point[i].clone());
    }
    match pool.vars().get(v.index())?.kind {
        VarKind::Param(p) => decimal(p),
        _ => None,
    }
}

/// Three-valued ∧ (`and`) or ∨: the absorbing value decides even next to
/// unknown terms.
fn junction(truths: impl Iterator<Item = Option<bool>>, and: bool) -> Option<bool> {
    let mut unknown = false;
    for t in truths {
        match t {
            Some(b) if b != and => return Some(!and),
            Some(_) => {}
            None => unknown = true,
        }
    }
    (!unknown).then_some(and)
}

fn comparison(op: Op2) -> bool {
    matches!(
        op,
        Op2::Lt | Op2::Le | Op2::Gt | Op2::Ge | Op2::Eq | Op2::Ne
    )
}

fn compare(op: Op2, a: &BigRational, b: &BigRational) -> bool {
    match op {
        Op2::Lt => a < b,
        Op2::Le => a <= b,
        Op2::Gt => a > b,
        Op2::Ge => a >= b,
        Op2::Ne => a != b,
        _ => a == b,
    }
}

fn unary(op: Op1, a: BigRational) -> Option<BigRational> {
    match op {
        Op1::Neg => Some(-a),
        Op1::Abs => Some(a.abs()),
        Op1::Sgn => Some(a.signum()),
        // Not rational in general: outside the exact fragment.
        _ => None,
    }
}

fn binary(op: Op2, a: BigRational, b: BigRational) -> Option<BigRational> {
    match op {
        Op2::Add => Some(a + b),
        Op2::Sub => Some(a - b),
        Op2::Mul => Some(a * b),
        Op2::Div => (!b.is_zero()).then(|| a / b),
        Op2::Pow => power(a, &b),
        Op2::Min => Some(a.min(b)),
        Op2::Max => Some(a.max(b)),
        // sat(x, m) = clamp(x, −m, m) = min(max(x, −m), m).
        Op2::Sat => Some(a.max(-b.clone()).min(b)),
        _ => None,
    }
}

/// a^n for an integer n with |n| ≤ 64 (the exact powers of the language);
/// 0 to a negative power is undefined.
fn power(a: BigRational, n: &BigRational) -> Option<BigRational> {
    if !n.is_integer() {
        return None;
    }
    let n = n.to_integer().to_i32().filter(|n| n.abs() <= 64)?;
    if n < 0 && a.is_zero() {
        return None;
    }
    // The result's size, bounded before computing it.
    let bits = a.numer().bits() + a.denom().bits();
    if bits.saturating_mul(u64::from(n.unsigned_abs())) > MAX_BITS {
        return None;
    }
    Some(num_traits::pow(a, n.unsigned_abs() as usize)).map(|p| if n < 0 { p.recip() } else { p })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(n: i64, d: i64) -> BigRational {
        BigRational::new(n.into(), d.into())
    }

    #[test]
    fn z3_numerals_parse_exactly() {
        assert_eq!(parse_numeral("4.0"), Some(q(4, 1)));
        assert_eq!(parse_numeral("(- 4.0)"), Some(q(-4, 1)));
        assert_eq!(parse_numeral("(/ 4.0 15.0)"), Some(q(4, 15)));
        assert_eq!(parse_numeral("(- (/ 4.0 15.0))"), Some(q(-4, 15)));
        assert_eq!(parse_numeral("0.25"), Some(q(1, 4)));
        let big = parse_numeral("(/ 123456789012345678901234567890.0 7.0)").unwrap();
        assert_eq!(
            big * q(7, 1),
            "123456789012345678901234567890"
                .parse::<BigInt>()
                .unwrap()
                .into()
        );
        for bad in [
            "(root-obj (+ (^ x 2) (- 2)) 1)",
            "",
            "(/ 1.0 0.0)",
            "1e5",
            "-4.0",
            "(- )",
        ] {
            assert_eq!(parse_numeral(bad), None, "{bad}");
        }
    }

    #[test]
    fn literals_are_their_decimals() {
        assert_eq!(decimal(0.1), Some(q(1, 10)));
        assert_eq!(decimal(-0.56), Some(q(-56, 100)));
        assert_eq!(decimal(f64::NAN), None);
    }

    #[test]
    fn three_valued_junctions() {
        assert_eq!(junction([Some(false), None].into_iter(), true), Some(false));
        assert_eq!(junction([Some(true), None].into_iter(), true), None);
        assert_eq!(junction([Some(true), None].into_iter(), false), Some(true));
        assert_eq!(
            junction([Some(false), Some(false)].into_iter(), false),
            Some(false)
        );
        assert_eq!(junction(std::iter::empty(), true), Some(true));
    }

    #[test]
    fn powers_and_division() {
        assert_eq!(power(q(-2, 3), &q(3, 1)), Some(q(-8, 27)));
        assert_eq!(power(q(2, 1), &q(-2, 1)), Some(q(1, 4)));
        assert_eq!(power(q(0, 1), &q(-1, 1)), None);
        assert_eq!(power(q(2, 1), &q(1, 2)), None);
        assert_eq!(power(q(2, 1), &q(65, 1)), None);
        // Past MAX_BITS a value is not known (bounded work on the solver
        // thread): (1/3)^64 has about 100 bits; its 64th power 6 500; the
        // next 64th power would have 416 000.
        let p1 = power(q(1, 3), &q(64, 1)).expect("about 100 bits");
        let p2 = power(p1, &q(64, 1)).expect("about 6 500 bits");
        assert_eq!(power(p2, &q(64, 1)), None);
        assert_eq!(binary(Op2::Div, q(1, 1), q(0, 1)), None);
        assert_eq!(binary(Op2::Sat, q(5, 1), q(2, 1)), Some(q(2, 1)));
        assert_eq!(binary(Op2::Sat, q(-5, 1), q(2, 1)), Some(q(-2, 1)));
    }
}
