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
use crate::model::poly::Poly;
use crate::model::ss::StateSpace;
use crate::model::tf::TransferFunction;
use crate::numerics::bracketed::{newton_bisect, NewtonBisect};
use num_complex::Complex64;
use serde::Serialize;

mod horizon;
mod modal;
mod state_space;

use horizon::*;
use modal::ModalTrajectory;
use state_space::*;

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

/// Step-response characteristics, as MATLAB `stepinfo(sys)` defines them
/// (module docs), computed on the continuous-time response with every time
/// located by root finding.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StepInfo {
    /// Rise time `t₉₀ − t₁₀` (first crossings of 10 % and 90 % of `y_final`), s.
    /// None when there is no finite non-zero final value or a level is never
    /// reached within the horizon.
    pub rise_time_s: Option<f64>,
    /// Settling time (2 % band of `|y_final|` for good), s. None = never settles
    /// (infinite), or undefined because `y_final = 0`.
    pub settling_time_s: Option<f64>,
    /// True when the response converges to `y_final` (asymptotically stable).
    pub settles: bool,
    /// Why `settling_time_s` is None, e.g. "undamped modes at ±j4.8335, ±j93.736 rad/s".
    pub not_settling_reason: Option<String>,
    /// Overshoot `100·(max s·y − |y_final|)/|y_final|` ≥ 0, percent. For a
    /// marginal system, over the horizon examined. None when unbounded.
    pub overshoot_pct: Option<f64>,
    /// Undershoot `100·max(0, −min s·y)/|y_final|`, percent.
    pub undershoot_pct: Option<f64>,
    /// Peak `max |y(t)|` (a stable response that approaches its final value
    /// monotonically has peak `|y_final|`, a supremum reached as t → ∞).
    pub peak: Option<f64>,
    /// Time of the peak, s; None when the peak is unbounded or is the limit
    /// `|y_final|` approached as t → ∞.
    pub peak_time_s: Option<f64>,
    /// Final value = DC gain `G(0)` when the response converges to it or
    /// oscillates around it; None when infinite, undefined or unstable.
    pub final_value: Option<f64>,
    /// Time span examined, s (see module docs for how it is chosen).
    pub horizon_s: f64,
    /// Why a metric that is None here is not given although the response
    /// settles (e.g. a time that falls inside the transient of a parasitic
    /// pole far faster than the rest, "Stiff systems" in the module docs).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// Thresholds of [`step_info_with`], as fractions (MATLAB
/// `SettlingTimeThreshold`, `RiseTimeThreshold`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepInfoOptions {
    /// Settling band as a fraction of `|y_final|` (default 0.02).
    pub settling_band: f64,
    /// Lower rise level as a fraction of `y_final` (default 0.1).
    pub rise_low: f64,
    /// Upper rise level as a fraction of `y_final` (default 0.9).
    pub rise_high: f64,
    /// Longest time span to examine, seconds (default: none). When the
    /// horizon that makes the settling time exact exceeds it, the response is
    /// not simulated: `settling_time_s` is None with the reason, and only
    /// `final_value` and `horizon_s` (then the envelope horizon, an upper
    /// bound on the settling time) are filled in. For
    /// optimizers, where a candidate settling after the cap is uninteresting
    /// and its long simulation is the dominant cost.
    pub max_horizon_s: Option<f64>,
    /// Make peak and overshoot exact over all t ≥ 0 (default true). When
    /// false, they are the maxima over the settling horizon only (they can be
    /// low by at most the settling band) and the response is never resampled
    /// for them: for optimizers that use only the settling time.
    pub exact_peak: bool,
    /// Settling band in output units, replacing `settling_band·|y_final|`
    /// (default: none). For responses whose final value is 0 — the link angle
    /// after a load-torque step under integral action — where the band is a
    /// fraction of the peak instead: the settling time is then the first time
    /// after which `|y − y_final| ≤ absolute_band` for good.
    pub absolute_band: Option<f64>,
}

impl StepInfo {
    /// Metrics withheld for `reason`: only `settles`, the final value (when
    /// finite) and the horizon are given.
    fn withheld(settles: bool, reason: String, final_value: Option<f64>, horizon_s: f64) -> StepInfo {
        StepInfo {
            rise_time_s: None,
            settling_time_s: None,
            settles,
            not_settling_reason: Some(reason),
            overshoot_pct: None,
            undershoot_pct: None,
            peak: None,
            peak_time_s: None,
            final_value: final_value.filter(|v| v.is_finite()),
            horizon_s,
            notes: Vec::new(),
        }
    }
}

impl Default for StepInfoOptions {
    fn default() -> Self {
        StepInfoOptions {
            settling_band: 0.02,
            rise_low: 0.1,
            rise_high: 0.9,
            max_horizon_s: None,
            exact_peak: true,
            absolute_band: None,
        }
    }
}

impl StepInfoOptions {
    fn validate(&self) -> Result<(), PlantError> {
        check_positive("settling_band", self.settling_band)?;
        let bad = |field: &str, v: f64, req: &str| PlantError::OutOfRange {
            field: field.into(),
            value: v,
            requirement: req.into(),
        };
        if self.settling_band >= 1.0 {
            return Err(bad("settling_band", self.settling_band, "must be < 1"));
        }
        if !(self.rise_low >= 0.0 && self.rise_low < self.rise_high) {
            return Err(bad("rise_low", self.rise_low, "must satisfy 0 <= rise_low < rise_high"));
        }
        if self.rise_high.is_nan() || self.rise_high > 1.0 {
            return Err(bad("rise_high", self.rise_high, "must be <= 1"));
        }
        if let Some(t) = self.max_horizon_s {
            check_positive("max_horizon_s", t)?;
        }
        if let Some(b) = self.absolute_band {
            check_positive("absolute_band", b)?;
        }
        Ok(())
    }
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

/// [`step_info_with`] with the default thresholds (2 % settling, 10–90 % rise).
pub fn step_info(g: &TransferFunction) -> Result<StepInfo, PlantError> {
    step_info_with(g, &StepInfoOptions::default())
}

/// Step-response characteristics of a proper `g` (MATLAB `stepinfo`, module
/// docs). Stable: all defined. Marginal (simple poles on the jω axis): no
/// settling time, the reason lists the undamped modes, the other metrics are
/// over the horizon. Unstable or integrating: only the reason and horizon.
pub fn step_info_with(g: &TransferFunction, opts: &StepInfoOptions) -> Result<StepInfo, PlantError> {
    step_info_by(g, opts, Path::Auto, None)
}

/// As [`step_info_with`], given the poles of `g` (rad/s): the roots of its
/// denominator, as [`TransferFunction::poles`] computes them — for a closed
/// loop `T = L/(1+L)` whose poles, the roots of D + N, are already known from
/// its stability and margins, an eigenvalue problem saved. The count must be
/// the denominator's degree.
pub fn step_info_with_poles(
    g: &TransferFunction,
    opts: &StepInfoOptions,
    poles: &[Complex64],
) -> Result<StepInfo, PlantError> {
    if poles.len() != g.den().degree() {
        return Err(PlantError::Invalid {
            field: "poles".into(),
            message: format!("{} poles given for a denominator of degree {}", poles.len(), g.den().degree()),
        });
    }
    step_info_by(g, opts, Path::Auto, Some(poles))
}

/// How [`step_info_by`] evaluates the response.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Path {
    /// The modal form when it is accurate ([`modal::Modal::new`]), else the
    /// state-space realization.
    Auto,
    /// Always the state-space realization (tests compare the two).
    #[cfg(test)]
    StateSpace,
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
    /// [`initial_direction`] of the system.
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

fn step_info_by(
    g: &TransferFunction,
    opts: &StepInfoOptions,
    path: Path,
    given_poles: Option<&[Complex64]>,
) -> Result<StepInfo, PlantError> {
    opts.validate()?;
    g.require_proper("g")?;
    let computed;
    let poles: &[Complex64] = match given_poles {
        Some(p) => p,
        None => {
            computed = g.poles()?;
            &computed
        }
    };
    let regime = classify_poles(poles);
    if !matches!(regime, Regime::Growing { .. }) {
        if let Some((fast, slow)) = stiff_split(poles) {
            if let Some(info) = step_info_two_scale(g, opts, path, &fast, &slow)? {
                return Ok(info);
            }
        }
    }
    let yf = g.dc_gain();
    let amps = step_amplitudes(g, poles);
    let scale = response_scale(yf, &amps);
    let band = opts.absolute_band.unwrap_or(opts.settling_band * scale);
    // First horizon: where the modal envelope falls to the band itself — no
    // band exit can follow, so the settling time is exact. The peak may still
    // be exceeded later by at most the envelope; that is handled below.
    let horizon = auto_horizon(poles, &regime, &amps, band);

    let undamped = match &regime {
        Regime::Growing { reason } => return Ok(StepInfo::withheld(false, reason.clone(), None, horizon)),
        Regime::Marginal { undamped_w } => Some(undamped_w.clone()),
        Regime::Stable => None,
    };
    let stable = undamped.is_none();
    if let Some(cap) = opts.max_horizon_s {
        if stable && horizon > cap {
            // horizon_s is the envelope horizon: no band exit after it, so an
            // upper bound on the settling time.
            let reason = format!(
                "not examined: the exact horizon {horizon:.4} s exceeds the {cap} s limit (settling time ≤ horizon)"
            );
            return Ok(StepInfo::withheld(true, reason, Some(yf), horizon));
        }
    }
    let setup = Setup {
        poles,
        amps: &amps,
        regime: &regime,
        yf,
        band,
        sig: SIGNIFICANT_FRACTION * band,
        stable,
        dir0: initial_direction(g),
        opts,
    };
    // The realization is built on both paths: the modal form only speeds up
    // the evaluation of the same response, so it keeps the same domain (a
    // system the realization rejects, e.g. for coefficients beyond the double
    // range, is an error whichever path would have run), and the O(n²)
    // realization is small beside the sampling.
    let ss = StateSpace::from_tf(g)?;
    let modal = match path {
        Path::Auto => modal::Modal::new(g, poles, yf, scale, CLUSTER_TOL, horizon),
        #[cfg(test)]
        Path::StateSpace => None,
    };
    match modal {
        Some(m) => step_info_modal(&setup, &m, horizon, undamped.as_deref()),
        None => {
            // Beyond the sampling budget the state-space path can only say
            // so; the two-window modal evaluation needs the modal form to an
            // accuracy far below the band only (1e-8 of the scale, 5e-7 of
            // a 2 % band), not the 1e-10 that the full scan asks.
            let needed = required_intervals(horizon, poles, &amps, setup.sig);
            if stable
                && yf.is_finite()
                && yf != 0.0
                && needed > STEPINFO_MAX_INTERVALS as f64
                && path == Path::Auto
            {
                if let Some(m) =
                    modal::Modal::new(g, poles, yf, WINDOW_TOL_FACTOR * scale, CLUSTER_TOL, horizon)
                {
                    return step_info_modal_windows(&setup, &m, horizon, needed);
                }
            }
            step_info_state_space(&ss, &setup, horizon, undamped.as_deref())
        }
    }
}

/// The poles split at the widest gap of their magnitudes when it is at
/// least [`STIFF_GAP`] and every pole above it is stable (off the axis, in
/// the left half-plane): (fast, slow).
fn stiff_split(poles: &[Complex64]) -> Option<(Vec<Complex64>, Vec<Complex64>)> {
    let mut by_mag: Vec<Complex64> = poles.to_vec();
    by_mag.sort_by(|a, b| a.norm().total_cmp(&b.norm()));
    let first_nonzero = by_mag.iter().position(|p| p.norm() > 0.0)?;
    let mut best: Option<(usize, f64)> = None;
    for k in first_nonzero.max(1)..by_mag.len() {
        let lo = by_mag[k - 1].norm();
        if lo == 0.0 {
            continue;
        }
        let ratio = by_mag[k].norm() / lo;
        if best.is_none_or(|(_, r)| ratio > r) {
            best = Some((k, ratio));
        }
    }
    let (k, ratio) = best?;
    if !(ratio >= STIFF_GAP) {
        return None;
    }
    let floor = crate::analysis::stability::axis_floor_rad_s(poles);
    let fast = by_mag[k..].to_vec();
    if fast.iter().any(|p| p.re >= 0.0 || on_axis(*p, floor)) {
        return None;
    }
    // A conjugate pair must not straddle the cut (equal magnitudes: it cannot).
    Some((fast, by_mag[..k].to_vec()))
}

/// Step metrics of a stiff system (module docs, "Stiff systems"): `G = N/D`
/// with poles `fast` at least [`STIFF_GAP`] above the `slow` ones. With
/// `D = D_f·D_s`, `D_f(s) = Π(1 − s/p_f)` (unit DC gain), the fast modes have
/// died out after a few `1/|p_f|` seconds, after which the response is that of
/// the residualized system `G_r = N/D_s` (singular perturbation: D_f replaced
/// by D_f(0) = 1) to a relative error of about `|p_s|/|p_f|`. When
/// `deg N < deg D_s` the fast modes carry no amplitude of their own (the
/// residues of `G(s)/s` at the fast poles are of that order), so the metrics
/// of `G_r` are those of `G`. When `deg N = deg D_s`, `G_r` jumps at t = 0 to
/// its feedthrough `d`, which `G` reaches through the fast transient
/// `d·φ(t)`, φ the step response of `1/D_f`: the metrics of `G_r` stand when φ
/// is monotone and no event of `G_r` sits at the jump (a level reached at
/// t = 0, a peak at t = 0, settled from t = 0), whose true time lies inside
/// the fast transient and is withheld with the reason. Otherwise (φ
/// oscillates, or the fast modes carry part of the feedthrough) None: the
/// single-scale evaluation is used, which resolves the fast modes (its
/// graded grid samples them only while they matter) unless slow poles
/// cluster; in that case the metrics are withheld with the reason.
fn step_info_two_scale(
    g: &TransferFunction,
    opts: &StepInfoOptions,
    path: Path,
    fast: &[Complex64],
    slow: &[Complex64],
) -> Result<Option<StepInfo>, PlantError> {
    let fastest_slow = slow.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let slowest_fast = fast.iter().map(|p| p.norm()).fold(f64::INFINITY, f64::min);
    let fast_list: Vec<String> = fast.iter().filter(|p| p.im >= 0.0).map(|p| format_pole(*p)).collect();
    let fast_desc = format!("the fast poles at s = {}", fast_list.join(", "));
    let yf = g.dc_gain();
    let transient_s = 40.0 / slowest_fast;
    let withheld = |what: &str| {
        let reason = format!(
            "not computed: {what} ({fast_desc} are {:.1e} times faster than the rest; their transient lasts about {transient_s:.1e} s)",
            slowest_fast / fastest_slow.max(f64::MIN_POSITIVE)
        );
        Ok(Some(StepInfo::withheld(true, reason, Some(yf), transient_s)))
    };
    // Slow poles that cluster (a repeated pole) leave only the state-space
    // path, whose one uniform grid cannot span both time scales.
    let slow_cluster = (0..slow.len()).any(|i| slow[i + 1..].iter().any(|q| close_poles(slow[i], *q)));
    let f = Poly::from_roots(fast);
    let f0 = f.constant_term();
    if !(f0.is_finite() && f0 != 0.0 && f.coeffs().iter().all(|v| v.is_finite())) {
        return withheld("the fast factor of the denominator leaves the double range");
    }
    let df = f.scale(1.0 / f0);
    let (ds, err) = g.den().deflate(&df);
    if !err.is_finite() || ds.degree() != slow.len() || !ds.coeffs().iter().all(|v| v.is_finite()) {
        return withheld("the fast factor could not be divided out of the denominator");
    }
    let n = g.num();
    if n.degree() > ds.degree() {
        return if slow_cluster {
            withheld("the fast modes carry part of the feedthrough")
        } else {
            Ok(None)
        };
    }
    let gr = TransferFunction::from_polys(n.clone(), ds)?;
    if gr.is_strictly_proper() {
        return Ok(Some(step_info_by(&gr, opts, path, Some(slow))?));
    }
    // deg N = deg D_s: G_r jumps to d at t = 0; G gets there through d·φ(t).
    let d = n.lead() / gr.den().lead();
    let phi = TransferFunction::from_polys(Poly::constant(1.0), df)?;
    let phi_info = step_info_by(&phi, &StepInfoOptions::default(), path, Some(fast))?;
    let monotone = phi_info.overshoot_pct.is_some_and(|o| o <= 1e-9)
        && phi_info.undershoot_pct.is_some_and(|u| u <= 1e-9);
    if !monotone {
        return if slow_cluster {
            withheld("the fast modes overshoot while carrying the initial jump of the response")
        } else {
            Ok(None)
        };
    }
    let mut info = step_info_by(&gr, opts, path, Some(slow))?;
    let sgn = if yf < 0.0 { -1.0 } else { 1.0 };
    let jump = sgn * d;
    let a = yf.abs();
    if yf.is_finite() && yf != 0.0 && jump >= opts.rise_low * a {
        info.rise_time_s = None;
        info.notes.push(format!(
            "rise time not computed: the {:.0} % level is crossed within the fast transient of {fast_desc} (about {transient_s:.1e} s)",
            100.0 * opts.rise_low
        ));
    }
    if info.settling_time_s == Some(0.0) {
        info.settling_time_s = None;
        info.not_settling_reason = Some(format!(
            "not computed: the response enters the settling band within the fast transient of {fast_desc} (about {transient_s:.1e} s)"
        ));
    }
    if info.peak_time_s == Some(0.0) {
        info.peak_time_s = None;
        info.notes.push(format!(
            "peak time not computed: the peak is reached within the fast transient of {fast_desc}"
        ));
    }
    Ok(Some(info))
}

/// The modal path: the response on the graded grid (module docs), extended
/// for the peak by sampling on from the first horizon.
fn step_info_modal(
    s: &Setup,
    m: &modal::Modal,
    horizon: f64,
    undamped: Option<&[f64]>,
) -> Result<StepInfo, PlantError> {
    // The floor of MIN_INTERVALS intervals over the first horizon; the peak
    // extension to T has T/MIN_INTERVALS, as the state-space grid over [0, T].
    let h_floor = horizon / MIN_INTERVALS as f64;
    let (pieces, needed) = graded_grid(0.0, horizon, s.poles, s.amps, s.sig, h_floor);
    if needed > STEPINFO_MAX_INTERVALS as f64 {
        if s.stable && s.yf.is_finite() && s.yf != 0.0 {
            return step_info_modal_windows(s, m, horizon, needed);
        }
        return Ok(StepInfo::withheld(s.stable, s.budget_reason(horizon, needed), Some(s.yf), horizon));
    }
    let budget = STEPINFO_MAX_INTERVALS as f64;
    let mut traj = ModalTrajectory::new(m, needed as usize, s.dir0);
    traj.extend(&pieces);
    let (mut horizon, mut needed) = (horizon, needed);
    // The envelope puts the last sample in the band; should rounding not, sample
    // on (doubling, up to three times, as the state-space path does).
    for _ in 0..3 {
        let last = traj.y[traj.y.len() - 1];
        if !s.stable || (last - s.yf).abs() <= s.band || last.is_nan() {
            break;
        }
        let (more, extra) = graded_grid(horizon, 2.0 * horizon, s.poles, s.amps, s.sig, h_floor);
        if needed + extra > budget {
            break;
        }
        traj.extend(&more);
        (horizon, needed) = (2.0 * horizon, needed + extra);
    }
    if traj.y.iter().any(|v| !v.is_finite()) {
        return Err(PlantError::Numerical { what: "time response overflowed".into() });
    }
    let mut ext = traj.extrema(0, None, s.limit());
    if s.opts.exact_peak && s.stable && s.yf.is_finite() && s.yf != 0.0 {
        // As in the state-space path, but the samples up to the first horizon
        // are kept and only the extension is scanned.
        let sgn = if s.yf < 0.0 { -1.0 } else { 1.0 };
        let best = supremum(&ext, sgn);
        if let Some(longer) = s.peak_horizon(best.value - s.yf.abs(), horizon) {
            let floor = longer / MIN_INTERVALS as f64;
            let (more, extra) = graded_grid(horizon, longer, s.poles, s.amps, s.sig, floor);
            if needed + extra <= budget {
                let k1 = traj.n_int();
                traj.extend(&more);
                ext = traj.extrema(k1, Some(ext), s.limit());
            }
        }
    }
    Ok(metrics(&traj, s, undamped, &ext))
}

/// The modal form's accuracy for [`step_info_modal_windows`], relative to the
/// 1e-10 of the full scan.
const WINDOW_TOL_FACTOR: f64 = 100.0;
/// Intervals of each window of [`step_info_modal_windows`].
const WINDOW_INTERVALS: f64 = 100_000.0;

/// The longest window `[t0, t0 + w]` (`forward`) or `[t1 − w, t1]` within
/// `[t0, t1]` whose graded grid needs at most [`WINDOW_INTERVALS`]
/// intervals: its pieces (halving w from the whole span).
fn fitting_window(s: &Setup, t0: f64, t1: f64, forward: bool) -> Option<Vec<Piece>> {
    let mut w = t1 - t0;
    for _ in 0..200 {
        let (a, b) = if forward { (t0, t0 + w) } else { (t1 - w, t1) };
        let (pieces, needed) = graded_grid(a, b, s.poles, s.amps, s.sig, w / MIN_INTERVALS as f64);
        if needed <= WINDOW_INTERVALS {
            return Some(pieces);
        }
        w *= 0.5;
    }
    None
}

/// A stable response whose exact horizon T needs more samples than the budget
/// (a lightly damped mode, ζ ≈ 1e-6, decays over millions of periods): the
/// metrics from two windows of the same exact modal response instead of the
/// whole of [0, T]. The head window [0, W₀] gives the rise time (first
/// crossings) and the peak and undershoot, exact when the modal envelope
/// `env(W₀) = Σ|ρᵢ|e^{Re pᵢ W₀}` bounds what comes later: the supremum of
/// `s·y` seen in the head is at least `|y_final| + env(W₀)`, and
/// `|y_final| − env(W₀) ≥ 0` (else the metric is withheld with a note). The
/// tail window [T − W, T] gives the settling time: no band exit follows T
/// (envelope), so the last exit found in the tail window is the last of all;
/// when the tail window holds none the settling time is withheld, with T as
/// its upper bound.
fn step_info_modal_windows(
    s: &Setup,
    m: &modal::Modal,
    horizon: f64,
    needed: f64,
) -> Result<StepInfo, PlantError> {
    let over_budget =
        || Ok(StepInfo::withheld(s.stable, s.budget_reason(horizon, needed), Some(s.yf), horizon));
    let (Some(head), Some(tail)) =
        (fitting_window(s, 0.0, horizon, true), fitting_window(s, 0.0, horizon, false))
    else {
        return over_budget();
    };
    let mut head_traj = ModalTrajectory::new(m, WINDOW_INTERVALS as usize, s.dir0);
    head_traj.extend(&head);
    let t_head = head_traj.horizon();
    let t_tail = tail[0].start;
    let mut tail_traj = ModalTrajectory::starting_at(m, t_tail, WINDOW_INTERVALS as usize, s.dir0);
    tail_traj.extend(&tail);
    if head_traj.y.iter().chain(&tail_traj.y).any(|v| !v.is_finite()) {
        return Err(PlantError::Numerical { what: "time response overflowed".into() });
    }
    let ext = head_traj.extrema(0, None, s.limit());
    let mut info = metrics(&head_traj, s, None, &ext);
    info.horizon_s = horizon;
    let env: f64 = s.poles.iter().zip(s.amps).map(|(p, a)| a * (p.re * t_head).exp()).sum();
    let a = s.yf.abs();
    let sgn = if s.yf < 0.0 { -1.0 } else { 1.0 };
    let best = supremum(&ext, sgn);
    if !(best.value >= a + env) {
        info.overshoot_pct = None;
        info.peak = None;
        info.peak_time_s = None;
        info.notes.push(format!(
            "peak and overshoot not computed: the response examined up to {t_head:.4e} s (of a {horizon:.4e} s horizon) does not bound its later maxima"
        ));
    }
    if !(a - env >= 0.0) {
        info.undershoot_pct = None;
        info.notes.push(format!("undershoot not computed beyond {t_head:.4e} s"));
    }
    if info.rise_time_s.is_none() {
        info.notes.push(format!("rise time not computed: the rise levels are not reached by {t_head:.4e} s"));
    }
    match tail_traj.settling_time(s.yf, s.band) {
        // (A tail window from t = 0 is the whole horizon: its answer stands.)
        Some(t) if t > t_tail || t_tail == 0.0 => {
            info.settling_time_s = Some(t);
            info.not_settling_reason = None;
        }
        // The last sample outside the band: the envelope horizon did not
        // hold for this modal form, so neither window is trusted.
        None => return over_budget(),
        Some(_) => {
            info.settling_time_s = None;
            info.not_settling_reason = Some(format!(
                "not computed: the last exit from the band lies before {t_tail:.4e} s, outside the sampled windows; settling time ≤ {horizon:.4e} s (the envelope horizon)"
            ));
        }
    }
    Ok(info)
}

/// The metrics from a sampled response and its [`Sampled::extrema`] `ext`.
fn metrics(traj: &impl Sampled, s: &Setup, undamped: Option<&[f64]>, ext: &[Extremum; 2]) -> StepInfo {
    let (yf, band, stable, opts) = (s.yf, s.band, s.stable, s.opts);
    let has_final = yf.is_finite() && yf != 0.0;
    let sgn = if yf < 0.0 { -1.0 } else { 1.0 };
    let rise_time_s = if has_final {
        match (traj.first_reach(opts.rise_low * yf, sgn), traj.first_reach(opts.rise_high * yf, sgn)) {
            (Some(lo), Some(hi)) => Some(hi - lo),
            _ => None,
        }
    } else {
        None
    };
    let (settling_time_s, not_settling_reason) = match undamped {
        Some(w) => (None, Some(undamped_reason(w))),
        None if has_final || (opts.absolute_band.is_some() && yf.is_finite()) => {
            match traj.settling_time(yf, band) {
                Some(t) => (Some(t), None),
                None => (None, Some("response did not settle within the horizon".to_string())),
            }
        }
        None => (None, Some("final value is 0: the settling band is undefined".to_string())),
    };
    let hi = supremum(ext, 1.0);
    let lo = supremum(ext, -1.0);
    let (peak, peak_time_s) = if hi.value >= lo.value { (hi.value, hi.time) } else { (lo.value, lo.time) };
    let (overshoot_pct, undershoot_pct) = if has_final {
        let (max_s, min_s) = if sgn > 0.0 { (hi.value, -lo.value) } else { (lo.value, -hi.value) };
        let a = yf.abs();
        (Some(100.0 * (max_s - a).max(0.0) / a), Some(100.0 * (-min_s).max(0.0) / a))
    } else {
        (None, None)
    };
    StepInfo {
        rise_time_s,
        settling_time_s,
        settles: stable,
        not_settling_reason,
        overshoot_pct,
        undershoot_pct,
        peak: Some(peak.abs()),
        peak_time_s,
        final_value: if yf.is_finite() { Some(yf) } else { None },
        horizon_s: traj.horizon(),
        notes: Vec::new(),
    }
}

// ---------------------------------------------------------------------------
// Poles: classification, modal amplitudes, horizon and grid.

/// Where the poles lie, and what that means for the step response.
#[derive(Debug, Clone, PartialEq)]
enum Regime {
    /// All poles strictly in the left half-plane.
    Stable,
    /// Simple non-zero poles on the jω axis (frequencies ω > 0, one per pair,
    /// ascending), the others stable.
    Marginal { undamped_w: Vec<f64> },
    /// Right half-plane poles, repeated axis poles or a pole at s = 0: the step
    /// response grows without bound.
    Growing { reason: String },
}

/// True when `p` is on the imaginary axis: `|Re p| ≤ AXIS_TOL·max(|p|, floor)`
/// with `floor` from [`crate::analysis::stability::axis_floor_rad_s`] of the pole set
/// (relative to the system's own scale: a stable pole at −1e-9 rad/s of a
/// first-order lag is a slow pole, not an integrator).
fn on_axis(p: Complex64, floor: f64) -> bool {
    crate::analysis::stability::is_on_axis(p, floor)
}

/// A pole at the origin: on the axis and within the floor of it.
fn at_origin(p: Complex64, floor: f64) -> bool {
    p.norm() <= floor && on_axis(p, floor)
}

fn classify_poles(poles: &[Complex64]) -> Regime {
    let floor = crate::analysis::stability::axis_floor_rad_s(poles);
    let rhp: Vec<Complex64> = poles.iter().copied().filter(|p| p.re > 0.0 && !on_axis(*p, floor)).collect();
    let origin = poles.iter().filter(|p| at_origin(**p, floor)).count();
    let mut axis_w: Vec<f64> = poles
        .iter()
        .filter(|p| on_axis(**p, floor) && !at_origin(**p, floor) && p.im > 0.0)
        .map(|p| p.im)
        .collect();
    axis_w.sort_by(f64::total_cmp);
    let repeated: Vec<f64> = axis_w
        .windows(2)
        .filter(|w| (w[1] - w[0]).abs() <= REPEAT_TOL * w[1].max(1.0))
        .map(|w| w[0])
        .collect();
    let mut reasons = Vec::new();
    if !rhp.is_empty() {
        let list: Vec<String> = rhp.iter().filter(|p| p.im >= 0.0).map(|p| format_pole(*p)).collect();
        reasons.push(format!("unstable poles at s = {} (response grows without bound)", list.join(", ")));
    }
    if !repeated.is_empty() {
        let list: Vec<String> = repeated.iter().map(|w| format!("±j{}", fmt_sig(*w, 5))).collect();
        reasons.push(format!(
            "repeated undamped poles at {} rad/s (response grows without bound)",
            list.join(", ")
        ));
    }
    match origin {
        0 => {}
        1 => reasons.push("response grows without bound (pole at s = 0)".to_string()),
        m => reasons.push(format!("response grows without bound (pole of multiplicity {m} at s = 0)")),
    }
    if !reasons.is_empty() {
        Regime::Growing { reason: reasons.join("; ") }
    } else if !axis_w.is_empty() {
        Regime::Marginal { undamped_w: axis_w }
    } else {
        Regime::Stable
    }
}

fn undamped_reason(w: &[f64]) -> String {
    let list: Vec<String> = w.iter().map(|w| format!("±j{}", fmt_sig(*w, 5))).collect();
    format!("undamped modes at {} rad/s", list.join(", "))
}

/// `x` with `sig` significant digits, trailing zeros removed.
fn fmt_sig(x: f64, sig: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        // Scientific notation: never hundreds of digits for a huge or tiny value.
        let s = format!("{x:.prec$e}", prec = sig.saturating_sub(1));
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') { m.trim_end_matches('0').trim_end_matches('.') } else { m };
        return format!("{m}e{e}");
    }
    let decimals = (sig as i32 - 1 - mag).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A pole as `a`, `±jb` or `a ± jb` (the conjugate implied).
fn format_pole(p: Complex64) -> String {
    if p.im == 0.0 {
        fmt_sig(p.re, 5)
    } else {
        format!("{} ± j{}", fmt_sig(p.re, 5), fmt_sig(p.im.abs(), 5))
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

/// A value of the response and when it occurs (None: as t → ∞).
#[derive(Debug, Clone, Copy)]
struct Extremum {
    value: f64,
    time: Option<f64>,
}

/// Which function of the state a root is sought for.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Signal {
    /// `y = C x + D u`.
    Output,
    /// `ẏ = C (A x + B u)`.
    Slope,
}

/// A response sampled exactly at `t_0 = 0 < t_1 < … < t_N` (the horizon),
/// with `y` and `ẏ` kept at every sample and an exact evaluation between
/// samples; the scans below are the same for both paths.
trait Sampled {
    /// Number of intervals N.
    fn n_int(&self) -> usize;
    /// Sample time `t_k`, s.
    fn t(&self, k: usize) -> f64;
    /// Length of interval k, `t_{k+1} − t_k`, s.
    fn h(&self, k: usize) -> f64;
    /// `y(t_k)`.
    fn ys(&self) -> &[f64];
    /// `ẏ(t_k)`.
    fn dys(&self) -> &[f64];
    /// Root of `signal(t_k + τ) = level` for τ in `[a, b] ⊂ [0, h_k]`, where the
    /// function changes sign on `[a, b]` with `signal(t_k + a) > level` iff
    /// `a_above`. Returns the absolute time and the output y there.
    fn locate(&self, k: usize, a: f64, b: f64, a_above: bool, signal: Signal, level: f64) -> (f64, f64);

    /// The last sample time, s.
    fn horizon(&self) -> f64;
    /// Sign of `y(t) − y(0⁺)` for small t > 0 (see [`initial_direction`]); 0
    /// when unknown.
    fn initial_direction(&self) -> f64;
    /// `ẏ(h_0/2^j)`, j ≥ 1: the slope at a dyadic point of the first interval.
    fn dyadic_slope(&self, j: i32) -> f64;

    /// The slopes at the ends of interval k, and whether the tangent bound may
    /// screen the interval. When ẏ(0⁺) = 0 (relative degree ≥ 2) the response
    /// starts like `c·t^r`, not locally concave, so the bound does not hold in
    /// the first interval; the initial direction stands in for the zero slope
    /// there, and an interval whose end slope opposes it holds a critical point
    /// (one the bound would have missed: an undershoot within the first
    /// interval).
    fn slopes(&self, k: usize) -> (f64, f64, bool) {
        let dy = self.dys();
        if k == 0 && dy[0] == 0.0 {
            (self.initial_direction(), dy[1], false)
        } else {
            (dy[k], dy[k + 1], true)
        }
    }

    /// True when the last 10 % of the samples lie within `band` of `yf`.
    fn tail_within(&self, yf: f64, band: f64) -> bool {
        let start = self.n_int() - self.n_int() / 10;
        self.ys()[start..].iter().all(|v| (v - yf).abs() <= band)
    }

    /// The critical point of y inside interval k (ẏ changes sign there):
    /// local time τ* and y(τ*).
    fn critical_point(&self, k: usize) -> (f64, f64) {
        let dir = self.initial_direction();
        if k == 0 && self.dys()[0] == 0.0 && dir != 0.0 {
            // ẏ vanishes at the start too: bracket the root by halving towards
            // 0 until ẏ has the initial direction again.
            let h = self.h(0);
            for j in 1..=60 {
                if self.dyadic_slope(j) * dir > 0.0 {
                    let a = h * (-j as f64).exp2();
                    let (t, y) = self.locate(0, a, 2.0 * a, dir > 0.0, Signal::Slope, 0.0);
                    return (t - self.t(0), y);
                }
            }
            return (0.0, self.ys()[0]);
        }
        let (t, y) = self.locate(k, 0.0, self.h(k), self.dys()[k] > 0.0, Signal::Slope, 0.0);
        (t - self.t(k), y)
    }

    /// First time t ≥ 0 with `s·(y(t) − level) ≥ 0`, or None within the horizon.
    fn first_reach(&self, level: f64, s: f64) -> Option<f64> {
        if s * (self.ys()[0] - level) >= 0.0 {
            return Some(0.0);
        }
        for k in 0..self.n_int() {
            let f0 = s * (self.ys()[k] - level);
            let f1 = s * (self.ys()[k + 1] - level);
            if f1 >= 0.0 {
                // f0 < 0 ≤ f1 with at most one critical point: exactly one crossing.
                return Some(self.locate(k, 0.0, self.h(k), s < 0.0, Signal::Output, level).0);
            }
            let (d0, d1, screen) = self.slopes(k);
            let (g0, g1) = (s * d0, s * d1);
            if g0 > 0.0 && g1 < 0.0 && (!screen || guarded_tangent_max(f0, f1, g0, g1, self.h(k)) >= 0.0) {
                let (tc, yc) = self.critical_point(k);
                if s * (yc - level) >= 0.0 {
                    return Some(self.locate(k, 0.0, tc, s < 0.0, Signal::Output, level).0);
                }
            }
        }
        None
    }

    /// First time after which `|y − yf| ≤ band` for good, scanning backward
    /// from the end of the horizon (see module docs); None if the last sample
    /// is outside the band.
    fn settling_time(&self, yf: f64, band: f64) -> Option<f64> {
        if (self.ys()[self.n_int()] - yf).abs() > band {
            return None;
        }
        for k in (0..self.n_int()).rev() {
            let (e0, e1) = (self.ys()[k] - yf, self.ys()[k + 1] - yf);
            let (g0, g1, screen) = self.slopes(k);
            if g0 * g1 < 0.0 {
                // Interior extremum: a maximum of s·e with s = sign(g0).
                let s = g0.signum();
                if !screen
                    || guarded_tangent_max(s * e0 - band, s * e1 - band, s * g0, s * g1, self.h(k)) > 0.0
                {
                    let (tc, yc) = self.critical_point(k);
                    let ec = yc - yf;
                    if s * ec > band {
                        let level = yf + s * band;
                        return Some(self.locate(k, tc, self.h(k), s > 0.0, Signal::Output, level).0);
                    }
                }
            }
            if e0.abs() > band {
                let s = e0.signum();
                return Some(self.locate(k, 0.0, self.h(k), s > 0.0, Signal::Output, yf + s * band).0);
            }
        }
        Some(0.0)
    }

    /// Suprema of `y` and of `−y` (in that order) over the samples and
    /// intervals from `k0` on, and over t → ∞ when `limit` is the final value
    /// of a stable response: the best sample, then every interior maximum that
    /// the tangent bound cannot exclude, located exactly. The limit takes part
    /// from the start (time None; a sample or maximum replaces it only when
    /// strictly larger), so maxima below it are not located: a response
    /// approaching y_final from below with ripple would otherwise locate every
    /// ripple. `seed`: the suprema over the part before `k0` (the scan
    /// continues them, so that extending a trajectory does not rescan it). One
    /// pass for both signs: an interval holds a maximum of y or of −y, never both.
    fn extrema(&self, k0: usize, seed: Option<[Extremum; 2]>, limit: Option<f64>) -> [Extremum; 2] {
        let y = self.ys();
        let start = |s: f64| {
            let sample = Extremum { value: s * y[k0], time: Some(self.t(k0)) };
            match limit {
                Some(yf) if s * yf >= sample.value => Extremum { value: s * yf, time: None },
                _ => sample,
            }
        };
        let mut best = seed.unwrap_or([start(1.0), start(-1.0)]);
        for (k, &v) in y.iter().enumerate().skip(k0) {
            if v > best[0].value {
                best[0] = Extremum { value: v, time: Some(self.t(k)) };
            }
            if -v > best[1].value {
                best[1] = Extremum { value: -v, time: Some(self.t(k)) };
            }
        }
        for k in k0..self.n_int() {
            let (d0, d1, screen) = self.slopes(k);
            let (idx, s) = match (d0, d1) {
                (g0, g1) if g0 > 0.0 && g1 < 0.0 => (0, 1.0),
                (g0, g1) if g0 < 0.0 && g1 > 0.0 => (1, -1.0),
                _ => continue,
            };
            let b = &mut best[idx];
            let (f0, f1) = (s * y[k] - b.value, s * y[k + 1] - b.value);
            if !screen || guarded_tangent_max(f0, f1, s * d0, s * d1, self.h(k)) > 0.0 {
                let (tc, yc) = self.critical_point(k);
                if s * yc > b.value {
                    *b = Extremum { value: s * yc, time: Some(self.t(k) + tc) };
                }
            }
        }
        best
    }
}

/// The supremum of `s·y` from [`Sampled::extrema`] (`s = ±1`).
fn supremum(ext: &[Extremum; 2], s: f64) -> Extremum {
    if s > 0.0 {
        ext[0]
    } else {
        ext[1]
    }
}

/// Sign of `y(t) − y(0⁺)` for small t > 0, i.e. of the first non-zero
/// Markov parameter `h_j` of `G = D + Σ_{j≥1} h_j s^{−j}` (0 if all vanish):
/// with N padded to the degree n of the denominator and `D = n₀/d₀`, the
/// residual `N − D·den` has the coefficients `n_j − D·d_j`, j ≥ 1, the first
/// non-zero of which is `h_j·d₀`. Exact from the coefficients (for a
/// strictly proper G it is the sign of `n_lead/d_lead`).
fn initial_direction(g: &TransferFunction) -> f64 {
    let (den, nc) = (g.den().coeffs(), g.num().coeffs());
    let n = den.len() - 1;
    if n == 0 || nc.len() > n + 1 {
        return 0.0;
    }
    let mut num = vec![0.0; n + 1];
    num[n + 1 - nc.len()..].copy_from_slice(nc);
    let d = num[0] / den[0];
    (1..=n).map(|j| num[j] - d * den[j]).find(|&c| c != 0.0).map_or(0.0, |c| (c / den[0]).signum())
}

/// Upper bound of the maximum of f on `[0, h]` from the tangent lines at the
/// ends (`g0 > 0 > g1`), exact for concave f, with the excess over the larger
/// endpoint doubled as a guard.
fn guarded_tangent_max(f0: f64, f1: f64, g0: f64, g1: f64, h: f64) -> f64 {
    let tx = ((f1 - f0 - g1 * h) / (g0 - g1)).clamp(0.0, h);
    let ub = f0 + g0 * tx;
    let base = f0.max(f1);
    base + 2.0 * (ub - base).max(0.0)
}

/// Polynomial `Σ c_j τ^j` (ascending coefficients) by Horner.
fn horner(c: &[f64], tau: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &v| acc * tau + v)
}

/// Value and derivative of `Σ c_j τ^j`.
fn horner_with_derivative(c: &[f64], tau: f64) -> (f64, f64) {
    let mut p = 0.0;
    let mut dp = 0.0;
    for &v in c.iter().rev() {
        dp = dp * tau + p;
        p = p * tau + v;
    }
    (p, dp)
}

/// Root of the polynomial `c` (ascending coefficients) in `[a, b]` (a sign
/// change is expected), by [`safeguarded_newton_by`].
fn safeguarded_newton(c: &[f64], a: f64, b: f64, tol: f64) -> f64 {
    safeguarded_newton_by(
        |x| {
            let (p, dp) = horner_with_derivative(c, x);
            (p, dp, 0.0)
        },
        a,
        b,
        tol,
    )
}

/// Root in `[a, b]` of f, given `x ↦ (f(x), f'(x), e(x))` with `e` a bound
/// of the rounding error of f: [`newton_bisect`] from the midpoint, until the
/// step or the bracket is below `tol` (seconds), or `f = 0` or `|f| < e`.
fn safeguarded_newton_by(f: impl Fn(f64) -> (f64, f64, f64), a: f64, b: f64, tol: f64) -> f64 {
    let (fa, fb) = (f(a).0, f(b).0);
    let settings = NewtonBisect { start: None, bisect_slow_steps: false, rel_width: 0.0, abs_tol: tol };
    let with_zero_test = |x: f64| {
        let (fx, dfx, e) = f(x);
        (fx, dfx, fx == 0.0 || fx.abs() < e)
    };
    newton_bisect(with_zero_test, (a, fa), (b, fb), &settings)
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
