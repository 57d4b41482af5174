//! A law compiled for evaluation at run time: the schedule the emitter prints, as a flat tape
//! of register instructions, with no Rust build of the plant.
//!
//! The tape is compiled from the very `Schedule` the generated function is printed from, step
//! for step and operation for operation, and calls the runtime's `math` functions the
//! generated code calls, so the two compute the same floats in the same order.

use super::code::Code;
use super::law_body;
use super::schedule::{Schedule, StepValue};
use crate::dag::{Func, Var};
use crate::design::Design;
use crate::signal::{LawKind, Signal};
use backstep_runtime::math;
use std::collections::BTreeMap;

/// A register of a tape.
type Reg = u32;

/// One instruction: every operand is a register, every result goes to a new register.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Instruction {
    Const(f64),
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

/// A law as a flat tape: the leaves it loads into the first registers, then one instruction
/// per further register, and the registers that hold its signals.
#[derive(Clone, Debug, PartialEq)]
pub struct Tape {
    law: LawKind,
    loads: Vec<Var>,
    instructions: Vec<Instruction>,
    outputs: Vec<(Signal, Reg)>,
}

impl Tape {
    /// Compiles a law of a design.
    pub fn compile(design: &Design, law: LawKind) -> Tape {
        let schedule = law_body(design, law).body;
        let mut compiler = Compiler::default();
        compiler.schedule(&schedule);
        let outputs = design
            .signals(law)
            .into_iter()
            .map(|(signal, _)| {
                let local = signal.local(law);
                match compiler.locals.get(&local) {
                    Some(&reg) => (signal, reg),
                    None => unreachable!("signal `{local}` is not bound by its schedule"),
                }
            })
            .collect();
        Tape {
            law,
            loads: compiler.loads,
            instructions: compiler.instructions,
            outputs,
        }
    }

    /// The law it computes.
    pub fn law(&self) -> LawKind {
        self.law
    }

    /// The registers a run needs: the leaves' and one per instruction.
    pub fn registers(&self) -> usize {
        self.loads.len() + self.instructions.len()
    }

    /// The leaves the tape reads, in the order `run` asks for them.
    pub fn leaves(&self) -> &[Var] {
        &self.loads
    }

    /// Runs the tape: loads each leaf from `leaf`, then evaluates every instruction into
    /// `registers`, which must hold [`Tape::registers`] values (a longer slice is fine). No
    /// allocation, so a run costs only its instructions.
    pub fn run(&self, registers: &mut [f64], leaf: impl Fn(Var) -> f64) {
        let loads = self.loads.len();
        for (slot, &var) in registers.iter_mut().zip(&self.loads) {
            *slot = leaf(var);
        }
        for (i, instruction) in self.instructions.iter().enumerate() {
            let r = |reg: Reg| registers[reg as usize];
            let value = match *instruction {
                Instruction::Const(value) => value,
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
            registers[loads + i] = value;
        }
    }

    /// A signal's value after a run, or `None` for a signal the law does not have.
    pub fn signal(&self, registers: &[f64], signal: Signal) -> Option<f64> {
        self.outputs
            .iter()
            .find(|(s, _)| *s == signal)
            .map(|&(_, reg)| registers[reg as usize])
    }

    /// Every signal of the law with its register, in the table's order.
    pub fn outputs(&self) -> &[(Signal, u32)] {
        &self.outputs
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

/// Compiles a schedule's steps, in order, into loads and instructions.
#[derive(Default)]
struct Compiler {
    loads: Vec<Var>,
    instructions: Vec<Instruction>,
    /// The register that holds each local of the printed function.
    locals: BTreeMap<String, Reg>,
}

impl Compiler {
    fn schedule(&mut self, schedule: &Schedule) {
        // Loads take the first registers, so they are collected first.
        for step in &schedule.steps {
            if let StepValue::Load { var, .. } | StepValue::Parameter(var) = &step.value {
                let reg = self.loads.len() as Reg;
                self.loads.push(*var);
                self.locals.insert(step.local.to_string(), reg);
            }
        }
        for step in &schedule.steps {
            let code = match &step.value {
                StepValue::Load { .. } | StepValue::Parameter(_) => continue,
                StepValue::Node { code, .. } | StepValue::Alias(code) => code,
            };
            let reg = self.code(code);
            self.locals.insert(step.local.to_string(), reg);
        }
    }

    fn push(&mut self, instruction: Instruction) -> Reg {
        self.instructions.push(instruction);
        (self.loads.len() + self.instructions.len() - 1) as Reg
    }

    /// The register holding a code tree's value, emitting its instructions in the order the
    /// printed expression evaluates them (left operand first).
    fn code(&mut self, code: &Code) -> Reg {
        match code {
            Code::Local(ident) => match self.locals.get(&ident.to_string()) {
                Some(&reg) => reg,
                None => unreachable!("local `{ident}` read before it is bound"),
            },
            Code::Literal(value) => self.push(Instruction::Const(*value)),
            Code::Add(a, b) => {
                let (a, b) = (self.code(a), self.code(b));
                self.push(Instruction::Add(a, b))
            }
            Code::Sub(a, b) => {
                let (a, b) = (self.code(a), self.code(b));
                self.push(Instruction::Sub(a, b))
            }
            Code::Mul(a, b) => {
                let (a, b) = (self.code(a), self.code(b));
                self.push(Instruction::Mul(a, b))
            }
            Code::Div(a, b) => {
                let (a, b) = (self.code(a), self.code(b));
                self.push(Instruction::Div(a, b))
            }
            Code::Neg(a) => {
                let a = self.code(a);
                self.push(Instruction::Neg(a))
            }
            Code::Func(func, a) => {
                let a = self.code(a);
                self.push(Instruction::Func(*func, a))
            }
            Code::Powi(a, k) => {
                let a = self.code(a);
                self.push(Instruction::Powi(a, *k))
            }
            Code::Powf(a, p) => {
                let a = self.code(a);
                self.push(Instruction::Powf(a, *p))
            }
            Code::Select(c, a, b) => {
                let (c, a, b) = (self.code(c), self.code(a), self.code(b));
                self.push(Instruction::Select(c, a, b))
            }
        }
    }
}
