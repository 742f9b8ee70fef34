//! Continuous-time step and impulse responses of proper LTI systems, and the
//! step-response metrics of MATLAB `stepinfo` located exactly on the
//! continuous-time response.
//!
//! # Definitions (MATLAB `stepinfo(sys)`)
//! The step is applied at t = 0 to a system at rest, so the reference
//! `y_init = 0` is the value *before* the step (as MATLAB does for a model;
//! a biproper system jumps to `y(0⁺) = D`), and `y_final = G(0)` (DC gain).
//! With `s = sign(y_final)`:
//! * rise time: `t₉₀ − t₁₀`, first times at which `s·y(t) ≥ 0.9·|y_final|` and
//!   `≥ 0.1·|y_final|` (a jump at t = 0 counts as reaching a level at 0);
//! * settling time: the first time after which `|y − y_final| ≤ 2 %·|y_final|`
//!   for good (0 if the response never leaves the band);
//! * overshoot `100·max(0, max s·y − |y_final|)/|y_final|`, undershoot
//!   `100·max(0, −min s·y)/|y_final|` (percent);
//! * peak `max |y(t)|` and its time.
//!
//! # Method
//! Samples of the continuous response are exact values; events (level
//! crossings, band exits, the peak) are bracketed on the samples and then
//! located by root finding on the continuous response, so every time is
//! exact to rounding, not to the grid. The samples come from one of two
//! evaluations of the same response:
//! - **modal path** (simple, well-separated poles: the usual case, the
//!   `modal` submodule): `y(t) = y_final + Σ rᵢ e^{pᵢ t}` with
//!   `rᵢ = N(pᵢ)/(pᵢ D'(pᵢ))` from the poles already computed, taken only when
//!   an a posteriori bound of its error is below 1e-10 of the response scale;
//!   crossings and the peak are zeros of closed forms, found by safeguarded
//!   Newton;
//! - **state-space path** (otherwise: repeated, clustered or ill-conditioned
//!   poles, the `state_space` submodule): the realization of
//!   [`StateSpace::from_tf`] sampled with the exact ZOH transition, evaluated
//!   between samples by the Taylor series of the augmented exponential.
//!
//! How long and how densely to sample (the horizon from the modal envelope,
//! the samples per period of the significant oscillatory modes, the graded
//! grid) is the `horizon` submodule's.
//!
//! # Pole classification
//! As closed-loop stability classifies ([`crate::analysis::stability::is_on_axis`] with
//! the floor of [`crate::analysis::stability::axis_floor_rad_s`]): a pole p is on the
//! imaginary axis when `|Re p| ≤ 1e-8·|p|` (relative to its own magnitude:
//! a slow stable pole at −1e-12 rad/s is a pole, not s = 0; only s = 0
//! itself is the origin), in the right half-plane when `Re p` is larger,
//! stable otherwise. A loop called stable therefore has a settling time and
//! one called marginal has none. Axis poles closer than `1e-6·max(|p|, 1)`
//! count as repeated (the response grows).
//!
//! # Stiff systems
//! When the pole magnitudes have a gap of at least [`STIFF_GAP`] = 1e6 and
//! every pole above it is stable (a parasitic pole, 1e6–1e30 times faster
//! than the rest), no single grid spans both time scales. With
//! `D = D_f·D_s`, `D_f(s) = Π(1 − s/p_f)`, the fast modes die within a few
//! `1/|p_f|` seconds and the response afterwards is that of the residualized
//! `G_r = N/D_s` (singular perturbation), to a relative error of about
//! `|p_s|/|p_f|` ≤ 1e-6. When `deg N < deg D_s` the fast modes carry no
//! amplitude of their own and the metrics of `G_r` are those of `G`. When
//! `deg N = deg D_s` the jump of `G_r` at t = 0 is reached through the fast
//! transient `d·φ(t)` (φ the step response of `1/D_f`): with φ monotone the
//! metrics of `G_r` stand, except the times of events inside the fast
//! transient (a rise level reached by the jump, a peak at the jump), which
//! are withheld with a note ([`StepInfo::notes`]). Otherwise the single-scale
//! evaluation runs (its graded grid samples a fast mode only while it
//! matters), unless the slow poles cluster, where the metrics are withheld
//! with the reason.
//!
//! # Long horizons
//! A stable response whose exact horizon needs more than the sampling budget
//! (a dominant mode with ζ ≈ 1e-6 decays over millions of periods) is
//! evaluated on two windows of the same modal response: the tail window
//! before the envelope horizon T gives the settling time (no band exit
//! follows T, so the last exit found there is the last of all), the head
//! window from 0 gives the rise time, the peak and the undershoot, each
//! exact when the modal envelope at the window's end bounds what follows,
//! else withheld with a note.
//!
//! # References
//! - MATLAB `stepinfo` (definitions of the metrics and their thresholds).
//! - Moler & Van Loan, "Nineteen dubious ways to compute the exponential of a
//!   matrix, twenty-five years later", SIAM Review 45 (2003): scaling and
//!   squaring, and the Taylor series of the exponential.
//! - Van Loan, "Computing integrals involving the matrix exponential", IEEE
//!   Trans. Automatic Control 23 (1978): the augmented exponential
//!   `e^{Mτ}`, `M = [[A, B], [0, 0]]`, of the ZOH transition.
//! - Kokotović, Khalil & O'Reilly, "Singular perturbation methods in
//!   control" (1986): the residualized model of a stiff system.
//! - Press et al., "Numerical Recipes", §9.4: Newton's method kept inside a
//!   bracket (`rtsafe`).

use crate::model::error::{check_positive, PlantError};
use crate::model::ss::StateSpace;
use crate::model::tf::TransferFunction;
use num_complex::Complex64;
use serde::Serialize;

mod classification;
mod events;
mod horizon;
mod long_horizon;
mod metrics;
mod modal;
mod newton;
mod state_space;
mod step_info;

pub use metrics::{StepInfo, StepInfoOptions};
pub use step_info::{step_info, step_info_with, step_info_with_poles};

use classification::{classify_poles, Regime};
use horizon::{auto_horizon, grid_intervals, impulse_amplitudes, response_scale, step_amplitudes};
use state_space::Trajectory;

/// Poles faster than every other pole by at least this factor are treated on
/// their own time scale (module docs, "Stiff systems").
pub const STIFF_GAP: f64 = 1e6;
/// Relative distance below which two axis poles are repeated.
const REPEAT_TOL: f64 = 1e-6;
/// Relative distance below which stable poles are treated as a cluster.
const CLUSTER_TOL: f64 = 1e-3;
/// Samples per `2π/|p|` of every significant oscillatory mode.
const SAMPLES_PER_PERIOD: f64 = 16.0;
const MIN_INTERVALS: usize = 400;
const MAX_INTERVALS: usize = 20_000;
/// Sampling budget of `step_info`: beyond `MAX_INTERVALS` the grid grows as
/// needed (lightly damped modes over long horizons) up to this many intervals;
/// a response needing more gets no metrics and says why, rather than metrics
/// from a grid too coarse to resolve its oscillation.
const STEPINFO_MAX_INTERVALS: usize = 400_000;
/// The modal envelope at the horizon, as a fraction of the settling band.
const TAIL_FRACTION: f64 = 0.01;
/// Oscillatory modes below this fraction of the band do not set the spacing.
const SIGNIFICANT_FRACTION: f64 = 0.01;
const MARGINAL_PERIODS: f64 = 10.0;
const UNSTABLE_TIME_CONSTANTS: f64 = 5.0;
/// Horizon when the poles give no time scale (integrators only, static gain).
const DEFAULT_HORIZON_S: f64 = 10.0;
/// Taylor evaluation only where `‖M‖₁·τ ≤ TAYLOR_THETA`.
const TAYLOR_THETA: f64 = 0.25;
const TAYLOR_TERMS: usize = 12;
/// Impulse-response horizon: envelope down to this fraction of its value at 0.
const IMPULSE_TAIL: f64 = 1e-4;

/// A sampled response: `output[i] = y(time_s[i])`, times in seconds on a
/// uniform grid starting at 0.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimeResponse {
    /// Sample times, s.
    pub time_s: Vec<f64>,
    /// Output values (units of the system output).
    pub output: Vec<f64>,
}

/// Step response `y(t)` of a proper `g` from rest, sampled exactly (ZOH
/// transition of the constant input) at `n_points` uniform times in
/// `[0, t_end_s]`. `t_end_s = None` picks the horizon from the poles (module
/// docs); `n_points = None` picks a grid dense enough for the fastest
/// significant oscillation. `y(0)` is `y(0⁺) = D`.
pub fn step_response(
    g: &TransferFunction,
    t_end_s: Option<f64>,
    n_points: Option<usize>,
) -> Result<TimeResponse, PlantError> {
    sampled_response(g, Input::Step, t_end_s, n_points)
}

/// Impulse response `y(t) = C e^{At} B` of a proper `g`, sampled exactly at
/// `n_points` uniform times in `[0, t_end_s]` (defaults as in
/// [`step_response`]). For a biproper system the term `D·δ(t)` is omitted from
/// the samples, as MATLAB `impulse` does; `y(0)` is the limit `t → 0⁺`.
pub fn impulse_response(
    g: &TransferFunction,
    t_end_s: Option<f64>,
    n_points: Option<usize>,
) -> Result<TimeResponse, PlantError> {
    sampled_response(g, Input::Impulse, t_end_s, n_points)
}

/// What the sampling needs to know about the poles and the thresholds.
struct Setup<'a> {
    poles: &'a [Complex64],
    amps: &'a [f64],
    regime: &'a Regime,
    yf: f64,
    band: f64,
    /// Oscillatory modes below this amplitude do not set the grid spacing.
    sig: f64,
    stable: bool,
    /// [`initial_direction`](events::initial_direction) of the system.
    dir0: f64,
    opts: &'a StepInfoOptions,
}

impl Setup<'_> {
    /// The horizon extended so that the peak is exact (module docs), given the
    /// overshoot `over` seen up to `horizon`; None when no extension is needed.
    fn peak_horizon(&self, over: f64, horizon: f64) -> Option<f64> {
        if over >= self.band {
            return None;
        }
        let tail = over.max(TAIL_FRACTION * self.band);
        let longer = auto_horizon(self.poles, self.regime, self.amps, tail);
        let longer = self.opts.max_horizon_s.map_or(longer, |cap| longer.min(cap.max(horizon)));
        (longer > horizon * (1.0 + 1e-9)).then_some(longer)
    }

    /// How far the largest value of the response seen so far (the extrema
    /// `ext`) lies beyond `|y_final|`, in output units, for
    /// [`Setup::peak_horizon`]: the overshoot `max s·y − |y_final|` (s the
    /// sign of `y_final`), or for `y_final = 0` the peak `max |y|` itself
    /// (both signs: a disturbance or impulse response decaying to 0).
    fn peak_excess(&self, ext: &[events::Extremum; 2]) -> f64 {
        if self.yf == 0.0 {
            events::supremum(ext, 1.0).value.max(events::supremum(ext, -1.0).value)
        } else {
            let sgn = if self.yf < 0.0 { -1.0 } else { 1.0 };
            events::supremum(ext, sgn).value - self.yf.abs()
        }
    }

    /// The final value when the response converges to it (the peak and the
    /// undershoot are then suprema over t → ∞ as well).
    fn limit(&self) -> Option<f64> {
        (self.stable && self.yf.is_finite()).then_some(self.yf)
    }

    fn budget_reason(&self, horizon: f64, needed: f64) -> String {
        format!(
            "not computed: resolving the response over its {horizon:.4e} s horizon needs {needed:.3e} samples \
             (more than {STEPINFO_MAX_INTERVALS}); a lightly damped mode decays too slowly"
        )
    }
}

// ---------------------------------------------------------------------------
// Exact sampling and exact evaluation between samples.

#[derive(Debug, Clone, Copy, PartialEq)]
enum Input {
    /// Unit step at t = 0 from rest: u = 1, x(0) = 0.
    Step,
    /// Unit impulse: u = 0 for t > 0, x(0⁺) = B; the D·δ(t) term is omitted.
    Impulse,
}

fn sampled_response(
    g: &TransferFunction,
    input: Input,
    t_end_s: Option<f64>,
    n_points: Option<usize>,
) -> Result<TimeResponse, PlantError> {
    g.require_proper("g")?;
    let poles = g.poles()?;
    let (amps, tail, sig) = match input {
        Input::Step => {
            let amps = step_amplitudes(g, &poles);
            let band = StepInfoOptions::default().settling_band * response_scale(g.dc_gain(), &amps);
            (amps, TAIL_FRACTION * band, SIGNIFICANT_FRACTION * band)
        }
        Input::Impulse => {
            let amps = impulse_amplitudes(g, &poles);
            let total: f64 = amps.iter().filter(|a| a.is_finite()).sum::<f64>().max(f64::MIN_POSITIVE);
            (amps, IMPULSE_TAIL * total, IMPULSE_TAIL * total)
        }
    };
    let horizon = match t_end_s {
        Some(t) => check_positive("t_end_s", t)?,
        None => auto_horizon(&poles, &classify_poles(&poles), &amps, tail),
    };
    let n_int = match n_points {
        Some(n) if n < 2 => {
            return Err(PlantError::OutOfRange {
                field: "n_points".into(),
                value: n as f64,
                requirement: "must be >= 2".into(),
            })
        }
        Some(n) => n - 1,
        None => grid_intervals(horizon, &poles, &amps, sig),
    };
    let ss = StateSpace::from_tf(g)?;
    let traj = Trajectory::sample(&ss, input, horizon / n_int as f64, n_int)?;
    let time_s = (0..=n_int).map(|k| k as f64 * traj.h).collect();
    Ok(TimeResponse { time_s, output: traj.y })
}

/// `gain·Π(−pᵢ)/Π(s − pᵢ)`: unit-DC-gain all-pole system (test helper).
#[cfg(test)]
fn companion_from_poles(poles: &[Complex64], gain: f64) -> TransferFunction {
    let den = crate::model::poly::Poly::from_roots(poles);
    let k = gain * den.constant_term();
    TransferFunction::from_polys(crate::model::poly::Poly::constant(k), den).unwrap()
}

#[cfg(test)]
mod tests;
