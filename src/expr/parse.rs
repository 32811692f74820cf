//! The expression parser: operator precedence over a hand-written lexer,
//! type-checking as it builds, so every error has a column. It keeps its
//! pending operators on a heap stack (`Frame`s) rather than recursing, so
//! no input can overflow the thread's stack; [`MAX_NESTING`] bounds the work.
//!
//! Grammar, loosest first: `or`/`||`, `and`/`&&`, `not`/`!`, one comparison
//! (`< <= > >= == !=`, not chained), `+ -`, `* /`, unary `-`, `^` (right
//! associative, binds tighter than unary minus: `-x^2` is `-(x^2)`, and its
//! exponent may carry a sign: `x^-2`), atoms.

use super::compile::{eval1, eval2, eval3};
use super::{ExprId, ExprPool, Op1, Op2, Op3, Type, VarId, VarKind};

/// The deepest nesting the parser accepts: each parenthesis, function call,
/// unary `-`/`not` and exponent opens one level. Deeper input is refused,
/// never a stack overflow.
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
    /// The value of a name that resolves to a constant term (a define of
    /// parameters and literals), so constant subexpressions that use it can
    /// be checked for finiteness. `None` when unknown or not constant.
    fn value(&self, _name: &str) -> Option<f64> {
        None
    }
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

// Longer operators first: the lexer takes the first that matches.
const OPERATORS: [&str; 18] = [
    "<=", ">=", "==", "!=", "&&", "||", "**", "<", ">", "+", "-", "*", "/", "^", "!", "=", "&", "|",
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
        let tok = if c.is_ascii_digit()
            || (c == '.' && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit()))
        {
            i = scan_number(&chars, i);
            number(&chars[start..i], start)?
        } else if c.is_alphabetic() || c == '_' {
            while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            Tok::Ident(chars[start..i].iter().collect())
        } else if let Some(tok) = punctuation(c) {
            i += 1;
            tok
        } else {
            let op = operator(&chars, i)?;
            i += op.chars().count();
            Tok::Op(op)
        };
        out.push(Token {
            tok,
            at: start,
            width: i - start,
        });
    }
    out.push(Token {
        tok: Tok::End,
        at: chars.len(),
        width: 1,
    });
    Ok(out)
}

fn punctuation(c: char) -> Option<Tok> {
    match c {
        '(' => Some(Tok::LParen),
        ')' => Some(Tok::RParen),
        ',' => Some(Tok::Comma),
        _ => None,
    }
}

/// The operator at `chars[i]`; the look-alikes of other languages are
/// refused here with the spelling this language uses.
fn operator(chars: &[char], i: usize) -> Result<&'static str, ParseError> {
    let rest: String = chars[i..(i + 2).min(chars.len())].iter().collect();
    let Some(op) = OPERATORS.iter().find(|op| rest.starts_with(**op)) else {
        return Err(err(
            i,
            1,
            format!("unexpected character `{}`", chars[i]),
            None,
        ));
    };
    let refuse = |what: &str, help: &str| {
        Err(err(
            i,
            op.chars().count(),
            format!("`{what}` is not an operator"),
            Some(help.into()),
        ))
    };
    match *op {
        "=" => refuse("=", "write `==` to compare"),
        "&" => refuse("&", "write `and` or `&&`"),
        "|" => refuse("|", "write `or` or `||`"),
        "**" => refuse("**", "write `^` for powers"),
        _ => Ok(op),
    }
}

/// The value of a numeric literal. Literals must survive as written: one
/// that overflows to infinity or underflows to zero is refused rather than
/// silently changed.
fn number(text: &[char], at: usize) -> Result<Tok, ParseError> {
    let s: String = text.iter().collect();
    let width = text.len();
    let v: f64 = s
        .parse()
        .map_err(|_| err(at, width, format!("`{s}` is not a number"), None))?;
    if !v.is_finite() {
        return Err(err(
            at,
            width,
            format!("`{s}` is too large for a 64-bit float"),
            Some("use a smaller exponent".into()),
        ));
    }
    let mantissa = s.split(['e', 'E']).next().unwrap_or_default();
    if v == 0.0 && mantissa.chars().any(|c| ('1'..='9').contains(&c)) {
        return Err(err(
            at,
            width,
            format!("`{s}` is too small for a 64-bit float (it would be 0)"),
            Some("write `0` or use a larger exponent".into()),
        ));
    }
    Ok(Tok::Num(v))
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
    ParseError {
        column: at + 1,
        width: width.max(1),
        message,
        help,
    }
}

/// Parses `src` into `pool`, resolving names with `names`, and checks that
/// the result has type `expect`.
pub fn parse(
    src: &str,
    pool: &ExprPool,
    names: &dyn Resolve,
    expect: Type,
) -> Result<ExprId, ParseError> {
    let (e, ty) = parse_typed(src, pool, names)?;
    check_type(src, ty, expect)?;
    Ok(e)
}

/// [`parse`], and refuses constant subexpressions that are not finite
/// (see [`parse_value`]). The spec layer parses every expression this way.
pub fn parse_strict(
    src: &str,
    pool: &ExprPool,
    names: &dyn Resolve,
    expect: Type,
) -> Result<ExprId, ParseError> {
    let ParsedValue { term, ty, .. } = parse_value(src, pool, names)?;
    check_type(src, ty, expect)?;
    Ok(term)
}

fn check_type(src: &str, ty: Type, expect: Type) -> Result<(), ParseError> {
    if ty != expect {
        // Point at the whole expression, leading and trailing blanks excluded.
        let at = src.chars().take_while(|c| c.is_whitespace()).count();
        let width = src.trim().chars().count();
        let help = match expect {
            Type::Boolean => "a predicate must be a condition, e.g. `x <= 1`",
            Type::Number => "a control or dynamics must be a number, e.g. `if(x > 0, 1, -1)`",
        };
        return Err(err(
            at,
            width,
            format!("expected {expect}, found {ty}"),
            Some(help.into()),
        ));
    }
    Ok(())
}

/// Parses `src` into `pool` and returns the term with its type. Constant
/// subexpressions may be non-finite here (`1e300 * 1e300` is a term); use
/// [`parse_value`] or [`parse_strict`] to refuse them.
pub fn parse_typed(
    src: &str,
    pool: &ExprPool,
    names: &dyn Resolve,
) -> Result<(ExprId, Type), ParseError> {
    parse_operand(src, pool, names).map(|o| (o.e, o.ty))
}

/// A parsed expression with its type and, when constant, its value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParsedValue {
    pub term: ExprId,
    pub ty: Type,
    /// The value of a constant expression (literals, parameters and
    /// constant defines only; booleans are 1 or 0).
    pub value: Option<f64>,
}

/// [`parse_typed`], also returning the value of the expression when it is
/// constant (literals, parameters and constant defines only; booleans are
/// 1 or 0).
///
/// Every constant numeric subexpression must be finite: one that evaluates
/// to ±inf or NaN (`1e308*1e308`, `log(-1)`, `1/k` with `k = 0`) is an error
/// at its column. A branch of `if` that a constant condition never takes is
/// exempt (`if(k > 0, 1/k, 0)` with `k = 0` is fine).
pub fn parse_value(
    src: &str,
    pool: &ExprPool,
    names: &dyn Resolve,
) -> Result<ParsedValue, ParseError> {
    let done = parse_operand(src, pool, names)?;
    if let Some((span, v)) = done.bad {
        let text: String = src.chars().skip(span.at).take(span.width).collect();
        return Err(span.error(
            format!("`{text}` is a constant that evaluates to {v}, not a finite number"),
            Some(
                "check the parameters and literals it uses (a division by zero, log or sqrt of a negative number, an overflow)"
                    .into(),
            ),
        ));
    }
    Ok(ParsedValue {
        term: done.e,
        ty: done.ty,
        value: done.value,
    })
}

fn parse_operand(src: &str, pool: &ExprPool, names: &dyn Resolve) -> Result<Operand, ParseError> {
    if src.len() > MAX_LENGTH {
        return Err(err(
            0,
            1,
            format!(
                "expression is {} bytes long; the limit is {MAX_LENGTH}",
                src.len()
            ),
            None,
        ));
    }
    let tokens = lex(src)?;
    if tokens.len() == 1 {
        return Err(err(
            0,
            1,
            "the expression is empty".into(),
            Some("write a number, a name or a condition, e.g. `0` or `true`".into()),
        ));
    }
    let mut p = Parser {
        tokens,
        pos: 0,
        frames: Vec::new(),
        depth: 0,
        pool,
        names,
    };
    p.expression()
}

struct Parser<'a> {
    tokens: Vec<Token>,
    pos: usize,
    /// Work waiting for the operand being parsed. The parser keeps it on
    /// the heap instead of recursing, so no input can overflow the stack.
    frames: Vec<Frame>,
    /// Open nesting levels (see [`MAX_NESTING`]).
    depth: usize,
    pool: &'a ExprPool,
    names: &'a dyn Resolve,
}

// Binding powers, loosest first (higher binds tighter); `print.rs` uses the
// same table.
const OR: u8 = 1;
const AND: u8 = 2;
const NOT: u8 = 3;
const CMP: u8 = 4;
const SUM: u8 = 5;
const PRODUCT: u8 = 6;
const NEG: u8 = 7;
const POW: u8 = 8;

/// Binary operators with their binding power.
fn infix(tok: &Tok) -> Option<(u8, Infix)> {
    let Tok::Op(op) = tok else {
        return match tok {
            Tok::Ident(w) if w == "or" => Some((OR, Infix::Or)),
            Tok::Ident(w) if w == "and" => Some((AND, Infix::And)),
            _ => None,
        };
    };
    let arith = |power, op| Some((power, Infix::Arith(op)));
    match *op {
        "||" => Some((OR, Infix::Or)),
        "&&" => Some((AND, Infix::And)),
        "<" => arith(CMP, Op2::Lt),
        "<=" => arith(CMP, Op2::Le),
        ">" => arith(CMP, Op2::Gt),
        ">=" => arith(CMP, Op2::Ge),
        "==" => arith(CMP, Op2::Eq),
        "!=" => arith(CMP, Op2::Ne),
        "+" => arith(SUM, Op2::Add),
        "-" => arith(SUM, Op2::Sub),
        "*" => arith(PRODUCT, Op2::Mul),
        "/" => arith(PRODUCT, Op2::Div),
        "^" => arith(POW, Op2::Pow),
        _ => None,
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Infix {
    Or,
    And,
    Arith(Op2),
}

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

/// A stretch of the source, in characters.
#[derive(Clone, Copy, Debug)]
struct Span {
    at: usize,
    width: usize,
}

impl Span {
    fn of(t: &Token) -> Span {
        Span {
            at: t.at,
            width: t.width,
        }
    }

    /// From the start of `self` to the end of `end`.
    fn to(self, end: Span) -> Span {
        Span {
            at: self.at,
            width: (end.at + end.width).saturating_sub(self.at),
        }
    }

    fn error(self, message: String, help: Option<String>) -> ParseError {
        err(self.at, self.width, message, help)
    }
}

/// A parsed operand: its term, type and source text.
#[derive(Clone, Copy, Debug)]
struct Operand {
    e: ExprId,
    ty: Type,
    span: Span,
    /// A comparison outside parentheses: no comparison may follow it
    /// (`a < b < c` is refused rather than read as `(a < b) < c`).
    bare_comparison: bool,
    /// The value, when the operand is constant (booleans as 1 or 0).
    value: Option<f64>,
    /// The first constant numeric subexpression that is not finite.
    bad: Option<(Span, f64)>,
}

impl Operand {
    /// A built operand of type `ty` over `args`: constant when every
    /// argument is and `eval` gives its value; records the first argument's
    /// non-finite constant subexpression, else its own.
    fn built(
        e: ExprId,
        ty: Type,
        span: Span,
        args: &[Operand],
        eval: impl FnOnce(&[f64]) -> Option<f64>,
    ) -> Operand {
        let values: Option<Vec<f64>> = args.iter().map(|a| a.value).collect();
        let value = values.and_then(|v| eval(&v));
        let bad = args.iter().find_map(|a| a.bad).or(match value {
            Some(v) if ty == Type::Number && !v.is_finite() => Some((span, v)),
            _ => None,
        });
        Operand {
            e,
            ty,
            span,
            bare_comparison: false,
            value,
            bad,
        }
    }
}

/// An operator or bracket waiting for the operand being parsed.
enum Frame {
    /// `lhs op _` for an arithmetic or comparison operator.
    Infix { op: Op2, power: u8, lhs: Operand },
    /// `a and b and _` (or `or`): a run of one junction is built in one
    /// step, as building it pairwise would copy the flattened terms at
    /// every operator (quadratic in the length of the run).
    Junction {
        op: Infix,
        terms: Vec<ExprId>,
        first: Span,
        /// Constant values of the terms so far (None once one is not).
        values: Option<Vec<f64>>,
        bad: Option<(Span, f64)>,
    },
    /// `- _` or `not _`.
    Prefix { op: Op1, at: Span },
    /// `( _ )`.
    Group { open: Span },
    /// `name(args, _ )`.
    Call {
        name: String,
        at: Span,
        args: Vec<Operand>,
    },
}

impl Frame {
    /// Operators binding tighter than this extend the pending operand.
    fn min_power(&self) -> u8 {
        match self {
            // The exponent is parsed below `^` itself: `2^3^2` is `2^(3^2)`,
            // and it may carry a sign: `x^-2`.
            Frame::Infix { power: POW, .. } => NEG,
            // At the operator's own power: `a - b - c` is `(a - b) - c`.
            Frame::Infix { power, .. } => *power,
            Frame::Junction { op: Infix::Or, .. } => OR,
            Frame::Junction { .. } => AND,
            Frame::Prefix { op: Op1::Neg, .. } => NEG,
            Frame::Prefix { .. } => NOT,
            Frame::Group { .. } | Frame::Call { .. } => 0,
        }
    }

    /// Whether the frame opens a nesting level. Other infix frames need no
    /// count: between two levels they stack only in strictly rising power,
    /// so the frame stack stays within a constant factor of the limit.
    fn nests(&self) -> bool {
        match self {
            Frame::Infix { power, .. } => *power == POW,
            Frame::Junction { .. } => false,
            _ => true,
        }
    }
}

/// The terms of a junction before its last one (see [`Frame::Junction`]).
struct JunctionTerms {
    terms: Vec<ExprId>,
    values: Option<Vec<f64>>,
    bad: Option<(Span, f64)>,
}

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

    fn push(&mut self, frame: Frame, at: Span) -> Result<(), ParseError> {
        if frame.nests() {
            if self.depth >= MAX_NESTING {
                return Err(at.error(
                    format!("expression nests deeper than {MAX_NESTING} levels"),
                    Some("split it with `define`".into()),
                ));
            }
            self.depth += 1;
        }
        self.frames.push(frame);
        Ok(())
    }

    fn pop(&mut self) -> Option<Frame> {
        let frame = self.frames.pop()?;
        if frame.nests() {
            self.depth -= 1;
        }
        Some(frame)
    }

    /// The whole expression: operands alternate with the operators and
    /// brackets they complete.
    fn expression(&mut self) -> Result<Operand, ParseError> {
        loop {
            let a = self.operand()?;
            if let Some(done) = self.reduce(a)? {
                return Ok(done);
            }
        }
    }

    /// Reads prefix operators, `(` and `name(` (pushing a frame for each)
    /// up to the first atom.
    fn operand(&mut self) -> Result<Operand, ParseError> {
        loop {
            let t = self.next();
            let at = Span::of(&t);
            let frame = match &t.tok {
                Tok::Op("-") => Frame::Prefix { op: Op1::Neg, at },
                Tok::Op("!") => Frame::Prefix { op: Op1::Not, at },
                Tok::Ident(w) if w == "not" => Frame::Prefix { op: Op1::Not, at },
                Tok::LParen => Frame::Group { open: at },
                Tok::Ident(name) if self.peek().tok == Tok::LParen => self.open_call(name, at)?,
                _ => return self.atom(&t),
            };
            self.push(frame, at)?;
        }
    }

    fn atom(&mut self, t: &Token) -> Result<Operand, ParseError> {
        let at = Span::of(t);
        let (e, ty, value) = match &t.tok {
            Tok::Num(v) => (self.pool.num(*v), Type::Number, Some(*v)),
            Tok::Ident(w) if w == "true" || w == "false" => (
                self.pool.bool(w == "true"),
                Type::Boolean,
                Some(f64::from(u8::from(w == "true"))),
            ),
            Tok::Ident(w) if w == "and" || w == "or" => {
                return Err(at.error(format!("`{w}` needs an operand before it"), None))
            }
            Tok::Ident(name) => {
                let (e, ty) = self.name(name, at)?;
                let value = match self.pool.node(e) {
                    super::Node::Num(n) => Some(n.0),
                    super::Node::Bool(b) => Some(f64::from(u8::from(*b))),
                    super::Node::Var(v) => match self.pool.var(*v).kind {
                        VarKind::Param(x) => Some(x),
                        _ => None,
                    },
                    _ => self.names.value(name),
                };
                (e, ty, value)
            }
            other => {
                return Err(at.error(
                    format!(
                        "expected a number, a name or `(`, found {}",
                        describe(other)
                    ),
                    None,
                ))
            }
        };
        Ok(Operand {
            e,
            ty,
            span: at,
            bare_comparison: false,
            value,
            bad: None,
        })
    }

    /// Completes frames with `operand` while the next token does not bind
    /// tighter. Returns the whole expression at its end, or `None` when an
    /// operator or `,` calls for another operand.
    fn reduce(&mut self, mut operand: Operand) -> Result<Option<Operand>, ParseError> {
        loop {
            if self.extend_junction(operand)? {
                return Ok(None);
            }
            let min = self.frames.last().map_or(0, Frame::min_power);
            if let Some((power, op)) = infix(&self.peek().tok).filter(|(p, _)| *p > min) {
                self.shift(op, power, operand)?;
                return Ok(None);
            }
            let Some(frame) = self.pop() else {
                self.finish()?;
                return Ok(Some(operand));
            };
            operand = match frame {
                Frame::Infix { op, lhs, .. } => self.apply(op, lhs, operand)?,
                Frame::Junction {
                    op,
                    terms,
                    first,
                    values,
                    bad,
                } => {
                    let so_far = JunctionTerms { terms, values, bad };
                    self.junction(op, so_far, first, operand)?
                }
                Frame::Prefix { op, at } => self.prefix(op, at, operand)?,
                Frame::Group { open } => self.close_group(open, operand)?,
                Frame::Call { name, at, mut args } => {
                    args.push(operand);
                    let t = self.next();
                    match t.tok {
                        Tok::Comma => {
                            self.push(Frame::Call { name, at, args }, at)?;
                            return Ok(None);
                        }
                        Tok::RParen => self.call(&name, at.to(Span::of(&t)), &args)?,
                        _ => {
                            return Err(Span::of(&t).error(
                                format!(
                                    "expected `,` or `)` in the argument list, found {}",
                                    describe(&t.tok)
                                ),
                                None,
                            ))
                        }
                    }
                }
            };
        }
    }

    /// Consumes an infix operator and waits for its right operand.
    fn shift(&mut self, op: Infix, power: u8, lhs: Operand) -> Result<(), ParseError> {
        let t = self.next();
        if power == CMP && lhs.bare_comparison {
            return Err(Span::of(&t).error(
                "comparisons cannot be chained".into(),
                Some("write `a < b and b < c`".into()),
            ));
        }
        let frame = match op {
            Infix::Arith(op) => Frame::Infix { op, power, lhs },
            Infix::Or | Infix::And => {
                self.want(lhs, Type::Boolean, "the left side of a logical operator")?;
                Frame::Junction {
                    op,
                    terms: vec![lhs.e],
                    first: lhs.span,
                    values: lhs.value.map(|v| vec![v]),
                    bad: lhs.bad,
                }
            }
        };
        self.push(frame, Span::of(&t))
    }

    /// `operand` followed by the operator of the junction it belongs to:
    /// adds it as one more term and consumes the operator.
    fn extend_junction(&mut self, operand: Operand) -> Result<bool, ParseError> {
        let next = infix(&self.peek().tok).map(|(_, op)| op);
        let Some(Frame::Junction { op, .. }) = self.frames.last() else {
            return Ok(false);
        };
        if next != Some(*op) {
            return Ok(false);
        }
        self.want(
            operand,
            Type::Boolean,
            "the right side of a logical operator",
        )?;
        if let Some(Frame::Junction {
            terms, values, bad, ..
        }) = self.frames.last_mut()
        {
            terms.push(operand.e);
            match (values.as_mut(), operand.value) {
                (Some(vs), Some(v)) => vs.push(v),
                _ => *values = None,
            }
            *bad = bad.or(operand.bad);
        }
        self.next();
        Ok(true)
    }

    fn junction(
        &mut self,
        op: Infix,
        so_far: JunctionTerms,
        first: Span,
        last: Operand,
    ) -> Result<Operand, ParseError> {
        let JunctionTerms {
            mut terms,
            values,
            bad,
        } = so_far;
        self.want(last, Type::Boolean, "the right side of a logical operator")?;
        terms.push(last.e);
        let value = values.zip(last.value).map(|(vs, v)| {
            let truths = vs.iter().chain([&v]).map(|x| *x != 0.0);
            let b = if op == Infix::Or {
                truths.into_iter().any(|t| t)
            } else {
                truths.into_iter().all(|t| t)
            };
            f64::from(u8::from(b))
        });
        let e = if op == Infix::Or {
            self.pool.or(terms)
        } else {
            self.pool.and(terms)
        };
        Ok(Operand {
            e,
            ty: Type::Boolean,
            span: first.to(last.span),
            bare_comparison: false,
            value,
            bad: bad.or(last.bad),
        })
    }

    fn finish(&mut self) -> Result<(), ParseError> {
        let t = self.peek().clone();
        let help = match t.tok {
            Tok::End => return Ok(()),
            Tok::RParen => Some("no `(` matches it".to_string()),
            Tok::Num(_) | Tok::Ident(_) | Tok::LParen => {
                Some("is an operator missing before it?".to_string())
            }
            _ => None,
        };
        Err(Span::of(&t).error(
            format!(
                "unexpected {} after the end of the expression",
                describe(&t.tok)
            ),
            help,
        ))
    }

    /// `lhs o rhs` for an arithmetic or comparison operator.
    fn apply(&mut self, o: Op2, lhs: Operand, rhs: Operand) -> Result<Operand, ParseError> {
        self.want(
            lhs,
            Type::Number,
            "the left side of an arithmetic or comparison operator",
        )?;
        self.want(
            rhs,
            Type::Number,
            "the right side of an arithmetic or comparison operator",
        )?;
        let ty = if o.is_comparison() {
            Type::Boolean
        } else {
            Type::Number
        };
        let e = self.pool.binary(o, lhs.e, rhs.e);
        Ok(Operand {
            bare_comparison: o.is_comparison(),
            ..Operand::built(e, ty, lhs.span.to(rhs.span), &[lhs, rhs], |v| {
                Some(eval2(o, v[0], v[1]))
            })
        })
    }

    fn prefix(&mut self, op: Op1, at: Span, a: Operand) -> Result<Operand, ParseError> {
        let ty = if op == Op1::Neg {
            Type::Number
        } else {
            Type::Boolean
        };
        let role = if op == Op1::Neg {
            "the operand of unary `-`"
        } else {
            "the operand of `not`"
        };
        self.want(a, ty, role)?;
        let e = self.pool.unary(op, a.e);
        Ok(Operand::built(e, ty, at.to(a.span), &[a], |v| {
            Some(eval1(op, v[0]))
        }))
    }

    fn close_group(&mut self, open: Span, inner: Operand) -> Result<Operand, ParseError> {
        let t = self.next();
        if t.tok != Tok::RParen {
            let message = format!(
                "expected `)` to close the `(` at column {}, found {}",
                open.at + 1,
                describe(&t.tok)
            );
            return Err(Span::of(&t).error(message, None));
        }
        Ok(Operand {
            span: open.to(Span::of(&t)),
            bare_comparison: false,
            ..inner
        })
    }

    fn want(&self, got: Operand, ty: Type, role: &str) -> Result<(), ParseError> {
        if got.ty == ty {
            return Ok(());
        }
        let help = match ty {
            Type::Boolean => "compare it, e.g. `x > 0`",
            Type::Number => "use `if(c, a, b)` to turn a condition into a number",
        };
        Err(got.span.error(
            format!("{role} must be {ty}, found {}", got.ty),
            Some(help.into()),
        ))
    }

    fn name(&mut self, name: &str, at: Span) -> Result<Typed, ParseError> {
        match self.names.resolve(name) {
            // A variable's type is the pool's: flags are boolean.
            Resolved::Var(v) => {
                let e = self.pool.var_ref(v);
                Ok((e, self.pool.ty(e)))
            }
            Resolved::Term(e) => Ok((e, self.pool.ty(e))),
            Resolved::Forbidden(why) => {
                Err(at.error(format!("`{name}` cannot be used here: {why}"), None))
            }
            Resolved::Unknown if super::is_function(name) => Err(at.error(
                format!("`{name}` is a function"),
                Some(format!("call it as `{}`", signature(name))),
            )),
            Resolved::Unknown => {
                let mut known = self.names.candidates();
                known.extend(["true", "false"].map(String::from));
                known.extend(FUNCTIONS.iter().map(|(f, _)| f.to_string()));
                let help = suggest(name, &known).map(|s| format!("did you mean `{s}`?"));
                Err(at.error(format!("unknown name `{name}`"), help))
            }
        }
    }

    /// `name(`, with the `(` next: the frame that collects the arguments.
    fn open_call(&mut self, name: &str, at: Span) -> Result<Frame, ParseError> {
        let Some(&(_, arity)) = FUNCTIONS.iter().find(|(f, _)| *f == name) else {
            return Err(self.not_a_function(name, at));
        };
        self.next(); // (
        if self.peek().tok == Tok::RParen {
            return Err(arity_error(name, arity, 0, at));
        }
        Ok(Frame::Call {
            name: name.to_string(),
            at,
            args: Vec::with_capacity(arity),
        })
    }

    fn not_a_function(&self, name: &str, at: Span) -> ParseError {
        if !matches!(self.names.resolve(name), Resolved::Unknown) {
            return at.error(
                format!("`{name}` is not a function"),
                Some(format!("write `{name} * (...)` to multiply")),
            );
        }
        let known: Vec<String> = FUNCTIONS.iter().map(|(f, _)| f.to_string()).collect();
        let help = suggest(name, &known).map(|s| format!("did you mean `{s}`?"));
        at.error(format!("unknown function `{name}`"), help)
    }

    /// A complete call `name(args)` spanning `at`.
    fn call(&mut self, name: &str, at: Span, args: &[Operand]) -> Result<Operand, ParseError> {
        let arity = FUNCTIONS
            .iter()
            .find(|(f, _)| *f == name)
            .map_or(0, |(_, n)| *n);
        if args.len() != arity {
            return Err(arity_error(name, arity, args.len(), at));
        }
        if name == "if" {
            let (e, ty) = self.conditional(args)?;
            let (c, a, b) = (args[0], args[1], args[2]);
            // A constant condition: the branch not taken does not count.
            let (value, bad) = match c.value {
                Some(cv) => {
                    let taken = if cv != 0.0 { a } else { b };
                    (taken.value, c.bad.or(taken.bad))
                }
                None => (None, c.bad.or(a.bad).or(b.bad)),
            };
            return Ok(Operand {
                e,
                ty,
                span: at,
                bare_comparison: false,
                value,
                bad,
            });
        }
        for (k, a) in args.iter().enumerate() {
            self.want(*a, Type::Number, &format!("argument {} of `{name}`", k + 1))?;
        }
        let ids: Vec<ExprId> = args.iter().map(|a| a.e).collect();
        let e = self.function(name, &ids);
        Ok(Operand::built(e, Type::Number, at, args, |v| {
            Some(match (name, v) {
                ("sin", [x]) => eval1(Op1::Sin, *x),
                ("cos", [x]) => eval1(Op1::Cos, *x),
                ("tan", [x]) => eval1(Op1::Tan, *x),
                ("exp", [x]) => eval1(Op1::Exp, *x),
                ("log", [x]) => eval1(Op1::Log, *x),
                ("sqrt", [x]) => eval1(Op1::Sqrt, *x),
                ("abs", [x]) => eval1(Op1::Abs, *x),
                ("sgn", [x]) => eval1(Op1::Sgn, *x),
                ("min", [x, y]) => eval2(Op2::Min, *x, *y),
                ("max", [x, y]) => eval2(Op2::Max, *x, *y),
                ("atan2", [x, y]) => eval2(Op2::Atan2, *x, *y),
                ("sat", [x, y]) => eval2(Op2::Sat, *x, *y),
                ("clamp", [x, lo, hi]) => eval3(Op3::Clamp, *x, *lo, *hi),
                _ => return None,
            })
        }))
    }

    /// `if(c, a, b)`: a boolean condition and two branches of one type
    /// (numbers or booleans).
    fn conditional(&mut self, args: &[Operand]) -> Result<Typed, ParseError> {
        let (c, a, b) = (args[0], args[1], args[2]);
        self.want(c, Type::Boolean, "the condition of `if` (argument 1)")?;
        if a.ty != b.ty {
            return Err(b.span.error(
                format!(
                    "the branches of `if` must have one type, found {} and {}",
                    a.ty, b.ty
                ),
                None,
            ));
        }
        Ok((self.pool.ternary(Op3::If, c.e, a.e, b.e), a.ty))
    }

    fn function(&mut self, name: &str, a: &[ExprId]) -> ExprId {
        let op1 = match name {
            "sin" => Some(Op1::Sin),
            "cos" => Some(Op1::Cos),
            "tan" => Some(Op1::Tan),
            "exp" => Some(Op1::Exp),
            "log" => Some(Op1::Log),
            "sqrt" => Some(Op1::Sqrt),
            "abs" => Some(Op1::Abs),
            "sgn" => Some(Op1::Sgn),
            _ => None,
        };
        let op2 = match name {
            "min" => Some(Op2::Min),
            "max" => Some(Op2::Max),
            "atan2" => Some(Op2::Atan2),
            "sat" => Some(Op2::Sat),
            _ => None,
        };
        match (op1, op2) {
            (Some(op), _) => self.pool.unary(op, a[0]),
            (_, Some(op)) => self.pool.binary(op, a[0], a[1]),
            // `clamp`, the one numeric three-argument function.
            _ => self.pool.ternary(Op3::Clamp, a[0], a[1], a[2]),
        }
    }
}

fn arity_error(name: &str, arity: usize, found: usize, at: Span) -> ParseError {
    let s = if arity == 1 { "" } else { "s" };
    at.error(
        format!("`{name}` takes {arity} argument{s}, found {found}"),
        Some(format!("call it as `{}`", signature(name))),
    )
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
