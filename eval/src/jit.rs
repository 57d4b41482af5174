//! Native code for a tape, compiled at run time by Cranelift: the fast path of the run-time
//! evaluator, with the interpreter (`Tape::run`) as its fallback and its reference.
//!
//! The code performs the tape's operations, each on the values of its operands, and calls the
//! runtime's `math` functions for the transcendental ones, so it computes the interpreter's
//! floats (and the generated code's): Cranelift does not reassociate or contract float
//! operations, and `sqrt` is IEEE's correctly rounded one, as libm's is.
//!
//! This module holds the workspace's only unsafe code: the cast of the compiled code's
//! address to a function pointer. The architecture invariant that makes the calls sound is
//! written on [`JitFunction::call`].

use crate::tape::{Op, Tape};
use backstep_design::internals::{Func, Var};
use backstep_runtime::math;
use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{AbiParam, InstBuilder, MemFlagsData, Value, types};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{Linkage, Module, default_libcall_names};

/// A tape compiled to native code: `fn(inputs, outputs)`.
#[derive(Clone, Copy, Debug)]
pub struct JitFunction {
    code: extern "C" fn(*const f64, *mut f64),
    inputs: usize,
    outputs: usize,
}

impl JitFunction {
    /// Runs the code: reads each leaf from `inputs` at the slot the compilation gave it, and
    /// writes every output into `outputs`, in the tape's output order.
    ///
    /// Architecture invariant: the compiled code reads only `inputs[..self.inputs]` and
    /// writes only `outputs[..self.outputs]`; the lengths are checked here, on every call, so
    /// no caller can make it read or write out of bounds.
    pub fn call(&self, inputs: &[f64], outputs: &mut [f64]) {
        assert!(
            inputs.len() >= self.inputs && outputs.len() >= self.outputs,
            "a compiled tape called with {} inputs and {} outputs; it needs {} and {}",
            inputs.len(),
            outputs.len(),
            self.inputs,
            self.outputs
        );
        (self.code)(inputs.as_ptr(), outputs.as_mut_ptr());
    }
}

/// The functions the compiled code calls, by symbol: the runtime's, as the generated code
/// calls them.
extern "C" fn jit_exp(x: f64) -> f64 {
    math::exp(x)
}
extern "C" fn jit_ln(x: f64) -> f64 {
    math::ln(x)
}
extern "C" fn jit_sin(x: f64) -> f64 {
    math::sin(x)
}
extern "C" fn jit_cos(x: f64) -> f64 {
    math::cos(x)
}
extern "C" fn jit_tan(x: f64) -> f64 {
    math::tan(x)
}
extern "C" fn jit_tanh(x: f64) -> f64 {
    math::tanh(x)
}
extern "C" fn jit_powf(x: f64, p: f64) -> f64 {
    math::powf(x, p)
}

/// The imported function of each transcendental, by symbol name.
fn unary_symbol(func: Func) -> Option<(&'static str, *const u8)> {
    let entry: (&'static str, extern "C" fn(f64) -> f64) = match func {
        // sqrt is an instruction: correctly rounded, as libm's is.
        Func::Sqrt => return None,
        Func::Exp => ("backstep_exp", jit_exp),
        Func::Ln => ("backstep_ln", jit_ln),
        Func::Sin => ("backstep_sin", jit_sin),
        Func::Cos => ("backstep_cos", jit_cos),
        Func::Tan => ("backstep_tan", jit_tan),
        Func::Tanh => ("backstep_tanh", jit_tanh),
    };
    Some((entry.0, entry.1 as *const u8))
}

/// Why a tape could not be compiled: the host is not one Cranelift targets, or Cranelift
/// refused the function. The caller falls back to the interpreter.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cannot compile the tape to native code: {0}")]
pub struct JitError(String);

fn jit_error(error: impl std::fmt::Display) -> JitError {
    JitError(error.to_string())
}

/// Compiles a tape whose leaf `var` is read from `inputs[slot(var)]`. The module that owns
/// the code is leaked: the code lives as long as the
/// process, so every `JitFunction` stays valid wherever it is copied. A design's code is
/// compiled once per process (tens of kilobytes), so nothing accumulates.
pub fn compile(tape: &Tape, slot: &dyn Fn(Var) -> usize) -> Result<JitFunction, JitError> {
    let mut module = native_module()?;
    let imports = Imports::declare(&mut module)?;
    let mut context = module.make_context();
    let pointer = module.target_config().pointer_type();
    context.func.signature.params.push(AbiParam::new(pointer));
    context.func.signature.params.push(AbiParam::new(pointer));
    let id = module
        .declare_function("tape", Linkage::Local, &context.func.signature)
        .map_err(jit_error)?;
    let mut function_context = FunctionBuilderContext::new();
    {
        let b = FunctionBuilder::new(&mut context.func, &mut function_context);
        define_body(b, &mut module, &imports, tape, slot)?;
    }
    module
        .define_function(id, &mut context)
        .map_err(jit_error)?;
    module.clear_context(&mut context);
    module.finalize_definitions().map_err(jit_error)?;
    let address = module.get_finalized_function(id);
    // Leaked on purpose: the code must outlive every copy of the function pointer.
    Box::leak(Box::new(module));
    // SAFETY: `address` is the entry of the function just defined and finalized, whose
    // signature is (pointer, pointer) -> () in the platform's C convention (the module's
    // default call convention for its ISA), and its module is never freed.
    #[allow(unsafe_code)]
    let code =
        unsafe { std::mem::transmute::<*const u8, extern "C" fn(*const f64, *mut f64)>(address) };
    Ok(JitFunction {
        code,
        inputs: tape
            .leaves()
            .iter()
            .map(|&var| slot(var) + 1)
            .max()
            .unwrap_or(0),
        outputs: tape.output_count(),
    })
}

/// A module for the host's ISA, optimising for speed, with the runtime's math functions as
/// its symbols.
fn native_module() -> Result<JITModule, JitError> {
    let mut flags = settings::builder();
    flags.set("opt_level", "speed").map_err(jit_error)?;
    flags
        .set("use_colocated_libcalls", "false")
        .map_err(jit_error)?;
    flags.set("is_pic", "false").map_err(jit_error)?;
    let isa = cranelift_native::builder()
        .map_err(jit_error)?
        .finish(settings::Flags::new(flags))
        .map_err(jit_error)?;
    let mut builder = JITBuilder::with_isa(isa, default_libcall_names());
    for func in Func::ALL {
        if let Some((name, address)) = unary_symbol(func) {
            builder.symbol(name, address);
        }
    }
    builder.symbol("backstep_powf", jit_powf as *const u8);
    Ok(JITModule::new(builder))
}

/// The math functions the code imports, declared in the module.
struct Imports {
    unary: Vec<(Func, cranelift_module::FuncId)>,
    powf: cranelift_module::FuncId,
}

impl Imports {
    fn declare(module: &mut JITModule) -> Result<Imports, JitError> {
        let mut unary = module.make_signature();
        unary.params.push(AbiParam::new(types::F64));
        unary.returns.push(AbiParam::new(types::F64));
        let mut binary = unary.clone();
        binary.params.push(AbiParam::new(types::F64));
        let mut imports = Vec::new();
        for func in Func::ALL {
            if let Some((name, _)) = unary_symbol(func) {
                let id = module
                    .declare_function(name, Linkage::Import, &unary)
                    .map_err(jit_error)?;
                imports.push((func, id));
            }
        }
        let powf = module
            .declare_function("backstep_powf", Linkage::Import, &binary)
            .map_err(jit_error)?;
        Ok(Imports {
            unary: imports,
            powf,
        })
    }
}

/// The function's body: each leaf loaded from the inputs, each constant, each operation on
/// its operands' values, each output stored.
fn define_body(
    mut b: FunctionBuilder<'_>,
    module: &mut JITModule,
    imports: &Imports,
    tape: &Tape,
    slot: &dyn Fn(Var) -> usize,
) -> Result<(), JitError> {
    let entry = b.create_block();
    b.append_block_params_for_function_params(entry);
    b.switch_to_block(entry);
    b.seal_block(entry);
    let (inputs, outputs) = (b.block_params(entry)[0], b.block_params(entry)[1]);
    let callees = Callees {
        unary: imports
            .unary
            .iter()
            .map(|&(func, id)| (func, module.declare_func_in_func(id, b.func)))
            .collect(),
        powf: module.declare_func_in_func(imports.powf, b.func),
        zero: b.ins().f64const(0.0),
    };
    // The code only touches its two buffers, which are valid for these accesses
    // (`JitFunction::call`), aligned and not aliased.
    let memory = MemFlagsData::trusted();
    let mut values: Vec<Option<Value>> = vec![None; tape.register_count()];
    for (i, &var) in tape.leaves().iter().enumerate() {
        let offset = i32::try_from(8 * slot(var)).map_err(jit_error)?;
        values[i] = Some(b.ins().load(types::F64, memory, inputs, offset));
    }
    for (reg, constant) in tape.constant_registers() {
        values[reg] = Some(b.ins().f64const(constant));
    }
    for (dst, op) in tape.operations() {
        let value = operation(&mut b, &callees, op, &values)?;
        values[dst as usize] = Some(value);
    }
    for (j, reg) in tape.output_registers().enumerate() {
        let value = values[reg as usize]
            .ok_or_else(|| JitError(format!("output register {reg} is never written")))?;
        let offset = i32::try_from(8 * j).map_err(jit_error)?;
        b.ins().store(memory, value, outputs, offset);
    }
    b.ins().return_(&[]);
    b.finalize(module.target_config());
    Ok(())
}

/// The imported functions as the body calls them, and the constant 0 a select compares with.
struct Callees {
    unary: Vec<(Func, cranelift_codegen::ir::FuncRef)>,
    powf: cranelift_codegen::ir::FuncRef,
    zero: Value,
}

/// One operation of the tape, on its operands' values.
fn operation(
    b: &mut FunctionBuilder<'_>,
    callees: &Callees,
    op: Op,
    values: &[Option<Value>],
) -> Result<Value, JitError> {
    let get = |reg: u32| {
        values[reg as usize]
            .ok_or_else(|| JitError(format!("register {reg} read before it is written")))
    };
    Ok(match op {
        Op::Add(a, c) => b.ins().fadd(get(a)?, get(c)?),
        Op::Sub(a, c) => b.ins().fsub(get(a)?, get(c)?),
        Op::Mul(a, c) => b.ins().fmul(get(a)?, get(c)?),
        Op::Div(a, c) => b.ins().fdiv(get(a)?, get(c)?),
        Op::Neg(a) => b.ins().fneg(get(a)?),
        Op::Func(Func::Sqrt, a) => b.ins().sqrt(get(a)?),
        Op::Func(func, a) => {
            let callee = callees
                .unary
                .iter()
                .find(|(f, _)| *f == func)
                .map(|(_, r)| *r)
                .ok_or_else(|| JitError(format!("no import for {func:?}")))?;
            let call = b.ins().call(callee, &[get(a)?]);
            b.inst_results(call)[0]
        }
        Op::Powf(a, p) => {
            let a = get(a)?;
            let p = b.ins().f64const(p);
            let call = b.ins().call(callees.powf, &[a, p]);
            b.inst_results(call)[0]
        }
        Op::Select(c, a, otherwise) => {
            let (c, a, otherwise) = (get(c)?, get(a)?, get(otherwise)?);
            // `if c > 0.0 { a } else { otherwise }`: false for NaN, as in Rust.
            let positive = b.ins().fcmp(FloatCC::GreaterThan, c, callees.zero);
            b.ins().select(positive, a, otherwise)
        }
    })
}
