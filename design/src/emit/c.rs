//! The C99 backend: a design's schedules printed as a header and a source file for C
//! firmware, with the Rust backend's functions and operation counts.
//!
//! The files are self-contained and reviewable: no heap, no globals, no VLAs, no recursion,
//! every identifier prefixed with the plant's snake-case name, one `const` per step of the
//! schedule, printed by the one printer (`emit::printer`) in C's [`Syntax`], every law
//! function's parameters in [`LawParameter::of`]'s order. With `float`, every literal carries `f` and every function is the `f` one
//! (`sinf`), so nothing is promoted to double. The law functions check the point's domain
//! as `backstep_runtime::domain` does, and write their results only on success.

use super::parallel::in_parallel;
use super::printer::{self, Operator, Syntax};
use crate::dag::{Func, Var};
use crate::design::Design;
use crate::float::FloatType;
use crate::schedule::{
    Function, FunctionBody, LawParameter, PlantFunction, Schedule, ScheduleJob, StepValue,
};
use crate::signal::{LawKind, Signal};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write;
use std::rc::Rc;

mod adaptive;
mod block;
mod sin_cos;

/// What the C files say of their origin beyond the design.
#[derive(Clone, Debug, Default)]
pub struct CHeader {
    /// The spec's right-hand sides as written, `x1' = …`, for the header's comment.
    pub dynamics: Vec<String>,
    /// The generator's version, for the header's version line.
    pub version: String,
}

/// A header and a source file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CFiles {
    /// `<snake>.h`.
    pub header_name: String,
    pub header: String,
    /// `<snake>.c`.
    pub source_name: String,
    pub source: String,
}

/// C's keywords and the names the files call or define (the math functions, the helpers'
/// prefixes aside): a local of one of these names would shadow or break it, so it is
/// renamed.
const RESERVED: &[&str] = &[
    "auto",
    "break",
    "case",
    "char",
    "const",
    "continue",
    "default",
    "do",
    "double",
    "else",
    "enum",
    "extern",
    "float",
    "for",
    "goto",
    "if",
    "inline",
    "int",
    "long",
    "register",
    "restrict",
    "return",
    "short",
    "signed",
    "sizeof",
    "static",
    "struct",
    "switch",
    "typedef",
    "union",
    "unsigned",
    "void",
    "volatile",
    "while",
    "_Bool",
    "_Complex",
    "_Imaginary",
    "sqrt",
    "sqrtf",
    "exp",
    "expf",
    "log",
    "logf",
    "sin",
    "sinf",
    "cos",
    "cosf",
    "tan",
    "tanf",
    "tanh",
    "tanhf",
    "pow",
    "powf",
    "isfinite",
    "fabs",
    "fabsf",
    "NULL",
    "x",
    "y_d",
    "y_lo",
    "y_hi",
    "k",
    "params",
    "actuator",
    "out",
    "status",
    "xi",
    "result",
    "f",
    "g",
    "i",
    "u_c",
    "base",
    "e",
];

/// The names a block plant's files give their own parameters and locals besides
/// [`RESERVED`]'s: the inputs' array (a single-input law names its input after its local), the
/// vector field's output, the domain check's locals.
const BLOCK_RESERVED: &[&str] = &["u", "dx", "j", "a", "lo", "hi", "y_dj"];

/// The plant's name in snake case: `SixthOrder` → `sixth_order`.
pub fn snake_name(name: &str) -> String {
    let mut snake = String::new();
    for (i, c) in name.chars().enumerate() {
        if c.is_ascii_uppercase() {
            if i > 0 && !snake.ends_with('_') {
                snake.push('_');
            }
            snake.push(c.to_ascii_lowercase());
        } else {
            snake.push(c);
        }
    }
    snake
}

/// The C files of a design, in its float type.
pub fn files(design: &Design, header: &CHeader) -> CFiles {
    let printer = CPrinter::new(design);
    let (header, source) = if printer.block {
        (printer.block_header(header), printer.block_source())
    } else {
        (printer.header(header), printer.source())
    };
    CFiles {
        header_name: format!("{}.h", printer.prefix),
        header,
        source_name: format!("{}.c", printer.prefix),
        source,
    }
}

/// The names and types every function of one design's files share.
struct CPrinter<'a> {
    design: &'a Design,
    /// `paper`: every identifier's prefix.
    prefix: String,
    /// `PAPER`: every macro's prefix.
    upper: String,
    float: FloatType,
    /// `double` or `float`.
    t: &'static str,
    /// A block plant's (several inputs, or a mass level): `block.rs` prints its files, and
    /// every per-channel leaf is indexed by its channel.
    block: bool,
    /// Each function's schedule and C names, made once, when the printer is: the header's
    /// comment and prototypes and the source all read them, and at order 6 an adaptive law's
    /// schedule is most of the printing's time.
    scheduled: Vec<(Function, Scheduled)>,
}

/// A function's schedule, made once and shared by every printing of it.
type Scheduled = Rc<ScheduledBody>;

/// A function's schedule with what the C prints it with.
struct ScheduledBody {
    function: FunctionBody,
    /// Each local's C name.
    names: BTreeMap<String, String>,
    /// The order the steps print in: [`Schedule::first_use_order`], because gcc allocates
    /// registers in statement order (`schedule/order.rs` says why).
    order: Vec<usize>,
}

/// `static double <p>_tanh(double x)`: the runtime's `math::tanh` (Cephes' rational form
/// below |x| = 0.625, 1 - 2/(e^(2|x|) + 1) above), the same operations in the same order, so
/// that the C and the Rust agree to the platform's `exp`; twice as fast as glibc's `tanh`,
/// which was a fifth of the sixth-order law's time.
fn tanh_helper(p: &str) -> String {
    format!(
        "/* tanh as the generated Rust computes it (the runtime's math::tanh): Cephes' rational form\n   below |x| = 0.625, 1 - 2/(e^(2|x|) + 1) above. */\n\
         static double {p}_tanh(double x) {{\n\
         \x20   const double z = fabs(x);\n\
         \x20   if (z >= 0.625) {{\n\
         \x20       const double t = 1.0 - 2.0 / (exp(2.0 * z) + 1.0);\n\
         \x20       return x < 0.0 ? -t : t;\n\
         \x20   }}\n\
         \x20   if (z < 7.450580596923828e-9) {{\n\
         \x20       return x;\n\
         \x20   }}\n\
         \x20   {{\n\
         \x20       const double s = x * x;\n\
         \x20       const double p = (-9.643991794250523e-1 * s - 9.928772310019186e1) * s - 1.6146876844170845e3;\n\
         \x20       const double q = ((s + 1.1281167849163293e2) * s + 2.2354883906010045e3) * s + 4.844063053251255e3;\n\
         \x20       return x + x * (s * (p / q));\n\
         \x20   }}\n\
         }}\n\n"
    )
}

/// One function's schedule with its locals mapped to C names.
struct CBody<'p> {
    printer: &'p CPrinter<'p>,
    scheduled: Scheduled,
}

impl<'a> CPrinter<'a> {
    fn new(design: &'a Design) -> CPrinter<'a> {
        let prefix = snake_name(&design.model().name().to_string());
        let float = design.model().float();
        let mut printer = CPrinter {
            design,
            upper: prefix.to_ascii_uppercase(),
            prefix,
            float,
            t: match float {
                FloatType::F64 => "double",
                FloatType::F32 => "float",
            },
            block: !design.model().is_single_input(),
            scheduled: Vec::new(),
        };
        printer.scheduled = printer.schedule_all();
        printer
    }

    /// Schedules every function the files define, on every core, the adaptive laws (the
    /// largest) first: the schedules are most of the printing's time.
    fn schedule_all(&self) -> Vec<(Function, Scheduled)> {
        let functions: Vec<Function> = (self.adaptive_functions().into_iter())
            .map(|(_, f)| f)
            .chain(self.functions().into_iter().map(|(_, f)| f))
            .collect();
        let jobs = functions.iter().map(|f| f.prepare(self.design)).collect();
        let graph = &self.design.model().graph;
        let block = self.block;
        let scheduled = in_parallel(jobs, |job: ScheduleJob| {
            let function = job.run(graph);
            ScheduledBody {
                names: c_names(&function.body, block),
                order: function.body.first_use_order(),
                function,
            }
        });
        (functions.into_iter())
            .zip(scheduled.into_iter().map(Rc::new))
            .collect()
    }

    /// `function`'s schedule and C names. The files print only the functions
    /// [`CPrinter::schedule_all`] schedules, so a miss is a bug in this module.
    fn scheduled(&self, function: Function) -> Scheduled {
        match self.scheduled.iter().find(|(f, _)| *f == function) {
            Some((_, scheduled)) => Rc::clone(scheduled),
            None => unreachable!("{function:?} is not a function the C files define"),
        }
    }

    fn order(&self) -> usize {
        self.design.model().order()
    }

    /// A finite constant as a literal of the float type, in the fewest digits that give it
    /// back (`0.3f`, not `0.30000001f`).
    fn literal(&self, v: f64) -> String {
        debug_assert!(v.is_finite(), "non-finite literal {v}");
        match self.float {
            FloatType::F64 => format!("{v:?}"),
            FloatType::F32 => {
                #[allow(clippy::cast_possible_truncation)]
                let single = v as f32;
                format!("{single:?}f")
            }
        }
    }

    /// A math function's name in the float type.
    fn math(&self, name: &str) -> String {
        match self.float {
            FloatType::F64 => name.to_owned(),
            FloatType::F32 => format!("{name}f"),
        }
    }

    /// The signature of a law function returning a status code: its parameters in
    /// [`LawParameter::of`]'s order, then `tail` (the output).
    fn law_signature(
        &self,
        name: &str,
        law: LawKind,
        input: &str,
        delta: &str,
        tail: &str,
    ) -> String {
        self.signature("int", name, law, (input, delta), Some(tail))
    }

    /// The signature of a law function: `result`, the name, the law's parameters in
    /// [`LawParameter::of`]'s order (the input and delta named as the schedule names them),
    /// then `tail` when there is one.
    fn signature(
        &self,
        result: &str,
        name: &str,
        law: LawKind,
        names: (&str, &str),
        tail: Option<&str>,
    ) -> String {
        self.signature_with(result, name, LawParameter::of(law), names, tail)
    }

    /// [`CPrinter::signature`] for a function taking `list`.
    fn signature_with(
        &self,
        result: &str,
        name: &str,
        list: &[LawParameter],
        (input, delta): (&str, &str),
        tail: Option<&str>,
    ) -> String {
        let (t, p, up) = (self.t, &self.prefix, &self.upper);
        let mut parameters: Vec<String> = list
            .iter()
            .map(|parameter| match parameter {
                LawParameter::State => format!("const {t} x[{up}_ORDER]"),
                LawParameter::Input => format!("{t} {input}"),
                LawParameter::Jet => format!("const {t} y_d[{up}_JET_LEN]"),
                LawParameter::Bounds => {
                    format!("const {t} y_lo[{up}_JET_LEN], const {t} y_hi[{up}_JET_LEN]")
                }
                LawParameter::Gains => format!("const {t} k[{up}_GAIN_COUNT]"),
                LawParameter::Delta => format!("{t} {delta}"),
                LawParameter::PlantParameters => format!("const {t} params[]"),
                LawParameter::Actuator => format!("const {p}_actuator *actuator"),
                LawParameter::Estimate => format!("const {t} theta_hat[{up}_UNKNOWN_COUNT]"),
                LawParameter::Adaptation => format!("const {t} adaptation[{up}_UNKNOWN_COUNT]"),
            })
            .collect();
        parameters.extend(tail.map(str::to_owned));
        format!("{result} {p}_{name}({})", parameters.join(", "))
    }

    /// The arguments of a call of a law function from another, in [`LawParameter::of`]'s
    /// order, then `tail`.
    fn law_arguments(law: LawKind, input: &str, delta: &str, tail: Option<&str>) -> String {
        Self::arguments_with(LawParameter::of(law), input, delta, tail)
    }

    /// [`CPrinter::law_arguments`] for a function taking `list`.
    fn arguments_with(
        list: &[LawParameter],
        input: &str,
        delta: &str,
        tail: Option<&str>,
    ) -> String {
        let mut arguments: Vec<&str> = list
            .iter()
            .map(|parameter| match parameter {
                LawParameter::State => "x",
                LawParameter::Input => input,
                LawParameter::Jet => "y_d",
                LawParameter::Bounds => "y_lo, y_hi",
                LawParameter::Gains => "k",
                LawParameter::Delta => delta,
                LawParameter::PlantParameters => "params",
                LawParameter::Actuator => "actuator",
                LawParameter::Estimate => "theta_hat",
                LawParameter::Adaptation => "adaptation",
            })
            .collect();
        arguments.extend(tail);
        arguments.join(", ")
    }

    /// The names the law functions give their input and delta parameters: the locals the
    /// schedule binds them to, renamed as every local is.
    fn law_parameter_names(&self, law: LawKind) -> (String, String) {
        self.parameter_names_of(Function::Command(law))
    }

    /// The names of the input and delta parameters in `function`'s body.
    fn parameter_names_of(&self, function: Function) -> (String, String) {
        let body = CBody::new(self, function);
        let input = body
            .local_of_parameter(Var::Input(0))
            .unwrap_or_else(|| "u".to_owned());
        let delta = body
            .local_of_parameter(Var::Delta(0))
            .unwrap_or_else(|| "delta".to_owned());
        (input, delta)
    }

    /// The header: its comment, the sizes and parameters, the status codes, the types and
    /// the prototypes.
    fn header(&self, header: &CHeader) -> String {
        let mut h = String::new();
        self.header_comment(&mut h, header);
        self.header_sizes(&mut h);
        self.adaptive_sizes(&mut h);
        self.header_status_codes(&mut h);
        self.header_types(&mut h);
        self.header_prototypes(&mut h);
        let _ = writeln!(h, "#endif /* {}_H */", self.upper);
        h
    }

    /// The header's opening comment: the plant, the float type, the operations per call.
    fn header_comment(&self, h: &mut String, header: &CHeader) {
        let (t, p, n) = (self.t, &self.prefix, self.order());
        let model = self.design.model();
        let _ = writeln!(
            *h,
            "/* {p}.h: the backstepping laws of the plant `{}`, generated by backstep {}.",
            model.name(),
            header.version
        );
        let _ = writeln!(
            *h,
            " * Do not edit: regenerate with `backstep expand SPEC --lang c`."
        );
        let _ = writeln!(*h, " *");
        let _ = writeln!(
            *h,
            " * The plant, x_i' = f_i(x) + g_i(x) x_{{i+1}} with x_{{n+1}} = u:"
        );
        for line in &header.dynamics {
            let _ = writeln!(*h, " *   {}", line.replace("*/", "* /"));
        }
        let _ = writeln!(
            *h,
            " * Float type: {t}. Order n = {n}; gamma = {}, r = {}.",
            self.literal_plain(model.gamma()),
            model.barrier_order()
        );
        let _ = writeln!(
            *h,
            " * Operations per call (the same schedule as the generated Rust):"
        );
        let functions = self
            .functions()
            .into_iter()
            .map(|(name, f)| (name.to_owned(), f));
        for (name, function) in functions.chain(self.adaptive_functions()) {
            let ops = self.scheduled(function).function.body.total_operations();
            let _ = writeln!(*h, " *   {p}_{name}: {ops}");
        }
        let _ = writeln!(*h, " */");
    }

    /// The include guard, the sizes, the parameters and their defaults.
    fn header_sizes(&self, h: &mut String) {
        let (up, n) = (&self.upper, self.order());
        let model = self.design.model();
        let _ = writeln!(*h, "#ifndef {up}_H\n#define {up}_H\n");
        let _ = writeln!(
            *h,
            "/* The order n, the jets' length n + 2 (y_d, y_d', ..., y_d^(n+1)) and the gains' n + 1. */"
        );
        let _ = writeln!(
            *h,
            "#define {up}_ORDER {n}\n#define {up}_JET_LEN {}\n#define {up}_GAIN_COUNT {}",
            model.shape().jet(),
            model.shape().gains()
        );
        self.parameter_sizes(h);
    }

    /// The parameters' count, names and defaults.
    fn parameter_sizes(&self, h: &mut String) {
        let t = self.t;
        let up = &self.upper;
        let model = self.design.model();
        let params = model.params();
        let _ = writeln!(
            *h,
            "/* The parameters, in the order `params` holds them: {}. */",
            if params.is_empty() {
                "none".to_owned()
            } else {
                params
                    .iter()
                    .map(|p| p.name.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        );
        let _ = writeln!(*h, "#define {up}_PARAM_COUNT {}", params.len());
        let defaults: Vec<String> = params
            .iter()
            .map(|p| self.literal(p.default.unwrap_or(0.0)))
            .collect();
        let _ = writeln!(
            *h,
            "/* The spec's values: `const {t} params[{up}_PARAM_COUNT] = {up}_DEFAULT_PARAMS;`. */"
        );
        let _ = writeln!(
            *h,
            "#define {up}_DEFAULT_PARAMS {{ {} }}\n",
            if defaults.is_empty() {
                "0".to_owned()
            } else {
                defaults.join(", ")
            }
        );
    }

    /// What a law function returns.
    fn header_status_codes(&self, h: &mut String) {
        let up = &self.upper;
        let _ = writeln!(
            *h,
            "/* What a law function returns: 0, or why it wrote nothing. */"
        );
        let _ = writeln!(
            *h,
            "#define {up}_OK 0\n/* A pointer is NULL, an actuator constant or a gain out of range, or delta <= 0. */\n#define {up}_INVALID_ARGUMENT 1\n/* u is not strictly inside (u_min, u_max), where h(u) > 0. */\n#define {up}_U_OUTSIDE_BOUNDS 2\n/* A g_i(x) is zero or not finite: the law divides by it. */\n#define {up}_SINGULAR_INPUT_GAIN 3\n/* The state, the reference or a signal is NaN or infinite. */\n#define {up}_NON_FINITE 4\n/* The barrier law only: y_d or y is not strictly inside (y_lo, y_hi). */\n#define {up}_OUTPUT_OUTSIDE_BOUNDS 5\n"
        );
    }

    /// The actuator, the signal structs and the sampled command.
    fn header_types(&self, h: &mut String) {
        let (t, p, n) = (self.t, &self.prefix, self.order());
        let _ = writeln!(
            *h,
            "/* The actuator: u in (u_min, u_max), u_min < 0 < u_max, p1 > 0, p2 > 0. */"
        );
        let _ = writeln!(
            *h,
            "typedef struct {{ {t} u_min, u_max, p1, p2; }} {p}_actuator;\n"
        );
        for law in [LawKind::Tracking, LawKind::Constrained] {
            let _ = writeln!(*h, "/* Every signal of the {} law. */", law.name());
            let _ = writeln!(*h, "typedef struct {{");
            for (field, count) in signal_fields(law, n) {
                if let Some(count) = count {
                    let _ = writeln!(*h, "    {t} {field}[{count}];");
                } else {
                    let _ = writeln!(*h, "    {t} {field};");
                }
            }
            let _ = writeln!(*h, "}} {p}_{}_signals;\n", law.name());
        }
        let _ = writeln!(
            *h,
            "/* A sampled command: u_c clamped to |u_c| <= xi, and whether it was clamped. */"
        );
        let _ = writeln!(
            *h,
            "typedef struct {{ {t} u_c; int clamped; }} {p}_sample;\n"
        );
    }

    /// The functions' prototypes.
    fn header_prototypes(&self, h: &mut String) {
        let (t, p, up) = (self.t, &self.prefix, &self.upper);
        let _ = writeln!(*h, "/* f_i(x) and g_i(x). */");
        let _ = writeln!(
            *h,
            "void {p}_drift(const {t} x[{up}_ORDER], const {t} params[], {t} f[{up}_ORDER]);"
        );
        let _ = writeln!(
            *h,
            "void {p}_input_gain(const {t} x[{up}_ORDER], const {t} params[], {t} g[{up}_ORDER]);\n"
        );
        for law in LawKind::ALL {
            self.law_prototypes(h, law);
        }
        self.adaptive_prototypes(h);
        let _ = writeln!(*h, "/* u_c clamped to [-xi, xi], xi > 0. */");
        let _ = writeln!(*h, "{t} {p}_clamp_command({t} u_c, {t} xi);\n");
        let (input, _) = self.law_parameter_names(LawKind::Tracking);
        let _ = writeln!(
            *h,
            "/* One period of the physical semantics: x and u measured, u_c of the tracking law, clamped to\n * xi; the firmware applies out->u_c until the next sample. */"
        );
        let _ = writeln!(
            *h,
            "{};\n",
            self.law_signature(
                "sampled_step",
                LawKind::Tracking,
                &input,
                "",
                &format!("{t} xi, {p}_sample *out")
            )
        );
    }

    /// A law's prototypes: its domain check, its command (checked, then unchecked) and the
    /// whole law.
    fn law_prototypes(&self, h: &mut String, law: LawKind) {
        let (t, p) = (self.t, &self.prefix);
        let names = self.law_parameter_names(law);
        let (input, delta) = (names.0.as_str(), names.1.as_str());
        let name = law.name();
        let check = check_name(law);
        let _ = writeln!(
            h,
            "/* Whether the point is inside the {name} law's domain, as backstep_runtime::domain checks it:\n * {}_OK, or the code of the first check it fails. */",
            self.upper
        );
        let _ = writeln!(
            h,
            "{};",
            self.signature("int", check, law, (input, delta), None)
        );
        let _ = writeln!(
            h,
            "/* u_c of the {name} law and only what it needs; *u_c is written only on success. */"
        );
        let command = format!("{name}_command");
        let u_c = format!("{t} *u_c");
        let _ = writeln!(
            h,
            "{};",
            self.law_signature(&command, law, input, delta, &u_c)
        );
        let _ = writeln!(
            h,
            "/* The same without the domain checks, for a firmware's every sample: the caller has checked\n * the point, e.g. with {p}_{check}; *u_c is written always. */"
        );
        let _ = writeln!(
            h,
            "{};",
            self.signature(
                "void",
                &format!("{command}_unchecked"),
                law,
                (input, delta),
                Some(&u_c)
            )
        );
        let _ = writeln!(
            h,
            "/* Every signal of the {name} law; *out is written only on success. */"
        );
        let out = format!("{p}_{name}_signals *out");
        let _ = writeln!(
            h,
            "{};\n",
            self.law_signature(name, law, input, delta, &out)
        );
    }

    /// A constant for a comment: the shortest decimal that gives it back.
    fn literal_plain(&self, v: f64) -> String {
        format!("{v}")
    }

    /// The functions the files define from schedules, by their name after the prefix.
    fn functions(&self) -> Vec<(&'static str, Function)> {
        if self.block {
            return block::functions();
        }
        vec![
            ("drift", Function::Plant(PlantFunction::Drift)),
            ("input_gain", Function::Plant(PlantFunction::InputGain)),
            ("tracking_command", Function::Command(LawKind::Tracking)),
            ("tracking", Function::Law(LawKind::Tracking)),
            (
                "constrained_command",
                Function::Command(LawKind::Constrained),
            ),
            ("constrained", Function::Law(LawKind::Constrained)),
        ]
    }

    /// The source: the helpers, the plant's functions, the domain checks, the laws, the
    /// clamp and the sampled step.
    fn source(&self) -> String {
        let mut c = String::new();
        for (name, function) in self.functions().into_iter().take(2) {
            c.push_str(&self.plant_function(name, function));
        }
        for law in LawKind::ALL {
            c.push_str(&self.domain_check(law));
        }
        for law in LawKind::ALL {
            c.push_str(&self.law_function(law, true));
            c.push_str(&self.unchecked_command(law));
            c.push_str(&self.law_function(law, false));
        }
        c.push_str(&self.adaptive_source());
        c.push_str(&self.sampled_step());
        // The helpers the functions call, and only those: an unused static function is a
        // warning under -Wall.
        let tanh = c.contains(&format!("{}_tanh(", self.prefix));
        self.source_preamble(tanh) + &sin_cos::helpers(&self.prefix, &c) + &c
    }

    /// The source's first lines: its comment, the includes, `powi`, and `tanh` when the
    /// functions call it.
    fn source_preamble(&self, tanh: bool) -> String {
        let (t, p) = (self.t, &self.prefix);
        let mut c = String::new();
        let _ = writeln!(
            c,
            "/* {p}.c: generated by backstep; see {p}.h. Do not edit. */"
        );
        let _ = writeln!(
            c,
            "#include \"{p}.h\"\n#include <math.h>\n#include <stddef.h>\n"
        );
        // Repeated squaring, as the runtime's math::powi does it, so the multiplications are
        // the generated Rust's.
        let one = self.literal(1.0);
        let _ = writeln!(
            c,
            "/* x^k by repeated squaring: the multiplications the generated Rust performs, in its order. */"
        );
        let _ = writeln!(
            c,
            "static {t} {p}_powi({t} x, int k) {{\n    {t} base = k < 0 ? {one} / x : x;\n    unsigned int e = k < 0 ? 0u - (unsigned int)k : (unsigned int)k;\n    {t} result = {one};\n    while (e > 0u) {{\n        if ((e & 1u) == 1u) {{\n            result *= base;\n        }}\n        e >>= 1;\n        if (e > 0u) {{\n            base *= base;\n        }}\n    }}\n    return result;\n}}\n"
        );
        if tanh {
            c.push_str(&tanh_helper(p));
        }
        c
    }

    /// `void <p>_drift(…)` or `void <p>_input_gain(…)`: f or g into its array.
    fn plant_function(&self, name: &str, function: Function) -> String {
        let (t, p, up) = (self.t, &self.prefix, &self.upper);
        let body = CBody::new(self, function);
        let out = if name == "drift" { "f" } else { "g" };
        let mut c = String::new();
        let _ = writeln!(
            c,
            "void {p}_{name}(const {t} x[{up}_ORDER], const {t} params[], {t} {out}[{up}_ORDER]) {{"
        );
        let _ = writeln!(c, "    (void)params;");
        c.push_str(&body.statements());
        for (i, output) in body.function().body.outputs().enumerate() {
            let _ = writeln!(c, "    {out}[{i}] = {};", body.output(output));
        }
        let _ = writeln!(c, "}}\n");
        c
    }

    /// `<p>_clamp_command` and `<p>_sampled_step`: one period of the physical semantics.
    fn sampled_step(&self) -> String {
        let (t, p, up) = (self.t, &self.prefix, &self.upper);
        let zero = self.literal(0.0);
        let mut c = String::new();
        let _ = writeln!(
            c,
            "{t} {p}_clamp_command({t} u_c, {t} xi) {{\n    if (u_c > xi) {{\n        return xi;\n    }}\n    if (u_c < -xi) {{\n        return -xi;\n    }}\n    return u_c;\n}}\n"
        );
        let (input, _) = self.law_parameter_names(LawKind::Tracking);
        let _ = writeln!(
            c,
            "{} {{",
            self.law_signature(
                "sampled_step",
                LawKind::Tracking,
                &input,
                "",
                &format!("{t} xi, {p}_sample *out")
            )
        );
        let _ = writeln!(
            c,
            "    {t} u_c;\n    int status;\n    if (out == NULL || !(xi > {zero}) || !isfinite(xi)) {{\n        return {up}_INVALID_ARGUMENT;\n    }}"
        );
        let arguments = Self::law_arguments(LawKind::Tracking, &input, "", Some("&u_c"));
        let _ = writeln!(
            c,
            "    status = {p}_tracking_command({arguments});\n    if (status != {up}_OK) {{\n        return status;\n    }}"
        );
        let _ = writeln!(
            c,
            "    out->u_c = {p}_clamp_command(u_c, xi);\n    out->clamped = out->u_c != u_c;\n    return {up}_OK;\n}}"
        );
        c
    }

    /// `static int <p>_check_<law>(…)`: the point inside the law's domain, as
    /// `backstep_runtime::domain` checks it: the pointers, the actuator constants, the gains
    /// (and delta), u strictly inside (u_min, u_max), a finite state and reference (and
    /// bounds), every g_i(x) finite and non-zero, and for the barrier law y_d and y strictly
    /// inside the bounds.
    fn domain_check(&self, law: LawKind) -> String {
        let (t, p, up) = (self.t, &self.prefix, &self.upper);
        let zero = self.literal(0.0);
        let (input, delta) = self.law_parameter_names(law);
        let signature = self.signature("int", check_name(law), law, (&input, &delta), None);
        let mut c = String::new();
        let _ = writeln!(
            c,
            "/* The point inside the {} law's domain, as backstep_runtime::domain checks it. */",
            law.name()
        );
        let _ = writeln!(c, "{signature} {{");
        let _ = writeln!(c, "    {t} g[{up}_ORDER];\n    int i;");
        let bounds_null = match law {
            LawKind::Tracking => String::new(),
            LawKind::Constrained => " || y_lo == NULL || y_hi == NULL".to_owned(),
        };
        let _ = writeln!(
            c,
            "    if (x == NULL || y_d == NULL || k == NULL || actuator == NULL{bounds_null} || ({up}_PARAM_COUNT > 0 && params == NULL)) {{\n        return {up}_INVALID_ARGUMENT;\n    }}"
        );
        let _ = writeln!(
            c,
            "    if (!(actuator->u_min < {zero} && {zero} < actuator->u_max && actuator->p1 > {zero} && actuator->p2 > {zero})\n        || !isfinite(actuator->u_min) || !isfinite(actuator->u_max) || !isfinite(actuator->p1) || !isfinite(actuator->p2)) {{\n        return {up}_INVALID_ARGUMENT;\n    }}"
        );
        let _ = writeln!(
            c,
            "    for (i = 0; i < {up}_GAIN_COUNT; ++i) {{\n        if (!(k[i] > {zero}) || !isfinite(k[i])) {{\n            return {up}_INVALID_ARGUMENT;\n        }}\n    }}"
        );
        if law == LawKind::Constrained {
            let _ = writeln!(
                c,
                "    if (!({delta} > {zero}) || !isfinite({delta})) {{\n        return {up}_INVALID_ARGUMENT;\n    }}"
            );
        }
        let _ = writeln!(
            c,
            "    if (!(actuator->u_min < {input} && {input} < actuator->u_max)) {{\n        return {up}_U_OUTSIDE_BOUNDS;\n    }}"
        );
        let _ = writeln!(
            c,
            "    for (i = 0; i < {up}_ORDER; ++i) {{\n        if (!isfinite(x[i])) {{\n            return {up}_NON_FINITE;\n        }}\n    }}"
        );
        let jets = match law {
            LawKind::Tracking => " || !isfinite(y_d[i])".to_owned(),
            LawKind::Constrained => {
                " || !isfinite(y_d[i]) || !isfinite(y_lo[i]) || !isfinite(y_hi[i])".to_owned()
            }
        };
        let _ = writeln!(
            c,
            "    for (i = 0; i < {up}_JET_LEN; ++i) {{\n        if (0{jets}) {{\n            return {up}_NON_FINITE;\n        }}\n    }}"
        );
        let _ = writeln!(
            c,
            "    {p}_input_gain(x, params, g);\n    for (i = 0; i < {up}_ORDER; ++i) {{\n        if (!isfinite(g[i]) || g[i] == {zero}) {{\n            return {up}_SINGULAR_INPUT_GAIN;\n        }}\n    }}"
        );
        if law == LawKind::Constrained {
            let _ = writeln!(
                c,
                "    if (!(y_lo[0] < y_d[0] && y_d[0] < y_hi[0]) || !(y_lo[0] < x[0] && x[0] < y_hi[0])) {{\n        return {up}_OUTPUT_OUTSIDE_BOUNDS;\n    }}"
            );
        }
        let _ = writeln!(c, "    return {up}_OK;\n}}\n");
        c
    }

    /// A law's function: its command only, or every signal into the struct.
    fn law_function(&self, law: LawKind, command: bool) -> String {
        let (t, p, up) = (self.t, &self.prefix, &self.upper);
        let function = Function::of_law(law, command);
        let body = CBody::new(self, function);
        let (input, delta) = self.law_parameter_names(law);
        let name = law.name();
        let (fn_name, tail, out) = if command {
            (format!("{name}_command"), format!("{t} *u_c"), "u_c")
        } else {
            (name.to_owned(), format!("{p}_{name}_signals *out"), "out")
        };
        let mut c = String::new();
        let _ = writeln!(
            c,
            "{} {{",
            self.law_signature(&fn_name, law, &input, &delta, &tail)
        );
        let _ = writeln!(
            c,
            "    int status;\n    if ({out} == NULL) {{\n        return {up}_INVALID_ARGUMENT;\n    }}\n    status = {p}_{}({});\n    if (status != {up}_OK) {{\n        return status;\n    }}",
            check_name(law),
            Self::law_arguments(law, &input, &delta, None)
        );
        let _ = writeln!(c, "    {{");
        c.push_str(&self.computed_and_written(&body, law, Signal::of(law, self.order()), command));
        c
    }

    /// A checked law function's block after its checks: the body's statements, every
    /// output among `signals` checked finite, then written (u_c to `*u_c` for a command, every
    /// other signal to its [`target`]), and the status.
    fn computed_and_written(
        &self,
        body: &CBody<'_>,
        law: LawKind,
        signals: Vec<Signal>,
        command: bool,
    ) -> String {
        let up = &self.upper;
        let mut c = String::new();
        for line in body.statements().lines() {
            let _ = writeln!(c, "    {line}");
        }
        let outputs: Vec<(Signal, String)> = signals
            .into_iter()
            .filter_map(|signal| {
                let local = body.function().body.output_local(&signal.local(law))?;
                Some((signal, body.c_name(local)))
            })
            .collect();
        let finite: Vec<String> = outputs
            .iter()
            .map(|(_, local)| format!("!isfinite({local})"))
            .collect();
        let _ = writeln!(
            c,
            "        if ({}) {{\n            return {up}_NON_FINITE;\n        }}",
            finite.join(" || ")
        );
        for (signal, local) in &outputs {
            let place = match signal {
                Signal::Uc(0) if command => "*u_c".to_owned(),
                other => target(*other, law),
            };
            let _ = writeln!(c, "        {place} = {local};");
        }
        let _ = writeln!(c, "    }}\n    return {up}_OK;\n}}\n");
        c
    }
}

impl CPrinter<'_> {
    /// `<p>_<law>_command_unchecked`: u_c alone, no check of the point and no status; the
    /// caller has checked the point (`<p>_check_point`), as a firmware does once for its
    /// constants and at each sample for what changes.
    fn unchecked_command(&self, law: LawKind) -> String {
        let t = self.t;
        let body = CBody::new(self, Function::Command(law));
        let (input, delta) = self.law_parameter_names(law);
        let name = format!("{}_command_unchecked", law.name());
        let tail = format!("{t} *u_c");
        let mut c = String::new();
        let _ = writeln!(
            c,
            "{} {{",
            self.signature("void", &name, law, (&input, &delta), Some(&tail))
        );
        c.push_str(&unused_parameters(
            &body,
            LawParameter::of(law),
            (&input, &delta),
        ));
        c.push_str(&body.statements());
        let _ = writeln!(c, "    *u_c = {};\n}}\n", body.output("u_c"));
        c
    }
}

/// Where a law function writes a signal: its field of `*out`, or for the update law its
/// entry of `theta_hat_dot`.
fn target(signal: Signal, law: LawKind) -> String {
    match signal {
        Signal::Phi(i) | Signal::Eta(i) | Signal::EtaDot(i) => {
            format!("out->{}[{i}]", signal.field(law))
        }
        Signal::ThetaHatDot(k) => format!("theta_hat_dot[{k}]"),
        other => format!("out->{}", other.field(law)),
    }
}

/// `(void)name;` for each parameter of `list` the body does not read (a plant without
/// parameters has no use for `params`), as -Wunused-parameter asks.
fn unused_parameters(
    body: &CBody<'_>,
    list: &[LawParameter],
    (input, delta): (&str, &str),
) -> String {
    let mut c = String::new();
    for parameter in list {
        if body
            .function()
            .body
            .leaves()
            .any(|var| parameter.reads(var))
        {
            continue;
        }
        let names: &[&str] = match parameter {
            LawParameter::State => &["x"],
            LawParameter::Input => &[input],
            LawParameter::Jet => &["y_d"],
            LawParameter::Bounds => &["y_lo", "y_hi"],
            LawParameter::Gains => &["k"],
            LawParameter::Delta => &[delta],
            LawParameter::PlantParameters => &["params"],
            LawParameter::Actuator => &["actuator"],
            LawParameter::Estimate => &["theta_hat"],
            LawParameter::Adaptation => &["adaptation"],
        };
        for name in names {
            let _ = writeln!(c, "    (void){name};");
        }
    }
    c
}

/// The name, after the prefix, of a law's domain check: `check_point` for the tracking law
/// (what every law needs), `check_constrained_point` for the barrier law.
fn check_name(law: LawKind) -> &'static str {
    match law {
        LawKind::Tracking => "check_point",
        LawKind::Constrained => "check_constrained_point",
    }
}

/// The fields of a law's signal struct, from the signal table: each field once, with its
/// number of entries for a vector signal (an array even at order 1).
fn signal_fields(law: LawKind, n: usize) -> Vec<(&'static str, Option<usize>)> {
    let mut fields: Vec<(&'static str, Option<usize>)> = Vec::new();
    for signal in Signal::of(law, n) {
        let field = signal.field(law);
        match fields.last_mut() {
            Some((last, Some(count))) if *last == field => *count += 1,
            _ => fields.push((field, signal.is_vector_entry().then_some(1))),
        }
    }
    fields
}

impl<'p> CBody<'p> {
    fn new(printer: &'p CPrinter<'p>, function: Function) -> CBody<'p> {
        CBody {
            printer,
            scheduled: printer.scheduled(function),
        }
    }

    /// The function's schedule.
    fn function(&self) -> &FunctionBody {
        &self.scheduled.function
    }

    /// A local's C name.
    fn c_name(&self, local: &str) -> String {
        (self.scheduled.names)
            .get(local)
            .cloned()
            .unwrap_or_else(|| local.to_owned())
    }

    /// The C name of the local a parameter leaf (the input, delta) is bound to, if the
    /// body reads it.
    fn local_of_parameter(&self, var: Var) -> Option<String> {
        self.function()
            .body
            .steps()
            .iter()
            .find_map(|step| match step.value {
                StepValue::Parameter(v) if v == var => Some(self.c_name(&step.local)),
                _ => None,
            })
    }

    /// An output's local, by the output's name.
    fn output(&self, name: &str) -> String {
        self.function()
            .body
            .output_local(name)
            .map_or_else(|| name.to_owned(), |local| self.c_name(local))
    }

    /// A leaf's load from the function's parameters.
    fn load_leaf(&self, var: Var) -> String {
        if self.printer.block {
            return self.load_block_leaf(var);
        }
        match var {
            Var::State(i) => format!("x[{i}]"),
            Var::Param(i) => format!("params[{i}]"),
            Var::Ref(_, k) => format!("y_d[{k}]"),
            Var::Gain(i) => format!("k[{i}]"),
            Var::Actuator(constant, _) => format!("actuator->{}", constant.field()),
            Var::Lower(_, k) => format!("y_lo[{k}]"),
            Var::Upper(_, k) => format!("y_hi[{k}]"),
            Var::Estimate(k) => format!("theta_hat[{k}]"),
            Var::Adaptation(k) => format!("adaptation[{k}]"),
            Var::Input(_) | Var::Delta(_) => {
                unreachable!("{var:?} is a parameter, never loaded")
            }
        }
    }

    /// A block plant's leaf: each per-channel value indexed by its channel first.
    fn load_block_leaf(&self, var: Var) -> String {
        let jet = self.printer.design.shape().jet();
        match var {
            Var::State(i) => format!("x[{i}]"),
            Var::Param(i) => format!("params[{i}]"),
            Var::Ref(j, k) => format!("y_d[{}]", j * jet + k),
            Var::Gain(i) => format!("k[{i}]"),
            Var::Actuator(constant, j) => format!("actuator[{j}].{}", constant.field()),
            Var::Lower(j, k) => format!("y_lo[{}]", j * jet + k),
            Var::Upper(j, k) => format!("y_hi[{}]", j * jet + k),
            Var::Input(j) => format!("u[{j}]"),
            Var::Estimate(_) | Var::Adaptation(_) => {
                unreachable!("{var:?}: a block plant has no adaptive law")
            }
            Var::Delta(j) => format!("delta[{j}]"),
        }
    }

    /// A `const` per step, indented one level, by the one printer.
    fn statements(&self) -> String {
        printer::statements_in(self, &self.function().body, &self.scheduled.order)
    }
}

impl Syntax for CBody<'_> {
    type Out = String;

    const PARENTHESIZED_BRANCHES: bool = true;
    /// In f64, one call of the file's own `<p>_sin_cos` (`sin_cos.rs`); the f32 C calls
    /// `sinf` and `cosf`, as the runtime's f32 math does, and gcc pairs them itself.
    fn pairs_sin_cos(&self) -> bool {
        self.printer.float == FloatType::F64
    }

    fn local(&self, name: &str) -> String {
        self.c_name(name)
    }

    fn literal(&self, value: f64) -> String {
        self.printer.literal(value)
    }

    fn load(&self, var: Var) -> String {
        self.load_leaf(var)
    }

    fn binary(&self, a: String, op: Operator, b: String) -> String {
        printer::binary_text(&a, op, &b)
    }

    fn negate(&self, a: String) -> String {
        printer::negated_text(&a)
    }

    fn parenthesized(&self, a: String) -> String {
        printer::parenthesized_text(&a)
    }

    fn call(&self, func: Func, argument: String) -> String {
        let name = match func.name() {
            "ln" => "log",
            // The runtime's own tanh in f64 (see `tanh_helper`), and its libm's sin and cos
            // (`sin_cos.rs`); libm's tanhf, sinf and cosf in f32, as the runtime's f32 math
            // calls them.
            "tanh" | "sin" | "cos" if self.printer.float == FloatType::F64 => {
                return format!("{}_{}({argument})", self.printer.prefix, func.name());
            }
            other => other,
        };
        format!("{}({argument})", self.printer.math(name))
    }

    fn powi(&self, base: String, k: i32) -> String {
        format!("{}_powi({base}, {k})", self.printer.prefix)
    }

    fn powf(&self, base: String, exponent: f64) -> String {
        let p = self.printer;
        format!("{}({base}, {})", p.math("pow"), p.literal(exponent))
    }

    fn select(&self, condition: String, a: String, b: String) -> String {
        format!("{condition} > {} ? {a} : {b}", self.printer.literal(0.0))
    }

    fn bind(&self, local: &str, value: String) -> String {
        format!(
            "    const {} {} = {value};\n",
            self.printer.t,
            self.c_name(local)
        )
    }

    /// `double s, c;` and one call of `<p>_sin_cos` that writes both (f64 only).
    fn bind_sin_cos(&self, sin: &str, cos: &str, argument: String) -> String {
        debug_assert!(self.pairs_sin_cos(), "only the f64 C defines <p>_sin_cos");
        let (p, t) = (&self.printer.prefix, self.printer.t);
        let (sin, cos) = (self.c_name(sin), self.c_name(cos));
        format!("    {t} {sin}, {cos};\n    {p}_sin_cos({argument}, &{sin}, &{cos});\n")
    }

    fn sequence(&self, statements: Vec<String>) -> String {
        statements.concat()
    }
}

/// Every local of a schedule with its C name: itself, or with `_` appended until it is
/// neither reserved in C nor another local's.
fn c_names(body: &Schedule, block: bool) -> BTreeMap<String, String> {
    let reserved =
        |name: &str| RESERVED.contains(&name) || (block && BLOCK_RESERVED.contains(&name));
    let locals: Vec<&str> = body.steps().iter().map(|s| s.local.as_str()).collect();
    let mut taken: BTreeSet<String> = locals
        .iter()
        .filter(|l| !reserved(l))
        .map(|l| (*l).to_owned())
        .collect();
    let mut names = BTreeMap::new();
    for local in locals {
        if !reserved(local) {
            names.insert(local.to_owned(), local.to_owned());
            continue;
        }
        let mut name = format!("{local}_");
        while reserved(&name) || taken.contains(&name) {
            name.push('_');
        }
        taken.insert(name.clone());
        names.insert(local.to_owned(), name);
    }
    names
}
