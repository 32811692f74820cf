//! A term DAG compiled to a flat instruction list, for evaluation without
//! allocation: one slot per distinct subterm, booleans as 1.0 / 0.0.

use super::{ExprId, ExprPool, Node, Op1, Op2, Op3};
use std::collections::HashMap;

#[derive(Clone, Copy, Debug)]
enum Instr {
    Const(f64),
    Var(u32),
    Unary(Op1, u32),
    Binary(Op2, u32, u32),
    Ternary(Op3, u32, u32, u32),
    /// Operands are `args[start..start + len]`.
    And(u32, u32),
    Or(u32, u32),
}

/// Several terms compiled together, sharing common subterms.
#[derive(Clone, Debug)]
pub struct Program {
    instrs: Vec<Instr>,
    args: Vec<u32>,
    outputs: Vec<u32>,
}

impl Program {
    /// Compiles `roots`; output k of [`Program::run`] is the value of `roots[k]`.
    pub fn compile(pool: &ExprPool, roots: &[ExprId]) -> Program {
        let mut slot: HashMap<ExprId, u32> = HashMap::new();
        let mut instrs = Vec::new();
        let mut args = Vec::new();
        for t in pool.topological(roots) {
            let s = |c: &ExprId| slot[c];
            let instr = match pool.node(t) {
                Node::Num(n) => Instr::Const(n.0),
                Node::Bool(b) => Instr::Const(f64::from(u8::from(*b))),
                Node::Var(v) => Instr::Var(v.0),
                Node::Unary(op, a) => Instr::Unary(*op, s(a)),
                Node::Binary(op, a, b) => Instr::Binary(*op, s(a), s(b)),
                Node::Ternary(op, a, b, c) => Instr::Ternary(*op, s(a), s(b), s(c)),
                Node::And(ts) | Node::Or(ts) => {
                    let start = args.len() as u32;
                    args.extend(ts.iter().map(s));
                    let len = ts.len() as u32;
                    if matches!(pool.node(t), Node::And(_)) {
                        Instr::And(start, len)
                    } else {
                        Instr::Or(start, len)
                    }
                }
            };
            slot.insert(t, instrs.len() as u32);
            instrs.push(instr);
        }
        let outputs = roots.iter().map(|r| slot[r]).collect();
        Program {
            instrs,
            args,
            outputs,
        }
    }

    /// Slots needed by [`Program::run`].
    pub fn slots(&self) -> usize {
        self.instrs.len()
    }

    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Evaluates every slot; `vars` is indexed by `VarId`, `regs` must have
    /// [`Program::slots`] entries.
    pub fn run(&self, vars: &[f64], regs: &mut [f64]) {
        for (i, instr) in self.instrs.iter().enumerate() {
            let r = |k: u32| regs[k as usize];
            regs[i] = match *instr {
                Instr::Const(v) => v,
                Instr::Var(v) => vars[v as usize],
                Instr::Unary(op, a) => apply1(op, r(a)),
                Instr::Binary(op, a, b) => apply2(op, r(a), r(b)),
                Instr::Ternary(op, a, b, c) => apply3(op, r(a), r(b), r(c)),
                Instr::And(start, len) => truth(
                    self.args[start as usize..(start + len) as usize]
                        .iter()
                        .all(|&k| r(k) != 0.0),
                ),
                Instr::Or(start, len) => truth(
                    self.args[start as usize..(start + len) as usize]
                        .iter()
                        .any(|&k| r(k) != 0.0),
                ),
            };
        }
    }

    /// The value of output `k` after [`Program::run`].
    pub fn output(&self, regs: &[f64], k: usize) -> f64 {
        regs[self.outputs[k] as usize]
    }

    /// Convenience: run and collect all outputs (allocates).
    pub fn eval(&self, vars: &[f64]) -> Vec<f64> {
        let mut regs = vec![0.0; self.slots()];
        self.run(vars, &mut regs);
        (0..self.outputs()).map(|k| self.output(&regs, k)).collect()
    }
}

fn truth(b: bool) -> f64 {
    f64::from(u8::from(b))
}

/// sgn with sgn(0) = 0 (and NaN for NaN).
pub fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x * 0.0
    }
}

pub(crate) fn apply1(op: Op1, a: f64) -> f64 {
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

pub(crate) fn apply2(op: Op2, a: f64, b: f64) -> f64 {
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

pub(crate) fn apply3(op: Op3, a: f64, b: f64, c: f64) -> f64 {
    match op {
        Op3::Clamp => clamp(a, b, c),
        Op3::If => {
            if a != 0.0 {
                b
            } else {
                c
            }
        }
    }
}

/// Integer exponents use repeated squaring semantics of `powi` where exact
/// enough; `powf` otherwise (x^1e9 is a finite, correctly rounded or infinite value).
fn pow(a: f64, b: f64) -> f64 {
    if b.fract() == 0.0 && b.abs() <= 64.0 {
        a.powi(b as i32)
    } else {
        a.powf(b)
    }
}

/// clamp(x, lo, hi) = min(max(x, lo), hi); never panics (unlike `f64::clamp`
/// when lo > hi).
fn clamp(x: f64, lo: f64, hi: f64) -> f64 {
    x.max(lo).min(hi)
}
