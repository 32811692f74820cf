//! Formulas compiled for the integrator's inner loop.
//!
//! [`crate::expr::Program`] is the general evaluator (any variable vector,
//! two-level dispatch on node kind then operator). The simulator evaluates
//! the same few formulas millions of times with the parameters fixed, so it
//! compiles them once more into a [`Kernel`]: parameters folded into
//! constants, states read straight from the state slice, and one flat
//! opcode per operation (constant operands inlined, x^2 as x·x). Every
//! opcode computes exactly what `expr::compile` computes — the same f64
//! operations in the same order — so results are bit-identical (a test
//! checks this against `Program` on every shipped spec).

use crate::expr::{ExprId, ExprPool, Node, Op1, Op2, Op3, VarId, VarKind};
use std::collections::HashMap;

#[derive(Clone, Copy, Debug)]
enum Op {
    State(u32),
    Const(f64),
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    AddC(u32, f64),
    /// c − a.
    SubFromC(u32, f64),
    MulC(u32, f64),
    DivC(u32, f64),
    Sqr(u32),
    Neg(u32),
    Sin(u32),
    Cos(u32),
    Un(Op1, u32),
    Bin(Op2, u32, u32),
    Tern(Op3, u32, u32, u32),
    And(u32, u32),
    Or(u32, u32),
}

/// Several formulas over the states, compiled together.
#[derive(Clone, Debug)]
pub struct Kernel {
    code: Vec<Op>,
    args: Vec<u32>,
    outputs: Vec<u32>,
}

impl Kernel {
    /// Compiles `roots`; `states[i]` is read from `y[i]`. Parameters become
    /// constants; any other variable (inputs, flags) reads as 0, as in
    /// `eval::parameter_values`.
    pub fn compile(pool: &ExprPool, roots: &[ExprId], states: &[VarId]) -> Kernel {
        let mut b = Builder {
            pool,
            states,
            code: Vec::new(),
            args: Vec::new(),
            slot: HashMap::new(),
        };
        for t in pool.topological(roots) {
            match b.op(t) {
                // x·1 is x and x·(−1) is −x exactly: no instruction.
                Op::MulC(a, 1.0) => {
                    b.slot.insert(t, a);
                }
                op => {
                    let op = match op {
                        Op::MulC(a, -1.0) => Op::Neg(a),
                        op => op,
                    };
                    b.slot.insert(t, b.code.len() as u32);
                    b.code.push(op);
                }
            }
        }
        let outputs: Vec<u32> = roots.iter().map(|r| b.slot[r]).collect();
        prune(Kernel {
            code: b.code,
            args: b.args,
            outputs,
        })
    }

    /// Registers needed by [`Kernel::run`].
    pub fn slots(&self) -> usize {
        self.code.len()
    }

    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Evaluates every slot at state `y`; `regs` needs [`Kernel::slots`].
    #[inline]
    pub fn run(&self, y: &[f64], regs: &mut [f64]) {
        let regs = &mut regs[..self.code.len()];
        for (i, op) in self.code.iter().enumerate() {
            let r = |k: u32| regs[k as usize];
            regs[i] = match *op {
                Op::State(k) => y[k as usize],
                Op::Const(c) => c,
                Op::Add(a, b) => r(a) + r(b),
                Op::Sub(a, b) => r(a) - r(b),
                Op::Mul(a, b) => r(a) * r(b),
                Op::Div(a, b) => r(a) / r(b),
                Op::AddC(a, c) => r(a) + c,
                Op::SubFromC(a, c) => c - r(a),
                Op::MulC(a, c) => r(a) * c,
                Op::DivC(a, c) => r(a) / c,
                Op::Sqr(a) => r(a) * r(a),
                Op::Neg(a) => -r(a),
                Op::Sin(a) => r(a).sin(),
                Op::Cos(a) => r(a).cos(),
                Op::Un(op, a) => apply1(op, r(a)),
                Op::Bin(op, a, b) => apply2(op, r(a), r(b)),
                Op::Tern(op, a, b, c) => apply3(op, r(a), r(b), r(c)),
                Op::And(s, n) => truth(
                    self.args[s as usize..(s + n) as usize]
                        .iter()
                        .all(|&k| r(k) != 0.0),
                ),
                Op::Or(s, n) => truth(
                    self.args[s as usize..(s + n) as usize]
                        .iter()
                        .any(|&k| r(k) != 0.0),
                ),
            };
        }
    }

    /// Output `k` after [`Kernel::run`].
    #[inline]
    pub fn output(&self, regs: &[f64], k: usize) -> f64 {
        regs[self.outputs[k] as usize]
    }
}

/// The operands an instruction reads.
fn operands(op: &Op, args: &[u32]) -> Vec<u32> {
    match *op {
        Op::State(_) | Op::Const(_) => vec![],
        Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) | Op::Bin(_, a, b) => {
            vec![a, b]
        }
        Op::AddC(a, _) | Op::SubFromC(a, _) | Op::MulC(a, _) | Op::DivC(a, _) => vec![a],
        Op::Sqr(a) | Op::Neg(a) | Op::Sin(a) | Op::Cos(a) | Op::Un(_, a) => vec![a],
        Op::Tern(_, a, b, c) => vec![a, b, c],
        Op::And(s, n) | Op::Or(s, n) => args[s as usize..(s + n) as usize].to_vec(),
    }
}

/// Drops instructions no output needs (constants folded into their users)
/// and renumbers the rest.
fn prune(k: Kernel) -> Kernel {
    let mut live = vec![false; k.code.len()];
    for &o in &k.outputs {
        live[o as usize] = true;
    }
    for i in (0..k.code.len()).rev() {
        if live[i] {
            for a in operands(&k.code[i], &k.args) {
                live[a as usize] = true;
            }
        }
    }
    let mut new_index = vec![u32::MAX; k.code.len()];
    let (mut code, mut args) = (Vec::new(), Vec::new());
    for (i, op) in k.code.iter().enumerate() {
        if !live[i] {
            continue;
        }
        let m = |a: u32| new_index[a as usize];
        let op = match *op {
            Op::Add(a, b) => Op::Add(m(a), m(b)),
            Op::Sub(a, b) => Op::Sub(m(a), m(b)),
            Op::Mul(a, b) => Op::Mul(m(a), m(b)),
            Op::Div(a, b) => Op::Div(m(a), m(b)),
            Op::Bin(o, a, b) => Op::Bin(o, m(a), m(b)),
            Op::AddC(a, c) => Op::AddC(m(a), c),
            Op::SubFromC(a, c) => Op::SubFromC(m(a), c),
            Op::MulC(a, c) => Op::MulC(m(a), c),
            Op::DivC(a, c) => Op::DivC(m(a), c),
            Op::Sqr(a) => Op::Sqr(m(a)),
            Op::Neg(a) => Op::Neg(m(a)),
            Op::Sin(a) => Op::Sin(m(a)),
            Op::Cos(a) => Op::Cos(m(a)),
            Op::Un(o, a) => Op::Un(o, m(a)),
            Op::Tern(o, a, b, c) => Op::Tern(o, m(a), m(b), m(c)),
            Op::And(s, n) | Op::Or(s, n) => {
                let start = args.len() as u32;
                args.extend(k.args[s as usize..(s + n) as usize].iter().map(|&a| m(a)));
                if matches!(op, Op::And(..)) {
                    Op::And(start, n)
                } else {
                    Op::Or(start, n)
                }
            }
            op @ (Op::State(_) | Op::Const(_)) => op,
        };
        new_index[i] = code.len() as u32;
        code.push(op);
    }
    let outputs = k.outputs.iter().map(|&o| new_index[o as usize]).collect();
    Kernel {
        code,
        args,
        outputs,
    }
}

struct Builder<'a> {
    pool: &'a ExprPool,
    states: &'a [VarId],
    code: Vec<Op>,
    args: Vec<u32>,
    slot: HashMap<ExprId, u32>,
}

impl Builder<'_> {
    fn constant(&self, e: ExprId) -> Option<f64> {
        match self.code[self.slot[&e] as usize] {
            Op::Const(c) => Some(c),
            _ => None,
        }
    }

    fn op(&mut self, t: ExprId) -> Op {
        let s = |b: &Self, e: &ExprId| b.slot[e];
        match self.pool.node(t) {
            Node::Num(n) => Op::Const(n.0),
            Node::Bool(v) => Op::Const(truth(*v)),
            Node::Var(v) => match self.states.iter().position(|x| x == v) {
                Some(i) => Op::State(i as u32),
                None => Op::Const(match self.pool.var(*v).kind {
                    VarKind::Param(p) => p,
                    _ => 0.0,
                }),
            },
            Node::Unary(op, a) => match (self.constant(*a), op) {
                (Some(x), _) => Op::Const(apply1(*op, x)),
                (None, Op1::Neg) => Op::Neg(s(self, a)),
                (None, Op1::Sin) => Op::Sin(s(self, a)),
                (None, Op1::Cos) => Op::Cos(s(self, a)),
                (None, _) => Op::Un(*op, s(self, a)),
            },
            Node::Binary(op, a, b) => self.binary(*op, *a, *b),
            Node::Ternary(op, a, b, c) => {
                match (self.constant(*a), self.constant(*b), self.constant(*c)) {
                    (Some(x), Some(y), Some(z)) => Op::Const(apply3(*op, x, y, z)),
                    _ => Op::Tern(*op, s(self, a), s(self, b), s(self, c)),
                }
            }
            Node::And(ts) | Node::Or(ts) => {
                let start = self.args.len() as u32;
                let ts: Vec<u32> = ts.iter().map(|e| s(self, e)).collect();
                self.args.extend(&ts);
                if matches!(self.pool.node(t), Node::And(_)) {
                    Op::And(start, ts.len() as u32)
                } else {
                    Op::Or(start, ts.len() as u32)
                }
            }
        }
    }

    /// Inlines constant operands where the operation stays exactly the
    /// same in IEEE arithmetic: c·x = x·c, c + x = x + c, x − c = x + (−c).
    fn binary(&self, op: Op2, a: ExprId, b: ExprId) -> Op {
        let (sa, sb) = (self.slot[&a], self.slot[&b]);
        match (self.constant(a), self.constant(b), op) {
            (Some(x), Some(y), _) => Op::Const(apply2(op, x, y)),
            (None, Some(c), Op2::Add) => Op::AddC(sa, c),
            (Some(c), None, Op2::Add) => Op::AddC(sb, c),
            (None, Some(c), Op2::Sub) => Op::AddC(sa, -c),
            (Some(c), None, Op2::Sub) => Op::SubFromC(sb, c),
            (None, Some(c), Op2::Mul) => Op::MulC(sa, c),
            (Some(c), None, Op2::Mul) => Op::MulC(sb, c),
            (None, Some(c), Op2::Div) => Op::DivC(sa, c),
            (None, Some(2.0), Op2::Pow) => Op::Sqr(sa),
            (_, _, Op2::Add) => Op::Add(sa, sb),
            (_, _, Op2::Sub) => Op::Sub(sa, sb),
            (_, _, Op2::Mul) => Op::Mul(sa, sb),
            (_, _, Op2::Div) => Op::Div(sa, sb),
            _ => Op::Bin(op, sa, sb),
        }
    }
}

// The semantics below mirror `expr::compile` operation for operation.

fn truth(b: bool) -> f64 {
    f64::from(u8::from(b))
}

fn apply1(op: Op1, a: f64) -> f64 {
    match op {
        Op1::Neg => -a,
        Op1::Not => truth(a == 0.0),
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

/// sgn with sgn(0) = 0 and NaN for NaN, as `expr::compile::sgn`.
fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x * 0.0
    }
}

fn apply2(op: Op2, a: f64, b: f64) -> f64 {
    match op {
        Op2::Add => a + b,
        Op2::Sub => a - b,
        Op2::Mul => a * b,
        Op2::Div => a / b,
        Op2::Pow => {
            if b.fract() == 0.0 && b.abs() <= 64.0 {
                a.powi(b as i32)
            } else {
                a.powf(b)
            }
        }
        Op2::Min => a.min(b),
        Op2::Max => a.max(b),
        Op2::Atan2 => a.atan2(b),
        Op2::Sat => a.max(-b).min(b),
        Op2::Lt => truth(a < b),
        Op2::Le => truth(a <= b),
        Op2::Gt => truth(a > b),
        Op2::Ge => truth(a >= b),
        Op2::Eq => truth(a == b),
        Op2::Ne => truth(a != b),
    }
}

fn apply3(op: Op3, a: f64, b: f64, c: f64) -> f64 {
    match op {
        Op3::Clamp => a.max(b).min(c),
        Op3::If => {
            if a != 0.0 {
                b
            } else {
                c
            }
        }
    }
}
