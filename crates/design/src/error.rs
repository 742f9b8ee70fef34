//! The design crate's errors: an input that fails validation
//! ([`InputError`]) and a design that cannot run ([`DesignError`]). Each
//! message is one line that names the field and the offending value.

use plant::PlantError;

/// An input that fails validation (a design file, a result file, settings).
#[derive(Debug, Clone, PartialEq)]
pub enum InputError {
    /// A field with a bad value. Displayed as `field: message`; the message
    /// states the value and the rule it breaks, e.g. `requirements.max_ms:
    /// value 0.5 is invalid (Ms ≥ 1 for every loop)`.
    Field {
        /// The field's path in the input, e.g. `requirements.max_ms`.
        field: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// A problem no single field names (text that is not JSON, a grid too
    /// large); displayed as is.
    Other(String),
    /// A model the plant crate rejects (its message names the field).
    Plant(PlantError),
}

impl InputError {
    /// The field `field` with the problem `message`.
    pub fn field(field: impl Into<String>, message: impl Into<String>) -> InputError {
        InputError::Field { field: field.into(), message: message.into() }
    }

    /// The field `field` whose value `value` breaks `rule`: `field: value
    /// {value} is invalid ({rule})`.
    pub fn invalid(field: impl Into<String>, value: impl std::fmt::Display, rule: &str) -> InputError {
        InputError::field(field, format!("value {value} is invalid ({rule})"))
    }

    /// The same problem with the field's path under `prefix`, e.g.
    /// `plant` + `mass_kg` → `plant.mass_kg`.
    pub fn under(self, prefix: &str) -> InputError {
        match self {
            InputError::Field { field, message } => InputError::field(format!("{prefix}.{field}"), message),
            other => other,
        }
    }
}

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            InputError::Field { field, message } => write!(f, "{field}: {message}"),
            InputError::Other(m) => f.write_str(m),
            InputError::Plant(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for InputError {}

/// A design that cannot run.
#[derive(Debug, Clone, PartialEq)]
pub enum DesignError {
    /// The design file fails validation.
    Input(InputError),
    /// The plant crate failed to build or analyse a loop.
    Plant(PlantError),
    /// The search failed (the particle swarm or Nelder–Mead).
    Search(String),
}

impl std::fmt::Display for DesignError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DesignError::Input(e) => write!(f, "{e}"),
            DesignError::Plant(e) => write!(f, "{e}"),
            DesignError::Search(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for DesignError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            DesignError::Input(e) => Some(e),
            DesignError::Plant(e) => Some(e),
            DesignError::Search(_) => None,
        }
    }
}

impl From<InputError> for DesignError {
    fn from(e: InputError) -> Self {
        DesignError::Input(e)
    }
}

impl From<PlantError> for DesignError {
    fn from(e: PlantError) -> Self {
        DesignError::Plant(e)
    }
}
