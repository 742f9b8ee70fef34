//! What the convex PID design returns: the gains and filter, and the exact
//! check of the designed loop on every model.

use super::affine_loop::pid_filter_tf;
use plant::Stability;
use plant::{PlantError, TransferFunction};

/// Exact evaluation of the designed loop for one plant of the model set.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelCheck {
    /// Closed-loop stability from the roots of `D + N` (no cancellation).
    pub stability: Stability,
    /// Headline gain margin (closest to 0 dB), dB; None without phase crossover.
    pub gm_db: Option<f64>,
    /// Smallest |gain margin| over all phase crossovers, dB (None without any).
    pub worst_abs_gm_db: Option<f64>,
    /// Headline phase margin (smallest |PM|), degrees; None without gain crossover.
    pub pm_deg: Option<f64>,
    /// Exact `‖S‖∞` (None unless the closed loop is stable or marginal).
    pub ms: Option<f64>,
    /// Exact `‖T‖∞` (None unless the closed loop is stable or marginal).
    pub mt: Option<f64>,
    /// True when the exact loop is stable and within every constraint of the
    /// settings (Ms, Mt, GM, PM) to [`SEARCH_REL_TOL`](super::SEARCH_REL_TOL).
    pub within_constraints: bool,
}

/// Result of a convex PID design.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexPidResult {
    /// Proportional gain Kp (dimensionless controller gain units).
    pub kp: f64,
    /// Integral gain Ki (gain·rad/s).
    pub ki: f64,
    /// Derivative gain Kd (gain·s).
    pub kd: f64,
    /// Filter natural frequency ωf, rad/s.
    pub wf_rad_s: f64,
    /// Filter damping ratio ζf (dimensionless).
    pub zf: f64,
    /// Number of SOCP solves (phase 1 and 2, all refinement rounds).
    pub iterations: usize,
    /// Total clarabel solve time over all SOCPs, seconds.
    pub solver_time_s: f64,
    /// Total wall time of the design including the exact checks, seconds.
    pub wall_time_s: f64,
    /// True when the convex-concave iteration converged (Ki change < tol)
    /// before `max_iterations`.
    pub converged: bool,
    /// Exact closed-loop stability per model (same order as the plants).
    pub per_model_stable: Vec<bool>,
    /// Exact margins and peaks per model (same order as the plants).
    pub per_model: Vec<ModelCheck>,
    /// True only when every model's exact loop is stable and within every
    /// constraint of the settings to [`SEARCH_REL_TOL`](super::SEARCH_REL_TOL) (the search's
    /// criterion; certify the controller with [`crate::evaluate::certify`]).
    /// Callers must check this flag.
    pub within_constraints: bool,
    /// Number of grid frequencies used in the last round.
    pub grid_size: usize,
}

impl ConvexPidResult {
    /// The compensator `C(s) = (Kd s² + Kp s + Ki)·ωf² / (s·(s² + 2ζf ωf s + ωf²))`.
    pub fn controller(&self) -> Result<TransferFunction, PlantError> {
        pid_filter_tf([self.kp, self.ki, self.kd], self.wf_rad_s, self.zf)
    }
}
