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
        /// The names of the elementary structures, in catalog order (a family
        /// by its pattern, e.g. `tf<m>/<n>`).
        available: Vec<&'static str>,
    },
    /// A name of a family (it starts with `tf`) that breaks the family's
    /// naming rule, e.g. `tf5/3`.
    BadFamilyName {
        /// The ill-formed part, lower-cased and trimmed.
        part: String,
        /// The whole name, lower-cased and trimmed.
        input: String,
        /// What is wrong with it, e.g. "numerator degree 5 exceeds denominator degree 3".
        reason: String,
        /// The family's naming rule.
        rule: &'static str,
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
        /// The first part that carries a gain, by its name.
        first: String,
        /// The second part that carries a gain, by its name.
        second: String,
        /// Every elementary structure that carries its own gain, in catalog
        /// order (a family by its pattern).
        with_gain: Vec<&'static str>,
        /// Every elementary structure that combines without a gain of its own.
        gain_free: Vec<&'static str>,
    },
    /// A part of a combination feeds back several measured signals (a
    /// channel each), which a series of transfer functions cannot hold.
    SeveralChannels {
        /// The whole name, lower-cased and trimmed.
        input: String,
        /// The part, by its name.
        part: String,
        /// Its number of channels.
        channels: usize,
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
            StructureError::BadFamilyName { part, input, reason, rule } => {
                if part == input {
                    write!(f, "compensator structure '{part}': {reason}; {rule}")
                } else {
                    write!(f, "compensator structure '{part}' in '{input}': {reason}; {rule}")
                }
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
            StructureError::SeveralChannels { input, part, channels } => write!(
                f,
                "'{input}': '{part}' feeds back {channels} measured signals (a channel each) and does not combine in series"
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
