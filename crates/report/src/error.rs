//! The report crate's error: why a report could not be built, as one line
//! naming the input field or option and its value.

use design::error::InputError;
use plant::PlantError;

/// Why a report could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum ReportError {
    /// The result file fails validation (its field and value).
    Input(InputError),
    /// The plant crate failed to build or analyse a loop.
    Plant(PlantError),
    /// A report option with an unusable value: `option: message`, the
    /// message stating the value.
    Option {
        /// The option, e.g. "step" or "torque limit".
        option: &'static str,
        /// What is wrong, with the value.
        message: String,
    },
    /// Drawing, encoding or serializing an output failed.
    Render(String),
}

impl std::fmt::Display for ReportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ReportError::Input(e) => write!(f, "{e}"),
            ReportError::Plant(e) => write!(f, "{e}"),
            ReportError::Option { option, message } => write!(f, "{option}: {message}"),
            ReportError::Render(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for ReportError {}

impl From<InputError> for ReportError {
    fn from(e: InputError) -> Self {
        ReportError::Input(e)
    }
}

impl From<PlantError> for ReportError {
    fn from(e: PlantError) -> Self {
        ReportError::Plant(e)
    }
}
