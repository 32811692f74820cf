//! Printing in the spec's syntax, with the fewest parentheses that make
//! `parse` read the same term back.
//!
//! The printer walks the term with an explicit stack and writes into one
//! buffer: terms can be deep (long sums) and, as a DAG printed as a tree,
//! exponentially large, so it neither recurses nor keeps a string per
//! subterm, and it stops at [`MAX_PRINTED`].

use super::{ExprId, ExprPool, Node, Op1, Op2, Op3};

/// Printed text longer than this is cut (a shared DAG printed as a tree can
/// grow exponentially; the cut keeps `ctbt regions` bounded).
const MAX_PRINTED: usize = 1 << 20;

// Binding powers, as in the parser.
const OR: u8 = 1;
const AND: u8 = 2;
const NOT: u8 = 3;
const CMP: u8 = 4;
const SUM: u8 = 5;
const PRODUCT: u8 = 6;
const NEG: u8 = 7;
const POW: u8 = 8;
const ATOM: u8 = 9;

/// Work for the printer: a term to print where the context needs at least
/// the given binding power (else it is parenthesised), or fixed text.
enum Task {
    Term(ExprId, u8),
    Text(&'static str),
    /// A literal that is not a term of the pool (see [`signed_literal`]).
    Number(f64),
}

pub(super) fn to_string(pool: &ExprPool, e: ExprId) -> String {
    write(pool, e, &|_| None, false)
}

/// For reading: as [`to_string`], but a subterm that `name` names prints as
/// that name (a `define`'s, so messages keep what the user wrote; a name
/// must be an identifier: it binds tightest and needs no parentheses), and
/// `x - -4` prints `x + 4` (see [`signed_literal`]). The text reads back
/// to a term equal over the reals, not always to the same term.
pub(super) fn to_string_named<'a>(
    pool: &ExprPool,
    e: ExprId,
    name: &dyn Fn(ExprId) -> Option<&'a str>,
) -> String {
    write(pool, e, name, true)
}

fn write<'a>(
    pool: &ExprPool,
    e: ExprId,
    name: &dyn Fn(ExprId) -> Option<&'a str>,
    reading: bool,
) -> String {
    let mut out = String::new();
    let mut stack = vec![Task::Term(e, 0)];
    while let Some(task) = stack.pop() {
        if out.len() > MAX_PRINTED {
            cut(&mut out);
            break;
        }
        match task {
            Task::Text(s) => out.push_str(s),
            Task::Number(v) => out.push_str(&number(v)),
            Task::Term(t, _) if name(t).is_some_and(is_identifier) => {
                out.push_str(name(t).unwrap_or_default());
            }
            Task::Term(t, need) => {
                if power(pool, t) < need {
                    out.push('(');
                    stack.push(Task::Text(")"));
                }
                match signed_literal(pool, t).filter(|_| reading) {
                    Some(SignedLiteral {
                        left: a,
                        operator: sym,
                        magnitude: v,
                    }) => {
                        let (left, _) = needs(Op2::Sub);
                        stack.extend([Task::Number(v), Task::Text(sym), Task::Term(a, left)]);
                    }
                    None => emit(pool, t, &mut out, &mut stack),
                }
            }
        }
    }
    out
}

/// A sum printed with the other sign (see [`signed_literal`]).
struct SignedLiteral {
    left: ExprId,
    /// ` + ` or ` - `.
    operator: &'static str,
    /// |n|.
    magnitude: f64,
}

/// `a - n` or `a + n` with a negative literal n (`omega - -4`, which a
/// surface `omega >= -4` becomes): the left operand, the operator that
/// reads better and |n| (`omega + 4`). Same power (a sum), same value.
fn signed_literal(pool: &ExprPool, t: ExprId) -> Option<SignedLiteral> {
    let Node::Binary(op @ (Op2::Add | Op2::Sub), a, b) = pool.node(t) else {
        return None;
    };
    let Node::Num(n) = pool.node(*b) else {
        return None;
    };
    if n.0.is_nan() || n.0 >= 0.0 {
        return None;
    }
    let sym = if *op == Op2::Sub { " + " } else { " - " };
    Some(SignedLiteral {
        left: *a,
        operator: sym,
        magnitude: -n.0,
    })
}

/// `need`, `x_1`: a name that prints as an atom.
fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_alphabetic() || c == '_')
        && chars.all(|c| c.is_alphanumeric() || c == '_')
}

/// Truncates `out` to [`MAX_PRINTED`] bytes at a character boundary.
fn cut(out: &mut String) {
    let mut end = MAX_PRINTED;
    while !out.is_char_boundary(end) {
        end -= 1;
    }
    out.truncate(end);
    out.push('…');
}

/// How tightly the printed form of `t` binds.
fn power(pool: &ExprPool, t: ExprId) -> u8 {
    match pool.node(t) {
        // A negative literal prints with a leading `-` (so does -0.0).
        Node::Num(n) if n.0.is_sign_negative() => NEG,
        Node::Num(_) | Node::Bool(_) | Node::Var(_) => ATOM,
        Node::Unary(Op1::Neg, _) => NEG,
        Node::Unary(Op1::Not, _) => NOT,
        Node::Unary(..) | Node::Ternary(..) => ATOM,
        Node::Binary(op, ..) => binary_power(*op),
        Node::And(_) => AND,
        Node::Or(_) => OR,
    }
}

fn binary_power(op: Op2) -> u8 {
    match op {
        Op2::Add | Op2::Sub => SUM,
        Op2::Mul | Op2::Div => PRODUCT,
        Op2::Pow => POW,
        o if o.is_comparison() => CMP,
        _ => ATOM,
    }
}

/// Writes the head of `t` and schedules its operands; tasks pop in
/// reverse, so they are pushed last first.
fn emit(pool: &ExprPool, t: ExprId, out: &mut String, stack: &mut Vec<Task>) {
    match pool.node(t) {
        Node::Num(n) => out.push_str(&number(n.0)),
        Node::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        Node::Var(v) => out.push_str(&pool.var(*v).name),
        Node::Unary(Op1::Neg, a) => {
            out.push('-');
            stack.push(Task::Term(*a, NEG));
        }
        Node::Unary(Op1::Not, a) => {
            out.push_str("not ");
            stack.push(Task::Term(*a, NOT));
        }
        Node::Unary(op, a) => call(unary_name(*op), &[*a], out, stack),
        Node::Binary(op, a, b) => match syntax(*op) {
            Syntax::Infix(sym) => {
                let (left, right) = needs(*op);
                stack.extend([Task::Term(*b, right), Task::Text(sym), Task::Term(*a, left)]);
            }
            Syntax::Call(name) => call(name, &[*a, *b], out, stack),
        },
        Node::Ternary(op, a, b, c) => call(
            if *op == Op3::If { "if" } else { "clamp" },
            &[*a, *b, *c],
            out,
            stack,
        ),
        Node::And(ts) => junction(ts, " and ", NOT, stack),
        Node::Or(ts) => junction(ts, " or ", AND, stack),
    }
}

fn call(name: &str, args: &[ExprId], out: &mut String, stack: &mut Vec<Task>) {
    out.push_str(name);
    out.push('(');
    stack.push(Task::Text(")"));
    for (k, a) in args.iter().enumerate().rev() {
        stack.push(Task::Term(*a, 0));
        if k > 0 {
            stack.push(Task::Text(", "));
        }
    }
}

fn junction(terms: &[ExprId], sep: &'static str, need: u8, stack: &mut Vec<Task>) {
    for (k, t) in terms.iter().enumerate().rev() {
        stack.push(Task::Term(*t, need));
        if k > 0 {
            stack.push(Task::Text(sep));
        }
    }
}

/// Shortest text that reads back to the same f64 (Rust's `{}` and `{:e}`
/// both print the shortest round-tripping digits).
fn number(v: f64) -> String {
    let plain = format!("{v}");
    let exp = format!("{v:e}");
    if plain.len() <= exp.len() + 2 {
        plain
    } else {
        exp
    }
}

fn unary_name(op: Op1) -> &'static str {
    match op {
        Op1::Sin => "sin",
        Op1::Cos => "cos",
        Op1::Tan => "tan",
        Op1::Exp => "exp",
        Op1::Log => "log",
        Op1::Sqrt => "sqrt",
        Op1::Abs => "abs",
        Op1::Sgn => "sgn",
        // Printed as prefix operators by `emit`.
        Op1::Neg => "-",
        Op1::Not => "not",
    }
}

/// How a binary operator prints: infix (with its spaced symbol) or as a call.
enum Syntax {
    Infix(&'static str),
    Call(&'static str),
}

fn syntax(op: Op2) -> Syntax {
    use Syntax::{Call, Infix};
    match op {
        Op2::Add => Infix(" + "),
        Op2::Sub => Infix(" - "),
        Op2::Mul => Infix(" * "),
        Op2::Div => Infix(" / "),
        Op2::Pow => Infix("^"),
        Op2::Lt => Infix(" < "),
        Op2::Le => Infix(" <= "),
        Op2::Gt => Infix(" > "),
        Op2::Ge => Infix(" >= "),
        Op2::Eq => Infix(" == "),
        Op2::Ne => Infix(" != "),
        Op2::Min => Call("min"),
        Op2::Max => Call("max"),
        Op2::Atan2 => Call("atan2"),
        Op2::Sat => Call("sat"),
    }
}

/// The binding power each operand of an infix operator needs: the left one
/// at the operator's own power (left associative), the right one tighter;
/// `^` the other way round (right associative, signed exponent).
fn needs(op: Op2) -> (u8, u8) {
    match op {
        Op2::Pow => (ATOM, NEG),
        o if o.is_comparison() => (SUM, SUM),
        o => {
            let p = binary_power(o);
            (p, p + 1)
        }
    }
}
