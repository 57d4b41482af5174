//! The one validator of a spec's values: names, gamma, r, parameter values and the order.
//!
//! Both front doors (the attribute in `attr.rs`, the TOML file in `spec.rs`) call these
//! functions where each value enters, so a value is checked once, by the same rule, with
//! the same message, whichever way it was written. Each returns the message, lowercase and
//! saying what to do; the caller adds where the value came from (its tokens or its key).

use crate::float::FloatType;
use crate::limits::{GAMMA_RANGE, MAX_BARRIER_ORDER, MAX_INPUTS, MAX_ORDER};

/// Rust's keywords, strict and reserved (2024 edition): none can name a state, a parameter,
/// the input or the plant, because the generated code binds each name as a local or a field.
const KEYWORDS: &[&str] = &[
    "as", "async", "await", "break", "const", "continue", "crate", "dyn", "else", "enum", "extern",
    "false", "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod", "move", "mut",
    "pub", "ref", "return", "self", "Self", "static", "struct", "super", "trait", "true", "type",
    "unsafe", "use", "where", "while", "abstract", "become", "box", "do", "final", "macro",
    "override", "priv", "try", "typeof", "unsized", "virtual", "yield",
];

/// Type names the generated code refers to unqualified (the float type, the derives and the
/// `Default` impl of `backstep expand`): a plant named after one would shadow it and the
/// generated code would not compile.
const TYPE_NAMES_IN_USE: &[&str] = &[
    "bool",
    "char",
    "str",
    "f32",
    "f64",
    "i8",
    "i16",
    "i32",
    "i64",
    "i128",
    "isize",
    "u8",
    "u16",
    "u32",
    "u64",
    "u128",
    "usize",
    "Default",
    "Clone",
    "Copy",
    "Debug",
    "PartialEq",
    "Option",
    "Some",
    "None",
    "Result",
    "Ok",
    "Err",
    "Sized",
    "Send",
    "Sync",
];

/// A name for a state, a parameter or the input: a plain Rust identifier that is not a
/// keyword. `what` says which, for the message.
pub fn value_name(text: &str, what: &str) -> Result<(), String> {
    if KEYWORDS.contains(&text) {
        return Err(format!(
            "`{text}` is a Rust keyword, and the generated code binds {what} as a variable; rename it, e.g. `{}_`",
            text.to_lowercase()
        ));
    }
    let mut chars = text.chars();
    let plain = match chars.next() {
        Some(first) => {
            (first.is_ascii_alphabetic() || first == '_')
                && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
        }
        None => false,
    };
    if !plain || text == "_" {
        return Err(format!(
            "`{text}` is not a Rust identifier; {what} needs a name of ASCII letters, digits and `_` that does not start with a digit"
        ));
    }
    Ok(())
}

/// A name for the plant's type: a value name that also does not shadow a type the generated
/// code uses.
pub fn type_name(text: &str) -> Result<(), String> {
    value_name(text, "the plant's name")?;
    if TYPE_NAMES_IN_USE.contains(&text) {
        return Err(format!(
            "`{text}` is a type the generated code uses, so it cannot name the plant; choose another name, e.g. `{text}Plant`"
        ));
    }
    Ok(())
}

/// The float type of the generated code: `"f64"` or `"f32"`.
pub fn float_type(value: &str) -> Result<FloatType, String> {
    match value {
        "f64" => Ok(FloatType::F64),
        "f32" => Ok(FloatType::F32),
        other => Err(format!(
            "float = {other:?} is not a float type; write \"f64\" (the default) or \"f32\""
        )),
    }
}

/// gamma, the exponent of h(u), within [`GAMMA_RANGE`].
pub fn gamma(value: f64) -> Result<f64, String> {
    let (lo, hi) = GAMMA_RANGE;
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(value)
    } else {
        Err(format!(
            "gamma = {value:?} is outside [{lo}, {hi}], the accepted range of the exponent of h(u); the paper uses 2"
        ))
    }
}

/// r, the barrier exponent: an integer in 1..=[`MAX_BARRIER_ORDER`]. It arrives as written
/// (an attribute literal or a TOML integer), so any number is checked here, not cast first.
pub fn barrier_order(value: f64) -> Result<u32, String> {
    if value.fract() == 0.0 && value >= 1.0 && value <= f64::from(MAX_BARRIER_ORDER) {
        // In range, so the cast is exact.
        Ok(value as u32)
    } else {
        Err(format!(
            "r = {value:?} must be an integer from 1 to {MAX_BARRIER_ORDER}; the paper asks for 2r >= n"
        ))
    }
}

/// A parameter's value in a spec file: any finite number.
pub fn param_value(name: &str, value: f64) -> Result<f64, String> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(format!(
            "parameter `{name}` = {value:?} is not a finite number; give it a finite default"
        ))
    }
}

/// A parameter's value within the range of the spec's float type (a finite value is
/// checked by [`param_value`] first).
pub fn param_in_range(value: f64, float: FloatType) -> Result<(), String> {
    if value.is_finite() && value.abs() > float.max_value() {
        Err(format!(
            "{value} is beyond the range of {}, which the spec's `float` asks for; rescale the parameter",
            float.name()
        ))
    } else {
        Ok(())
    }
}

/// m, the inputs (each level's width): at least one, at most [`MAX_INPUTS`].
pub fn input_count(m: usize) -> Result<(), String> {
    if m > MAX_INPUTS {
        Err(format!(
            "each level has {m} states, so the plant would take {m} inputs, more than {MAX_INPUTS}, the limit; split the plant into smaller coupled blocks"
        ))
    } else {
        Ok(())
    }
}

/// `[mass]`'s `level`, 1-based as written: an integer naming one of the plant's `levels`.
/// Returns it 0-based.
pub fn mass_level(value: f64, levels: usize) -> Result<usize, String> {
    if value.fract() == 0.0 && value >= 1.0 && value <= levels as f64 {
        // In range, so the cast is exact.
        Ok(value as usize - 1)
    } else {
        Err(format!(
            "level = {value:?} names no level of the plant, which has {levels}; give the level (1 to {levels}) whose equations the mass matrix multiplies"
        ))
    }
}

/// The order n: at least one state and at most [`MAX_ORDER`].
pub fn order(n: usize) -> Result<(), String> {
    match n {
        0 => Err("the plant has no states; list them in order, the output first".to_owned()),
        n if n > MAX_ORDER => Err(format!(
            "the plant has {n} states, more than {MAX_ORDER}, the largest order backstep designs; reduce the model"
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_reject_keywords_and_non_identifiers() {
        assert!(value_name("x1", "a state").is_ok());
        assert!(value_name("_theta", "a state").is_ok());
        for bad in [
            "type", "self", "Self", "crate", "super", "fn", "1x", "x-1", "", "_", "é",
        ] {
            assert!(value_name(bad, "a state").is_err(), "{bad:?} accepted");
        }
        let message = value_name("type", "a state").unwrap_err();
        assert!(message.contains("keyword"), "{message}");
        assert!(
            type_name("f64")
                .unwrap_err()
                .contains("type the generated code uses")
        );
        assert!(type_name("Default").is_err());
        assert!(type_name("Paper").is_ok());
    }

    #[test]
    fn numbers_are_checked_against_their_ranges() {
        assert_eq!(gamma(2.0), Ok(2.0));
        for bad in [1e-300, 0.0, -1.0, f64::NAN, f64::INFINITY, 65.0] {
            assert!(gamma(bad).is_err(), "gamma {bad} accepted");
        }
        assert_eq!(barrier_order(1.0), Ok(1));
        assert_eq!(barrier_order(32.0), Ok(32));
        for bad in [0.0, 1.5, 33.0, 4294967295.0, 1073741824.0, -1.0, f64::NAN] {
            assert!(barrier_order(bad).is_err(), "r {bad} accepted");
        }
        assert!(param_value("a", f64::NAN).is_err());
        assert!(param_value("a", f64::NEG_INFINITY).is_err());
        assert!(order(0).is_err() && order(33).is_err() && order(32).is_ok());
    }
}
