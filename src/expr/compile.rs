//! A term DAG compiled to a flat program, for evaluation without
//! allocation: one register per distinct subterm, booleans as 1.0 / 0.0.
//!
//! Layout of the register file: the program's constants first, then the
//! variables it reads (copied in by [`Program::run`]), then one register per
//! operation. Operands address registers directly, so `x > 0.3` is one
//! operation with no load instructions.
//!
//! The operations are scheduled into *runs* of one kind (all `Mul`s whose
//! operands are ready, then all `Gt`s, ...): [`Program::run`] dispatches once
//! per run and executes each run as a tight monomorphic loop, instead of
//! dispatching once per operation. Within a run an operation's register is
//! implicit (the next one), so an operation is just its operand registers.
//!
//! Conjunctions and disjunctions are kinds by width ([`WIDTHS`]: narrower
//! ones are padded by repeating an operand, wider ones carry their operand
//! count), so a run's loop has a fixed trip count and counts true operands
//! without a data-dependent branch. `a < b` is compiled as `b > a` and
//! `a <= b` as `b >= a` (the same in IEEE arithmetic, NaN included), so
//! comparisons share runs.
//!
//! Conjunctions and disjunctions are compiled through a prefix trie of
//! their operand lists: the region prefixes ∩_{l<k} S_l are flattened by the
//! pool, and the trie recovers their sharing, so a chain of k prefixes costs
//! O(k) operand reads instead of O(k²).
//!
//! Invariant (checked in [`Program::compile`] and relied on by `run`, whose
//! register reads are unchecked because of it): every operand of a run's
//! operations is a register below the run's first register, and the operand
//! stream holds exactly what the runs consume.

use super::scalar::{self, apply_binary, apply_ternary, apply_unary, holds, junction};
use super::{ExprId, ExprPool, Node, Op1, Op2, Op3, VarId};

/// The parser folds literal calls with these (so a constant it refuses as
/// not finite is one `run` would compute).
pub(crate) use super::scalar::{
    apply_binary as eval2, apply_ternary as eval3, apply_unary as eval1,
};
use std::collections::HashMap;

/// What a run computes.
#[derive(Clone, Copy, PartialEq, Eq, Hash, Debug)]
enum Kind {
    Un(Op1),
    /// Any two-argument operator but `<` and `<=`.
    Bin(Op2),
    Tern(Op3),
    /// Conjunction / disjunction of this many operands.
    And(u8),
    Or(u8),
    /// Conjunction / disjunction with the operand count first in the
    /// stream: `n, op_1, ..., op_n`.
    AndN,
    OrN,
}

/// Junction widths with a loop of their own (narrower junctions are padded
/// by repeating an operand); wider ones are [`Kind::AndN`] / [`Kind::OrN`].
const WIDTHS: [usize; 4] = [2, 4, 8, 16];

impl Kind {
    /// Operand words per operation, `None` for the variadic kinds.
    fn words(self) -> Option<usize> {
        match self {
            Kind::Un(_) => Some(1),
            Kind::Bin(_) => Some(2),
            Kind::Tern(_) => Some(3),
            Kind::And(k) | Kind::Or(k) => Some(k as usize),
            Kind::AndN | Kind::OrN => None,
        }
    }
}

/// `len` consecutive operations of one kind.
#[derive(Clone, Copy, Debug)]
struct Run {
    kind: Kind,
    len: u32,
}

/// Several terms compiled together, sharing common subterms.
#[derive(Clone, Debug)]
pub struct Program {
    /// Values of registers `0..consts.len()`.
    consts: Vec<f64>,
    /// Variable index (into `run`'s `vars`) of each following register.
    vars: Vec<u32>,
    runs: Vec<Run>,
    /// Operand registers (and the variadic kinds' counts), consumed in
    /// order by the runs.
    code: Vec<u32>,
    outputs: Vec<u32>,
    slots: usize,
}

/// One operation of a compiled program, its operands registers (see
/// [`Program::operations`]): what a lowering of the program translates.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Operation<'a> {
    Unary(Op1, u32),
    Binary(Op2, u32, u32),
    Ternary(Op3, u32, u32, u32),
    /// A conjunction (true) or disjunction of the operands (possibly
    /// repeated: narrow junctions are padded).
    Junction(bool, &'a [u32]),
}

impl Operation<'_> {
    pub(crate) fn operands(&self) -> Vec<u32> {
        match *self {
            Operation::Unary(_, a) => vec![a],
            Operation::Binary(_, a, b) => vec![a, b],
            Operation::Ternary(_, a, b, c) => vec![a, b, c],
            Operation::Junction(_, ops) => ops.to_vec(),
        }
    }
}

/// An operation before scheduling: its kind and operand terms (indices
/// into the compile-time term list).
struct Op {
    kind: Kind,
    args: Vec<usize>,
}

impl Op {
    fn plain(kind: Kind, args: Vec<usize>) -> Op {
        Op { kind, args }
    }

    /// The conjunction or disjunction of `args`, padded to a width in
    /// [`WIDTHS`] by repeating its last operand.
    fn junction(is_and: bool, mut args: Vec<usize>) -> Op {
        let kind = match WIDTHS.iter().find(|&&w| w >= args.len()) {
            Some(&w) => {
                let last = *args.last().expect("a junction has operands");
                args.resize(w, last);
                if is_and {
                    Kind::And(w as u8)
                } else {
                    Kind::Or(w as u8)
                }
            }
            None if is_and => Kind::AndN,
            None => Kind::OrN,
        };
        Op { kind, args }
    }
}

/// Operand lists of junctions, by shared prefix. Node 0 is the root.
struct Trie {
    nodes: Vec<TrieNode>,
    edges: HashMap<(usize, usize), usize>,
}

struct TrieNode {
    parent: usize,
    /// The last operand of the prefix this node stands for.
    operand: usize,
    depth: usize,
    children: usize,
    /// The junction whose operand list ends here.
    end: Option<usize>,
}

impl Trie {
    fn new() -> Trie {
        let root = TrieNode {
            parent: 0,
            operand: usize::MAX,
            depth: 0,
            children: 0,
            end: None,
        };
        Trie {
            nodes: vec![root],
            edges: HashMap::new(),
        }
    }

    /// Adds `junction`'s operand list; returns the junction the list
    /// already belonged to, else `junction`.
    fn insert(&mut self, operands: &[usize], junction: usize) -> usize {
        let mut at = 0;
        for &o in operands {
            at = match self.edges.get(&(at, o)) {
                Some(&next) => next,
                None => {
                    let depth = self.nodes[at].depth + 1;
                    self.nodes[at].children += 1;
                    self.nodes.push(TrieNode {
                        parent: at,
                        operand: o,
                        depth,
                        children: 0,
                        end: None,
                    });
                    self.edges.insert((at, o), self.nodes.len() - 1);
                    self.nodes.len() - 1
                }
            };
        }
        *self.nodes[at].end.get_or_insert(junction)
    }
}

/// Where [`Program::run`] takes a variable's value from.
#[derive(Clone, Copy, PartialEq, Debug)]
pub enum Binding {
    /// `vars[k]` of the run.
    Input(u32),
    /// A constant: the variable is folded into the program, and with it
    /// every operation whose operands are all constant.
    Const(f64),
}

impl Program {
    /// Compiles `roots`; output k of [`Program::run`] is the value of `roots[k]`.
    /// Every variable is read from `vars` at its `VarId`.
    pub fn compile(pool: &ExprPool, roots: &[ExprId]) -> Program {
        Program::compile_bound(pool, roots, &|v| Binding::Input(v.0))
    }

    /// Compiles `roots` with each variable bound by `bind`: constants are
    /// folded (through [`super::scalar`], so a folded operation has the
    /// value `run` would compute), the rest read from `vars` at the index
    /// `bind` gives.
    pub(crate) fn compile_bound(
        pool: &ExprPool,
        roots: &[ExprId],
        bind: &dyn Fn(VarId) -> Binding,
    ) -> Program {
        let order = pool.topological(roots);
        let index: HashMap<ExprId, usize> =
            order.iter().enumerate().map(|(i, &t)| (t, i)).collect();
        let values = constant_values(pool, &order, &index, bind);
        let LeafRegisters {
            consts,
            vars,
            mut reg,
        } = leaf_registers(pool, &order, &index, roots, &values, bind);
        let base = consts.len() + vars.len();
        let Operations { mut ops, junctions } = operations(pool, &order, &index, &values);
        // The term each term is computed as (itself, except for junctions
        // equal up to order, which become one).
        let mut same: Vec<usize> = (0..order.len()).collect();
        for (is_and, lists) in [false, true].into_iter().zip(junctions) {
            share_prefixes(is_and, lists, &mut ops, &mut same);
        }
        reg.resize(ops.len(), None);
        for op in ops.iter_mut().flatten() {
            for a in &mut op.args {
                *a = same[*a];
            }
        }

        let Schedule { runs, code, slots } = schedule(&ops, &mut reg, base);
        let outputs = roots
            .iter()
            .map(|r| reg[same[index[r]]].expect("every term has a register"))
            .collect();
        let program = Program {
            consts,
            vars,
            runs,
            code,
            outputs,
            slots,
        };
        program.validate();
        program
    }

    /// Checks the invariant `run` relies on (its unchecked register reads
    /// are sound because of it): every operand of a run's operations is a
    /// register below the run's first one, the operand stream is consumed
    /// exactly (checked by `operations`), and outputs are in range. Panics
    /// otherwise (a compiler bug).
    fn validate(&self) {
        let ops = self.operations();
        for (run_start, op) in &ops {
            assert!(
                op.operands().iter().all(|&a| (a as usize) < *run_start),
                "operand not computed before its run"
            );
        }
        assert_eq!(self.consts.len() + self.vars.len() + ops.len(), self.slots);
        assert!(self.outputs.iter().all(|&o| (o as usize) < self.slots));
    }

    /// Every operation in execution order, the k-th computing register
    /// `constants().len() + inputs().len() + k`, each with the first
    /// register of its run.
    pub(crate) fn operations(&self) -> Vec<(usize, Operation<'_>)> {
        let mut ops = Vec::with_capacity(self.slots);
        let mut code = &self.code[..];
        let mut start = self.consts.len() + self.vars.len();
        for run in &self.runs {
            for _ in 0..run.len {
                let words = match run.kind.words() {
                    Some(n) => n,
                    None => {
                        let (&n, rest) = code.split_first().expect("operand count");
                        code = rest;
                        n as usize
                    }
                };
                let (operands, rest) = code.split_at(words);
                code = rest;
                let op = match run.kind {
                    Kind::Un(op) => Operation::Unary(op, operands[0]),
                    Kind::Bin(op) => Operation::Binary(op, operands[0], operands[1]),
                    Kind::Tern(op) => Operation::Ternary(op, operands[0], operands[1], operands[2]),
                    Kind::And(_) | Kind::AndN => Operation::Junction(true, operands),
                    Kind::Or(_) | Kind::OrN => Operation::Junction(false, operands),
                };
                ops.push((start, op));
            }
            start += run.len as usize;
        }
        assert!(code.is_empty(), "operand stream not consumed exactly");
        ops
    }

    /// Values of registers `0..constants().len()`.
    pub(crate) fn constants(&self) -> &[f64] {
        &self.consts
    }

    /// The `vars` index of each register after the constants.
    pub(crate) fn inputs(&self) -> &[u32] {
        &self.vars
    }

    /// Registers needed by [`Program::run`].
    pub fn slots(&self) -> usize {
        self.slots
    }

    pub fn outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Evaluates every register; `vars` is indexed by `VarId` (only the
    /// variables the terms mention are read), `regs` must have at least
    /// [`Program::slots`] entries.
    pub fn run(&self, vars: &[f64], regs: &mut [f64]) {
        let regs = &mut regs[..self.slots];
        let (consts, rest) = regs.split_at_mut(self.consts.len());
        consts.copy_from_slice(&self.consts);
        for (r, &v) in rest.iter_mut().zip(&self.vars) {
            *r = vars[v as usize];
        }
        let mut start = self.consts.len() + self.vars.len();
        let mut code = &self.code[..];
        for run in &self.runs {
            let (done, rest) = regs.split_at_mut(start);
            let out = &mut rest[..run.len as usize];
            code = match run.kind {
                Kind::Un(op) => run1(op, done, out, code),
                Kind::Bin(op) => run2(op, done, out, code),
                Kind::Tern(op) => run3(op, done, out, code),
                Kind::And(2) => each2(done, out, code, scalar::and2),
                Kind::Or(2) => each2(done, out, code, scalar::or2),
                Kind::And(4) => junctions::<4, true>(done, out, code),
                Kind::Or(4) => junctions::<4, false>(done, out, code),
                Kind::And(8) => junctions::<8, true>(done, out, code),
                Kind::Or(8) => junctions::<8, false>(done, out, code),
                Kind::And(16) => junctions::<16, true>(done, out, code),
                Kind::Or(16) => junctions::<16, false>(done, out, code),
                Kind::And(_) | Kind::Or(_) => unreachable!("junction widths are WIDTHS"),
                Kind::AndN => wide_junctions::<true>(done, out, code),
                Kind::OrN => wide_junctions::<false>(done, out, code),
            };
            start += run.len as usize;
        }
    }

    /// The register that holds output `k` after [`Program::run`].
    pub fn output_register(&self, k: usize) -> usize {
        self.outputs[k] as usize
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

/// A junction's term (its index in the topological order) and its
/// operand terms.
type JunctionOperands = (usize, Vec<usize>);

/// Every term's operation before junctions are shared.
struct Operations {
    /// Per term: its operation; `None` for constants, variables and
    /// junctions (filled in by [`share_prefixes`]).
    ops: Vec<Option<Op>>,
    /// Per connective (or, and): each junction's operand list.
    junctions: [Vec<JunctionOperands>; 2],
}

/// The operation of every term that is neither constant nor a leaf;
/// junctions only listed, for [`share_prefixes`].
fn operations(
    pool: &ExprPool,
    order: &[ExprId],
    index: &HashMap<ExprId, usize>,
    values: &[Option<f64>],
) -> Operations {
    let mut ops: Vec<Option<Op>> = Vec::with_capacity(order.len());
    let mut junctions: [Vec<JunctionOperands>; 2] = [Vec::new(), Vec::new()];
    for (i, &t) in order.iter().enumerate() {
        let at = |c: &ExprId| index[c];
        let op = match pool.node(t) {
            _ if values[i].is_some() => None,
            Node::Num(_) | Node::Bool(_) | Node::Var(_) => None,
            Node::Unary(op, a) => Some(Op::plain(Kind::Un(*op), vec![at(a)])),
            Node::Binary(Op2::Lt, a, b) => Some(Op::plain(Kind::Bin(Op2::Gt), vec![at(b), at(a)])),
            Node::Binary(Op2::Le, a, b) => Some(Op::plain(Kind::Bin(Op2::Ge), vec![at(b), at(a)])),
            Node::Binary(op, a, b) => Some(Op::plain(Kind::Bin(*op), vec![at(a), at(b)])),
            Node::Ternary(op, a, b, c) => {
                Some(Op::plain(Kind::Tern(*op), vec![at(a), at(b), at(c)]))
            }
            Node::And(ts) | Node::Or(ts) => {
                let is_and = matches!(pool.node(t), Node::And(_));
                junctions[usize::from(is_and)].push((i, ts.iter().map(at).collect()));
                None
            }
        };
        ops.push(op);
    }
    Operations { ops, junctions }
}

/// The junctions of one connective through a prefix trie: every branching
/// point of the trie becomes an operation of its own, and each junction is
/// the nearest such prefix above it plus the operands after it. Operands
/// are first ordered by how many junctions of the connective share them,
/// most shared first (junctions are commutative: evaluation has no short
/// circuit), so common operands form common prefixes whatever order the
/// flattening left them in. Fills in `ops` (new prefix operations
/// appended) and `same` (junctions equal up to order become one).
fn share_prefixes(
    is_and: bool,
    mut lists: Vec<JunctionOperands>,
    ops: &mut Vec<Option<Op>>,
    same: &mut Vec<usize>,
) {
    let mut uses: HashMap<usize, usize> = HashMap::new();
    for (_, args) in lists.iter() {
        for &a in args {
            *uses.entry(a).or_default() += 1;
        }
    }
    let mut trie = Trie::new();
    for (i, args) in lists.iter_mut() {
        args.sort_by_key(|a| (std::cmp::Reverse(uses[a]), *a));
        same[*i] = trie.insert(args, *i);
    }
    // The operation of each materialised trie node: the junction that
    // ends there, or a new one.
    let mut node_of: Vec<Option<usize>> = vec![None; trie.nodes.len()];
    for (n, tn) in trie.nodes.iter().enumerate() {
        if tn.depth >= 2 && (tn.end.is_some() || tn.children >= 2) {
            node_of[n] = Some(tn.end.unwrap_or_else(|| {
                ops.push(None);
                same.push(ops.len() - 1);
                ops.len() - 1
            }));
        }
    }
    for n in 0..trie.nodes.len() {
        let Some(node) = node_of[n] else { continue };
        let mut args = Vec::new();
        let mut up = n;
        loop {
            args.push(trie.nodes[up].operand);
            up = trie.nodes[up].parent;
            if let Some(prefix) = node_of[up] {
                args.push(prefix);
                break;
            }
            if up == 0 {
                break;
            }
        }
        args.reverse();
        ops[node] = Some(Op::junction(is_and, args));
    }
}

/// The registers of the terms that are not operations.
struct LeafRegisters {
    consts: Vec<f64>,
    /// The `vars` index of each register after the constants.
    vars: Vec<u32>,
    /// Per term (of the topological order): its register, if it has one yet.
    reg: Vec<Option<u32>>,
}

/// Constants (deduplicated by bit pattern) that an operation or an output
/// reads, from register 0; then the variables read from `vars`.
fn leaf_registers(
    pool: &ExprPool,
    order: &[ExprId],
    index: &HashMap<ExprId, usize>,
    roots: &[ExprId],
    values: &[Option<f64>],
    bind: &dyn Fn(VarId) -> Binding,
) -> LeafRegisters {
    let mut reg: Vec<Option<u32>> = vec![None; order.len()];
    let mut needed = vec![false; order.len()];
    for r in roots {
        needed[index[r]] = true;
    }
    for (i, &t) in order.iter().enumerate() {
        if values[i].is_none() {
            for c in pool.children(t) {
                needed[index[&c]] = true;
            }
        }
    }
    let mut consts: Vec<f64> = Vec::new();
    let mut const_reg: HashMap<u64, u32> = HashMap::new();
    let mut var_terms: Vec<(usize, u32)> = Vec::new();
    for (i, &t) in order.iter().enumerate() {
        let value = match (values[i], pool.node(t)) {
            (Some(v), _) if needed[i] => v,
            (None, Node::Var(v)) => {
                if let Binding::Input(k) = bind(*v) {
                    var_terms.push((i, k));
                }
                continue;
            }
            _ => continue,
        };
        let r = *const_reg.entry(value.to_bits()).or_insert_with(|| {
            consts.push(value);
            consts.len() as u32 - 1
        });
        reg[i] = Some(r);
    }
    let vars: Vec<u32> = var_terms.iter().map(|&(_, v)| v).collect();
    for (j, &(i, _)) in var_terms.iter().enumerate() {
        reg[i] = Some((consts.len() + j) as u32);
    }
    LeafRegisters { consts, vars, reg }
}

/// The value of every term that is constant under `bind`, by the same
/// operations [`Program::run`] executes (so folding never changes a bit).
fn constant_values(
    pool: &ExprPool,
    order: &[ExprId],
    index: &HashMap<ExprId, usize>,
    bind: &dyn Fn(VarId) -> Binding,
) -> Vec<Option<f64>> {
    let mut values: Vec<Option<f64>> = Vec::with_capacity(order.len());
    for &t in order {
        let v = |c: &ExprId| values[index[c]];
        let value = match pool.node(t) {
            Node::Num(n) => Some(n.0),
            Node::Bool(b) => Some(scalar::truth(*b)),
            Node::Var(x) => match bind(*x) {
                Binding::Const(c) => Some(c),
                Binding::Input(_) => None,
            },
            Node::Unary(op, a) => v(a).map(|a| scalar::apply_unary(*op, a)),
            Node::Binary(op, a, b) => v(a).zip(v(b)).map(|(a, b)| scalar::apply_binary(*op, a, b)),
            Node::Ternary(op, a, b, c) => match (v(a), v(b), v(c)) {
                (Some(a), Some(b), Some(c)) => Some(scalar::apply_ternary(*op, a, b, c)),
                _ => None,
            },
            Node::And(ts) | Node::Or(ts) => {
                let and = matches!(pool.node(t), Node::And(_));
                let operands: Option<Vec<f64>> = ts.iter().map(v).collect();
                operands.map(|xs| {
                    let trues = xs.iter().filter(|&&x| scalar::holds(x)).count();
                    scalar::junction(and, trues, xs.len())
                })
            }
        };
        values.push(value);
    }
    values
}

/// The scheduled program: what [`Program`] keeps of [`schedule`].
struct Schedule {
    runs: Vec<Run>,
    /// The operand stream the runs consume.
    code: Vec<u32>,
    /// Registers in all: constants, inputs and one per operation.
    slots: usize,
}

/// List scheduling into runs: repeatedly emit every ready operation of one
/// kind, preferring a kind all of whose remaining operations are ready (it
/// cannot gain by waiting), then the kind with the most ready. Assigns the
/// registers from `base` on.
fn schedule(ops: &[Option<Op>], reg: &mut [Option<u32>], base: usize) -> Schedule {
    let mut pending: Vec<usize> = vec![0; ops.len()];
    let mut users: Vec<Vec<usize>> = vec![Vec::new(); ops.len()];
    let mut ready: Vec<(Kind, Vec<usize>)> = Vec::new();
    let push_ready = |ready: &mut Vec<(Kind, Vec<usize>)>, kind: Kind, i: usize| match ready
        .iter_mut()
        .find(|(k, _)| *k == kind)
    {
        Some((_, v)) => v.push(i),
        None => ready.push((kind, vec![i])),
    };
    let mut left: HashMap<Kind, usize> = HashMap::new();
    for (i, op) in ops.iter().enumerate() {
        let Some(op) = op else { continue };
        *left.entry(op.kind).or_default() += 1;
        for &a in &op.args {
            if ops[a].is_some() {
                pending[i] += 1;
                users[a].push(i);
            }
        }
        if pending[i] == 0 {
            push_ready(&mut ready, op.kind, i);
        }
    }
    let (mut runs, mut code, mut next) = (Vec::new(), Vec::new(), base);
    while let Some(best) = (0..ready.len()).max_by_key(|&j| {
        let (kind, batch) = &ready[j];
        (left[kind] == batch.len(), batch.len(), std::cmp::Reverse(j))
    }) {
        let (kind, batch) = ready.swap_remove(best);
        *left.get_mut(&kind).expect("counted") -= batch.len();
        for &i in &batch {
            reg[i] = Some(next as u32);
            next += 1;
        }
        for &i in &batch {
            let op = ops[i].as_ref().expect("scheduled an operation");
            if kind.words().is_none() {
                code.push(op.args.len() as u32);
            }
            code.extend(
                op.args
                    .iter()
                    .map(|&a| reg[a].expect("operand scheduled first")),
            );
            for &u in &users[i] {
                pending[u] -= 1;
                if pending[u] == 0 {
                    push_ready(
                        &mut ready,
                        ops[u].as_ref().expect("user is an operation").kind,
                        u,
                    );
                }
            }
        }
        runs.push(Run {
            kind,
            len: batch.len() as u32,
        });
    }
    Schedule {
        runs,
        code,
        slots: next,
    }
}

/// `done[a]` without a bounds check.
#[inline(always)]
fn get(done: &[f64], a: u32) -> f64 {
    debug_assert!((a as usize) < done.len());
    // SAFETY: `done` is the register file below the run being executed
    // (`regs[..start]`), and `validate` checked when the program was built
    // that every operand register of the run is below `start`; the program
    // is immutable afterwards.
    unsafe { *done.get_unchecked(a as usize) }
}

// One loop per operator: `f` is a closure, so each call site is its own
// monomorphic loop. Each returns the rest of the operand stream.

fn each1<'c>(done: &[f64], out: &mut [f64], code: &'c [u32], f: impl Fn(f64) -> f64) -> &'c [u32] {
    let (ops, rest) = code.split_at(out.len());
    for (o, &a) in out.iter_mut().zip(ops) {
        *o = f(get(done, a));
    }
    rest
}

fn each2<'c>(
    done: &[f64],
    out: &mut [f64],
    code: &'c [u32],
    f: impl Fn(f64, f64) -> f64,
) -> &'c [u32] {
    let (ops, rest) = code.split_at(2 * out.len());
    for (o, ab) in out.iter_mut().zip(ops.chunks_exact(2)) {
        *o = f(get(done, ab[0]), get(done, ab[1]));
    }
    rest
}

fn each3<'c>(
    done: &[f64],
    out: &mut [f64],
    code: &'c [u32],
    f: impl Fn(f64, f64, f64) -> f64,
) -> &'c [u32] {
    let (ops, rest) = code.split_at(3 * out.len());
    for (o, abc) in out.iter_mut().zip(ops.chunks_exact(3)) {
        *o = f(get(done, abc[0]), get(done, abc[1]), get(done, abc[2]));
    }
    rest
}

/// Junctions of `K` operands each.
fn junctions<'c, const K: usize, const AND: bool>(
    done: &[f64],
    out: &mut [f64],
    code: &'c [u32],
) -> &'c [u32] {
    let (ops, rest) = code.split_at(K * out.len());
    for (o, op) in out.iter_mut().zip(ops.chunks_exact(K)) {
        let trues: usize = op.iter().map(|&a| usize::from(holds(get(done, a)))).sum();
        *o = junction(AND, trues, K);
    }
    rest
}

/// Junctions with their operand count in the stream.
fn wide_junctions<'c, const AND: bool>(
    done: &[f64],
    out: &mut [f64],
    mut code: &'c [u32],
) -> &'c [u32] {
    for o in out.iter_mut() {
        let (&len, rest) = code.split_first().expect("operand count");
        let (ops, rest) = rest.split_at(len as usize);
        let trues: usize = ops.iter().map(|&a| usize::from(holds(get(done, a)))).sum();
        *o = junction(AND, trues, ops.len());
        code = rest;
    }
    code
}

// The operator is matched once per run and passed as a constant to a loop
// of its own, so each arm is a monomorphic loop of the bare operation (the
// operations themselves are `scalar`'s).

fn run1<'c>(op: Op1, done: &[f64], out: &mut [f64], code: &'c [u32]) -> &'c [u32] {
    macro_rules! each {
        ($($op:ident),*) => {
            match op {
                $(Op1::$op => each1(done, out, code, |a| apply_unary(Op1::$op, a)),)*
            }
        };
    }
    each!(Neg, Not, Sin, Cos, Tan, Exp, Log, Sqrt, Abs, Sgn)
}

fn run2<'c>(op: Op2, done: &[f64], out: &mut [f64], code: &'c [u32]) -> &'c [u32] {
    macro_rules! each {
        ($($op:ident),*) => {
            match op {
                $(Op2::$op => each2(done, out, code, |a, b| apply_binary(Op2::$op, a, b)),)*
            }
        };
    }
    each!(Add, Sub, Mul, Div, Pow, Min, Max, Atan2, Sat, Lt, Le, Gt, Ge, Eq, Ne)
}

fn run3<'c>(op: Op3, done: &[f64], out: &mut [f64], code: &'c [u32]) -> &'c [u32] {
    match op {
        Op3::Clamp => each3(done, out, code, |a, b, c| {
            apply_ternary(Op3::Clamp, a, b, c)
        }),
        Op3::If => each3(done, out, code, |a, b, c| apply_ternary(Op3::If, a, b, c)),
    }
}

#[cfg(test)]
mod tests {
    //! The compiler's own transformations (junction tries, padding, wide
    //! junctions, swapped comparisons, duplicate junctions, the scheduler)
    //! against a plain recursive evaluator; tests/expr.rs checks the
    //! operators on parsed terms.

    use super::super::scalar::{apply_binary, apply_ternary, apply_unary, truth};
    use super::super::{ExprId, ExprPool, Node, Op1, Op2, Op3, VarKind};
    use super::Program;

    /// A plain recursive evaluation (the operations are `scalar`'s:
    /// tests/scalar_ops.rs checks those against their semantics stated
    /// directly; this checks the compiler's rewrites).
    fn reference(pool: &ExprPool, e: ExprId, vars: &[f64]) -> f64 {
        let r = |c: &ExprId| reference(pool, *c, vars);
        match pool.node(e) {
            Node::Num(n) => n.0,
            Node::Bool(b) => truth(*b),
            Node::Var(v) => vars[v.index()],
            Node::Unary(op, a) => apply_unary(*op, r(a)),
            Node::Binary(op, a, b) => apply_binary(*op, r(a), r(b)),
            Node::Ternary(op, a, b, c) => apply_ternary(*op, r(a), r(b), r(c)),
            Node::And(ts) => truth(ts.iter().all(|t| r(t) != 0.0)),
            Node::Or(ts) => truth(ts.iter().any(|t| r(t) != 0.0)),
        }
    }

    struct Gen(u64);

    impl Gen {
        fn below(&mut self, n: u64) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 33) % n
        }
    }

    /// Random boolean terms over comparisons of four variables, with
    /// prefix-sharing junction chains (as the region formulas have), junctions
    /// of up to 40 operands and negations.
    fn terms(g: &mut Gen, pool: &mut ExprPool, n: usize) -> Vec<ExprId> {
        let vars: Vec<ExprId> = (0..4)
            .map(|i| {
                let v = pool.add_var(&format!("v{i}"), VarKind::State);
                pool.var_ref(v)
            })
            .collect();
        let mut atoms = Vec::new();
        for _ in 0..24 {
            let a = vars[g.below(4) as usize];
            let c = pool.num(g.below(5) as f64 / 4.0 - 0.5);
            let b = if g.below(3) == 0 {
                vars[g.below(4) as usize]
            } else {
                c
            };
            let op = [Op2::Lt, Op2::Le, Op2::Gt, Op2::Ge, Op2::Eq, Op2::Ne][g.below(6) as usize];
            let cmp = pool.binary(op, a, b);
            atoms.push(if g.below(4) == 0 { pool.not(cmp) } else { cmp });
        }
        let mut out: Vec<ExprId> = Vec::new();
        for _ in 0..n {
            let pick = |g: &mut Gen, out: &[ExprId]| {
                if !out.is_empty() && g.below(3) == 0 {
                    out[g.below(out.len() as u64) as usize]
                } else {
                    atoms[g.below(atoms.len() as u64) as usize]
                }
            };
            let t = match g.below(5) {
                // A prefix chain: each step extends the last.
                0 => {
                    let mut prefix = pick(g, &out);
                    for _ in 0..g.below(8) {
                        let next = pick(g, &out);
                        prefix = pool.and([prefix, next]);
                        out.push(prefix);
                    }
                    prefix
                }
                1 => {
                    let k = 2 + g.below(40) as usize;
                    let ts: Vec<ExprId> = (0..k).map(|_| pick(g, &out)).collect();
                    if g.below(2) == 0 {
                        pool.and(ts)
                    } else {
                        pool.or(ts)
                    }
                }
                // The same operands in another order.
                2 if !out.is_empty() => {
                    let last = *out.last().expect("nonempty");
                    match pool.node(last).clone() {
                        Node::And(ts) => pool.and(ts.iter().rev().copied()),
                        Node::Or(ts) => pool.or(ts.iter().rev().copied()),
                        _ => pool.not(last),
                    }
                }
                3 => {
                    let (c, a, b) = (pick(g, &out), pick(g, &out), pick(g, &out));
                    pool.ternary(Op3::If, c, a, b)
                }
                _ => {
                    let (a, b) = (pick(g, &out), pick(g, &out));
                    let ab = pool.or([a, b]);
                    pool.not(ab)
                }
            };
            out.push(t);
        }
        out
    }

    #[test]
    fn junction_sharing_padding_and_scheduling_keep_the_meaning() {
        let values = [
            -1.0,
            -0.5,
            -0.25,
            0.0,
            -0.0,
            0.25,
            0.5,
            1.0,
            f64::NAN,
            f64::INFINITY,
        ];
        for seed in 0..40 {
            let mut g = Gen(seed);
            let mut pool = ExprPool::new();
            let roots = terms(&mut g, &mut pool, 30);
            let program = Program::compile(&pool, &roots);
            let mut regs = vec![0.0; program.slots() + 3];
            for _ in 0..50 {
                let vars: Vec<f64> = (0..4)
                    .map(|_| values[g.below(values.len() as u64) as usize])
                    .collect();
                program.run(&vars, &mut regs);
                for (k, &r) in roots.iter().enumerate() {
                    let want = reference(&pool, r, &vars);
                    let got = program.output(&regs, k);
                    assert!(
                        want.to_bits() == got.to_bits() || (want.is_nan() && got.is_nan()),
                        "seed {seed}, root {k} = {}: {got} != {want} at {vars:?}",
                        pool.display(r)
                    );
                }
            }
        }
    }

    #[test]
    fn constants_and_variables_are_outputs_too() {
        let mut pool = ExprPool::new();
        let x = pool.add_var("x", VarKind::State);
        let p = pool.add_var("p", VarKind::Param(2.5));
        let (xr, pr, one, t) = (
            pool.var_ref(x),
            pool.var_ref(p),
            pool.num(1.0),
            pool.bool(true),
        );
        let sum = pool.binary(Op2::Add, xr, pr);
        let e = pool.unary(Op1::Sgn, sum);
        let program = Program::compile(&pool, &[one, xr, t, e, one]);
        assert_eq!(program.eval(&[-4.0, 2.5]), vec![1.0, -4.0, 1.0, -1.0, 1.0]);
        // A register file shared with a larger program still works: the
        // constants are rewritten by every run.
        let mut regs = vec![7.0; program.slots() + 10];
        program.run(&[3.0, 2.5], &mut regs);
        assert_eq!(program.output(&regs, 3), 1.0);
        assert_eq!(program.output(&regs, 0), 1.0);
    }
}
