//! The expression parser: precedence climbing over a hand-written lexer,
//! type-checking as it builds, so every error has a column.
//!
//! Grammar, loosest first: `or`/`||`, `and`/`&&`, `not`/`!`, one comparison
//! (`< <= > >= == !=`, not chained), `+ -`, `* /`, unary `-`, `^` (right
//! associative, binds tighter than unary minus: `-x^2` is `-(x^2)`, and its
//! exponent may carry a sign: `x^-2`), atoms.

use super::{ExprId, ExprPool, Op1, Op2, Op3, Type, VarId};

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

/// A stretch of the source, in characters.
#[derive(Clone, Copy, Debug)]
struct Span {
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
    pool: &mut ExprPool,
    names: &dyn Resolve,
    expect: Type,
) -> Result<ExprId, ParseError> {
    let (e, ty) = parse_typed(src, pool, names)?;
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
    Ok(e)
}

/// Parses `src` into `pool` and returns the term with its type.
pub fn parse_typed(
    src: &str,
    pool: &mut ExprPool,
    names: &dyn Resolve,
) -> Result<(ExprId, Type), ParseError> {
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
        depth: 0,
        pool,
        names,
    };
    let typed = p.expr(0)?;
    p.finish()?;
    Ok(typed)
}

struct Parser<'a> {
    tokens: Vec<Token>,
    pos: usize,
    /// Open nesting levels (see [`MAX_NESTING`]).
    depth: usize,
    pool: &'a mut ExprPool,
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

#[derive(Clone, Copy)]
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

    /// The source from `first` to the end of the last consumed token.
    fn span(&self, first: &Token) -> Span {
        let last = &self.tokens[self.pos.saturating_sub(1)];
        Span {
            at: first.at,
            width: (last.at + last.width).saturating_sub(first.at),
        }
    }

    /// Runs `f` one nesting level deeper. Every recursion of the parser
    /// passes through here at most a fixed number of frames apart, so the
    /// limit bounds the stack.
    fn nested<T>(
        &mut self,
        at: &Token,
        f: impl FnOnce(&mut Self) -> Result<T, ParseError>,
    ) -> Result<T, ParseError> {
        if self.depth >= MAX_NESTING {
            return Err(err(
                at.at,
                at.width,
                format!("expression nests deeper than {MAX_NESTING} levels"),
                Some("split it with `define`".into()),
            ));
        }
        self.depth += 1;
        let result = f(self);
        self.depth -= 1;
        result
    }

    fn finish(&mut self) -> Result<(), ParseError> {
        let t = self.peek().clone();
        if t.tok == Tok::End {
            return Ok(());
        }
        let help = match t.tok {
            Tok::RParen => Some("no `(` matches it".to_string()),
            Tok::Num(_) | Tok::Ident(_) | Tok::LParen => {
                Some("is an operator missing before it?".to_string())
            }
            _ => None,
        };
        Err(err(
            t.at,
            t.width,
            format!(
                "unexpected {} after the end of the expression",
                describe(&t.tok)
            ),
            help,
        ))
    }

    /// Precedence climbing: parses an operand and then every operator that
    /// binds tighter than `min_power`.
    fn expr(&mut self, min_power: u8) -> Result<Typed, ParseError> {
        let first = self.peek().clone();
        let mut lhs = self.prefix()?;
        let mut compared = false;
        while let Some((power, op)) = infix(&self.peek().tok) {
            // Stopping at equal power makes `+ - * /` left associative (the
            // right operand is parsed at the operator's own power); `^` is
            // right associative because its exponent is parsed at NEG < POW.
            if power <= min_power {
                break;
            }
            if power == CMP && compared {
                let t = self.peek();
                return Err(err(
                    t.at,
                    t.width,
                    "comparisons cannot be chained".into(),
                    Some("write `a < b and b < c`".into()),
                ));
            }
            let lhs_span = self.span(&first);
            let at = self.next();
            let rhs_first = self.peek().clone();
            let rhs = if power == POW {
                self.nested(&at, |p| p.expr(NEG))?
            } else {
                self.expr(power)?
            };
            let rhs_span = self.span(&rhs_first);
            lhs = self.apply(op, (lhs, lhs_span), (rhs, rhs_span))?;
            compared |= power == CMP;
        }
        Ok(lhs)
    }

    fn apply(
        &mut self,
        op: Infix,
        lhs: (Typed, Span),
        rhs: (Typed, Span),
    ) -> Result<Typed, ParseError> {
        let (l, r) = (lhs.0 .0, rhs.0 .0);
        match op {
            Infix::Or | Infix::And => {
                self.want(lhs, Type::Boolean, "the left side of a logical operator")?;
                self.want(rhs, Type::Boolean, "the right side of a logical operator")?;
                let e = if matches!(op, Infix::Or) {
                    self.pool.or([l, r])
                } else {
                    self.pool.and([l, r])
                };
                Ok((e, Type::Boolean))
            }
            Infix::Arith(o) => {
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
                let e = self.pool.binary(o, l, r);
                Ok((
                    e,
                    if o.is_comparison() {
                        Type::Boolean
                    } else {
                        Type::Number
                    },
                ))
            }
        }
    }

    fn want(&self, got: (Typed, Span), ty: Type, role: &str) -> Result<(), ParseError> {
        let ((_, got_ty), span) = got;
        if got_ty == ty {
            return Ok(());
        }
        let help = match ty {
            Type::Boolean => "compare it, e.g. `x > 0`",
            Type::Number => "use `if(c, a, b)` to turn a condition into a number",
        };
        Err(err(
            span.at,
            span.width,
            format!("{role} must be {ty}, found {got_ty}"),
            Some(help.into()),
        ))
    }

    fn prefix(&mut self) -> Result<Typed, ParseError> {
        let t = self.next();
        match &t.tok {
            Tok::Num(v) => Ok((self.pool.num(*v), Type::Number)),
            Tok::Op("-") => self.minus(&t),
            Tok::Op("!") => self.negation(&t),
            Tok::Ident(w) if w == "not" => self.negation(&t),
            Tok::Ident(w) if w == "true" || w == "false" => {
                Ok((self.pool.bool(w == "true"), Type::Boolean))
            }
            Tok::Ident(w) if w == "and" || w == "or" => Err(err(
                t.at,
                t.width,
                format!("`{w}` needs an operand before it"),
                None,
            )),
            Tok::Ident(name) if self.peek().tok == Tok::LParen => {
                self.nested(&t, |p| p.call(name, &t))
            }
            Tok::Ident(name) => self.name(name, &t),
            Tok::LParen => self.nested(&t, |p| p.group(&t)),
            other => Err(err(
                t.at,
                t.width,
                format!(
                    "expected a number, a name or `(`, found {}",
                    describe(other)
                ),
                None,
            )),
        }
    }

    fn minus(&mut self, t: &Token) -> Result<Typed, ParseError> {
        let first = self.peek().clone();
        let a = self.nested(t, |p| p.expr(NEG))?;
        self.want(
            (a, self.span(&first)),
            Type::Number,
            "the operand of unary `-`",
        )?;
        Ok((self.pool.unary(Op1::Neg, a.0), Type::Number))
    }

    fn negation(&mut self, t: &Token) -> Result<Typed, ParseError> {
        let first = self.peek().clone();
        let a = self.nested(t, |p| p.expr(NOT))?;
        self.want(
            (a, self.span(&first)),
            Type::Boolean,
            "the operand of `not`",
        )?;
        Ok((self.pool.not(a.0), Type::Boolean))
    }

    /// `( expr )`, after the `(`.
    fn group(&mut self, open: &Token) -> Result<Typed, ParseError> {
        let inner = self.expr(0)?;
        let t = self.next();
        if t.tok != Tok::RParen {
            let message = format!(
                "expected `)` to close the `(` at column {}, found {}",
                open.at + 1,
                describe(&t.tok)
            );
            return Err(err(t.at, t.width, message, None));
        }
        Ok(inner)
    }

    fn name(&mut self, name: &str, t: &Token) -> Result<Typed, ParseError> {
        match self.names.resolve(name) {
            // A variable's type is the pool's: flags are boolean.
            Resolved::Var(v) => {
                let e = self.pool.var_ref(v);
                Ok((e, self.pool.ty(e)))
            }
            Resolved::Term(e) => Ok((e, self.pool.ty(e))),
            Resolved::Forbidden(why) => Err(err(
                t.at,
                t.width,
                format!("`{name}` cannot be used here: {why}"),
                None,
            )),
            Resolved::Unknown if super::is_function(name) => Err(err(
                t.at,
                t.width,
                format!("`{name}` is a function"),
                Some(format!("call it as `{}`", signature(name))),
            )),
            Resolved::Unknown => {
                let mut known = self.names.candidates();
                known.extend(["true", "false"].map(String::from));
                known.extend(FUNCTIONS.iter().map(|(f, _)| f.to_string()));
                let help = suggest(name, &known).map(|s| format!("did you mean `{s}`?"));
                Err(err(t.at, t.width, format!("unknown name `{name}`"), help))
            }
        }
    }

    /// A call `name(args)`, at the `(`.
    fn call(&mut self, name: &str, t: &Token) -> Result<Typed, ParseError> {
        let Some(&(_, arity)) = FUNCTIONS.iter().find(|(f, _)| *f == name) else {
            return Err(self.not_a_function(name, t));
        };
        self.next(); // (
        let args = self.arguments()?;
        if args.len() != arity {
            let s = if arity == 1 { "" } else { "s" };
            let message = format!("`{name}` takes {arity} argument{s}, found {}", args.len());
            return Err(err(
                t.at,
                t.width,
                message,
                Some(format!("call it as `{}`", signature(name))),
            ));
        }
        if name == "if" {
            return self.conditional(&args);
        }
        for (k, arg) in args.iter().enumerate() {
            self.want(
                *arg,
                Type::Number,
                &format!("argument {} of `{name}`", k + 1),
            )?;
        }
        let a: Vec<ExprId> = args.iter().map(|((e, _), _)| *e).collect();
        Ok((self.function(name, &a), Type::Number))
    }

    fn not_a_function(&self, name: &str, t: &Token) -> ParseError {
        if !matches!(self.names.resolve(name), Resolved::Unknown) {
            return err(
                t.at,
                t.width,
                format!("`{name}` is not a function"),
                Some(format!("write `{name} * (...)` to multiply")),
            );
        }
        let known: Vec<String> = FUNCTIONS.iter().map(|(f, _)| f.to_string()).collect();
        let help = suggest(name, &known).map(|s| format!("did you mean `{s}`?"));
        err(t.at, t.width, format!("unknown function `{name}`"), help)
    }

    /// Comma-separated arguments up to and including the `)`.
    fn arguments(&mut self) -> Result<Vec<(Typed, Span)>, ParseError> {
        let mut args = Vec::new();
        if self.peek().tok == Tok::RParen {
            self.next();
            return Ok(args);
        }
        loop {
            let first = self.peek().clone();
            let a = self.expr(0)?;
            args.push((a, self.span(&first)));
            let t = self.next();
            match t.tok {
                Tok::Comma => continue,
                Tok::RParen => return Ok(args),
                _ => {
                    return Err(err(
                        t.at,
                        t.width,
                        format!(
                            "expected `,` or `)` in the argument list, found {}",
                            describe(&t.tok)
                        ),
                        None,
                    ))
                }
            }
        }
    }

    /// `if(c, a, b)`: a boolean condition and two branches of one type
    /// (numbers or booleans).
    fn conditional(&mut self, args: &[(Typed, Span)]) -> Result<Typed, ParseError> {
        self.want(args[0], Type::Boolean, "the condition of `if` (argument 1)")?;
        let (((c, _), _), ((a, ta), _), ((b, tb), span)) = (args[0], args[1], args[2]);
        if ta != tb {
            return Err(err(
                span.at,
                span.width,
                format!("the branches of `if` must have one type, found {ta} and {tb}"),
                None,
            ));
        }
        Ok((self.pool.ternary(Op3::If, c, a, b), ta))
    }

    fn function(&mut self, name: &str, a: &[ExprId]) -> ExprId {
        let unary = |op| (Some(op), None);
        let binary = |op| (None, Some(op));
        let (op1, op2) = match name {
            "sin" => unary(Op1::Sin),
            "cos" => unary(Op1::Cos),
            "tan" => unary(Op1::Tan),
            "exp" => unary(Op1::Exp),
            "log" => unary(Op1::Log),
            "sqrt" => unary(Op1::Sqrt),
            "abs" => unary(Op1::Abs),
            "sgn" => unary(Op1::Sgn),
            "min" => binary(Op2::Min),
            "max" => binary(Op2::Max),
            "atan2" => binary(Op2::Atan2),
            "sat" => binary(Op2::Sat),
            _ => (None, None),
        };
        match (op1, op2) {
            (Some(op), _) => self.pool.unary(op, a[0]),
            (_, Some(op)) => self.pool.binary(op, a[0], a[1]),
            // `clamp`, the one numeric three-argument function.
            _ => self.pool.ternary(Op3::Clamp, a[0], a[1], a[2]),
        }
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
