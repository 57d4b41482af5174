//! The C of the adaptive laws: theta_hat and Gamma in, u_c and theta_hat' out, each entry
//! point checked as the known laws' are, with an unchecked command for a firmware's every
//! sample, every parameter list in [`LawParameter::of_adaptive`]'s order.

use super::{CBody, CPrinter, check_name, unused_parameters};
use crate::schedule::{Function, LawParameter};
use crate::signal::{LawKind, Signal};
use std::fmt::Write;

/// The name, after the prefix, of an adaptive law's domain check.
fn adaptive_check_name(law: LawKind) -> String {
    format!("check_adaptive_{}", &check_name(law)["check_".len()..])
}

impl CPrinter<'_> {
    /// The functions the adaptive laws add, by their name after the prefix (none for a
    /// spec without unknowns).
    pub(super) fn adaptive_functions(&self) -> Vec<(String, Function)> {
        if !self.design.is_adaptive() {
            return Vec::new();
        }
        LawKind::ALL
            .iter()
            .flat_map(|&law| {
                let name = format!("adaptive_{}", law.name());
                [
                    (format!("{name}_command"), Function::AdaptiveCommand(law)),
                    (name, Function::AdaptiveLaw(law)),
                ]
            })
            .collect()
    }

    /// The unknowns' count, names and nominal values, for the header.
    pub(super) fn adaptive_sizes(&self, h: &mut String) {
        if !self.design.is_adaptive() {
            return;
        }
        let (t, up) = (self.t, &self.upper);
        let model = self.design.model();
        let unknowns = model.unknown().iter().map(|&i| &model.params()[i]);
        let names: Vec<String> = unknowns.clone().map(|p| p.name.to_string()).collect();
        let nominal: Vec<String> = unknowns
            .map(|p| self.literal(p.default.unwrap_or(0.0)))
            .collect();
        let _ = writeln!(
            *h,
            "/* The unknowns the adaptive laws estimate, in the order theta_hat and adaptation hold them:\n * {}. */",
            names.join(", ")
        );
        let _ = writeln!(*h, "#define {up}_UNKNOWN_COUNT {}", names.len());
        let _ = writeln!(
            *h,
            "/* Their nominal values, theta_hat's start: `{t} theta_hat[{up}_UNKNOWN_COUNT] = {up}_NOMINAL_ESTIMATES;`. */"
        );
        let _ = writeln!(
            *h,
            "#define {up}_NOMINAL_ESTIMATES {{ {} }}\n",
            nominal.join(", ")
        );
    }

    /// The names the adaptive law functions give their input and delta.
    fn adaptive_names(&self, law: LawKind) -> (String, String) {
        self.parameter_names_of(Function::AdaptiveCommand(law))
    }

    /// A signature of an adaptive law's function.
    fn adaptive_signature(
        &self,
        result: &str,
        name: &str,
        law: LawKind,
        tail: Option<&str>,
    ) -> String {
        let (input, delta) = self.adaptive_names(law);
        self.signature_with(
            result,
            name,
            LawParameter::of_adaptive(law),
            (&input, &delta),
            tail,
        )
    }

    /// What an adaptive function returns through its last parameters: the command's u_c,
    /// or the whole law's signals, then theta_hat'.
    fn adaptive_tail(&self, law: LawKind, command: bool) -> String {
        let (t, p, up) = (self.t, &self.prefix, &self.upper);
        let first = if command {
            format!("{t} *u_c")
        } else {
            format!("{p}_{}_signals *out", law.name())
        };
        format!("{first}, {t} theta_hat_dot[{up}_UNKNOWN_COUNT]")
    }

    /// The adaptive laws' prototypes, each with its comment.
    pub(super) fn adaptive_prototypes(&self, h: &mut String) {
        if !self.design.is_adaptive() {
            return;
        }
        let p = &self.prefix;
        for law in LawKind::ALL {
            let name = format!("adaptive_{}", law.name());
            let check = adaptive_check_name(law);
            let _ = writeln!(
                *h,
                "/* Whether the point is inside the adaptive {} law's domain: {p}_{}'s checks, every\n * theta_hat finite and every adaptation gain finite and >= 0. */",
                law.name(),
                check_name(law)
            );
            let _ = writeln!(*h, "{};", self.adaptive_signature("int", &check, law, None));
            let command = self.adaptive_tail(law, true);
            let _ = writeln!(
                *h,
                "/* u_c and the update law theta_hat' = Gamma tau of the adaptive {} law, and only what\n * they need; written only on success. */",
                law.name()
            );
            let _ = writeln!(
                *h,
                "{};",
                self.adaptive_signature("int", &format!("{name}_command"), law, Some(&command))
            );
            let _ = writeln!(
                *h,
                "/* The same without the checks: the caller has checked the point, e.g. with {p}_{check}. */"
            );
            let _ = writeln!(
                *h,
                "{};",
                self.adaptive_signature(
                    "void",
                    &format!("{name}_command_unchecked"),
                    law,
                    Some(&command)
                )
            );
            let whole = self.adaptive_tail(law, false);
            let _ = writeln!(
                *h,
                "/* Every signal of the adaptive {} law (at theta_hat), and theta_hat'; written only on success. */",
                law.name()
            );
            let _ = writeln!(
                *h,
                "{};\n",
                self.adaptive_signature("int", &name, law, Some(&whole))
            );
        }
    }

    /// The adaptive laws' functions: per law its check, its command checked and unchecked,
    /// and the whole law.
    pub(super) fn adaptive_source(&self) -> String {
        let mut c = String::new();
        if !self.design.is_adaptive() {
            return c;
        }
        for law in LawKind::ALL {
            c.push_str(&self.adaptive_check(law));
            c.push_str(&self.adaptive_function(law, true));
            c.push_str(&self.adaptive_unchecked(law));
            c.push_str(&self.adaptive_function(law, false));
        }
        c
    }

    /// The known law's check, then theta_hat finite and Gamma >= 0, as the runtime's
    /// `domain::estimates` and `domain::adaptation_gains` check them.
    fn adaptive_check(&self, law: LawKind) -> String {
        let (p, up) = (&self.prefix, &self.upper);
        let zero = self.literal(0.0);
        let (input, delta) = self.adaptive_names(law);
        let check = adaptive_check_name(law);
        let mut c = String::new();
        let _ = writeln!(
            c,
            "{} {{",
            self.adaptive_signature("int", &check, law, None)
        );
        let _ = writeln!(
            c,
            "    int i;\n    int status;\n    if (theta_hat == NULL || adaptation == NULL) {{\n        return {up}_INVALID_ARGUMENT;\n    }}\n    status = {p}_{}({});\n    if (status != {up}_OK) {{\n        return status;\n    }}",
            check_name(law),
            Self::law_arguments(law, &input, &delta, None)
        );
        let _ = writeln!(
            c,
            "    for (i = 0; i < {up}_UNKNOWN_COUNT; ++i) {{\n        if (!isfinite(theta_hat[i])) {{\n            return {up}_NON_FINITE;\n        }}\n    }}"
        );
        let _ = writeln!(
            c,
            "    for (i = 0; i < {up}_UNKNOWN_COUNT; ++i) {{\n        if (!(adaptation[i] >= {zero}) || !isfinite(adaptation[i])) {{\n            return {up}_INVALID_ARGUMENT;\n        }}\n    }}\n    return {up}_OK;\n}}\n"
        );
        c
    }

    /// An adaptive law's checked function: its command (u_c and theta_hat') or every signal.
    fn adaptive_function(&self, law: LawKind, command: bool) -> String {
        let (p, up) = (&self.prefix, &self.upper);
        let function = if command {
            Function::AdaptiveCommand(law)
        } else {
            Function::AdaptiveLaw(law)
        };
        let body = CBody::new(self, function);
        let (input, delta) = self.adaptive_names(law);
        let base = format!("adaptive_{}", law.name());
        let name = if command {
            format!("{base}_command")
        } else {
            base
        };
        let out = if command { "u_c" } else { "out" };
        let mut c = String::new();
        let tail = self.adaptive_tail(law, command);
        let _ = writeln!(
            c,
            "{} {{",
            self.adaptive_signature("int", &name, law, Some(&tail))
        );
        let arguments = Self::arguments_with(LawParameter::of_adaptive(law), &input, &delta, None);
        let _ = writeln!(
            c,
            "    int status;\n    if ({out} == NULL || theta_hat_dot == NULL) {{\n        return {up}_INVALID_ARGUMENT;\n    }}\n    status = {p}_{}({arguments});\n    if (status != {up}_OK) {{\n        return status;\n    }}\n    {{",
            adaptive_check_name(law)
        );
        let signals = Signal::of_adaptive(law, self.order(), self.design.unknown_count());
        c.push_str(&self.computed_and_written(&body, law, signals, command));
        c
    }

    /// An adaptive law's command with no check and no status.
    fn adaptive_unchecked(&self, law: LawKind) -> String {
        let body = CBody::new(self, Function::AdaptiveCommand(law));
        let (input, delta) = self.adaptive_names(law);
        let name = format!("adaptive_{}_command_unchecked", law.name());
        let tail = self.adaptive_tail(law, true);
        let mut c = String::new();
        let _ = writeln!(
            c,
            "{} {{",
            self.adaptive_signature("void", &name, law, Some(&tail))
        );
        c.push_str(&unused_parameters(
            &body,
            LawParameter::of_adaptive(law),
            (&input, &delta),
        ));
        c.push_str(&body.statements());
        let _ = writeln!(c, "    *u_c = {};", body.output("u_c"));
        for k in 0..self.design.unknown_count() {
            let local = body.output(&Signal::ThetaHatDot(k).local(law));
            let _ = writeln!(c, "    theta_hat_dot[{k}] = {local};");
        }
        let _ = writeln!(c, "}}\n");
        c
    }
}
