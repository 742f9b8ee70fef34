//! Errors of the plant crate: every bad input is reported with the field and the value.

use std::fmt;

/// An error from building or evaluating a model. The message names the offending
/// field and value, so it can be shown to a user as one line.
#[derive(Debug, Clone, PartialEq)]
pub enum PlantError {
    /// A coefficient list is empty (or empty after removing leading zeros).
    Empty {
        /// The input that is empty.
        field: String,
    },
    /// A polynomial is identically zero where it must not be.
    AllZero {
        /// The polynomial's name.
        field: String,
    },
    /// A coefficient or parameter is NaN or infinite.
    NonFinite {
        /// The offending input.
        field: String,
        /// Its value.
        value: f64,
    },
    /// A physical parameter is out of its admissible range.
    OutOfRange {
        /// The offending input.
        field: String,
        /// Its value.
        value: f64,
        /// The range it must lie in, e.g. "must be > 0".
        requirement: String,
    },
    /// The transfer function is improper where a proper one is required.
    Improper {
        /// The transfer function's name.
        field: String,
        /// Degree of its numerator.
        num_degree: usize,
        /// Degree of its denominator.
        den_degree: usize,
    },
    /// A numerical procedure did not converge or produced an unusable result.
    Numerical {
        /// What failed.
        what: String,
    },
    /// Any other invalid input, with its explanation.
    Invalid {
        /// The offending input.
        field: String,
        /// What is wrong with it.
        message: String,
    },
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::Empty { field } => write!(f, "{field}: no coefficients given"),
            PlantError::AllZero { field } => write!(f, "{field}: all coefficients are zero"),
            PlantError::NonFinite { field, value } => {
                write!(f, "{field}: value {value} is not a finite number")
            }
            PlantError::OutOfRange { field, value, requirement } => {
                write!(f, "{field}: value {value} is invalid ({requirement})")
            }
            PlantError::Improper { field, num_degree, den_degree } => write!(
                f,
                "{field}: improper transfer function (numerator degree {num_degree} > denominator degree {den_degree}); a proper one is required"
            ),
            PlantError::Numerical { what } => write!(f, "numerical failure: {what}"),
            PlantError::Invalid { field, message } => write!(f, "{field}: {message}"),
        }
    }
}

impl std::error::Error for PlantError {}

/// Check that a scalar is finite, naming the field otherwise.
pub fn check_finite(field: &str, value: f64) -> Result<f64, PlantError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(PlantError::NonFinite { field: field.to_string(), value })
    }
}

/// Check that a scalar is finite and strictly positive, naming the field otherwise.
pub fn check_positive(field: &str, value: f64) -> Result<f64, PlantError> {
    check_finite(field, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(PlantError::OutOfRange { field: field.to_string(), value, requirement: "must be > 0".into() })
    }
}

/// Check that a scalar is finite and non-negative, naming the field otherwise.
pub fn check_non_negative(field: &str, value: f64) -> Result<f64, PlantError> {
    check_finite(field, value)?;
    if value >= 0.0 {
        Ok(value)
    } else {
        Err(PlantError::OutOfRange { field: field.to_string(), value, requirement: "must be >= 0".into() })
    }
}
