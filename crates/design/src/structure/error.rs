//! Errors from parsing a structure name or building a scale, each one line for users.

use plant::PlantError;
use std::fmt;

/// An error from parsing a structure name or building a scale; one line for users.
#[derive(Debug, Clone, PartialEq)]
pub enum StructureError {
    /// The name (or one part of a `+` combination) is not a known structure.
    Unknown {
        /// The unknown part, lower-cased and trimmed.
        part: String,
        /// The whole name, lower-cased and trimmed.
        input: String,
        /// The names of the elementary structures, in catalog order.
        available: Vec<&'static str>,
    },
    /// The name, or one part of a combination, is empty.
    Empty {
        /// The whole name as given.
        input: String,
    },
    /// Two parts of a combination each need their own gain (e.g. `pid2+pi`),
    /// which would make the loop gain non-identifiable.
    SeveralGains {
        /// The whole name, lower-cased and trimmed.
        input: String,
        /// The first part that carries a gain.
        first: &'static str,
        /// The second part that carries a gain.
        second: &'static str,
        /// Every elementary structure that carries its own gain, in catalog order.
        with_gain: Vec<&'static str>,
        /// Every elementary structure that combines without a gain of its own.
        gain_free: Vec<&'static str>,
    },
    /// A scale value is not finite and positive.
    InvalidScale {
        /// `"w_ref_rad_s"` or `"gain_ref"`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// The plant could not be analysed to build a scale.
    Plant(PlantError),
}

impl fmt::Display for StructureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StructureError::Unknown { part, input, available } => {
                if part == input {
                    write!(f, "unknown compensator structure '{part}'")?;
                } else {
                    write!(f, "unknown compensator structure '{part}' in '{input}'")?;
                }
                write!(
                    f,
                    "; available: {} (combine in series with '+', e.g. pid2+notch)",
                    available.join(", ")
                )
            }
            StructureError::Empty { input } => {
                write!(f, "empty compensator structure name in '{input}'; expected e.g. pid2 or pid2+notch")
            }
            StructureError::SeveralGains { input, first, second, with_gain, gain_free } => write!(
                f,
                "'{input}': parts '{first}' and '{second}' both carry a gain; combine at most \
                 one of {} with gain-free parts ({})",
                with_gain.join(", "),
                gain_free.join(", ")
            ),
            StructureError::InvalidScale { field, value } => {
                write!(f, "scale.{field}: value {value} is invalid (must be finite and > 0)")
            }
            StructureError::Plant(e) => write!(f, "cannot scale bounds to the plant: {e}"),
        }
    }
}

impl std::error::Error for StructureError {}

impl From<PlantError> for StructureError {
    fn from(e: PlantError) -> Self {
        StructureError::Plant(e)
    }
}
