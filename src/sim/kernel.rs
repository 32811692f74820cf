//! Formulas compiled for the integrator's inner loop: a lowering of a
//! [`Program`].
//!
//! The simulator evaluates the same few formulas millions of times with the
//! parameters fixed. So a kernel is a `Program` compiled with the states
//! bound to the state slice and every other variable a constant
//! (parameters their value; inputs and flags 0, as in
//! `eval::parameter_values`), which folds every constant subterm, lowered
//! to one flat instruction per operation, executed in order. Small formulas
//! then pay one dispatch per operation rather than a run's loop setup;
//! constant operands are inlined (x + c, x − c, c − x, x·c, x / c), x^2 is
//! x·x and x·1 is x.
//!
//! An instruction says where its operands come from, never what an
//! operation means: every one computes through [`crate::expr::scalar`], so
//! a kernel's outputs are its program's bit for bit (NaN for NaN;
//! tests/scalar_ops.rs checks every operator, tests/sim.rs every shipped
//! spec's formulas).

use crate::expr::scalar::{apply_binary, apply_ternary, apply_unary, holds, junction, square};
use crate::expr::{Binding, ExprId, ExprPool, Op1, Op2, Op3, Operation, Program, VarId, VarKind};

#[derive(Clone, Copy, Debug)]
enum Instr {
    /// `y[k]`.
    Input(u32),
    Const(f64),
    // The hot operations with their operator fixed, so each is a match arm
    // of its own rather than a second dispatch.
    Add(u32, u32),
    Sub(u32, u32),
    Mul(u32, u32),
    Div(u32, u32),
    /// x + c (also c + x: IEEE addition commutes).
    AddC(u32, f64),
    /// x − c.
    SubC(u32, f64),
    /// c − x.
    CSub(u32, f64),
    /// x·c (also c·x).
    MulC(u32, f64),
    /// x / c.
    DivC(u32, f64),
    /// x^2.
    Sqr(u32),
    Neg(u32),
    Sin(u32),
    Cos(u32),
    Un(Op1, u32),
    Bin(Op2, u32, u32),
    Tern(Op3, u32, u32, u32),
    /// A conjunction (true) or disjunction of `args[start..start + n]`.
    Junction(bool, u32, u32),
}

/// Several formulas over the states, compiled together.
#[derive(Clone, Debug)]
pub struct Kernel {
    code: Vec<Instr>,
    args: Vec<u32>,
    outputs: Vec<u32>,
}

impl Kernel {
    /// Compiles `roots`; `states[i]` is read from `y[i]`. Parameters become
    /// constants; any other variable (inputs, flags) reads as 0, as in
    /// `eval::parameter_values`.
    pub fn compile(pool: &ExprPool, roots: &[ExprId], states: &[VarId]) -> Kernel {
        let bind = |v: VarId| match states.iter().position(|&s| s == v) {
            Some(i) => Binding::Input(i as u32),
            None => Binding::Const(match pool.var(v).kind {
                VarKind::Param(p) => p,
                _ => 0.0,
            }),
        };
        Kernel::lower(&Program::compile_bound(pool, roots, &bind))
    }

    /// One instruction per operation of `program`, in its order; constants
    /// and inputs become instructions only where an operand reads them from
    /// a register.
    fn lower(program: &Program) -> Kernel {
        let mut l = Lowering {
            program,
            kernel: Kernel {
                code: Vec::new(),
                args: Vec::new(),
                outputs: Vec::new(),
            },
            at: vec![None; program.slots()],
        };
        let first = program.constants().len() + program.inputs().len();
        for (k, (_, op)) in program.operations().into_iter().enumerate() {
            let r = l.operation(op);
            l.at[first + k] = Some(r);
        }
        let outputs = (0..program.outputs())
            .map(|k| l.register(program.output_register(k) as u32))
            .collect();
        l.kernel.outputs = outputs;
        l.kernel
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
                Instr::Input(k) => y[k as usize],
                Instr::Const(c) => c,
                Instr::Add(a, b) => apply_binary(Op2::Add, r(a), r(b)),
                Instr::Sub(a, b) => apply_binary(Op2::Sub, r(a), r(b)),
                Instr::Mul(a, b) => apply_binary(Op2::Mul, r(a), r(b)),
                Instr::Div(a, b) => apply_binary(Op2::Div, r(a), r(b)),
                Instr::AddC(a, c) => apply_binary(Op2::Add, r(a), c),
                Instr::SubC(a, c) => apply_binary(Op2::Sub, r(a), c),
                Instr::CSub(a, c) => apply_binary(Op2::Sub, c, r(a)),
                Instr::MulC(a, c) => apply_binary(Op2::Mul, r(a), c),
                Instr::DivC(a, c) => apply_binary(Op2::Div, r(a), c),
                Instr::Sqr(a) => square(r(a)),
                Instr::Neg(a) => apply_unary(Op1::Neg, r(a)),
                Instr::Sin(a) => apply_unary(Op1::Sin, r(a)),
                Instr::Cos(a) => apply_unary(Op1::Cos, r(a)),
                Instr::Un(op, a) => apply_unary(op, r(a)),
                Instr::Bin(op, a, b) => apply_binary(op, r(a), r(b)),
                Instr::Tern(op, a, b, c) => apply_ternary(op, r(a), r(b), r(c)),
                Instr::Junction(and, s, n) => {
                    let operands = &self.args[s as usize..(s + n) as usize];
                    let trues: usize = operands.iter().map(|&k| usize::from(holds(r(k)))).sum();
                    junction(and, trues, operands.len())
                }
            };
        }
    }

    /// Output `k` after [`Kernel::run`].
    #[inline]
    pub fn output(&self, regs: &[f64], k: usize) -> f64 {
        regs[self.outputs[k] as usize]
    }
}

/// A kernel being built from a program.
struct Lowering<'p> {
    program: &'p Program,
    kernel: Kernel,
    /// The kernel register holding each program register, once it has one.
    at: Vec<Option<u32>>,
}

impl Lowering<'_> {
    fn emit(&mut self, instr: Instr) -> u32 {
        self.kernel.code.push(instr);
        self.kernel.code.len() as u32 - 1
    }

    /// The value of program register `r` when it is a constant.
    fn constant(&self, r: u32) -> Option<f64> {
        self.program.constants().get(r as usize).copied()
    }

    /// The kernel register of program register `r`: an operation's result,
    /// or a constant or input loaded on first use.
    fn register(&mut self, r: u32) -> u32 {
        if let Some(k) = self.at[r as usize] {
            return k;
        }
        let consts = self.program.constants().len();
        let instr = match self.constant(r) {
            Some(c) => Instr::Const(c),
            None => Instr::Input(self.program.inputs()[r as usize - consts]),
        };
        let k = self.emit(instr);
        self.at[r as usize] = Some(k);
        k
    }

    /// The kernel register computing `op` (a new instruction, or an operand
    /// for x·1).
    fn operation(&mut self, op: Operation) -> u32 {
        let instr = match op {
            Operation::Binary(op, a, b) => match self.binary(op, a, b) {
                Ok(instr) => instr,
                Err(same) => return same,
            },
            Operation::Unary(op, a) => {
                let a = self.register(a);
                match op {
                    Op1::Neg => Instr::Neg(a),
                    Op1::Sin => Instr::Sin(a),
                    Op1::Cos => Instr::Cos(a),
                    _ => Instr::Un(op, a),
                }
            }
            Operation::Ternary(op, a, b, c) => {
                Instr::Tern(op, self.register(a), self.register(b), self.register(c))
            }
            Operation::Junction(and, operands) => {
                let regs: Vec<u32> = operands.iter().map(|&a| self.register(a)).collect();
                let start = self.kernel.args.len() as u32;
                self.kernel.args.extend(&regs);
                Instr::Junction(and, start, regs.len() as u32)
            }
        };
        self.emit(instr)
    }

    /// The instruction for `a op b` with a constant operand inlined where
    /// one is; `Err(r)` when the operation is register `r` unchanged
    /// (x·1 = 1·x = x exactly in IEEE arithmetic).
    fn binary(&mut self, op: Op2, a: u32, b: u32) -> Result<Instr, u32> {
        let (ca, cb) = (self.constant(a), self.constant(b));
        Ok(match (ca, cb, op) {
            (None, Some(c), Op2::Mul) | (Some(c), None, Op2::Mul) if c == 1.0 => {
                return Err(self.register(if ca.is_none() { a } else { b }));
            }
            (None, Some(c), Op2::Add) => Instr::AddC(self.register(a), c),
            (Some(c), None, Op2::Add) => Instr::AddC(self.register(b), c),
            (None, Some(c), Op2::Sub) => Instr::SubC(self.register(a), c),
            (Some(c), None, Op2::Sub) => Instr::CSub(self.register(b), c),
            (None, Some(c), Op2::Mul) => Instr::MulC(self.register(a), c),
            (Some(c), None, Op2::Mul) => Instr::MulC(self.register(b), c),
            (None, Some(c), Op2::Div) => Instr::DivC(self.register(a), c),
            (None, Some(2.0), Op2::Pow) => Instr::Sqr(self.register(a)),
            _ => {
                let (a, b) = (self.register(a), self.register(b));
                match op {
                    Op2::Add => Instr::Add(a, b),
                    Op2::Sub => Instr::Sub(a, b),
                    Op2::Mul => Instr::Mul(a, b),
                    Op2::Div => Instr::Div(a, b),
                    _ => Instr::Bin(op, a, b),
                }
            }
        })
    }
}
