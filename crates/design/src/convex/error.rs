//! Errors of the convex PID design.

use plant::PlantError;

/// Errors of the convex design.
#[derive(Debug, Clone, PartialEq)]
pub enum ConvexError {
    /// Invalid settings or arguments.
    Invalid {
        /// Offending field.
        field: String,
        /// Explanation.
        message: String,
    },
    /// No initial point stabilizing every model was found.
    NoStabilizingInitialPoint {
        /// ωf of the attempted filter, rad/s.
        wf_rad_s: f64,
        /// ζf of the attempted filter.
        zf: f64,
    },
    /// The given initial point does not stabilize a model exactly.
    InitialPointNotStabilizing {
        /// Index of the first model not stabilized.
        model: usize,
    },
    /// The SOCP solver did not return a solution.
    Socp {
        /// Iteration (1-based SOCP solve count).
        iteration: usize,
        /// Solver status.
        status: String,
    },
    /// Phase 1 could not reach the specification: the slack stalled above 0.
    SpecificationInfeasible {
        /// SOCP solves done.
        iterations: usize,
        /// Remaining slack on the |S| rows (in units of |1 + L|).
        slack_ms: f64,
        /// Remaining slack on the |T| / disk rows (in units of |L|).
        slack_other: f64,
    },
    /// No filter of the outer search gave a design within the constraints.
    NoCertifiedDesign {
        /// Filters tried.
        tried: usize,
        /// Last error or reason met.
        last: String,
    },
    /// An error from the plant crate (building or evaluating a loop).
    Plant(PlantError),
}

impl std::fmt::Display for ConvexError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ConvexError::Invalid { field, message } => write!(f, "{field}: {message}"),
            ConvexError::NoStabilizingInitialPoint { wf_rad_s, zf } => write!(
                f,
                "no stabilizing initial point found (filter ωf = {wf_rad_s:.4} rad/s, ζf = {zf:.3})"
            ),
            ConvexError::InitialPointNotStabilizing { model } => write!(
                f,
                "the initial point does not stabilize model {model} (exact closed-loop check)"
            ),
            ConvexError::Socp { iteration, status } => {
                if status.contains("Infeasible") {
                    write!(f, "SOCP infeasible at iteration {iteration} ({status})")
                } else {
                    write!(f, "SOCP failed at iteration {iteration}: solver status {status}")
                }
            }
            ConvexError::SpecificationInfeasible {
                iterations,
                slack_ms,
                slack_other,
            } => write!(
                f,
                "specification appears infeasible: phase-1 slack stalled at {slack_ms:.3e} (|S| rows), {slack_other:.3e} (|T|/disk rows) after {iterations} SOCP solves"
            ),
            ConvexError::NoCertifiedDesign { tried, last } => write!(
                f,
                "no certified design over {tried} filter settings (last: {last})"
            ),
            ConvexError::Plant(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ConvexError {}

impl From<PlantError> for ConvexError {
    fn from(e: PlantError) -> Self {
        ConvexError::Plant(e)
    }
}
