//! A function body compiled for evaluation at run time: the schedule the emitter prints, as
//! a flat tape of register instructions, with no Rust build of the plant.
//!
//! The tape is compiled from the very `Schedule` the generated function is printed from, step
//! for step and operation for operation, and calls the runtime's `math` functions the
//! generated code calls, so the two compute the same floats in the same order.

use backstep_design::Design;
use backstep_design::internals::{Func, Var};
use backstep_design::{Code, Function, PlantFunction, Schedule, StepValue};
use backstep_design::{LawKind, Signal};
use backstep_runtime::math;
use std::collections::BTreeMap;

/// A register of a tape.
pub(crate) type Reg = u32;

/// One operation: every operand is a register. Constants are not operations: they sit in
/// registers of their own, filled once when the registers are made ([`Tape::registers`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Op {
    Add(Reg, Reg),
    Sub(Reg, Reg),
    Mul(Reg, Reg),
    Div(Reg, Reg),
    Neg(Reg),
    Func(Func, Reg),
    Powf(Reg, f64),
    /// `if cond > 0 { positive } else { otherwise }`.
    Select(Reg, Reg, Reg),
}

impl Op {
    /// The operation's kind, for grouping: operations of one kind run back to back, so the
    /// interpreter's dispatch branch is predicted.
    fn kind(&self) -> (u8, Option<Func>) {
        match *self {
            Op::Add(..) => (0, None),
            Op::Sub(..) => (1, None),
            Op::Mul(..) => (2, None),
            Op::Div(..) => (3, None),
            Op::Neg(..) => (4, None),
            Op::Func(func, _) => (5, Some(func)),
            Op::Powf(..) => (6, None),
            Op::Select(..) => (7, None),
        }
    }

    fn operands(&self) -> impl Iterator<Item = Reg> {
        let (a, b, c) = match *self {
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) => (a, Some(b), None),
            Op::Neg(a) | Op::Func(_, a) | Op::Powf(a, _) => (a, None, None),
            Op::Select(c, a, b) => (c, Some(a), Some(b)),
        };
        std::iter::once(a).chain(b).chain(c)
    }
}

/// An operation and the register it writes.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Instruction {
    dst: Reg,
    op: Op,
}

/// What a run of instructions does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum RunKind {
    Add,
    Sub,
    Mul,
    Div,
    Neg,
    Func(Func),
    Powf,
    Select,
}

/// A run of consecutive instructions of one kind: `start..end` of its shape's operands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct KindRun {
    kind: RunKind,
    start: u32,
    end: u32,
}

/// What a tape computes: one law's signals, or the plant's f, g and vector field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TapeKind {
    Law(LawKind),
    /// One of the plant's functions: `All`'s outputs are f_1..f_n, then g_1..g_n, then
    /// x_1'..x_n'; the others', their function's n outputs.
    Plant(PlantFunction),
}

/// A function body as a flat tape.
///
/// Register layout, an invariant `compile` establishes: first the leaves, in the order
/// [`Tape::leaves`] lists them; then the constants; then one register per instruction. The
/// instructions are in an order where every operand is written before it is read, with
/// operations of one kind grouped (see `Compiler::finish`). Each register is written once
/// and its value depends only on its operands', so any such order computes the same floats
/// as the printed function.
#[derive(Clone, Debug, PartialEq)]
pub struct Tape {
    kind: TapeKind,
    loads: Vec<Var>,
    constants: Vec<f64>,
    /// The instructions in execution order, as runs of one kind: the interpreter loops over
    /// each run with its operation fixed, so it dispatches once per run, not per instruction.
    runs: Vec<KindRun>,
    /// The operands of the runs, by shape, in execution order: `[dst, a, b]`.
    binary: Vec<[Reg; 3]>,
    /// `[dst, a]`.
    unary: Vec<[Reg; 2]>,
    /// `(dst, a, p)`.
    powf: Vec<(Reg, Reg, f64)>,
    /// `[dst, cond, positive, otherwise]`.
    select: Vec<[Reg; 4]>,
    /// The registers of the outputs, in the order of [`Signal::of`] for a law.
    outputs: Vec<Reg>,
    /// The signal of each output, for a law.
    signals: Vec<Signal>,
}

/// The registers a tape runs in, made by [`Tape::registers`] with its constants in place.
#[derive(Clone, Debug, PartialEq)]
pub struct Registers {
    values: Vec<f64>,
}

impl Registers {
    /// The value of every register, leaves first.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

impl Tape {
    /// Compiles a law of a design.
    pub fn compile(design: &Design, law: LawKind) -> Tape {
        let schedule = Function::Law(law).schedule(design).body;
        let signals: Vec<Signal> = design.signals(law).into_iter().map(|(s, _)| s).collect();
        let inputs = design.shape().inputs();
        let names: Vec<String> = signals.iter().map(|s| s.local_in(law, inputs)).collect();
        let mut tape = Tape::from_schedule(TapeKind::Law(law), &schedule, &names);
        tape.signals = signals;
        tape
    }

    /// Compiles a law's command-only entry point: each input's u_c and only what it depends
    /// on, from the schedule the generated `tracking_command` / `constrained_command` is
    /// printed from.
    pub fn command(design: &Design, law: LawKind) -> Tape {
        let schedule = Function::Command(law).schedule(design).body;
        let inputs = design.shape().inputs();
        let signals: Vec<Signal> = (0..inputs).map(Signal::Uc).collect();
        let names: Vec<String> = signals.iter().map(|s| s.local_in(law, inputs)).collect();
        let mut tape = Tape::from_schedule(TapeKind::Law(law), &schedule, &names);
        tape.signals = signals;
        tape
    }

    /// Compiles an adaptive law of a design (every signal at theta_hat, and theta_hat').
    ///
    /// Only for a design with unknowns ([`Design::is_adaptive`]).
    pub fn adaptive(design: &Design, law: LawKind) -> Tape {
        let signals: Vec<Signal> = (design.adaptive_signals(law).into_iter())
            .map(|(s, _)| s)
            .collect();
        Tape::adaptive_with(design, Function::AdaptiveLaw(law), signals)
    }

    /// Compiles an adaptive law's command-only entry point: u_c and theta_hat', from the
    /// schedule the generated `adaptive_*_command` is printed from.
    pub fn adaptive_command(design: &Design, law: LawKind) -> Tape {
        let signals: Vec<Signal> = (design.adaptive_signals(law).into_iter())
            .map(|(s, _)| s)
            .filter(|s| matches!(s, Signal::Uc(_) | Signal::ThetaHatDot(_)))
            .collect();
        Tape::adaptive_with(design, Function::AdaptiveCommand(law), signals)
    }

    fn adaptive_with(design: &Design, function: Function, signals: Vec<Signal>) -> Tape {
        debug_assert!(
            design.is_adaptive(),
            "an adaptive tape of a design with unknowns"
        );
        let law = function.law().unwrap_or(LawKind::Tracking);
        let schedule = function.schedule(design).body;
        let names: Vec<String> = signals.iter().map(|s| s.local(law)).collect();
        let mut tape = Tape::from_schedule(TapeKind::Law(law), &schedule, &names);
        tape.signals = signals;
        tape
    }

    /// Compiles the plant's f, g and vector field, as one body.
    pub fn plant(design: &Design) -> Tape {
        Tape::plant_function(design, PlantFunction::All)
    }

    /// Compiles one of the plant's functions alone (g for the domain checks, x' for the
    /// simulations), from the very schedule its generated function is printed from.
    pub fn plant_function(design: &Design, function: PlantFunction) -> Tape {
        let schedule = Function::Plant(function).schedule(design).body;
        let names: Vec<String> = schedule.outputs().map(str::to_owned).collect();
        Tape::from_schedule(TapeKind::Plant(function), &schedule, &names)
    }

    fn from_schedule(kind: TapeKind, schedule: &Schedule, outputs: &[String]) -> Tape {
        let mut compiler = Compiler::default();
        compiler.schedule(schedule);
        let outputs = outputs
            .iter()
            .map(|name| {
                let local = schedule
                    .output_local(name)
                    .map(ToString::to_string)
                    .unwrap_or_else(|| unreachable!("`{name}` is not an output of its body"));
                match compiler.locals.get(&local) {
                    Some(&reg) => compiler.final_register(reg),
                    None => unreachable!("output `{local}` is not bound by its schedule"),
                }
            })
            .collect();
        compiler.finish(kind, outputs)
    }

    /// What the tape computes.
    pub fn kind(&self) -> TapeKind {
        self.kind
    }

    /// The law it computes, for a law's tape.
    pub fn law(&self) -> Option<LawKind> {
        match self.kind {
            TapeKind::Law(law) => Some(law),
            TapeKind::Plant(_) => None,
        }
    }

    /// The instructions a run executes: the operations of the printed function.
    pub fn instruction_count(&self) -> usize {
        self.binary.len() + self.unary.len() + self.powf.len() + self.select.len()
    }

    /// The runs of consecutive instructions of one kind, each one dispatch of the interpreter.
    pub fn run_count(&self) -> usize {
        self.runs.len()
    }

    /// Fresh registers for this tape, its constants in place.
    pub fn registers(&self) -> Registers {
        let mut values = vec![0.0; self.loads.len() + self.constants.len()];
        values[self.loads.len()..].copy_from_slice(&self.constants);
        values.resize(values.len() + self.instruction_count(), 0.0);
        Registers { values }
    }

    /// The leaves the tape reads, in the order `run` asks for them.
    pub fn leaves(&self) -> &[Var] {
        &self.loads
    }

    /// Runs the tape: loads each leaf from `leaf`, then evaluates every instruction. No
    /// allocation, so a run costs only its loads and its instructions.
    ///
    /// `registers` must have been made by this tape's [`Tape::registers`].
    pub fn run(&self, registers: &mut Registers, leaf: impl Fn(Var) -> f64) {
        debug_assert_eq!(
            registers.values.len(),
            self.loads.len() + self.constants.len() + self.instruction_count(),
            "registers made by another tape"
        );
        for (slot, &var) in registers.values.iter_mut().zip(&self.loads) {
            *slot = leaf(var);
        }
        self.execute(&mut registers.values);
    }

    fn execute(&self, values: &mut [f64]) {
        let v = values;
        for run in &self.runs {
            let range = run.start as usize..run.end as usize;
            // One loop per kind, the operation fixed inside it.
            macro_rules! binary {
                ($op:tt) => {
                    for &[d, a, b] in &self.binary[range] {
                        v[d as usize] = v[a as usize] $op v[b as usize];
                    }
                };
            }
            macro_rules! unary {
                ($f:expr) => {
                    for &[d, a] in &self.unary[range] {
                        v[d as usize] = $f(v[a as usize]);
                    }
                };
            }
            match run.kind {
                RunKind::Add => binary!(+),
                RunKind::Sub => binary!(-),
                RunKind::Mul => binary!(*),
                RunKind::Div => binary!(/),
                RunKind::Neg => unary!(|x: f64| -x),
                RunKind::Func(Func::Sqrt) => unary!(math::sqrt),
                RunKind::Func(Func::Exp) => unary!(math::exp),
                RunKind::Func(Func::Ln) => unary!(math::ln),
                RunKind::Func(Func::Sin) => unary!(math::sin),
                RunKind::Func(Func::Cos) => unary!(math::cos),
                RunKind::Func(Func::Tan) => unary!(math::tan),
                RunKind::Func(Func::Tanh) => unary!(math::tanh),
                RunKind::Powf => {
                    for &(d, a, p) in &self.powf[range] {
                        v[d as usize] = math::powf(v[a as usize], p);
                    }
                }
                RunKind::Select => {
                    for &[d, c, a, b] in &self.select[range] {
                        v[d as usize] = if v[c as usize] > 0.0 {
                            v[a as usize]
                        } else {
                            v[b as usize]
                        };
                    }
                }
            }
        }
    }

    /// Output `index` after a run (for the plant: f_1..f_n, g_1..g_n, x'_1..x'_n).
    pub fn output(&self, registers: &Registers, index: usize) -> f64 {
        registers.values[self.outputs[index] as usize]
    }

    /// The number of outputs.
    pub fn output_count(&self) -> usize {
        self.outputs.len()
    }

    /// A signal's value after a run, or `None` for a signal the law does not have.
    pub fn signal(&self, registers: &Registers, signal: Signal) -> Option<f64> {
        self.signals
            .iter()
            .position(|s| *s == signal)
            .map(|index| self.output(registers, index))
    }

    /// The number of registers: leaves, constants and one per instruction.
    pub(crate) fn register_count(&self) -> usize {
        self.loads.len() + self.constants.len() + self.instruction_count()
    }

    /// Each constant with its register.
    pub(crate) fn constant_registers(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        let base = self.loads.len();
        self.constants
            .iter()
            .enumerate()
            .map(move |(i, &c)| (base + i, c))
    }

    /// A first-order bound on each register's rounding error, after a run, for the same
    /// tape evaluated in a float type whose unit roundoff is `unit` (2^-24 for f32): Wilkinson's
    /// running error analysis. Each leaf and constant is rounded once (|e| <= unit |v|); each
    /// operation propagates its operands' errors by its derivative and adds its own
    /// rounding: e(a ± b) = e_a + e_b + u |r|, e(a b) = |b| e_a + |a| e_b + u |r|,
    /// e(a / b) = (e_a + |r| e_b) / |b| + u |r|, e(f(a)) = |f'(a)| e_a + 4u |f(a)| (the
    /// runtime's single-precision functions are within two ulp, 4u: libm's `expf` and `logf`
    /// within one, its own `sin` and `cos` within two), and a select the error of the
    /// branch it takes. So the bound is relative to the size of the terms each operation
    /// combines, cancellation included, and not to the result's size.
    pub fn rounding_bounds(&self, registers: &Registers, unit: f64) -> Vec<f64> {
        let v = &registers.values;
        let mut e: Vec<f64> = v.iter().map(|x| unit * x.abs()).collect();
        for (dst, op) in self.operations() {
            let (d, r) = (dst as usize, v[dst as usize]);
            let own = unit * r.abs();
            let a = |reg: Reg| v[reg as usize];
            let ea = |reg: Reg| e[reg as usize];
            let bound = match op {
                Op::Add(x, y) | Op::Sub(x, y) => ea(x) + ea(y) + own,
                Op::Mul(x, y) => a(y).abs() * ea(x) + a(x).abs() * ea(y) + own,
                Op::Div(x, y) => (ea(x) + r.abs() * ea(y)) / a(y).abs() + own,
                Op::Neg(x) => ea(x),
                Op::Func(func, x) => {
                    let x_value = a(x);
                    let slope = match func {
                        Func::Sqrt => 0.5 / r,
                        Func::Exp => r,
                        Func::Ln => 1.0 / x_value,
                        Func::Sin => math::cos(x_value),
                        Func::Cos => math::sin(x_value),
                        Func::Tan | Func::Tanh => {
                            let sign = if func == Func::Tan { 1.0 } else { -1.0 };
                            1.0 + sign * r * r
                        }
                    };
                    slope.abs() * ea(x) + 4.0 * own
                }
                Op::Powf(x, p) => (p * r / a(x)).abs() * ea(x) + 4.0 * own,
                Op::Select(c, x, y) => {
                    if a(c) > 0.0 {
                        ea(x)
                    } else {
                        ea(y)
                    }
                }
            };
            e[d] = bound;
        }
        e
    }

    /// Output `index`'s entry of per-register values such as [`Tape::rounding_bounds`].
    pub fn output_of(&self, per_register: &[f64], index: usize) -> f64 {
        per_register[self.outputs[index] as usize]
    }

    /// Every instruction in execution order, as (destination, operation), without
    /// allocating (interval evaluation walks it once per box).
    pub(crate) fn operations(&self) -> impl Iterator<Item = (Reg, Op)> + '_ {
        self.runs.iter().flat_map(move |run| {
            (run.start as usize..run.end as usize).map(move |i| self.operation(run.kind, i))
        })
    }

    /// Instruction `i` of its shape's array, for a run of `kind`.
    fn operation(&self, kind: RunKind, i: usize) -> (Reg, Op) {
        match kind {
            RunKind::Add | RunKind::Sub | RunKind::Mul | RunKind::Div => {
                let [d, a, b] = self.binary[i];
                let op = match kind {
                    RunKind::Add => Op::Add(a, b),
                    RunKind::Sub => Op::Sub(a, b),
                    RunKind::Mul => Op::Mul(a, b),
                    _ => Op::Div(a, b),
                };
                (d, op)
            }
            RunKind::Neg => {
                let [d, a] = self.unary[i];
                (d, Op::Neg(a))
            }
            RunKind::Func(func) => {
                let [d, a] = self.unary[i];
                (d, Op::Func(func, a))
            }
            RunKind::Powf => {
                let (d, a, p) = self.powf[i];
                (d, Op::Powf(a, p))
            }
            RunKind::Select => {
                let [d, c, a, b] = self.select[i];
                (d, Op::Select(c, a, b))
            }
        }
    }

    /// The registers of the outputs, in order.
    pub(crate) fn output_registers(&self) -> impl Iterator<Item = Reg> + '_ {
        self.outputs.iter().copied()
    }

    /// The signals of a law's tape, in the order of its outputs ([`Signal::of`]).
    pub fn signals(&self) -> &[Signal] {
        &self.signals
    }
}

/// An operand while compiling: the constants' registers are known only at the end, when
/// their count is, so operands are numbered by kind and renumbered by `finish`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Operand {
    Leaf(u32),
    Constant(u32),
    Result(u32),
}

/// An instruction with operands not yet in the final layout.
#[derive(Clone, Copy, Debug)]
enum Draft {
    Add(Operand, Operand),
    Sub(Operand, Operand),
    Mul(Operand, Operand),
    Div(Operand, Operand),
    Neg(Operand),
    Func(Func, Operand),
    Powf(Operand, f64),
    Select(Operand, Operand, Operand),
}

/// Compiles a schedule's steps, in order, into loads, constants and instructions.
#[derive(Default)]
struct Compiler {
    loads: Vec<Var>,
    constants: Vec<f64>,
    /// Each constant's index, by its bits: equal constants share a register.
    constant_index: BTreeMap<u64, u32>,
    drafts: Vec<Draft>,
    /// The operand that holds each local of the printed function.
    locals: BTreeMap<String, Operand>,
}

impl Compiler {
    fn schedule(&mut self, schedule: &Schedule) {
        // Loads take the first registers, so they are collected first.
        for step in schedule.steps() {
            if let StepValue::Load(var) | StepValue::Parameter(var) = &step.value {
                let operand = Operand::Leaf(self.loads.len() as u32);
                self.loads.push(*var);
                self.locals.insert(step.local.to_string(), operand);
            }
        }
        for step in schedule.steps() {
            let code = match &step.value {
                StepValue::Load(_) | StepValue::Parameter(_) => continue,
                StepValue::Node { code, .. } | StepValue::Alias(code) => code,
            };
            let operand = self.code(code);
            self.locals.insert(step.local.to_string(), operand);
        }
    }

    fn push(&mut self, draft: Draft) -> Operand {
        self.drafts.push(draft);
        Operand::Result(self.drafts.len() as u32 - 1)
    }

    fn constant(&mut self, value: f64) -> Operand {
        let next = self.constants.len() as u32;
        let index = *self.constant_index.entry(value.to_bits()).or_insert(next);
        if index == next {
            self.constants.push(value);
        }
        Operand::Constant(index)
    }

    /// The operand holding a code tree's value, emitting its instructions in the order the
    /// printed expression evaluates them (left operand first).
    fn code(&mut self, code: &Code) -> Operand {
        match code {
            Code::Local(ident) => match self.locals.get(&ident.to_string()) {
                Some(&operand) => operand,
                None => unreachable!("local `{ident}` read before it is bound"),
            },
            Code::Literal(value) => self.constant(*value),
            Code::Add(a, b) => {
                let (a, b) = (self.code(a), self.code(b));
                self.push(Draft::Add(a, b))
            }
            Code::Sub(a, b) => {
                let (a, b) = (self.code(a), self.code(b));
                self.push(Draft::Sub(a, b))
            }
            Code::Mul(a, b) => {
                let (a, b) = (self.code(a), self.code(b));
                self.push(Draft::Mul(a, b))
            }
            Code::Div(a, b) => {
                let (a, b) = (self.code(a), self.code(b));
                self.push(Draft::Div(a, b))
            }
            Code::Neg(a) => {
                let a = self.code(a);
                self.push(Draft::Neg(a))
            }
            Code::Func(func, a) => {
                let a = self.code(a);
                self.push(Draft::Func(*func, a))
            }
            Code::Powi(a, k) => {
                let a = self.code(a);
                self.powi(a, *k)
            }
            Code::Powf(a, p) => {
                let a = self.code(a);
                self.push(Draft::Powf(a, *p))
            }
            Code::Select(c, a, b) => {
                let (c, a, b) = (self.code(c), self.code(a), self.code(b));
                self.push(Draft::Select(c, a, b))
            }
        }
    }

    /// x^k as the multiplications `math::powi` performs, in its order: square and multiply
    /// from the lowest bit, from 1/x for k < 0. The first multiplication by the initial 1.0
    /// is exact and left out. An interpreter pays for a loop with data-dependent branches
    /// where the generated code, with k a literal, has those multiplications unrolled.
    fn powi(&mut self, x: Operand, k: i32) -> Operand {
        let mut base = if k < 0 {
            let one = self.constant(1.0);
            self.push(Draft::Div(one, x))
        } else {
            x
        };
        let mut exponent = k.unsigned_abs();
        let mut result = None;
        while exponent > 0 {
            if exponent & 1 == 1 {
                result = Some(match result {
                    None => base,
                    Some(r) => self.push(Draft::Mul(r, base)),
                });
            }
            exponent >>= 1;
            if exponent > 0 {
                base = self.push(Draft::Mul(base, base));
            }
        }
        result.unwrap_or_else(|| self.constant(1.0))
    }

    /// An operand's register in the final layout: leaves, constants, results.
    fn final_register(&self, operand: Operand) -> Reg {
        let (loads, constants) = (self.loads.len() as u32, self.constants.len() as u32);
        match operand {
            Operand::Leaf(i) => i,
            Operand::Constant(i) => loads + i,
            Operand::Result(i) => loads + constants + i,
        }
    }

    /// The tape, its instructions grouped by kind: a greedy list schedule that runs every
    /// ready operation of the kind with the most ready, then picks again. An interpreter's
    /// dispatch is an indirect branch, and on a long tape of mixed operations most of its
    /// time went to mispredicting it; runs of one kind are predicted. The order is
    /// deterministic (ordered maps, FIFO queues).
    fn finish(self, kind: TapeKind, outputs: Vec<Reg>) -> Tape {
        let r = |operand| self.final_register(operand);
        let ops: Vec<Op> = self
            .drafts
            .iter()
            .map(|draft| match *draft {
                Draft::Add(a, b) => Op::Add(r(a), r(b)),
                Draft::Sub(a, b) => Op::Sub(r(a), r(b)),
                Draft::Mul(a, b) => Op::Mul(r(a), r(b)),
                Draft::Div(a, b) => Op::Div(r(a), r(b)),
                Draft::Neg(a) => Op::Neg(r(a)),
                Draft::Func(func, a) => Op::Func(func, r(a)),
                Draft::Powf(a, p) => Op::Powf(r(a), p),
                Draft::Select(c, a, b) => Op::Select(r(c), r(a), r(b)),
            })
            .collect();
        let base = (self.loads.len() + self.constants.len()) as Reg;
        let mut tape = Tape {
            kind,
            loads: self.loads,
            constants: self.constants,
            runs: Vec::new(),
            binary: Vec::new(),
            unary: Vec::new(),
            powf: Vec::new(),
            select: Vec::new(),
            outputs,
            signals: Vec::new(),
        };
        for Instruction { dst, op } in group_by_kind(&ops, base) {
            tape.append(dst, op);
        }
        tape
    }
}

impl Tape {
    /// Appends an instruction to its shape's operands, extending the last run or starting one.
    fn append(&mut self, dst: Reg, op: Op) {
        let (kind, index) = match op {
            Op::Add(a, b) | Op::Sub(a, b) | Op::Mul(a, b) | Op::Div(a, b) => {
                self.binary.push([dst, a, b]);
                let kind = match op {
                    Op::Add(..) => RunKind::Add,
                    Op::Sub(..) => RunKind::Sub,
                    Op::Mul(..) => RunKind::Mul,
                    _ => RunKind::Div,
                };
                (kind, self.binary.len())
            }
            Op::Neg(a) => {
                self.unary.push([dst, a]);
                (RunKind::Neg, self.unary.len())
            }
            Op::Func(func, a) => {
                self.unary.push([dst, a]);
                (RunKind::Func(func), self.unary.len())
            }
            Op::Powf(a, p) => {
                self.powf.push((dst, a, p));
                (RunKind::Powf, self.powf.len())
            }
            Op::Select(c, a, b) => {
                self.select.push([dst, c, a, b]);
                (RunKind::Select, self.select.len())
            }
        };
        let end = index as u32;
        match self.runs.last_mut() {
            Some(run) if run.kind == kind => run.end = end,
            _ => self.runs.push(KindRun {
                kind,
                start: end - 1,
                end,
            }),
        }
    }
}

/// Orders `ops` (op i writes register `base + i`, in an order where operands come first) so
/// that operations of one kind run together, keeping every operand before its reader.
fn group_by_kind(ops: &[Op], base: Reg) -> Vec<Instruction> {
    use std::collections::VecDeque;
    let mut waiting_on = vec![0usize; ops.len()];
    let mut readers: Vec<Vec<usize>> = vec![Vec::new(); ops.len()];
    for (i, op) in ops.iter().enumerate() {
        for operand in op.operands() {
            if operand >= base {
                let producer = (operand - base) as usize;
                debug_assert!(producer < i, "operand {operand} read before it is written");
                waiting_on[i] += 1;
                readers[producer].push(i);
            }
        }
    }
    let mut ready: BTreeMap<(u8, Option<Func>), VecDeque<usize>> = BTreeMap::new();
    for (i, op) in ops.iter().enumerate() {
        if waiting_on[i] == 0 {
            ready.entry(op.kind()).or_default().push_back(i);
        }
    }
    let mut order = Vec::with_capacity(ops.len());
    // The kind with the most ready operations; ties go to the first kind in order.
    while let Some(kind) = ready
        .iter()
        .filter(|(_, queue)| !queue.is_empty())
        .max_by_key(|(kind, queue)| (queue.len(), std::cmp::Reverse(**kind)))
        .map(|(kind, _)| *kind)
    {
        while let Some(i) = ready.get_mut(&kind).and_then(VecDeque::pop_front) {
            order.push(Instruction {
                dst: base + i as Reg,
                op: ops[i],
            });
            for &reader in &readers[i] {
                waiting_on[reader] -= 1;
                if waiting_on[reader] == 0 {
                    ready
                        .entry(ops[reader].kind())
                        .or_default()
                        .push_back(reader);
                }
            }
        }
    }
    debug_assert_eq!(order.len(), ops.len(), "every operation is scheduled once");
    order
}
