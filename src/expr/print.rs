//! Printing in the spec's syntax, with the fewest parentheses that make
//! `parse` read the same term back.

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

pub(super) fn to_string(pool: &ExprPool, e: ExprId) -> String {
    let mut done: std::collections::HashMap<ExprId, (String, u8)> = Default::default();
    for t in pool.topological(&[e]) {
        let get = |c: &ExprId, need: u8| -> String {
            let (s, p) = &done[c];
            if *p < need {
                format!("({s})")
            } else {
                s.clone()
            }
        };
        let printed = match pool.node(t) {
            Node::Num(n) => (number(n.0), if n.0.is_sign_negative() { NEG } else { ATOM }),
            Node::Bool(b) => (b.to_string(), ATOM),
            Node::Var(v) => (pool.var(*v).name.clone(), ATOM),
            Node::Unary(Op1::Neg, a) => (format!("-{}", get(a, NEG)), NEG),
            Node::Unary(Op1::Not, a) => (format!("not {}", get(a, NOT)), NOT),
            Node::Unary(op, a) => (format!("{}({})", unary_name(*op), get(a, 0)), ATOM),
            Node::Binary(op, a, b) => binary(*op, get(a, left_need(*op)), get(b, right_need(*op))),
            Node::Ternary(op, a, b, c) => {
                let name = if *op == Op3::If { "if" } else { "clamp" };
                (format!("{name}({}, {}, {})", get(a, 0), get(b, 0), get(c, 0)), ATOM)
            }
            Node::And(ts) => (join(ts.iter().map(|c| get(c, NOT)), " and "), AND),
            Node::Or(ts) => (join(ts.iter().map(|c| get(c, AND)), " or "), OR),
        };
        let printed = if printed.0.len() > MAX_PRINTED { (format!("{}…", &printed.0[..printed.0.floor_char_boundary(MAX_PRINTED)]), printed.1) } else { printed };
        done.insert(t, printed);
    }
    done.remove(&e).map(|(s, _)| s).unwrap_or_default()
}

fn join(parts: impl Iterator<Item = String>, sep: &str) -> String {
    parts.collect::<Vec<_>>().join(sep)
}

/// Shortest text that reads back to the same f64.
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
        Op1::Neg | Op1::Not => unreachable!("printed as operators"),
    }
}

fn left_need(op: Op2) -> u8 {
    match op {
        Op2::Add | Op2::Sub => SUM,
        Op2::Mul | Op2::Div => PRODUCT,
        Op2::Pow => ATOM,
        o if o.is_comparison() => SUM,
        _ => 0,
    }
}

fn right_need(op: Op2) -> u8 {
    match op {
        Op2::Add | Op2::Sub => PRODUCT,
        Op2::Mul | Op2::Div => NEG,
        Op2::Pow => NEG,
        o if o.is_comparison() => SUM,
        _ => 0,
    }
}

fn binary(op: Op2, a: String, b: String) -> (String, u8) {
    let infix = |sym: &str, p: u8| (format!("{a} {sym} {b}"), p);
    match op {
        Op2::Add => infix("+", SUM),
        Op2::Sub => infix("-", SUM),
        Op2::Mul => infix("*", PRODUCT),
        Op2::Div => infix("/", PRODUCT),
        Op2::Pow => (format!("{a}^{b}"), POW),
        Op2::Lt => infix("<", CMP),
        Op2::Le => infix("<=", CMP),
        Op2::Gt => infix(">", CMP),
        Op2::Ge => infix(">=", CMP),
        Op2::Eq => infix("==", CMP),
        Op2::Ne => infix("!=", CMP),
        Op2::Min => (format!("min({a}, {b})"), ATOM),
        Op2::Max => (format!("max({a}, {b})"), ATOM),
        Op2::Atan2 => (format!("atan2({a}, {b})"), ATOM),
        Op2::Sat => (format!("sat({a}, {b})"), ATOM),
    }
}
