//! The expression module: parse/print round trips, the compiled evaluator
//! against a reference evaluator, derivatives against finite differences,
//! diagnostics (with columns), size limits and hash-consing.

use ctbt::expr::{
    parse, parse_typed, ExprId, ExprPool, Node, Op1, Op2, ParseError, Program, Resolve, Resolved,
    Type, VarId, VarKind,
};
use proptest::prelude::*;

mod common;
use common::reference::{apply1, apply2, clamp, reference, same, truth};
use std::collections::HashMap;

// ---------------------------------------------------------------------------
// The test language: a resolver over a small symbol table.

/// States x, y, theta, omega, θ; param k = 2.5; input u; boolean flag p;
/// defines E = x*y + 1 (number) and near = x < 1 (boolean).
struct Names {
    vars: HashMap<String, VarId>,
    terms: HashMap<String, ExprId>,
    input: VarId,
    allow_input: bool,
}

impl Resolve for Names {
    fn resolve(&self, name: &str) -> Resolved {
        if let Some(&v) = self.vars.get(name) {
            if v == self.input && !self.allow_input {
                return Resolved::Forbidden("inputs may appear only in dynamics".into());
            }
            return Resolved::Var(v);
        }
        self.terms
            .get(name)
            .map_or(Resolved::Unknown, |&e| Resolved::Term(e))
    }

    fn candidates(&self) -> Vec<String> {
        self.vars.keys().chain(self.terms.keys()).cloned().collect()
    }
}

struct Env {
    pool: ExprPool,
    names: Names,
}

const K: f64 = 2.5;
// VarIds in creation order.
const X: usize = 0;
const Y: usize = 1;
const THETA: usize = 2;
const OMEGA: usize = 3;
const K_VAR: usize = 4;
const U: usize = 5;
const P: usize = 6;
const NVARS: usize = 8;

fn env() -> Env {
    let mut pool = ExprPool::new();
    let mut vars = HashMap::new();
    for n in ["x", "y", "theta", "omega"] {
        vars.insert(n.to_string(), pool.add_var(n, VarKind::State));
    }
    vars.insert("k".into(), pool.add_var("k", VarKind::Param(K)));
    let input = pool.add_var("u", VarKind::Input);
    vars.insert("u".into(), input);
    vars.insert("p".into(), pool.add_var("p", VarKind::Flag));
    vars.insert("θ".into(), pool.add_var("θ", VarKind::State));
    let mut names = Names {
        vars,
        terms: HashMap::new(),
        input,
        allow_input: true,
    };
    let e = parse("x * y + 1", &pool, &names, Type::Number).unwrap();
    let near = parse("x < 1", &pool, &names, Type::Boolean).unwrap();
    names.terms.insert("E".into(), e);
    names.terms.insert("near".into(), near);
    Env { pool, names }
}

impl Env {
    fn parse(&mut self, src: &str) -> Result<(ExprId, Type), ParseError> {
        parse_typed(src, &self.pool, &self.names)
    }

    fn ok(&mut self, src: &str) -> ExprId {
        match self.parse(src) {
            Ok((e, _)) => e,
            Err(err) => panic!("`{src}` should parse: {err}"),
        }
    }

    fn err(&mut self, src: &str) -> ParseError {
        match self.parse(src) {
            Ok((e, _)) => panic!(
                "`{src}` should be refused, parsed as `{}`",
                self.pool.display(e)
            ),
            Err(err) => err,
        }
    }

    fn var(&self, name: &str) -> VarId {
        self.names.vars[name]
    }

    fn eval(&self, e: ExprId, vars: &[f64]) -> f64 {
        Program::compile(&self.pool, &[e]).eval(vars)[0]
    }
}

/// The variable vector for a point (x, y, theta, omega, u, p).
fn point(x: f64, y: f64, theta: f64, omega: f64, u: f64, p: bool) -> Vec<f64> {
    let mut v = vec![0.0; NVARS];
    v[X] = x;
    v[Y] = y;
    v[THETA] = theta;
    v[OMEGA] = omega;
    v[K_VAR] = K;
    v[U] = u;
    v[P] = truth(p);
    v[7] = x - y; // θ
    v
}

// ---------------------------------------------------------------------------
// Random source text, with its own syntax tree as an independent oracle.

#[derive(Clone, Debug)]
enum Ast {
    /// A non-negative literal as written.
    Num(String),
    Name(&'static str),
    Bool(bool),
    Neg(Box<Ast>),
    /// Spelled `not ` or `!`.
    Not(&'static str, Box<Ast>),
    /// Operator text (`+`, `<=`, `and`, `&&`, ...), spaced or tight.
    Bin(&'static str, bool, Box<Ast>, Box<Ast>),
    Call(&'static str, Vec<Ast>),
    /// Redundant parentheses.
    Paren(Box<Ast>),
}

/// Binding power of an operator spelling, loosest first.
fn op_power(op: &str) -> u8 {
    match op {
        "or" | "||" => 1,
        "and" | "&&" => 2,
        "<" | "<=" | ">" | ">=" | "==" | "!=" => 4,
        "+" | "-" => 5,
        "*" | "/" => 6,
        "^" => 8,
        _ => unreachable!("{op}"),
    }
}

impl Ast {
    fn power(&self) -> u8 {
        match self {
            Ast::Neg(_) => 7,
            Ast::Not(..) => 3,
            Ast::Bin(op, ..) => op_power(op),
            _ => 9,
        }
    }

    /// Source text, parenthesised where the grammar needs it.
    fn render(&self) -> String {
        let wrap = |a: &Ast, need: u8| {
            if a.power() < need {
                format!("({})", a.render())
            } else {
                a.render()
            }
        };
        match self {
            Ast::Num(s) => s.clone(),
            Ast::Name(n) => n.to_string(),
            Ast::Bool(b) => b.to_string(),
            Ast::Neg(a) => format!("-{}", wrap(a, 7)),
            Ast::Not(spelling, a) => format!("{spelling}{}", wrap(a, 3)),
            Ast::Bin(op, spaced, a, b) => {
                let p = op_power(op);
                let (l, r) = match p {
                    8 => (9, 7),
                    4 => (5, 5),
                    _ => (p, p + 1),
                };
                let word = op.chars().all(char::is_alphabetic);
                let sep = if *spaced || word { " " } else { "" };
                format!("{}{sep}{op}{sep}{}", wrap(a, l), wrap(b, r))
            }
            Ast::Call(f, args) => {
                format!(
                    "{f}({})",
                    args.iter().map(Ast::render).collect::<Vec<_>>().join(", ")
                )
            }
            Ast::Paren(a) => format!("({})", a.render()),
        }
    }

    /// The value at `v`, from the tree as generated rather than the pool's
    /// term. `env` is asked only which arithmetic the pool rewrote (see
    /// [`Ast::arith`]).
    fn value(&self, v: &[f64], env: &mut Env) -> f64 {
        match self {
            Ast::Num(s) => s.parse().unwrap(),
            Ast::Name(n) => name_value(n, v),
            Ast::Bool(t) => truth(*t),
            Ast::Neg(a) => -a.value(v, env),
            Ast::Not(_, a) => truth(a.value(v, env) == 0.0),
            Ast::Bin("and" | "&&", _, l, r) => {
                truth(l.value(v, env) != 0.0 && r.value(v, env) != 0.0)
            }
            Ast::Bin("or" | "||", _, l, r) => {
                truth(l.value(v, env) != 0.0 || r.value(v, env) != 0.0)
            }
            Ast::Bin(op, _, l, r) => self.arith(binary_op(op), l, r, v, env),
            Ast::Call("if", args) => {
                if args[0].value(v, env) != 0.0 {
                    args[1].value(v, env)
                } else {
                    args[2].value(v, env)
                }
            }
            Ast::Call("clamp", args) => {
                let (x, lo, hi) = (
                    args[0].value(v, env),
                    args[1].value(v, env),
                    args[2].value(v, env),
                );
                clamp(x, lo, hi)
            }
            Ast::Call(f, args) if args.len() == 1 => apply1(unary_fn(f), args[0].value(v, env)),
            Ast::Call(f, args) => {
                let (a, b) = (args[0].value(v, env), args[1].value(v, env));
                apply2(binary_op(f), a, b)
            }
            Ast::Paren(a) => a.value(v, env),
        }
    }

    /// `l op r`. The pool may rewrite it by an identity of real arithmetic
    /// (x·0 = 0, x + 0 = x, ...), which differs from f64 evaluation only
    /// for infinities, NaN and the sign of zero. Follow the pool's choice
    /// there, but check that it is sound wherever f64 gives a finite value.
    fn arith(&self, op: Op2, l: &Ast, r: &Ast, v: &[f64], env: &mut Env) -> f64 {
        let (a, b) = (l.value(v, env), r.value(v, env));
        let direct = apply2(op, a, b);
        let (whole, el, er) = (
            env.ok(&self.render()),
            env.ok(&l.render()),
            env.ok(&r.render()),
        );
        let chosen = match env.pool.as_num(whole) {
            Some(c) => c,
            None if whole == el => a,
            None if whole == er => b,
            None => return direct,
        };
        let src = self.render();
        assert!(
            !direct.is_finite() || chosen == direct,
            "`{src}` rewritten to {chosen}, but it is {direct} at {v:?}"
        );
        chosen
    }
}

fn name_value(n: &str, v: &[f64]) -> f64 {
    match n {
        "x" => v[X],
        "y" => v[Y],
        "theta" => v[THETA],
        "omega" => v[OMEGA],
        "k" => K,
        "u" => v[U],
        "p" => v[P],
        "E" => v[X] * v[Y] + 1.0,
        "near" => truth(v[X] < 1.0),
        _ => unreachable!("{n}"),
    }
}

fn binary_op(op: &str) -> Op2 {
    match op {
        "+" => Op2::Add,
        "-" => Op2::Sub,
        "*" => Op2::Mul,
        "/" => Op2::Div,
        "^" => Op2::Pow,
        "<" => Op2::Lt,
        "<=" => Op2::Le,
        ">" => Op2::Gt,
        ">=" => Op2::Ge,
        "==" => Op2::Eq,
        "!=" => Op2::Ne,
        "min" => Op2::Min,
        "max" => Op2::Max,
        "atan2" => Op2::Atan2,
        "sat" => Op2::Sat,
        _ => unreachable!("{op}"),
    }
}

fn unary_fn(f: &str) -> Op1 {
    match f {
        "sin" => Op1::Sin,
        "cos" => Op1::Cos,
        "tan" => Op1::Tan,
        "exp" => Op1::Exp,
        "log" => Op1::Log,
        "sqrt" => Op1::Sqrt,
        "abs" => Op1::Abs,
        "sgn" => Op1::Sgn,
        _ => unreachable!("{f}"),
    }
}

/// Literals in the forms people write, and extreme ones.
fn literal() -> impl Strategy<Value = Ast> {
    let fixed = prop::sample::select(vec![
        "0",
        "0.0",
        "1",
        "2",
        "0.5",
        "3.25",
        ".5",
        "2.",
        "0.001",
        "1e-3",
        "2.5E+10",
        "1e-300",
        "1e21",
        "1e300",
        "5e-324",
        "1.7976931348623157e308",
        "123456789012345678",
        "9007199254740993",
        "64",
        "65",
        "1e9",
    ]);
    let random = (
        prop::num::f64::POSITIVE | prop::num::f64::ZERO,
        any::<bool>(),
    )
        .prop_map(|(v, e)| if e { format!("{v:e}") } else { format!("{v}") });
    prop_oneof![
        3 => (0u32..1000).prop_map(|n| n.to_string()),
        2 => fixed.prop_map(str::to_string),
        1 => random,
    ]
    .prop_map(Ast::Num)
}

fn num_leaf() -> BoxedStrategy<Ast> {
    let names =
        prop::sample::select(vec!["x", "y", "theta", "omega", "k", "u", "E"]).prop_map(Ast::Name);
    prop_oneof![literal(), names].boxed()
}

fn bool_leaf() -> BoxedStrategy<Ast> {
    prop_oneof![
        prop::sample::select(vec!["p", "near"]).prop_map(Ast::Name),
        any::<bool>().prop_map(Ast::Bool),
    ]
    .boxed()
}

fn bin(op: &'static str, spaced: bool, a: Ast, b: Ast) -> Ast {
    Ast::Bin(op, spaced, Box::new(a), Box::new(b))
}

/// Numeric and boolean expressions of at most `depth` levels.
fn exprs(depth: u32) -> (BoxedStrategy<Ast>, BoxedStrategy<Ast>) {
    if depth == 0 {
        return (num_leaf(), bool_leaf());
    }
    let (n, b) = exprs(depth - 1);
    let arith = prop::sample::select(vec!["+", "-", "*", "/", "^"]);
    let unary = prop::sample::select(vec![
        "sin", "cos", "tan", "exp", "log", "sqrt", "abs", "sgn",
    ]);
    let binary = prop::sample::select(vec!["min", "max", "atan2", "sat"]);
    let num = prop_oneof![
        3 => num_leaf(),
        6 => (arith, any::<bool>(), n.clone(), n.clone()).prop_map(|(op, s, a, b)| bin(op, s, a, b)),
        2 => n.clone().prop_map(|a| Ast::Neg(Box::new(a))),
        2 => (unary, n.clone()).prop_map(|(f, a)| Ast::Call(f, vec![a])),
        2 => (binary, n.clone(), n.clone()).prop_map(|(f, a, b)| Ast::Call(f, vec![a, b])),
        1 => (n.clone(), n.clone(), n.clone()).prop_map(|(a, b, c)| Ast::Call("clamp", vec![a, b, c])),
        1 => (b.clone(), n.clone(), n.clone()).prop_map(|(c, a, b)| Ast::Call("if", vec![c, a, b])),
        1 => n.clone().prop_map(|a| Ast::Paren(Box::new(a))),
    ]
    .boxed();
    let cmp = prop::sample::select(vec!["<", "<=", ">", ">=", "==", "!="]);
    let logic = prop::sample::select(vec!["and", "or", "&&", "||"]);
    let boolean = prop_oneof![
        2 => bool_leaf(),
        4 => (cmp, any::<bool>(), n.clone(), n.clone()).prop_map(|(op, s, a, b)| bin(op, s, a, b)),
        3 => (logic, b.clone(), b.clone()).prop_map(|(op, l, r)| bin(op, true, l, r)),
        2 => (prop::sample::select(vec!["not ", "!"]), b.clone()).prop_map(|(s, a)| Ast::Not(s, Box::new(a))),
        1 => (b.clone(), b.clone(), b.clone()).prop_map(|(c, l, r)| Ast::Call("if", vec![c, l, r])),
        1 => b.clone().prop_map(|a| Ast::Paren(Box::new(a))),
    ]
    .boxed();
    (num, boolean)
}

/// A numeric or boolean expression with its type.
fn any_expr() -> impl Strategy<Value = (Ast, Type)> {
    let (n, b) = exprs(4);
    prop_oneof![
        n.prop_map(|a| (a, Type::Number)),
        b.prop_map(|a| (a, Type::Boolean))
    ]
}

fn coordinate() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(-0.0),
        Just(1.0),
        Just(-1.0),
        Just(K),
        -10.0..10.0f64,
        prop::num::f64::NORMAL,
    ]
}

fn any_point() -> impl Strategy<Value = Vec<f64>> {
    (
        coordinate(),
        coordinate(),
        coordinate(),
        coordinate(),
        coordinate(),
        any::<bool>(),
    )
        .prop_map(|(x, y, t, o, u, p)| point(x, y, t, o, u, p))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// print ∘ parse is the identity on terms, and the printed text is a
    /// fixed point.
    #[test]
    fn print_parse_round_trip((ast, ty) in any_expr()) {
        let mut env = env();
        let src = ast.render();
        let (e, t) = env.parse(&src).map_err(|err| TestCaseError::fail(format!("`{src}`: {err}")))?;
        prop_assert_eq!(t, ty);
        prop_assert_eq!(env.pool.ty(e), ty);
        let printed = env.pool.display(e);
        let (again, t2) = env.parse(&printed).map_err(|err| TestCaseError::fail(format!("`{src}` printed as `{printed}`: {err}")))?;
        prop_assert_eq!(again, e, "`{}` printed as `{}`", src, printed);
        prop_assert_eq!(t2, ty);
        prop_assert_eq!(env.pool.display(again), printed);
    }

    /// The parsed term means what the source says (checked against the
    /// generated tree), and the compiled program agrees with the reference
    /// evaluator over the pool.
    #[test]
    fn evaluation_matches_reference((ast, _) in any_expr(), points in prop::collection::vec(any_point(), 1..4)) {
        let mut env = env();
        let src = ast.render();
        let e = env.ok(&src);
        let program = Program::compile(&env.pool, &[e]);
        for v in &points {
            let got = program.eval(v)[0];
            let want = reference(&env.pool, e, v);
            let meant = ast.value(v, &mut env);
            prop_assert!(same(got, want), "`{}` at {:?}: program {} vs reference {}", src, v, got, want);
            prop_assert!(same(want, meant), "`{}` parsed as `{}` at {:?}: {} vs source {}", src, env.pool.display(e), v, want, meant);
        }
    }

    /// Several roots compiled together share slots and give each root's value.
    #[test]
    fn multi_root_programs((a, _) in any_expr(), (b, _) in any_expr(), v in any_point()) {
        let mut env = env();
        let (ea, eb) = (env.ok(&a.render()), env.ok(&b.render()));
        let out = Program::compile(&env.pool, &[ea, eb, ea]).eval(&v);
        prop_assert!(same(out[0], reference(&env.pool, ea, &v)));
        prop_assert!(same(out[1], reference(&env.pool, eb, &v)));
        prop_assert!(same(out[2], out[0]));
    }
}

#[test]
fn precedence_by_hand() {
    let mut env = env();
    let cases = [
        ("-x^2", "-(x^2)"),
        ("x^-2", "x^(-2)"),
        ("2^3^2", "2^(3^2)"),
        ("x - y - theta", "(x - y) - theta"),
        ("x / y / theta", "(x / y) / theta"),
        ("x - (y - theta)", "x - (y - theta)"),
        ("x + y * theta", "x + (y * theta)"),
        ("x * y + theta", "(x * y) + theta"),
        ("-x * y", "(-x) * y"),
        ("x - -2", "x - (-2)"),
        ("x^-y^2", "x^(-(y^2))"),
        ("not x < 1 and y > 0", "(not (x < 1)) and (y > 0)"),
        (
            "(x < 1 or y < 1) and x > 0",
            "((x < 1) or (y < 1)) and (x > 0)",
        ),
        (
            "x < 1 or y < 1 and x > 0",
            "(x < 1) or ((y < 1) and (x > 0))",
        ),
        ("not p or p", "(not p) or p"),
        ("!p && p || p", "((!p) && p) || p"),
        ("x + 1 < y * 2", "(x + 1) < (y * 2)"),
        ("-2^2", "-(2^2)"),
        ("2 * -x^2", "2 * (-(x^2))"),
    ];
    for (src, explicit) in cases {
        let (a, b) = (env.ok(src), env.ok(explicit));
        assert_eq!(
            a,
            b,
            "`{src}` should mean `{explicit}`; got `{}`",
            env.pool.display(a)
        );
    }
    // Values, so the test does not rest on the parser alone.
    let v = point(3.0, 2.0, 0.5, 0.0, 0.0, false);
    for (src, want) in [
        ("-x^2", -9.0),
        ("2^3^2", 512.0),
        ("x - y - theta", 0.5),
        ("x + y * theta", 4.0),
        ("x^-2", 1.0 / 9.0),
    ] {
        let e = env.ok(src);
        assert_eq!(env.eval(e, &v), want, "{src}");
    }
    // The printer keeps the parentheses that matter.
    for (src, printed) in [
        ("x - (y - theta)", "x - (y - theta)"),
        ("(x - y) - theta", "x - y - theta"),
        ("(-x)^2", "(-x)^2"),
        ("(-2)^2", "(-2)^2"),
        ("-(x^2)", "-x^2"),
        ("x - -2", "x - -2"),
        ("x^(-2)", "x^-2"),
        ("(2^3)^2", "(2^3)^2"),
        ("not (x < 1 and y > 0)", "not (x < 1 and y > 0)"),
        ("(not x < 1) and y > 0", "not x < 1 and y > 0"),
        ("x / (y * theta)", "x / (y * theta)"),
        ("-(x * y)", "-(x * y)"),
    ] {
        let e = env.ok(src);
        assert_eq!(env.pool.display(e), printed, "{src}");
    }
}

#[test]
fn literals_print_exactly() {
    let mut env = env();
    for (src, printed) in [
        ("-0", "-0"),
        ("0", "0"),
        ("-2", "-2"),
        ("1e-300", "1e-300"),
        ("1e21", "1e21"),
        ("-1e21", "-1e21"),
        ("5e-324", "5e-324"),
        ("1.7976931348623157e308", "1.7976931348623157e308"),
        ("0.1", "0.1"),
        ("1e-3", "0.001"),
        ("123456.5", "123456.5"),
        ("x < -0", "x < -0"),
        ("(-0)^x", "(-0)^x"),
        ("x^-0", "x^-0"),
        ("x^-0.5", "x^-0.5"),
    ] {
        let e = env.ok(src);
        let shown = env.pool.display(e);
        assert_eq!(shown, printed, "{src}");
        assert_eq!(env.ok(&shown), e, "{src} printed as {shown}");
    }
    let (zero, minus_zero) = (env.ok("0"), env.ok("-0"));
    assert_ne!(zero, minus_zero, "0 and -0 are distinct literals");
    assert!(env.pool.as_num(minus_zero).unwrap().is_sign_negative());
    for v in [
        1e-300,
        1e21,
        1e22,
        1.0 / 3.0,
        -2.5e-8,
        f64::MAX,
        f64::MIN_POSITIVE,
        5e-324,
        -0.0,
        0.1 + 0.2,
    ] {
        let e = env.pool.num(v);
        let shown = env.pool.display(e);
        assert_eq!(env.ok(&shown), e, "{v:e} printed as {shown}");
    }
}

#[test]
fn boolean_if_and_flags_round_trip() {
    let mut env = env();
    for src in [
        "if(x < 1, y > 0, p)",
        "not if(p, x < 1, y < 1) and p",
        "if(p, if(near, true, p), x == 1) or p",
        "p and x < 1",
        "if(p, 1, 2) + if(x > 0, x, -x)",
    ] {
        let e = env.ok(src);
        let printed = env.pool.display(e);
        assert_eq!(env.ok(&printed), e, "{src} printed as {printed}");
    }
    let (e, ty) = env.parse("if(x < 1, y > 0, p)").unwrap();
    assert_eq!(ty, Type::Boolean);
    assert_eq!(env.pool.ty(e), Type::Boolean);
    // A flag is a boolean wherever it is used.
    assert_eq!(env.parse("p").unwrap().1, Type::Boolean);
    let err = env.err("p + 1");
    assert!(
        err.message.contains("must be a number, found a boolean"),
        "{err:?}"
    );
}

// ---------------------------------------------------------------------------
// Derivatives.

/// Smooth expressions over the positive box x, y ∈ [0.5, 2] (theta free):
/// `real` may be any sign, `pos` stays positive.
fn smooth(depth: u32) -> (BoxedStrategy<String>, BoxedStrategy<String>) {
    let real_leaf = prop::sample::select(vec!["x", "y", "theta", "k", "0.5", "3"])
        .prop_map(str::to_string)
        .boxed();
    let pos_leaf = prop::sample::select(vec!["x", "y", "k", "2", "0.5"])
        .prop_map(str::to_string)
        .boxed();
    if depth == 0 {
        return (real_leaf, pos_leaf);
    }
    let (r, p) = smooth(depth - 1);
    let real = prop_oneof![
        2 => real_leaf,
        1 => (r.clone(), r.clone()).prop_map(|(a, b)| format!("({a}) + ({b})")),
        1 => (r.clone(), r.clone()).prop_map(|(a, b)| format!("({a}) - ({b})")),
        1 => (r.clone(), r.clone()).prop_map(|(a, b)| format!("({a}) * ({b})")),
        1 => (r.clone(), p.clone()).prop_map(|(a, b)| format!("({a}) / ({b})")),
        1 => r.clone().prop_map(|a| format!("-({a})")),
        1 => (prop::sample::select(vec!["sin", "cos", "tan", "atan2"]), r.clone(), r.clone()).prop_map(|(f, a, b)| {
            if f == "atan2" { format!("atan2({a}, {b})") } else { format!("{f}({a})") }
        }),
        1 => p.clone().prop_map(|a| format!("log({a})")),
        1 => (r.clone(), prop::sample::select(vec!["2", "3", "0", "1"])).prop_map(|(a, n)| format!("({a})^{n}")),
        1 => (p.clone(), prop::sample::select(vec!["-1", "-2", "0.5", "1.5", "-0.5"])).prop_map(|(a, n)| format!("({a})^{n}")),
        1 => (p.clone(), r.clone()).prop_map(|(a, b)| format!("({a})^(({b}) / 4)")),
    ]
    .boxed();
    let pos = prop_oneof![
        2 => pos_leaf,
        1 => r.clone().prop_map(|a| format!("exp(({a}) / 4)")),
        1 => r.clone().prop_map(|a| format!("1 + ({a})^2")),
        1 => (p.clone(), p.clone()).prop_map(|(a, b)| format!("({a}) * ({b})")),
        1 => (p.clone(), p.clone()).prop_map(|(a, b)| format!("({a}) + ({b})")),
        1 => (p.clone(), p.clone()).prop_map(|(a, b)| format!("({a}) / ({b})")),
        1 => p.clone().prop_map(|a| format!("sqrt({a})")),
    ]
    .boxed();
    (real, pos)
}

/// The same, wrapped in the non-smooth functions (checked away from kinks).
fn kinked() -> impl Strategy<Value = String> {
    let (r, p) = smooth(2);
    prop_oneof![
        r.clone().prop_map(|a| format!("abs({a})")),
        (r.clone(), r.clone()).prop_map(|(a, b)| format!("min({a}, {b})")),
        (r.clone(), r.clone()).prop_map(|(a, b)| format!("max({a}, {b})")),
        (r.clone(), p.clone()).prop_map(|(a, b)| format!("sat({a}, {b})")),
        (r.clone(), r.clone()).prop_map(|(a, b)| format!("sat({a}, {b})")),
        (r.clone(), r.clone(), r.clone()).prop_map(|(a, b, c)| format!("clamp({a}, {b}, {c})")),
        (r.clone(), r.clone(), r.clone(), r.clone())
            .prop_map(|(a, b, c, d)| format!("if({a} < {b}, {c}, {d})")),
        (r.clone(), r.clone(), r.clone())
            .prop_map(|(a, b, c)| format!("if({a} > 0 and {b} > 0, {c}, 2 * ({c}))")),
        (r.clone(), r.clone()).prop_map(|(a, b)| format!("sgn({a}) * ({b})")),
        (r.clone(), r).prop_map(|(a, b)| format!("abs({a}) * ({b}) + max({a}, 0)")),
    ]
}

/// Outcome of comparing a symbolic derivative with finite differences.
enum Fd {
    /// Values huge, not finite, or the differences do not settle (a
    /// singularity or kink near the point): no verdict.
    Skip,
    Agree,
    Disagree(f64, f64),
}

fn check_derivative(env: &mut Env, src: &str, wrt: usize, v: &[f64]) -> Fd {
    let e = env.ok(src);
    let d = env.pool.derivative(e, VarId(wrt as u32));
    let program = Program::compile(&env.pool, &[e, d]);
    let at = |dv: f64| {
        let mut w = v.to_vec();
        w[wrt] += dv;
        program.eval(&w)
    };
    let base = at(0.0);
    let (f, symbolic) = (base[0], base[1]);
    let h = 1e-4 * v[wrt].abs().max(1.0);
    let central = |h: f64| (at(h)[0] - at(-h)[0]) / (2.0 * h);
    let (coarse, fine) = (central(h), central(h / 2.0));
    // Richardson extrapolation: O(h⁴) error for smooth functions.
    let fd = (4.0 * fine - coarse) / 3.0;
    let scale = symbolic.abs().max(fd.abs()).max(1.0);
    let values = [f, symbolic, coarse, fine];
    if values.iter().any(|x| !x.is_finite() || x.abs() > 1e4)
        || (coarse - fine).abs() > 1e-3 * scale
    {
        return Fd::Skip;
    }
    if (symbolic - fd).abs() <= 1e-5 * scale {
        Fd::Agree
    } else {
        Fd::Disagree(symbolic, fd)
    }
}

fn positive_point() -> impl Strategy<Value = Vec<f64>> {
    (0.5..2.0f64, 0.5..2.0f64, -3.0..3.0f64).prop_map(|(x, y, t)| point(x, y, t, 0.0, 0.0, false))
}

fn check(src: &str, wrt: usize, v: &[f64]) -> Result<(), TestCaseError> {
    let mut env = env();
    match check_derivative(&mut env, src, wrt, v) {
        Fd::Skip => Err(TestCaseError::reject("ill-conditioned point")),
        Fd::Agree => Ok(()),
        Fd::Disagree(s, fd) => {
            let e = env.ok(src);
            let d = env.pool.derivative(e, VarId(wrt as u32));
            Err(TestCaseError::fail(format!(
                "d/d{} `{src}` at {v:?}: symbolic {s} (`{}`) vs finite differences {fd}",
                ["x", "y", "theta"][wrt],
                env.pool.display(d)
            )))
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, max_global_rejects: 20000, ..ProptestConfig::default() })]

    #[test]
    fn derivatives_match_finite_differences(src in smooth(3).0, wrt in 0usize..3, v in positive_point()) {
        check(&src, wrt, &v)?;
    }

    #[test]
    fn derivatives_of_kinked_functions_away_from_kinks(src in kinked(), wrt in 0usize..3, v in positive_point()) {
        check(&src, wrt, &v)?;
    }
}

#[test]
fn derivative_rules_by_hand() {
    let mut env = env();
    let (x, y) = (env.var("x"), env.var("y"));
    let cases: [(&str, VarId, [f64; 2], f64); 20] = [
        ("abs(x)", x, [-2.0, 0.0], -1.0),
        ("abs(x)", x, [3.0, 0.0], 1.0),
        ("sgn(x) * 5", x, [3.0, 0.0], 0.0),
        ("min(x, y)", x, [1.0, 2.0], 1.0),
        ("min(x, y)", y, [1.0, 2.0], 0.0),
        ("max(x, y)", y, [1.0, 2.0], 1.0),
        ("sat(x, 1)", x, [0.5, 0.0], 1.0),
        ("sat(x, 1)", x, [2.0, 0.0], 0.0),
        ("sat(x, 1)", x, [-2.0, 0.0], 0.0),
        ("sat(2 * x, y)", y, [3.0, 1.0], 1.0),
        ("sat(2 * x, y)", y, [-3.0, 1.0], -1.0),
        // A negative bound: clamp(x, 1, -1) is -1 = y whatever x is.
        ("sat(x, y)", y, [0.3, -1.0], 1.0),
        ("clamp(x, y, 3)", y, [0.0, 1.0], 1.0),
        ("clamp(x, 0, 1)", x, [0.5, 0.0], 1.0),
        ("clamp(x, 2, y)", y, [0.0, 1.0], 1.0),
        ("clamp(x, 2, 1)", x, [1.5, 0.0], 0.0),
        ("if(x > 0, x^2, -x)", x, [3.0, 0.0], 6.0),
        ("if(x > 0, x^2, -x)", x, [-3.0, 0.0], -1.0),
        ("x^3", x, [2.0, 0.0], 12.0),
        ("atan2(y, x)", x, [1.0, 1.0], -0.5),
    ];
    for (src, wrt, [a, b], want) in cases {
        let e = env.ok(src);
        let d = env.pool.derivative(e, wrt);
        let got = env.eval(d, &point(a, b, 0.0, 0.0, 0.0, false));
        assert!(
            (got - want).abs() < 1e-12,
            "d `{src}` at ({a}, {b}) = `{}` = {got}, want {want}",
            env.pool.display(d)
        );
    }
    // Terms without the variable differentiate to the literal 0.
    let e = env.ok("sin(y) * k + if(p, y, 2)");
    let d = env.pool.derivative(e, x);
    assert_eq!(env.pool.as_num(d), Some(0.0), "{}", env.pool.display(d));
}

// ---------------------------------------------------------------------------
// Diagnostics.

fn assert_error(env: &mut Env, src: &str, column: usize, message: &str, help: Option<&str>) {
    let err = env.err(src);
    assert_eq!(err.column, column, "`{src}`: {err:?}");
    assert!(
        err.message.contains(message),
        "`{src}`: message {:?} should contain {message:?}",
        err.message
    );
    if let Some(h) = help {
        let got = err.help.clone().unwrap_or_default();
        assert!(
            got.contains(h),
            "`{src}`: help {got:?} should contain {h:?}"
        );
    }
    assert!(err.width >= 1);
}

#[test]
fn errors_name_the_column_and_the_fix() {
    let mut env = env();
    let e = &mut env;
    assert_error(
        e,
        "omga",
        1,
        "unknown name `omga`",
        Some("did you mean `omega`?"),
    );
    assert_error(e, "x + omga * 2", 5, "unknown name `omga`", Some("`omega`"));
    assert_error(e, "θ + omga", 5, "unknown name", Some("`omega`")); // columns count characters
    assert_error(
        e,
        "sine(x)",
        1,
        "unknown function `sine`",
        Some("did you mean `sin`?"),
    );
    assert_error(
        e,
        "2 * sine(x)",
        5,
        "unknown function `sine`",
        Some("`sin`"),
    );
    assert_error(e, "sin", 1, "`sin` is a function", Some("sin(x)"));
    assert_error(e, "x(2)", 1, "`x` is not a function", None);
    assert_error(
        e,
        "sat(x)",
        1,
        "`sat` takes 2 arguments, found 1",
        Some("sat(x, m)"),
    );
    assert_error(
        e,
        "clamp(x, 1)",
        1,
        "`clamp` takes 3 arguments, found 2",
        Some("clamp(x, lo, hi)"),
    );
    assert_error(
        e,
        "y + sin(x, y)",
        5,
        "`sin` takes 1 argument, found 2",
        None,
    );
    assert_error(e, "sin()", 1, "takes 1 argument, found 0", None);
    assert_error(
        e,
        "x + (y < 1)",
        5,
        "right side of an arithmetic or comparison operator must be a number, found a boolean",
        Some("if("),
    );
    assert_error(e, "(y < 1) * 2", 1, "left side", None);
    assert_error(
        e,
        "x and y < 1",
        1,
        "left side of a logical operator must be a boolean, found a number",
        None,
    );
    assert_error(
        e,
        "if(x, 1, 2)",
        4,
        "condition of `if` (argument 1) must be a boolean, found a number",
        None,
    );
    assert_error(
        e,
        "if(x < 1, 1, y > 2)",
        14,
        "branches of `if` must have one type",
        None,
    );
    assert_error(
        e,
        "sin(x < 1)",
        5,
        "argument 1 of `sin` must be a number",
        None,
    );
    assert_error(e, "not x", 5, "operand of `not` must be a boolean", None);
    assert_error(
        e,
        "-(x < 1)",
        2,
        "operand of unary `-` must be a number",
        None,
    );
    assert_error(
        e,
        "x < y < theta",
        7,
        "comparisons cannot be chained",
        Some("and"),
    );
    assert_error(e, "x == y != 1", 8, "comparisons cannot be chained", None);
    assert_error(e, "x = 1", 3, "`=` is not an operator", Some("=="));
    assert_error(e, "x ** 2", 3, "`**` is not an operator", Some("`^`"));
    assert_error(e, "x < 1 & y > 0", 7, "`&` is not an operator", Some("and"));
    assert_error(e, "x < 1 | y > 0", 7, "`|` is not an operator", Some("or"));
    assert_error(e, "x $ 1", 3, "unexpected character `$`", None);
    assert_error(
        e,
        "x y",
        3,
        "unexpected name `y` after the end of the expression",
        None,
    );
    assert_error(e, "2x", 2, "after the end", Some("operator"));
    assert_error(e, "x + 1)", 6, "unexpected `)`", None);
    assert_error(e, "", 1, "empty", None);
    assert_error(e, "   ", 1, "empty", None);
    assert_error(
        e,
        "(x + 1",
        7,
        "expected `)` to close the `(` at column 1",
        None,
    );
    assert_error(e, "((x) + (y)", 11, "to close the `(` at column 1", None);
    assert_error(e, "sin(x", 6, "expected `,` or `)`", None);
    assert_error(
        e,
        "x +",
        4,
        "expected a number, a name or `(`, found end of expression",
        None,
    );
    assert_error(e, "x * * y", 5, "found `*`", None);
    assert_error(e, "and x", 1, "`and` needs an operand", None);
    assert_error(e, "x < 1 and or y < 1", 11, "`or` needs an operand", None);
    assert_error(
        e,
        "near + 1",
        1,
        "left side of an arithmetic or comparison operator must be a number",
        None,
    );
    assert_error(
        e,
        "if",
        1,
        "`if` is a function",
        Some("if(condition, then, else)"),
    );
    assert_error(
        e,
        "p and x",
        7,
        "right side of a logical operator must be a boolean",
        None,
    );
    assert_error(
        e,
        "p or p or x",
        11,
        "right side of a logical operator must be a boolean",
        None,
    );
    assert_error(e, "1e999", 1, "too large", None);
    assert_error(e, "x + 1e-999", 5, "too small", None);
    // A type the caller expects, with the whole expression underlined.
    let err = parse("  x + 1 ", &e.pool, &e.names, Type::Boolean).unwrap_err();
    assert_eq!((err.column, err.width), (3, 5), "{err:?}");
    assert!(
        err.message.contains("expected a boolean, found a number"),
        "{err:?}"
    );
    let err = parse("x < 1", &e.pool, &e.names, Type::Number).unwrap_err();
    assert!(
        err.message.contains("expected a number, found a boolean"),
        "{err:?}"
    );
    // An input where the resolver forbids it.
    e.names.allow_input = false;
    assert_error(
        e,
        "x + u",
        5,
        "`u` cannot be used here: inputs may appear only in dynamics",
        None,
    );
    e.names.allow_input = true;
    e.ok("x + u");
}

#[test]
fn type_error_spans_cover_the_operand() {
    let mut env = env();
    let err = env.err("x + (y < 1)");
    assert_eq!((err.column, err.width), (5, 7), "{err:?}");
    let err = env.err("if(x + 1, 1, 2)");
    assert_eq!((err.column, err.width), (4, 5), "{err:?}");
}

// ---------------------------------------------------------------------------
// Limits: deep or long input is refused or handled without recursion.

fn assert_nesting_error(env: &mut Env, src: &str) {
    let err = env.err(src);
    assert!(err.message.contains("nests deeper"), "{err:?}");
}

#[test]
fn deep_nesting_is_a_clean_error() {
    let mut env = env();
    let n = 200_000;
    assert_nesting_error(&mut env, &format!("{}x{}", "(".repeat(n), ")".repeat(n)));
    assert_nesting_error(&mut env, &format!("{}x", "-".repeat(100_000)));
    assert_nesting_error(&mut env, &format!("{}p", "not ".repeat(100_000)));
    assert_nesting_error(&mut env, &format!("{}p", "!".repeat(100_000)));
    assert_nesting_error(
        &mut env,
        &format!("{}x{}", "sin(".repeat(100_000), ")".repeat(100_000)),
    );
    assert_nesting_error(&mut env, &format!("x{}", "^x".repeat(100_000)));
    // Unclosed: the nesting limit comes first.
    assert_nesting_error(&mut env, &"(".repeat(n));
}

#[test]
fn overlong_input_is_a_clean_error() {
    let mut env = env();
    let err = env.err(&"x + ".repeat(300_000));
    assert!(err.message.contains("the limit is"), "{err:?}");
}

#[test]
fn documented_depths_parse() {
    // The contract promises at least 200 expression levels.
    let mut env = env();
    for src in [
        format!("{}x{}", "(".repeat(200), ")".repeat(200)),
        format!("{}x{}", "sin(".repeat(200), ")".repeat(200)),
        format!("{}x{}", "(1 + ".repeat(200), ")".repeat(200)),
        format!("{}x{}", "max(x, 1 + 2 * ".repeat(200), ")".repeat(200)),
        format!("{}x", "- ".repeat(200)),
    ] {
        let e = env.ok(&src);
        let printed = env.pool.display(e);
        assert_eq!(env.ok(&printed), e);
    }
}

#[test]
fn long_flat_expressions_parse_print_compile() {
    let mut env = env();
    let n = 10_000;
    let terms: Vec<String> = (0..n)
        .map(|i| {
            if i % 2 == 0 {
                "x".to_string()
            } else {
                format!("{i}")
            }
        })
        .collect();
    let src = terms.join(" + ");
    let e = env.ok(&src);
    let printed = env.pool.display(e);
    assert_eq!(env.ok(&printed), e);
    let v = point(0.25, 0.0, 0.0, 0.0, 0.0, false);
    let want: f64 = (0..n)
        .map(|i| if i % 2 == 0 { 0.25 } else { i as f64 })
        .sum();
    assert_eq!(env.eval(e, &v), want);
    let d = env.pool.derivative(e, env.var("x"));
    assert_eq!(env.eval(d, &v), (n / 2) as f64);
    // Left-nested subtraction and a long conjunction, likewise.
    let diff = (0..n).map(|_| "x").collect::<Vec<_>>().join(" - ");
    let e = env.ok(&diff);
    assert_eq!(env.eval(e, &v), 0.25 - (n - 1) as f64 * 0.25);
    assert_eq!(env.ok(&env.pool.display(e)), e);
    let conj = (0..n)
        .map(|i| format!("x < {i}"))
        .collect::<Vec<_>>()
        .join(" and ");
    let e = env.ok(&conj);
    assert_eq!(env.eval(e, &v), 0.0, "x < 0 is false");
    assert_eq!(env.ok(&env.pool.display(e)), e);
}

#[test]
fn shared_dags_print_in_bounded_space() {
    let mut env = env();
    let mut e = env.ok("x + y");
    for _ in 0..60 {
        e = env.pool.binary(Op2::Mul, e, e);
    }
    let printed = env.pool.display(e);
    assert!(printed.len() <= (1 << 20) + 8, "{} bytes", printed.len());
    assert!(printed.ends_with('…'));
    assert!(env.eval(e, &point(1.0, 0.0, 0.0, 0.0, 0.0, false)) == 1.0);
}

#[test]
fn huge_exponents_do_not_hang_or_panic() {
    let mut env = env();
    let e = env.ok("x^1000000000");
    let at = |x: f64| point(x, 0.0, 0.0, 0.0, 0.0, false);
    assert_eq!(env.eval(e, &at(1.0)), 1.0);
    assert_eq!(env.eval(e, &at(0.5)), 0.0);
    assert_eq!(env.eval(e, &at(2.0)), f64::INFINITY);
    assert_eq!(env.eval(e, &at(-1.0)), 1.0);
    let d = env.pool.derivative(e, env.var("x"));
    assert_eq!(env.eval(d, &at(1.0)), 1e9);
    assert_eq!(env.eval(d, &at(0.5)), 0.0);
    assert_eq!(env.ok(&env.pool.display(e)), e);
    let e = env.ok("x^-1e300 + 2^x");
    assert!(!env.eval(e, &at(0.5)).is_nan());
    let d = env.pool.derivative(e, env.var("x"));
    env.eval(d, &at(0.5));
}

// ---------------------------------------------------------------------------
// Hash-consing and the exact rewrites of the constructors.

#[test]
fn equal_terms_share_an_id() {
    let mut env = env();
    let a = env.ok("sin(x) * (y + 1) < k");
    let size = env.pool.len();
    let b = env.ok("sin( x )*(y+1) < k");
    assert_eq!(a, b);
    assert_eq!(env.pool.len(), size, "re-parsing allocates nothing");
    // Built by hand, the same term.
    let x = env.pool.var_ref(env.var("x"));
    let y = env.pool.var_ref(env.var("y"));
    let k = env.pool.var_ref(env.var("k"));
    let one = env.pool.num(1.0);
    let s = env.pool.unary(Op1::Sin, x);
    let y1 = env.pool.binary(Op2::Add, y, one);
    let prod = env.pool.binary(Op2::Mul, s, y1);
    assert_eq!(env.pool.binary(Op2::Lt, prod, k), a);
    // Defines are shared, not copied.
    assert_eq!(env.ok("E"), env.ok("x * y + 1"));
}

#[test]
fn junctions_flatten_and_absorb() {
    let mut env = env();
    let (a, b, c) = (env.ok("x < 1"), env.ok("y < 1"), env.ok("theta < 1"));
    let left = env.ok("(x < 1 and y < 1) and theta < 1");
    let right = env.ok("x < 1 and (y < 1 and theta < 1)");
    assert_eq!(left, right);
    match env.pool.node(left) {
        Node::And(ts) => assert_eq!(&ts[..], &[a, b, c]),
        other => panic!("{other:?}"),
    }
    assert_eq!(env.ok("x < 1 and true"), a);
    assert_eq!(env.ok("true and x < 1"), a);
    assert_eq!(env.ok("x < 1 and false"), env.pool.bool(false));
    assert_eq!(env.ok("x < 1 or true"), env.pool.bool(true));
    assert_eq!(env.ok("false or x < 1"), a);
    assert_eq!(env.ok("x < 1 and x < 1"), a);
    assert_eq!(
        env.ok("(x < 1 or y < 1) or (theta < 1 or x < 1)"),
        env.ok("x < 1 or y < 1 or theta < 1")
    );
    assert_eq!(env.pool.and([]), env.pool.bool(true));
    assert_eq!(env.pool.or([]), env.pool.bool(false));
    // Mixed: an `or` inside an `and` stays a child.
    let mixed = env.ok("x < 1 and (y < 1 or theta < 1)");
    assert!(matches!(env.pool.node(mixed), Node::And(ts) if ts.len() == 2));
}

#[test]
fn negations_cancel() {
    let mut env = env();
    let p = env.ok("p");
    assert_eq!(env.ok("not not p"), p);
    assert_eq!(env.ok("!!p"), p);
    assert_eq!(env.ok("not !p"), p);
    assert_eq!(env.ok("not not x < 1"), env.ok("x < 1"));
    assert_eq!(env.ok("not true"), env.pool.bool(false));
    assert_eq!(env.ok("- -x"), env.ok("x"));
    assert_eq!(env.ok("-(-(x))"), env.ok("x"));
    assert_eq!(env.ok("-2"), env.pool.num(-2.0));
    assert_eq!(env.ok("-(2)"), env.pool.num(-2.0));
    assert_eq!(env.ok("if(true, x, y)"), env.ok("x"));
    assert_eq!(env.ok("if(false, x, y)"), env.ok("y"));
    assert_eq!(env.ok("if(p, x, x)"), env.ok("x"));
}

#[test]
fn literal_arithmetic_folds_only_when_exact() {
    let mut env = env();
    assert_eq!(env.ok("2 + 3"), env.pool.num(5.0));
    assert_eq!(env.ok("2 * 3 - 10"), env.pool.num(-4.0));
    assert_eq!(env.ok("3 < 2"), env.pool.bool(false));
    assert_eq!(env.ok("1 == 1"), env.pool.bool(true));
    for src in [
        "0.1 + 0.2",
        "9007199254740992 + 1",
        "1 / 3",
        "2^0.5",
        "2^3",
        "1e300 * 1e300",
        "0.5 * 3",
        "min(1, 2)",
        "sqrt(4)",
    ] {
        let e = env.ok(src);
        assert!(
            env.pool.as_num(e).is_none(),
            "`{src}` must stay symbolic, got {}",
            env.pool.display(e)
        );
        let printed = env.pool.display(e);
        assert_eq!(env.ok(&printed), e);
    }
    // 0 * -1 folds to -0 (what f64 evaluation gives), printed as such.
    let e = env.ok("0 * -1");
    assert_eq!(env.pool.display(e), "-0");
    assert_eq!(env.ok("-0"), e);
}

#[test]
fn substitution_rebuilds_and_folds() {
    let mut env = env();
    let e = env.ok("x * y + x");
    let two = env.pool.num(2.0);
    let x = env.var("x");
    let s = env.pool.substitute(e, &|v| (v == x).then_some(two));
    assert_eq!(s, env.ok("2 * y + 2"));
    let free = env.pool.free_vars(e);
    assert_eq!(free, vec![env.var("x"), env.var("y")]);
}

/// Solver answers are cached by (pool lineage, term id): a clone may grow
/// differently from its original, so it must not share the lineage, and
/// no two pools may.
#[test]
fn every_pool_and_clone_has_its_own_lineage() {
    let a = ctbt::expr::ExprPool::new();
    let b = ctbt::expr::ExprPool::new();
    let c = a.clone();
    assert_ne!(a.lineage(), b.lineage());
    assert_ne!(a.lineage(), c.lineage());
    assert_ne!(b.lineage(), c.lineage());
}

/// The pool is append-only: growing it keeps its lineage and what every
/// existing id means, and a reference to a node stays valid while terms are
/// interned through a shared reference (this test compiles only because
/// interning takes `&self`).
#[test]
fn growing_a_pool_keeps_its_lineage_and_every_id() {
    let mut pool = ExprPool::new();
    let x = pool.add_var("x", VarKind::State);
    let pool = pool; // from here on only shared references
    let xr = pool.var_ref(x);
    let one = pool.num(1.0);
    let sum = pool.binary(Op2::Add, xr, one);
    let lineage = pool.lineage();
    let node: &Node = pool.node(sum);
    let grown: Vec<ExprId> = (0..5_000)
        .map(|i| {
            let c = pool.num(i as f64 + 0.5);
            pool.binary(Op2::Lt, sum, c)
        })
        .collect();
    assert_eq!(node, &Node::Binary(Op2::Add, xr, one));
    assert_eq!(pool.node(sum), node);
    assert_eq!(pool.lineage(), lineage);
    assert_eq!(pool.len(), 3 + 2 * 5_000);
    assert_eq!(pool.display(grown[4_999]), "x + 1 < 4999.5");
}

/// Interning from several threads at once still hash-conses: every thread
/// gets the same id for the same term, and ids name one term each.
#[test]
fn concurrent_interning_gives_one_id_per_term() {
    let mut pool = ExprPool::new();
    let x = pool.add_var("x", VarKind::State);
    let pool = pool;
    let xr = pool.var_ref(x);
    let build = |pool: &ExprPool| -> Vec<ExprId> {
        (0..2_000)
            .map(|i| {
                let c = pool.num(i as f64);
                let sum = pool.binary(Op2::Add, xr, c);
                pool.binary(Op2::Ge, sum, c)
            })
            .collect()
    };
    let per_thread: Vec<Vec<ExprId>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..4).map(|_| s.spawn(|| build(&pool))).collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for ids in &per_thread[1..] {
        assert_eq!(ids, &per_thread[0]);
    }
    // x, and per i: the literal (i = 0 folds x + 0 to x), the sum, the bound.
    assert_eq!(pool.len(), 1 + 2_000 + 1_999 + 2_000);
    assert_eq!(
        build(&pool),
        per_thread[0],
        "a sequential rebuild adds nothing"
    );
    assert_eq!(pool.len(), 1 + 2_000 + 1_999 + 2_000);
}

/// The pool counts the terms of each junction it interns once (the memory
/// `MAX_JUNCTION_TERMS` bounds): asking for the same junction again adds
/// nothing, a clone starts from the original's count.
#[test]
fn junction_terms_count_each_new_junction_once() {
    let mut pool = ExprPool::new();
    let x = pool.add_var("x", VarKind::State);
    let x = pool.var_ref(x);
    let before = pool.junction_terms();
    let bounds: Vec<_> = (0..100)
        .map(|i| {
            let c = pool.num(f64::from(i));
            let sq = pool.binary(Op2::Mul, x, x);
            let shifted = pool.binary(Op2::Sub, sq, c);
            let zero = pool.num(0.0);
            pool.binary(Op2::Ne, shifted, zero)
        })
        .collect();
    let all = pool.and(bounds.clone());
    let after = pool.junction_terms();
    assert_eq!(after - before, 100, "{}", pool.display(all));
    assert_eq!(pool.and(bounds.clone()), all);
    assert_eq!(pool.junction_terms(), after);
    let clone = pool.clone();
    assert_eq!(clone.junction_terms(), after);
    let half = pool.or(bounds[..50].to_vec());
    assert_ne!(half, all);
    assert_eq!(pool.junction_terms(), after + 50);
    assert!(ctbt::expr::MAX_JUNCTION_TERMS >= 1 << 28);
}
