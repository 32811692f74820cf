//! Every f64 evaluator of the expression language agrees with a naive
//! recursive reference (tests/common/reference.rs: the semantics stated
//! directly), bit for bit (NaN for NaN), on random terms built
//! from every operator: the compiled `Program` (variables read at run
//! time), the simulator's `Kernel` (parameters folded into constants, then
//! lowered), and the constant folder (terms whose operands are all
//! parameters fold completely in the kernel).
//!
//! Operands are drawn from values where the operations' edge cases live:
//! ±0, ±1, 2, integers around powi's limit of 64, ±inf, NaN, subnormals.

mod common;

use common::reference::{reference, same};
use ctbt::expr::{ExprId, ExprPool, Node, Program, VarId, VarKind};
use ctbt::internals::scalar::{
    binary_ordinal, ternary_ordinal, unary_ordinal, BINARY, TERNARY, UNARY,
};
use ctbt::internals::sim::Kernel;

const VALUES: [f64; 20] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    2.0,
    0.5,
    -2.5,
    3.0,
    64.0,
    65.0,
    -64.0,
    1e308,
    -1e-310,
    std::f64::consts::PI,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    0.1,
    -7.0,
    1e-3,
];

struct Gen(u64);

impl Gen {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) % n as u64) as usize
    }

    fn value(&mut self) -> f64 {
        VALUES[self.below(VALUES.len())]
    }
}

/// Which operators the generated terms used.
#[derive(Default)]
struct Coverage {
    unary: [bool; UNARY.len()],
    binary: [bool; BINARY.len()],
    ternary: [bool; TERNARY.len()],
    junction_widths: std::collections::BTreeSet<usize>,
}

struct Terms<'a> {
    g: &'a mut Gen,
    pool: ExprPool,
    leaves: Vec<ExprId>,
    made: Vec<ExprId>,
    seen: &'a mut Coverage,
}

impl Terms<'_> {
    fn operand(&mut self, depth: u32) -> ExprId {
        match self.g.below(6) {
            0 if !self.made.is_empty() => self.made[self.g.below(self.made.len())],
            1 | 2 => self.leaves[self.g.below(self.leaves.len())],
            3 => {
                let v = self.g.value();
                self.pool.num(v)
            }
            _ if depth == 0 => self.leaves[self.g.below(self.leaves.len())],
            _ => self.term(depth - 1),
        }
    }

    /// A term of any operator (uniformly), with operands up to `depth` deep.
    fn term(&mut self, depth: u32) -> ExprId {
        let kinds = UNARY.len() + BINARY.len() + TERNARY.len() + 2;
        let k = self.g.below(kinds);
        let t = if k < UNARY.len() {
            let op = UNARY[k];
            self.seen.unary[unary_ordinal(op)] = true;
            let a = self.operand(depth);
            self.pool.unary(op, a)
        } else if k < UNARY.len() + BINARY.len() {
            let op = BINARY[k - UNARY.len()];
            self.seen.binary[binary_ordinal(op)] = true;
            let (a, b) = (self.operand(depth), self.operand(depth));
            self.pool.binary(op, a, b)
        } else if k < kinds - 2 {
            let op = TERNARY[k - UNARY.len() - BINARY.len()];
            self.seen.ternary[ternary_ordinal(op)] = true;
            let (a, b, c) = (
                self.operand(depth),
                self.operand(depth),
                self.operand(depth),
            );
            self.pool.ternary(op, a, b, c)
        } else {
            // Junction widths across the compiler's fixed widths (2, 4, 8,
            // 16, with padding) and wider ones.
            let n = [2, 3, 4, 5, 8, 11, 16, 17, 30][self.g.below(9)];
            let ts: Vec<ExprId> = (0..n).map(|_| self.operand(depth)).collect();
            let t = if k == kinds - 2 {
                self.pool.and(ts)
            } else {
                self.pool.or(ts)
            };
            if let Node::And(ts) | Node::Or(ts) = self.pool.node(t) {
                self.seen.junction_widths.insert(ts.len());
            }
            t
        };
        self.made.push(t);
        t
    }
}

/// Every variable's value by `VarId`: parameters theirs, the rest 0 (the
/// kernel reads inputs as 0; states are written in per point).
fn parameter_values(pool: &ExprPool) -> Vec<f64> {
    pool.vars()
        .iter()
        .map(|v| match v.kind {
            VarKind::Param(p) => p,
            _ => 0.0,
        })
        .collect()
}

#[test]
fn program_kernel_and_reference_agree_on_every_operator() {
    let mut seen = Coverage::default();
    for seed in 0..60 {
        let mut g = Gen(seed);
        let mut pool = ExprPool::new();
        let states: Vec<VarId> = (0..3)
            .map(|i| pool.add_var(&format!("x{i}"), VarKind::State))
            .collect();
        let params: Vec<VarId> = (0..2)
            .map(|i| pool.add_var(&format!("p{i}"), VarKind::Param(g.value())))
            .collect();
        let input = pool.add_var("u", VarKind::Input);
        let leaves: Vec<ExprId> = states
            .iter()
            .chain(&params)
            .chain([&input])
            .map(|&v| pool.var_ref(v))
            .collect();
        let mut terms = Terms {
            g: &mut g,
            pool,
            leaves,
            made: Vec::new(),
            seen: &mut seen,
        };
        let roots: Vec<ExprId> = (0..25).map(|_| terms.term(3)).collect();
        let pool = terms.pool;

        let program = Program::compile(&pool, &roots);
        let kernel = Kernel::compile(&pool, &roots, &states);
        // Kernels of one root each: other sharing, other constants inlined.
        let singles: Vec<Kernel> = roots
            .iter()
            .map(|r| Kernel::compile(&pool, &[*r], &states))
            .collect();
        let mut vars = parameter_values(&pool);
        let mut regs = vec![0.0; kernel.slots().max(program.slots())];
        for _ in 0..40 {
            let y: Vec<f64> = (0..3).map(|_| g.value()).collect();
            for (v, x) in states.iter().zip(&y) {
                vars[v.index()] = *x;
            }
            let from_program = program.eval(&vars);
            kernel.run(&y, &mut regs);
            for (k, &root) in roots.iter().enumerate() {
                let want = reference(&pool, root, &vars);
                let from_kernel = kernel.output(&regs, k);
                let single = &singles[k];
                let mut single_regs = vec![0.0; single.slots()];
                single.run(&y, &mut single_regs);
                let from_single = single.output(&single_regs, 0);
                assert!(
                    same(from_program[k], want)
                        && same(from_kernel, want)
                        && same(from_single, want),
                    "seed {seed}: {} at {y:?} (params {:?}): reference {want}, program {}, \
                     kernel {from_kernel}, one-root kernel {from_single}",
                    pool.display(root),
                    params.iter().map(|p| vars[p.index()]).collect::<Vec<_>>(),
                    from_program[k],
                );
            }
        }
    }
    assert!(seen.unary.iter().all(|&s| s), "unary not covered");
    assert!(seen.binary.iter().all(|&s| s), "binary not covered");
    assert!(seen.ternary.iter().all(|&s| s), "ternary not covered");
    for w in [2, 4, 8, 16, 17] {
        assert!(
            seen.junction_widths.iter().any(|&n| n >= w),
            "no junction of {w} operands"
        );
    }
}

/// Parameters only: the kernel folds the whole term to one constant with
/// the value the program computes at run time.
#[test]
fn folded_constants_equal_run_time_values() {
    let mut seen = Coverage::default();
    for seed in 100..160 {
        let mut g = Gen(seed);
        let mut pool = ExprPool::new();
        let x = pool.add_var("x", VarKind::State);
        let params: Vec<VarId> = (0..3)
            .map(|i| pool.add_var(&format!("p{i}"), VarKind::Param(g.value())))
            .collect();
        let leaves: Vec<ExprId> = params.iter().map(|&v| pool.var_ref(v)).collect();
        let mut terms = Terms {
            g: &mut g,
            pool,
            leaves,
            made: Vec::new(),
            seen: &mut seen,
        };
        let roots: Vec<ExprId> = (0..20).map(|_| terms.term(3)).collect();
        let pool = terms.pool;
        let vars = parameter_values(&pool);
        let program = Program::compile(&pool, &roots);
        let from_program = program.eval(&vars);
        let kernel = Kernel::compile(&pool, &roots, &[x]);
        // Every output is a constant: at most one instruction per root.
        assert!(kernel.slots() <= roots.len(), "seed {seed}: not folded");
        let mut regs = vec![0.0; kernel.slots()];
        kernel.run(&[f64::NAN], &mut regs);
        for (k, &root) in roots.iter().enumerate() {
            let want = reference(&pool, root, &vars);
            assert!(
                same(kernel.output(&regs, k), want) && same(from_program[k], want),
                "seed {seed}: {}: reference {want}, folded {}, program {}",
                pool.display(root),
                kernel.output(&regs, k),
                from_program[k]
            );
        }
    }
}
