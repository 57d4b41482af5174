//! A function body compiled for evaluation at run time: the schedule the emitter prints, as
//! a flat tape of register instructions, with no Rust build of the plant.
//!
//! The tape is compiled from the very `Schedule` the generated function is printed from, step
//! for step and operation for operation, and calls the runtime's `math` functions the
//! generated code calls, so the two compute the same floats in the same order.

use super::code::Code;
use super::schedule::{Schedule, StepValue};
use super::{law_body, plant_body};
use crate::dag::{Func, Var};
use crate::design::Design;
use crate::signal::{LawKind, Signal};
use backstep_runtime::math;
use std::collections::BTreeMap;

/// A register of a tape.
type Reg = u32;

/// One instruction: every operand is a register, every result goes to the next register.
/// Constants are not instructions: they sit in registers of their own, filled once when the
/// registers are made ([`Tape::registers`]).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Instruction {
    Add(Reg, Reg),
    Sub(Reg, Reg),
    Mul(Reg, Reg),
    Div(Reg, Reg),
    Neg(Reg),
    Func(Func, Reg),
    Powi(Reg, i32),
    Powf(Reg, f64),
    /// `if cond > 0 { positive } else { otherwise }`.
    Select(Reg, Reg, Reg),
}

/// What a tape computes: one law's signals, or the plant's f, g and vector field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TapeKind {
    Law(LawKind),
    /// Outputs f_1..f_n, then g_1..g_n, then x_1'..x_n'.
    Plant,
}

/// A function body as a flat tape.
///
/// Register layout, an invariant `compile` establishes: first the leaves, in the order
/// [`Tape::leaves`] lists them; then the constants; then one register per instruction, in
/// order. Every operand names a register before its instruction's own.
#[derive(Clone, Debug, PartialEq)]
pub struct Tape {
    kind: TapeKind,
    loads: Vec<Var>,
    constants: Vec<f64>,
    instructions: Vec<Instruction>,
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
        let schedule = law_body(design, law).body;
        let signals: Vec<Signal> = design.signals(law).into_iter().map(|(s, _)| s).collect();
        let names: Vec<String> = signals.iter().map(|s| s.local(law)).collect();
        let mut tape = Tape::from_schedule(TapeKind::Law(law), &schedule, &names);
        tape.signals = signals;
        tape
    }

    /// Compiles the plant's f, g and vector field, as one body.
    pub fn plant(design: &Design) -> Tape {
        let (schedule, names) = plant_body(design);
        Tape::from_schedule(TapeKind::Plant, &schedule, &names)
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
            TapeKind::Plant => None,
        }
    }

    /// The instructions a run executes: the operations of the printed function.
    pub fn instruction_count(&self) -> usize {
        self.instructions.len()
    }

    /// Fresh registers for this tape, its constants in place.
    pub fn registers(&self) -> Registers {
        let mut values = vec![0.0; self.loads.len() + self.constants.len()];
        values[self.loads.len()..].copy_from_slice(&self.constants);
        values.resize(values.len() + self.instructions.len(), 0.0);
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
            self.loads.len() + self.constants.len() + self.instructions.len(),
            "registers made by another tape"
        );
        for (slot, &var) in registers.values.iter_mut().zip(&self.loads) {
            *slot = leaf(var);
        }
        self.execute(&mut registers.values);
    }

    fn execute(&self, values: &mut [f64]) {
        let base = self.loads.len() + self.constants.len();
        for (i, instruction) in self.instructions.iter().enumerate() {
            // The layout's invariant: an operand is a leaf, a constant or an earlier result.
            let r = |reg: Reg| values[reg as usize];
            let value = match *instruction {
                Instruction::Add(a, b) => r(a) + r(b),
                Instruction::Sub(a, b) => r(a) - r(b),
                Instruction::Mul(a, b) => r(a) * r(b),
                Instruction::Div(a, b) => r(a) / r(b),
                Instruction::Neg(a) => -r(a),
                Instruction::Func(func, a) => apply(func, r(a)),
                Instruction::Powi(a, k) => math::powi(r(a), k),
                Instruction::Powf(a, p) => math::powf(r(a), p),
                Instruction::Select(c, a, b) => {
                    if r(c) > 0.0 {
                        r(a)
                    } else {
                        r(b)
                    }
                }
            };
            values[base + i] = value;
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

    /// The signals of a law's tape, in the order of its outputs ([`Signal::of`]).
    pub fn signals(&self) -> &[Signal] {
        &self.signals
    }
}

/// The runtime's function, as the generated code calls it.
fn apply(func: Func, x: f64) -> f64 {
    match func {
        Func::Sqrt => math::sqrt(x),
        Func::Exp => math::exp(x),
        Func::Ln => math::ln(x),
        Func::Sin => math::sin(x),
        Func::Cos => math::cos(x),
        Func::Tan => math::tan(x),
        Func::Tanh => math::tanh(x),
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
    Powi(Operand, i32),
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
        for step in &schedule.steps {
            if let StepValue::Load { var, .. } | StepValue::Parameter(var) = &step.value {
                let operand = Operand::Leaf(self.loads.len() as u32);
                self.loads.push(*var);
                self.locals.insert(step.local.to_string(), operand);
            }
        }
        for step in &schedule.steps {
            let code = match &step.value {
                StepValue::Load { .. } | StepValue::Parameter(_) => continue,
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
                self.push(Draft::Powi(a, *k))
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

    /// An operand's register in the final layout: leaves, constants, results.
    fn final_register(&self, operand: Operand) -> Reg {
        let (loads, constants) = (self.loads.len() as u32, self.constants.len() as u32);
        match operand {
            Operand::Leaf(i) => i,
            Operand::Constant(i) => loads + i,
            Operand::Result(i) => loads + constants + i,
        }
    }

    fn finish(self, kind: TapeKind, outputs: Vec<Reg>) -> Tape {
        let r = |operand| self.final_register(operand);
        let instructions = self
            .drafts
            .iter()
            .map(|draft| match *draft {
                Draft::Add(a, b) => Instruction::Add(r(a), r(b)),
                Draft::Sub(a, b) => Instruction::Sub(r(a), r(b)),
                Draft::Mul(a, b) => Instruction::Mul(r(a), r(b)),
                Draft::Div(a, b) => Instruction::Div(r(a), r(b)),
                Draft::Neg(a) => Instruction::Neg(r(a)),
                Draft::Func(func, a) => Instruction::Func(func, r(a)),
                Draft::Powi(a, k) => Instruction::Powi(r(a), k),
                Draft::Powf(a, p) => Instruction::Powf(r(a), p),
                Draft::Select(c, a, b) => Instruction::Select(r(c), r(a), r(b)),
            })
            .collect();
        Tape {
            kind,
            loads: self.loads,
            constants: self.constants,
            instructions,
            outputs,
            signals: Vec::new(),
        }
    }
}
