//! The float type a design computes in: one choice, made in the spec, that every backend
//! prints its types, literals and math calls from.

/// The float type the generated plant functions and laws compute in. The same spec serves
/// both: f64 for simulation and analysis, f32 for a microcontroller whose floating-point
/// unit is single precision only, where f64 is emulated in software.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum FloatType {
    #[default]
    F64,
    F32,
}

impl FloatType {
    /// The type's name, as the spec writes it and Rust spells it.
    pub fn name(self) -> &'static str {
        match self {
            FloatType::F64 => "f64",
            FloatType::F32 => "f32",
        }
    }

    /// The largest finite value of the type, as an f64.
    pub fn max_value(self) -> f64 {
        match self {
            FloatType::F64 => f64::MAX,
            FloatType::F32 => f64::from(f32::MAX),
        }
    }
}
