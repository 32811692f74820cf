//! The expression parser: precedence climbing over a hand-written lexer,
//! type-checking as it builds, so every error has a column.
//!
//! Grammar, loosest first: `or`/`||`, `and`/`&&`, `not`/`!`, one comparison
//! (`< <= > >= == !=`, not chained), `+ -`, `* /`, unary `-`, `^` (right
//! associative, binds tighter than unary minus: `-x^2` is `-(x^2)`), atoms.

use super::{ExprId, ExprPool, Op1, Op2, Op3, Type, VarId};

/// The deepest nesting (parentheses, unary operators, call arguments) the
/// parser accepts. Deeper input is refused, never a stack overflow.
pub const MAX_NESTING: usize = 256;
/// The longest expression text accepted, in bytes.
pub const MAX_LENGTH: usize = 1 << 20;

/// What a name stands for, as decided by the caller (the spec layer).
pub enum Resolved {
    Var(VarId),
    Term(ExprId),
    /// Known, but not allowed here; the string says why and what to do.
    Forbidden(String),
    Unknown,
}

/// Name resolution for [`parse`].
pub trait Resolve {
    fn resolve(&self, name: &str) -> Resolved;
    /// Names that could have been meant, for "did you mean" suggestions.
    fn candidates(&self) -> Vec<String>;
}

/// A parse or type error at a column of the expression text.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("column {column}: {message}")]
pub struct ParseError {
    /// 1-based column, counted in characters.
    pub column: usize,
    /// Width of the offending text, in characters (at least 1).
    pub width: usize,
    pub message: String,
    pub help: Option<String>,
}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Num(f64),
    Ident(String),
    Op(&'static str),
    LParen,
    RParen,
    Comma,
    End,
}

#[derive(Clone, Debug)]
struct Token {
    tok: Tok,
    /// Character offset and width.
    at: usize,
    width: usize,
}

const OPERATORS: [&str; 17] = [
    "<=", ">=", "==", "!=", "&&", "||", "**", "<", ">", "+", "-", "*", "/", "^", "!", "=", "&",
];

fn lex(src: &str) -> Result<Vec<Token>, ParseError> {
    let chars: Vec<char> = src.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        let start = i;
        let tok = if c.is_ascii_digit() || (c == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit())) {
            i = scan_number(&chars, i);
            let text: String = chars[start..i].iter().collect();
            let v: f64 = text.parse().map_err(|_| err(start, i - start, format!("`{text}` is not a number"), None))?;
            if !v.is_finite() {
                return Err(err(start, i - start, format!("`{text}` is too large for a 64-bit float"), Some("use a smaller exponent".into())));
            }
            Tok::Num(v)
        } else if c.is_alphabetic() || c == '_' {
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            Tok::Ident(chars[start..i].iter().collect())
        } else if c == '(' {
            i += 1;
            Tok::LParen
        } else if c == ')' {
            i += 1;
            Tok::RParen
        } else if c == ',' {
            i += 1;
            Tok::Comma
        } else {
            let rest: String = chars[i..(i + 2).min(chars.len())].iter().collect();
            let op = OPERATORS
                .iter()
                .find(|op| rest.starts_with(**op))
                .ok_or_else(|| err(i, 1, format!("unexpected character `{c}`"), None))?;
            i += op.chars().count();
            match *op {
                "=" => return Err(err(start, 1, "`=` is not an operator".into(), Some("write `==` to compare".into()))),
                "&" => return Err(err(start, 1, "`&` is not an operator".into(), Some("write `and` or `&&`".into()))),
                "**" => return Err(err(start, 2, "`**` is not an operator".into(), Some("write `^` for powers".into()))),
                _ => Tok::Op(op),
            }
        };
        out.push(Token { tok, at: start, width: i - start });
    }
    out.push(Token { tok: Tok::End, at: chars.len(), width: 1 });
    Ok(out)
}

fn scan_number(chars: &[char], mut i: usize) -> usize {
    let digits = |i: &mut usize| {
        while *i < chars.len() && chars[*i].is_ascii_digit() {
            *i += 1;
        }
    };
    digits(&mut i);
    if chars.get(i) == Some(&'.') {
        i += 1;
        digits(&mut i);
    }
    if matches!(chars.get(i), Some('e') | Some('E')) {
        let mut j = i + 1;
        if matches!(chars.get(j), Some('+') | Some('-')) {
            j += 1;
        }
        if chars.get(j).is_some_and(|d| d.is_ascii_digit()) {
            i = j;
            digits(&mut i);
        }
    }
    i
}

fn err(at: usize, width: usize, message: String, help: Option<String>) -> ParseError {
    ParseError { column: at + 1, width: width.max(1), message, help }
}

/// Parses `src` into `pool`, resolving names with `names`, and checks that
/// the result has type `expect`.
pub fn parse(src: &str, pool: &mut ExprPool, names: &dyn Resolve, expect: Type) -> Result<ExprId, ParseError> {
    if src.len() > MAX_LENGTH {
        return Err(err(0, 1, format!("expression is {} bytes long; the limit is {MAX_LENGTH}", src.len()), None));
    }
    let tokens = lex(src)?;
    let mut p = Parser { tokens, pos: 0, depth: 0, pool, names };
    let start = p.peek().at;
    let (e, ty) = p.expr(0)?;
    if p.peek().tok != Tok::End {
        let t = p.peek().clone();
        return Err(err(t.at, t.width, format!("unexpected {} after the end of the expression", describe(&t.tok)), None));
    }
    if ty != expect {
        let width = p.tokens.last().map_or(1, |t| t.at.saturating_sub(start));
        let help = match expect {
            Type::Boolean => "a predicate must be a condition, e.g. `x <= 1`",
            Type::Number => "a control or dynamics must be a number, e.g. `if(x > 0, 1, -1)`",
        };
        return Err(err(start, width, format!("expected {expect}, found {ty}"), Some(help.into())));
    }
    Ok(e)
}

struct Parser<'a> {
    tokens: Vec<Token>,
    pos: usize,
    depth: usize,
    pool: &'a mut ExprPool,
    names: &'a dyn Resolve,
}

/// Binary operators by binding power (higher binds tighter).
fn infix(tok: &Tok) -> Option<(u8, Infix)> {
    let Tok::Op(op) = tok else {
        return match tok {
            Tok::Ident(w) if w == "or" => Some((1, Infix::Or)),
            Tok::Ident(w) if w == "and" => Some((2, Infix::And)),
            _ => None,
        };
    };
    Some(match *op {
        "||" => (1, Infix::Or),
        "&&" => (2, Infix::And),
        "<" => (4, Infix::Arith(Op2::Lt)),
        "<=" => (4, Infix::Arith(Op2::Le)),
        ">" => (4, Infix::Arith(Op2::Gt)),
        ">=" => (4, Infix::Arith(Op2::Ge)),
        "==" => (4, Infix::Arith(Op2::Eq)),
        "!=" => (4, Infix::Arith(Op2::Ne)),
        "+" => (5, Infix::Arith(Op2::Add)),
        "-" => (5, Infix::Arith(Op2::Sub)),
        "*" => (6, Infix::Arith(Op2::Mul)),
        "/" => (6, Infix::Arith(Op2::Div)),
        "^" => (8, Infix::Arith(Op2::Pow)),
        _ => return None,
    })
}

#[derive(Clone, Copy)]
enum Infix {
    Or,
    And,
    Arith(Op2),
}

/// Binding power of prefix `not` (above `and`) and unary minus (above `*`).
const NOT_POWER: u8 = 3;
const NEG_POWER: u8 = 7;

fn describe(t: &Tok) -> String {
    match t {
        Tok::Num(v) => format!("number `{v}`"),
        Tok::Ident(s) => format!("name `{s}`"),
        Tok::Op(o) => format!("`{o}`"),
        Tok::LParen => "`(`".into(),
        Tok::RParen => "`)`".into(),
        Tok::Comma => "`,`".into(),
        Tok::End => "end of expression".into(),
    }
}

type Typed = (ExprId, Type);

impl Parser<'_> {
    fn peek(&self) -> &Token {
        &self.tokens[self.pos]
    }

    fn next(&mut self) -> Token {
        let t = self.tokens[self.pos].clone();
        if self.pos + 1 < self.tokens.len() {
            self.pos += 1;
        }
        t
    }

    fn enter(&mut self, at: &Token) -> Result<(), ParseError> {
        self.depth += 1;
        if self.depth > MAX_NESTING {
            return Err(err(at.at, at.width, format!("expression nests deeper than {MAX_NESTING} levels"), Some("split it with `define`".into())));
        }
        Ok(())
    }

    fn expr(&mut self, min_power: u8) -> Result<Typed, ParseError> {
        let first = self.peek().clone();
        self.enter(&first)?;
        let mut lhs = self.prefix()?;
        let mut compared = false;
        loop {
            let t = self.peek().clone();
            let Some((power, op)) = infix(&t.tok) else { break };
            if power < min_power || (power == min_power && !matches!(op, Infix::Arith(Op2::Pow))) {
                break;
            }
            if power == 4 && compared {
                return Err(err(t.at, t.width, "comparisons cannot be chained".into(), Some("write `a < b and b < c`".into())));
            }
            self.next();
            // `^` is right associative and its exponent may carry a sign.
            let rhs = if matches!(op, Infix::Arith(Op2::Pow)) { self.expr(NEG_POWER)? } else { self.expr(power + 1)? };
            lhs = self.apply(op, lhs, rhs, &first, &t)?;
            compared |= power == 4;
        }
        self.depth -= 1;
        Ok(lhs)
    }

    fn apply(&mut self, op: Infix, lhs: Typed, rhs: Typed, first: &Token, at: &Token) -> Result<Typed, ParseError> {
        match op {
            Infix::Or | Infix::And => {
                self.want(lhs, Type::Boolean, first, "the left side of a logical operator")?;
                self.want(rhs, Type::Boolean, at, "the right side of a logical operator")?;
                let e = if matches!(op, Infix::Or) { self.pool.or([lhs.0, rhs.0]) } else { self.pool.and([lhs.0, rhs.0]) };
                Ok((e, Type::Boolean))
            }
            Infix::Arith(o) => {
                self.want(lhs, Type::Number, first, "the left side of an arithmetic or comparison operator")?;
                self.want(rhs, Type::Number, at, "the right side of an arithmetic or comparison operator")?;
                let e = self.pool.binary(o, lhs.0, rhs.0);
                Ok((e, if o.is_comparison() { Type::Boolean } else { Type::Number }))
            }
        }
    }

    fn want(&self, got: Typed, ty: Type, at: &Token, role: &str) -> Result<(), ParseError> {
        if got.1 == ty {
            return Ok(());
        }
        let help = match ty {
            Type::Boolean => "compare it, e.g. `x > 0`",
            Type::Number => "use `if(c, a, b)` to turn a condition into a number",
        };
        Err(err(at.at, at.width, format!("{role} must be {ty}, found {}", got.1), Some(help.into())))
    }

    fn prefix(&mut self) -> Result<Typed, ParseError> {
        let t = self.next();
        match &t.tok {
            Tok::Num(v) => Ok((self.pool.num(*v), Type::Number)),
            Tok::Op("-") => {
                let a = self.expr(NEG_POWER)?;
                self.want(a, Type::Number, &t, "the operand of unary `-`")?;
                Ok((self.pool.unary(Op1::Neg, a.0), Type::Number))
            }
            Tok::Op("!") => self.negation(&t),
            Tok::Ident(w) if w == "not" => self.negation(&t),
            Tok::Ident(w) if w == "true" || w == "false" => Ok((self.pool.bool(w == "true"), Type::Boolean)),
            Tok::Ident(name) if self.peek().tok == Tok::LParen => self.call(name.clone(), &t),
            Tok::Ident(name) => self.name(name, &t),
            Tok::LParen => {
                let inner = self.expr(0)?;
                self.expect(Tok::RParen, "`)` to close the `(`")?;
                Ok(inner)
            }
            other => Err(err(t.at, t.width, format!("expected a number, a name or `(`, found {}", describe(other)), None)),
        }
    }

    fn negation(&mut self, t: &Token) -> Result<Typed, ParseError> {
        let a = self.expr(NOT_POWER)?;
        self.want(a, Type::Boolean, t, "the operand of `not`")?;
        Ok((self.pool.not(a.0), Type::Boolean))
    }

    fn expect(&mut self, tok: Tok, what: &str) -> Result<(), ParseError> {
        let t = self.next();
        if t.tok == tok {
            Ok(())
        } else {
            Err(err(t.at, t.width, format!("expected {what}, found {}", describe(&t.tok)), None))
        }
    }

    fn name(&mut self, name: &str, t: &Token) -> Result<Typed, ParseError> {
        match self.names.resolve(name) {
            Resolved::Var(v) => Ok((self.pool.var_ref(v), Type::Number)),
            Resolved::Term(e) => Ok((e, self.pool.ty(e))),
            Resolved::Forbidden(why) => Err(err(t.at, t.width, format!("`{name}` cannot be used here: {why}"), None)),
            Resolved::Unknown => {
                let mut known = self.names.candidates();
                known.extend(FUNCTIONS.iter().map(|(f, _)| f.to_string()));
                let help = suggest(name, &known).map(|s| format!("did you mean `{s}`?"));
                Err(err(t.at, t.width, format!("unknown name `{name}`"), help))
            }
        }
    }

    fn call(&mut self, name: String, t: &Token) -> Result<Typed, ParseError> {
        let Some(&(_, arity)) = FUNCTIONS.iter().find(|(f, _)| *f == name) else {
            let known: Vec<String> = FUNCTIONS.iter().map(|(f, _)| f.to_string()).collect();
            let help = suggest(&name, &known).map(|s| format!("did you mean `{s}`?"));
            return Err(err(t.at, t.width, format!("unknown function `{name}`"), help));
        };
        self.enter(t)?;
        self.next(); // (
        let mut args = Vec::new();
        if self.peek().tok != Tok::RParen {
            loop {
                args.push((self.expr(0)?, self.peek().clone()));
                if self.peek().tok == Tok::Comma {
                    self.next();
                    continue;
                }
                break;
            }
        }
        self.expect(Tok::RParen, "`,` or `)` in the argument list")?;
        self.depth -= 1;
        if args.len() != arity {
            return Err(err(t.at, t.width, format!("`{name}` takes {arity} argument{}, found {}", if arity == 1 { "" } else { "s" }, args.len()), Some(format!("call it as `{}`", signature(&name)))));
        }
        let is_if = name == "if";
        for (k, ((_, ty), _)) in args.iter().enumerate() {
            let want = if is_if && k == 0 { Type::Boolean } else { Type::Number };
            if !(is_if && k > 0) && *ty != want {
                return Err(err(t.at, t.width, format!("argument {} of `{name}` must be {want}, found {ty}", k + 1), Some(format!("call it as `{}`", signature(&name)))));
            }
        }
        let a: Vec<ExprId> = args.iter().map(|((e, _), _)| *e).collect();
        if is_if {
            let (tb, fb) = (args[1].0 .1, args[2].0 .1);
            if tb != fb {
                return Err(err(t.at, t.width, format!("the branches of `if` must have one type, found {tb} and {fb}"), None));
            }
            return Ok((self.pool.ternary(Op3::If, a[0], a[1], a[2]), tb));
        }
        let e = match name.as_str() {
            "sin" => self.pool.unary(Op1::Sin, a[0]),
            "cos" => self.pool.unary(Op1::Cos, a[0]),
            "tan" => self.pool.unary(Op1::Tan, a[0]),
            "exp" => self.pool.unary(Op1::Exp, a[0]),
            "log" => self.pool.unary(Op1::Log, a[0]),
            "sqrt" => self.pool.unary(Op1::Sqrt, a[0]),
            "abs" => self.pool.unary(Op1::Abs, a[0]),
            "sgn" => self.pool.unary(Op1::Sgn, a[0]),
            "min" => self.pool.binary(Op2::Min, a[0], a[1]),
            "max" => self.pool.binary(Op2::Max, a[0], a[1]),
            "atan2" => self.pool.binary(Op2::Atan2, a[0], a[1]),
            "sat" => self.pool.binary(Op2::Sat, a[0], a[1]),
            _ => self.pool.ternary(Op3::Clamp, a[0], a[1], a[2]),
        };
        Ok((e, Type::Number))
    }
}

/// The functions of the expression language and their arities.
pub(crate) const FUNCTIONS: [(&str, usize); 14] = [
    ("sin", 1),
    ("cos", 1),
    ("tan", 1),
    ("exp", 1),
    ("log", 1),
    ("sqrt", 1),
    ("abs", 1),
    ("sgn", 1),
    ("min", 2),
    ("max", 2),
    ("atan2", 2),
    ("sat", 2),
    ("clamp", 3),
    ("if", 3),
];

fn signature(name: &str) -> String {
    match name {
        "min" | "max" => format!("{name}(a, b)"),
        "atan2" => "atan2(y, x)".into(),
        "sat" => "sat(x, m)".into(),
        "clamp" => "clamp(x, lo, hi)".into(),
        "if" => "if(condition, then, else)".into(),
        _ => format!("{name}(x)"),
    }
}

/// The closest known name, if one is close enough to be a likely typo.
pub fn suggest(name: &str, known: &[String]) -> Option<String> {
    known
        .iter()
        .map(|k| (strsim::damerau_levenshtein(name, k), k))
        .filter(|(d, k)| *d <= 2.max(k.len() / 3) && *d < k.len().max(name.len()))
        .min_by_key(|(d, _)| *d)
        .map(|(_, k)| k.clone())
}
