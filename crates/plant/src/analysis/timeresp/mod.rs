//! Continuous-time step and impulse responses of proper LTI systems, and the
//! step-response metrics of MATLAB `stepinfo` located exactly on the
//! continuous-time response.
//!
//! # Definitions (BRIEF §3, MATLAB `stepinfo(sys)`)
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
//! # Algorithm
//! Samples of the continuous response are exact values, events are bracketed
//! on the samples and then located by root finding on the continuous response;
//! the samples come from one of two evaluations of the same response.
//!
//! **Modal path** (simple, well-separated poles: the usual case). From the
//! poles already computed, `y(t) = y_final + Σ rᵢ e^{pᵢ t}` with
//! `rᵢ = N(pᵢ)/(pᵢ D'(pᵢ))` (the `modal` submodule). Each sample advances every
//! mode by one multiplication by `e^{pᵢ h}` (re-anchored by a direct
//! exponential every 128 steps), O(n) per sample and no matrix exponential;
//! crossings are zeros of the closed form of `y − level` and the peak a zero
//! of the closed form of `ẏ`, both by safeguarded Newton (the derivative is
//! the next closed form). The path is taken only when a first-order bound of
//! the error of `y`, from a posteriori bounds of the pole errors (residual over
//! derivative) and of the residues, is below 1e-10 of the response scale, no
//! two poles are within the cluster tolerance below, and
//! `y(0⁺) = y_final + Σ rᵢ` reproduces the feedthrough D to that accuracy.
//!
//! **State-space path** (otherwise: repeated, clustered or ill-conditioned
//! poles). The system is realized by [`StateSpace::from_tf`] and sampled on a
//! uniform grid with the exact ZOH transition (`x_{k+1} = Φ x_k + Γ`; the step
//! input is constant, so the samples are exact values of the continuous
//! response). At every sample the output `y_k = C x_k + D` and its slope
//! `ẏ_k = C (A x_k + B)` are kept. Inside a sample interval,
//! `y(t_k + τ) = C e^{Aτ}… ` is evaluated from the exact Taylor series of the
//! augmented exponential `e^{Mτ}[x_k; 1]`, `M = [[A, B], [0, 0]]`, used only on
//! sub-intervals where `‖M‖₁·τ ≤ 1/4` (degree 12: truncation below
//! `e^{1/4}·0.25¹³/13! ≈ 3e-18` of `‖C‖·‖[x; 1]‖`); when `‖M‖₁·h` is larger the
//! interval is first narrowed by dyadic bisection with the exact transitions
//! over `h/2^j`, which are the intermediate stages of the scaling-and-squaring
//! evaluation of Φ itself ([`StateSpace::discretize_zoh_halvings`]).
//! Crossings are refined by safeguarded Newton (the polynomial's derivative is
//! free); the peak is the zero of `ẏ` near the largest sample.
//!
//! # Horizon and sampling bounds
//! * **Horizon (stable).** For simple poles the step response is
//!   `y(t) = y_final + Σ ρᵢ e^{pᵢ t}` with `ρᵢ = N(pᵢ)/(pᵢ D'(pᵢ))`, so for all
//!   `t ≥ T`: `|y(t) − y_final| ≤ env(T) = Σ |ρᵢ| e^{Re pᵢ T}` (monotone in T).
//!   T is first chosen with `env(T) = settling band`: no band excursion
//!   exists after T, so the settling time is exact. Beyond T the response can
//!   exceed `|y_final|` by at most the band, so when the overshoot seen on
//!   `[0, T]` is at least the band it is the supremum; otherwise T is extended
//!   to `env(T) = max(overshoot seen, 1 % of the band)` (the modal path samples
//!   on from T, the state-space path resamples), so peak and overshoot over
//!   `[0, T] ∪ {∞}` are those over all t ≥ 0 to 1 % of the band. (A lightly
//!   damped mode whose amplitude is below the band thus no longer stretches
//!   the horizon to its own decay time.) When poles cluster (relative gap
//!   below 1e-3, e.g. repeated poles) the residues are ill-conditioned, a
//!   multiplicity-aware heuristic is used instead, and the result is checked a
//!   posteriori (the last 10 % of the samples must lie within the band;
//!   otherwise the horizon is doubled, up to three times). With simple poles
//!   only the last sample has to be in the band (true by construction: the
//!   check guards rounding); asking the same 10 % of them would reject most
//!   exact horizons, since the last exit typically lies within the last 10 %.
//! * **Horizon (marginal / unstable).** Marginal: the stable part's horizon and
//!   at least 10 periods of the slowest undamped mode. Unstable: 5 time
//!   constants of the fastest unstable mode. Integrator only: 10 s.
//! * **Sampling density.** A sum of m real exponentials has at most m − 1
//!   critical points (generalized Descartes rule), so only oscillatory modes
//!   limit the spacing: every complex mode whose amplitude `|ρᵢ|` exceeds 1 % of
//!   the settling band gets ≥ 16 samples per `2π/|pᵢ|`. The scan assumes at most
//!   one critical point of y per interval; a band excursion or level crossing
//!   between two in-band samples then implies a sign change of `ẏ` in that
//!   interval, which is screened with the tangent-line bound (exact under local
//!   concavity, used with a factor-2 guard) and, if not excluded, located
//!   exactly. Oscillatory modes below 1 % of the band cannot by themselves leave
//!   the band. When `ẏ(0⁺) = 0` (relative degree ≥ 2) the response starts like
//!   `c·t^r`, where the tangent bound does not hold: the first interval is
//!   examined whenever its end slope opposes the initial direction (the sign
//!   of the first non-zero Markov parameter, from the coefficients), its
//!   critical point bracketed by halving towards 0. The spacing is at most 1/400 of the horizon sampled (on the
//!   modal path: of the first horizon up to it, of the extended one beyond);
//!   `step_info` withholds the metrics of a response that would need more than
//!   400 000 intervals (`step_response` caps its automatic grid at 20 000).
//! * **Graded grid (modal path).** The same rule applied at each time: a mode
//!   is significant at t when `|ρᵢ| e^{Re pᵢ t}` exceeds 1 % of the band, and
//!   once below it stays below, so it cannot leave the band by itself
//!   afterwards either. The grid is uniform on each of at most n/2 + 1 pieces,
//!   cut where a mode becomes insignificant, with the spacing its fastest
//!   significant mode needs (a fast, well-damped mode costs samples only while
//!   it matters). The state-space path keeps one uniform grid (one Φ).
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
//! # Cost
//! Measured with the `#[ignore]`d test `timing_of_step_info` (release build,
//! minimum over batches, shared 2-core Xeon under load ≈ 5), modal path: the
//! benchmark loops of benches/README.md take ≈ 24 µs (order 4), 43 µs
//! (order 8), 66 µs (order 12) and 39 µs (paper arm + PID2) per `step_info`
//! call, of which 3–24 µs are the pole computation (`TransferFunction::poles`);
//! the rest is mostly the ≈ 500–1000 samples (≈ 30 instructions per mode and
//! sample). The state-space path on the same loops costs 2–2.5× more at
//! order 4 and for the arm, 4× at order 8, 9× at order 10–12 (an (n+1)²
//! matrix exponential, n² per sample on a uniform grid, a stored state
//! history). Timings on the shared machine vary by up to 1.5× between runs.

use crate::model::error::{check_positive, PlantError};
use crate::model::poly::Poly;
use crate::model::ss::StateSpace;
use crate::model::tf::TransferFunction;
use crate::numerics::bracketed::{newton_bisect, NewtonBisect};
use num_complex::Complex64;
use serde::Serialize;

mod modal;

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
        if best.map_or(true, |(_, r)| ratio > r) {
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

/// The state-space path: exact ZOH sampling of the realization on a uniform grid.
fn step_info_state_space(
    ss: &StateSpace,
    s: &Setup,
    mut horizon: f64,
    undamped: Option<&[f64]>,
) -> Result<StepInfo, PlantError> {
    let (poles, amps, yf, band, stable) = (s.poles, s.amps, s.yf, s.band, s.stable);
    let sig = s.sig;
    let floor = crate::analysis::stability::axis_floor_rad_s(poles);
    let stable_modes: Vec<(Complex64, f64)> =
        poles.iter().zip(amps).filter(|(p, _)| !on_axis(**p, floor)).map(|(p, a)| (*p, *a)).collect();
    let heuristic_horizon = poles_cluster(&stable_modes);

    let intervals =
        |horizon: f64| (required_intervals(horizon, poles, amps, sig) as usize).max(MIN_INTERVALS);
    if intervals(horizon) > STEPINFO_MAX_INTERVALS {
        let reason = s.budget_reason(horizon, required_intervals(horizon, poles, amps, sig));
        return Ok(StepInfo::withheld(stable, reason, Some(yf), horizon));
    }
    let sample = |mut horizon: f64| -> Result<Trajectory, PlantError> {
        let mut attempt = 0;
        loop {
            let n_int = intervals(horizon).min(STEPINFO_MAX_INTERVALS);
            let mut traj = Trajectory::sample(ss, Input::Step, horizon / n_int as f64, n_int)?;
            traj.dir0 = s.dir0;
            // A posteriori check of the horizon (module docs): the heuristic
            // horizon of clustered poles needs its last 10 % in the band, the
            // exact one only its last sample.
            let ok = if heuristic_horizon {
                traj.tail_within(yf, band)
            } else {
                (traj.y[n_int] - yf).abs() <= band
            };
            if !stable || attempt >= 3 || ok {
                return Ok(traj);
            }
            horizon *= 2.0;
            attempt += 1;
        }
    };
    let mut traj = sample(horizon)?;
    let mut ext = traj.extrema(0, None, s.limit());
    if s.opts.exact_peak && stable && yf.is_finite() && yf != 0.0 {
        // Beyond the horizon |y − yf| ≤ envelope ≤ band: the maximum found so far
        // is the supremum unless the overshoot seen is below the band. Then
        // extend to where the envelope falls below that overshoot (at most to
        // the 1 %-of-band tail of the module docs).
        let sgn = if yf < 0.0 { -1.0 } else { 1.0 };
        let best = supremum(&ext, sgn);
        if let Some(longer) = s.peak_horizon(best.value - yf.abs(), horizon) {
            // (Within the sampling budget only; beyond it the peak can be low by
            // less than the band.)
            if intervals(longer) <= STEPINFO_MAX_INTERVALS {
                horizon = longer;
                traj = sample(horizon)?;
                ext = traj.extrema(0, None, s.limit());
            }
        }
    }
    Ok(metrics(&traj, s, undamped, &ext))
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

/// `|N(p)/(p·D'(p))|`: amplitude of the mode `e^{pt}` in the step response
/// (simple poles; non-finite for repeated ones, 0 for p = 0 by convention).
fn step_amplitudes(g: &TransferFunction, poles: &[Complex64]) -> Vec<f64> {
    let dd = g.den().derivative();
    poles
        .iter()
        .map(|&p| if p.norm() == 0.0 { 0.0 } else { (g.num().eval(p) / (p * dd.eval(p))).norm() })
        .collect()
}

/// `|N(p)/D'(p)|`: amplitude of the mode `e^{pt}` in the impulse response.
fn impulse_amplitudes(g: &TransferFunction, poles: &[Complex64]) -> Vec<f64> {
    let dd = g.den().derivative();
    poles.iter().map(|&p| (g.num().eval(p) / dd.eval(p)).norm()).collect()
}

/// Output scale for relative thresholds: `|y_final|`, or the total modal
/// amplitude when the final value is zero or infinite.
fn response_scale(yf: f64, amps: &[f64]) -> f64 {
    if yf.is_finite() && yf != 0.0 {
        return yf.abs();
    }
    let s: f64 = amps.iter().filter(|a| a.is_finite()).sum();
    if s > 0.0 {
        s
    } else {
        1.0
    }
}

/// Time span to examine (module docs): the decay horizon of the stable modes
/// down to `tail` in absolute output units, extended for undamped modes, or a
/// few time constants of the fastest unstable mode.
fn auto_horizon(poles: &[Complex64], regime: &Regime, amps: &[f64], tail: f64) -> f64 {
    let floor = crate::analysis::stability::axis_floor_rad_s(poles);
    let on_axis = |p: &Complex64| on_axis(*p, floor);
    let rhp_rate = poles.iter().filter(|p| p.re > 0.0 && !on_axis(p)).map(|p| p.re).fold(0.0, f64::max);
    if rhp_rate > 0.0 {
        return UNSTABLE_TIME_CONSTANTS / rhp_rate;
    }
    let stable: Vec<(Complex64, f64)> =
        poles.iter().zip(amps).filter(|(p, _)| !on_axis(p)).map(|(p, a)| (*p, *a)).collect();
    let mut t = decay_horizon(&stable, tail);
    let slowest_w = poles
        .iter()
        .filter(|p| on_axis(p) && !at_origin(**p, floor))
        .map(|p| p.im.abs())
        .fold(f64::INFINITY, f64::min);
    if slowest_w.is_finite() {
        t = t.max(MARGINAL_PERIODS * 2.0 * std::f64::consts::PI / slowest_w);
    }
    if t <= 0.0 || !t.is_finite() {
        t = match regime {
            Regime::Stable if !poles.is_empty() => 1.0,
            _ => DEFAULT_HORIZON_S,
        };
    }
    t
}

/// Smallest T with `Σ aᵢ e^{Re pᵢ T} ≤ tail` (all `Re pᵢ < 0`), at least one
/// time constant of the slowest mode. Clustered poles make the amplitudes
/// meaningless; then each cluster of m poles with decay rate σ and the output
/// scale `Σ finite aᵢ` gets `(ln(scale/tail) + 3(m−1))/σ`.
fn decay_horizon(stable: &[(Complex64, f64)], tail: f64) -> f64 {
    if stable.is_empty() {
        return 0.0;
    }
    // The one-time-constant floor applies to modes that matter: a mode whose
    // whole amplitude is already below `tail` cannot move the response out of
    // the band, and a nearly undamped but unexcited mode must not stretch the
    // horizon (and coarsen the grid) by orders of magnitude.
    let sigma_min = stable
        .iter()
        .filter(|(_, a)| !a.is_finite() || *a > tail)
        .map(|(p, _)| -p.re)
        .fold(f64::INFINITY, f64::min);
    let sigma_min = if sigma_min.is_finite() {
        sigma_min
    } else {
        stable.iter().map(|(p, _)| -p.re).fold(f64::INFINITY, f64::min)
    };
    if poles_cluster(stable) {
        let scale: f64 = stable.iter().map(|(_, a)| *a).filter(|a| a.is_finite()).sum::<f64>().max(tail);
        let t = (0..stable.len())
            .map(|i| ((scale / tail).ln().max(0.0) + 3.0 * cluster_size(stable, i) as f64) / -stable[i].0.re)
            .fold(0.0, f64::max);
        return t.max(1.0 / sigma_min);
    }
    let env = |t: f64| stable.iter().map(|(p, a)| a * (p.re * t).exp()).sum::<f64>();
    let n = stable.len() as f64;
    // Upper bound: every term below tail/n.
    let mut hi = stable.iter().map(|(p, a)| ((n * a / tail).ln().max(0.0)) / -p.re).fold(0.0, f64::max);
    let mut lo = 0.0;
    if env(0.0) > tail {
        // Newton on g(T) = ln(env(T)/tail) from T = 0 first: g is convex (a
        // log-sum-exp of affine functions of T) and decreasing, so every step
        // lands left of the root and the iterates rise to it, in a handful of
        // steps where bisection to 1e-6 takes ~25 envelope evaluations. The
        // bracket [lo, hi] it leaves is then already closed (or is finished by
        // the bisection below, which also covers a failed step).
        let mut t = 0.0;
        for _ in 0..30 {
            let (e, de) = stable.iter().fold((0.0, 0.0), |(e, de), (p, a)| {
                let v = a * (p.re * t).exp();
                (e + v, de + p.re * v)
            });
            let step = (e / tail).ln() * e / -de;
            if !(step.is_finite() && step >= 0.0 && t + step < hi) {
                break;
            }
            t += step;
            if env(t) <= tail {
                hi = t; // rounding: the step went past the root
                break;
            }
            lo = t;
            if step <= 1e-9 * t {
                // The root is about one step further.
                let c = t + 2.0 * step + 1e-12 * t;
                if c < hi && env(c) <= tail {
                    hi = c;
                }
                break;
            }
        }
        for _ in 0..60 {
            if hi - lo <= 1e-6 * hi {
                break;
            }
            let mid = 0.5 * (lo + hi);
            if env(mid) > tail {
                lo = mid;
            } else {
                hi = mid;
            }
        }
    } else {
        hi = 0.0;
    }
    hi.max(1.0 / sigma_min)
}

/// True when p and q are within `CLUSTER_TOL` of each other, relative to the
/// larger magnitude (squared: the cluster tests are O(n²) per call, and
/// `norm` is a careful `hypot`).
fn close_poles(p: Complex64, q: Complex64) -> bool {
    (p - q).norm_sqr() <= CLUSTER_TOL * CLUSTER_TOL * p.norm_sqr().max(q.norm_sqr())
}

/// Number of other poles within `CLUSTER_TOL` (relative) of `stable[i]`.
fn cluster_size(stable: &[(Complex64, f64)], i: usize) -> usize {
    let p = stable[i].0;
    stable.iter().enumerate().filter(|&(j, (q, _))| j != i && close_poles(p, *q)).count()
}

/// True when some poles cluster or an amplitude is not finite: the modal
/// amplitudes are then meaningless and the horizon is a heuristic.
fn poles_cluster(stable: &[(Complex64, f64)]) -> bool {
    stable.iter().any(|(_, a)| !a.is_finite())
        || (0..stable.len()).any(|i| stable[i + 1..].iter().any(|(q, _)| close_poles(stable[i].0, *q)))
}

/// Number of grid intervals over `[0, horizon]`: ≥ 16 samples per `2π/|p|` for
/// every oscillatory mode with amplitude ≥ `significant`, within
/// `MIN_INTERVALS..=MAX_INTERVALS`.
fn grid_intervals(horizon: f64, poles: &[Complex64], amps: &[f64], significant: f64) -> usize {
    (required_intervals(horizon, poles, amps, significant) as usize).clamp(MIN_INTERVALS, MAX_INTERVALS)
}

/// Intervals needed for ≥ 16 samples per period of every significant oscillatory mode.
fn required_intervals(horizon: f64, poles: &[Complex64], amps: &[f64], significant: f64) -> f64 {
    let fastest = poles
        .iter()
        .zip(amps)
        .filter(|(p, a)| p.im != 0.0 && (a.is_nan() || **a >= significant))
        .map(|(p, _)| p.norm())
        .fold(0.0, f64::max);
    (horizon * fastest * SAMPLES_PER_PERIOD / (2.0 * std::f64::consts::PI)).ceil()
}

/// `n` equal intervals over `[start, end]`, s: one piece of the graded grid.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    start: f64,
    end: f64,
    n: usize,
}

/// The graded grid of the modal path over `[t0, t1]` (module docs): piecewise
/// uniform, each piece with spacing ≤ `h_floor` and ≥ 16 samples per `2π/|p|`
/// of every oscillatory mode still significant on it, i.e. with
/// `aᵢ e^{Re pᵢ t} ≥ significant` somewhere in the piece (a NaN amplitude
/// counts as significant throughout). Returns the pieces and their total
/// number of intervals (as f64: it is checked against the budget before any
/// piece is sampled).
fn graded_grid(
    t0: f64,
    t1: f64,
    poles: &[Complex64],
    amps: &[f64],
    significant: f64,
    h_floor: f64,
) -> (Vec<Piece>, f64) {
    // (|p|, time after which the mode stays below `significant`).
    let osc: Vec<(f64, f64)> = poles
        .iter()
        .zip(amps)
        .filter(|(p, _)| p.im != 0.0)
        .map(|(p, &a)| {
            let until = if a.is_nan() || (a >= significant && p.re >= 0.0) {
                f64::INFINITY
            } else if a >= significant {
                (a / significant).ln() / -p.re
            } else {
                f64::NEG_INFINITY
            };
            (p.norm(), until)
        })
        .collect();
    let mut cuts: Vec<f64> = osc.iter().map(|o| o.1).filter(|&u| u > t0 && u < t1).collect();
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    cuts.push(t1);
    let mut pieces = Vec::with_capacity(cuts.len());
    let mut total = 0.0;
    let mut start = t0;
    for end in cuts {
        let fastest = osc.iter().filter(|o| o.1 > start).map(|o| o.0).fold(0.0, f64::max);
        let h = if fastest > 0.0 {
            h_floor.min(2.0 * std::f64::consts::PI / (SAMPLES_PER_PERIOD * fastest))
        } else {
            h_floor
        };
        let n = ((end - start) / h).ceil().max(1.0);
        total += n;
        // (`as` saturates; a piece that large is never sampled, the budget check comes first.)
        pieces.push(Piece { start, end, n: n as usize });
        start = end;
    }
    (pieces, total)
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

/// The response sampled exactly on `t_k = k·h`, with what is needed to
/// evaluate it exactly between samples.
struct Trajectory<'a> {
    ss: &'a StateSpace,
    n: usize,
    /// Input held after t = 0 (1 for the step, 0 for the impulse).
    u: f64,
    h: f64,
    n_int: usize,
    /// States, `x_k = x[k·n .. (k+1)·n]`.
    x: Vec<f64>,
    y: Vec<f64>,
    dy: Vec<f64>,
    /// `C A` and `C B u`: the slope is `ẏ = C A x + C B u`.
    ca: Vec<f64>,
    cbu: f64,
    /// Exact ZOH transitions over `h/2^j`, j = 1..=L, as (Φ_j column-major, Γ_j).
    ladder: Vec<(Vec<f64>, Vec<f64>)>,
    /// [`Sampled::initial_direction`] (set by `step_info`; 0 = unknown).
    dir0: f64,
}

/// `out = Φ x + u Γ` for a column-major n × n `phi`.
fn affine_step(phi: &[f64], gamma: &[f64], u: f64, x: &[f64], out: &mut [f64]) {
    let n = x.len();
    for (o, &g) in out.iter_mut().zip(gamma) {
        *o = u * g;
    }
    for (col, &xj) in phi.chunks_exact(n.max(1)).zip(x) {
        for (o, &pij) in out.iter_mut().zip(col) {
            *o += pij * xj;
        }
    }
}

/// `out = A x` for a column-major n × n `a`.
fn mat_vec(a: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    out.fill(0.0);
    for (col, &xj) in a.chunks_exact(n).zip(x) {
        for (o, &aij) in out.iter_mut().zip(col) {
            *o += aij * xj;
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p * q).sum()
}

impl<'a> Trajectory<'a> {
    fn sample(ss: &'a StateSpace, input: Input, h: f64, n_int: usize) -> Result<Self, PlantError> {
        let n = ss.order();
        let u = if input == Input::Step { 1.0 } else { 0.0 };
        let halvings = ss.discretize_zoh_halvings(h)?;
        let phi = halvings[0].0.as_slice();
        let gamma = halvings[0].1.as_slice();
        let c = ss.c.as_slice();
        let ca: Vec<f64> = (0..n).map(|j| dot(c, ss.a.column(j).as_slice())).collect();
        let cbu = u * dot(c, ss.b.as_slice());
        let du = u * ss.d;
        let mut x = vec![0.0; (n_int + 1) * n];
        if input == Input::Impulse {
            x[..n].copy_from_slice(ss.b.as_slice());
        }
        let mut y = Vec::with_capacity(n_int + 1);
        let mut dy = Vec::with_capacity(n_int + 1);
        for k in 0..=n_int {
            let (done, rest) = x.split_at_mut((k + 1) * n);
            let xk = &done[k * n..];
            y.push(dot(c, xk) + du);
            dy.push(dot(&ca, xk) + cbu);
            if k < n_int {
                affine_step(phi, gamma, u, xk, &mut rest[..n]);
            }
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(PlantError::Numerical { what: "time response overflowed".into() });
        }
        let col_sum = |j: usize| ss.a.column(j).iter().map(|v| v.abs()).sum::<f64>();
        let norm_m = (0..n).map(col_sum).fold(u * ss.b.iter().map(|v| v.abs()).sum::<f64>(), f64::max);
        // Dyadic levels needed so that ‖M‖₁·h/2^L ≤ TAYLOR_THETA; the
        // scaling-and-squaring stages of Φ provide them (L ≤ s by construction).
        let excess = norm_m * h / TAYLOR_THETA;
        let levels = if excess > 1.0 { excess.log2().ceil() as usize } else { 0 };
        let ladder = halvings
            .iter()
            .skip(1)
            .take(levels)
            .map(|(p, g)| (p.as_slice().to_vec(), g.as_slice().to_vec()))
            .collect();
        Ok(Trajectory { ss, n, ca, cbu, u, h, n_int, x, y, dy, ladder, dir0: 0.0 })
    }

    fn state(&self, k: usize) -> &[f64] {
        &self.x[k * self.n..(k + 1) * self.n]
    }

    /// Taylor coefficients `c_j = y^{(j)}(t)/j!` of the output at state `x`,
    /// `j = 0..TAYLOR_TERMS`, from the Krylov vectors `A^{j−1}(A x + B u)`.
    fn taylor_coeffs(&self, x: &[f64]) -> [f64; TAYLOR_TERMS + 1] {
        let n = self.n;
        let a = self.ss.a.as_slice();
        let c = self.ss.c.as_slice();
        let mut coef = [0.0; TAYLOR_TERMS + 1];
        coef[0] = dot(c, x) + self.u * self.ss.d;
        let mut v: Vec<f64> = vec![0.0; n];
        affine_step(a, self.ss.b.as_slice(), self.u, x, &mut v);
        let mut w = vec![0.0; n];
        let mut fact = 1.0;
        for (j, cj) in coef.iter_mut().enumerate().skip(1) {
            fact *= j as f64;
            *cj = dot(c, &v) / fact;
            mat_vec(a, &v, &mut w);
            std::mem::swap(&mut v, &mut w);
        }
        coef
    }

    /// [`Sampled::locate`] on the state-space trajectory: dyadic narrowing by
    /// the exact transitions over `h/2^j`, then Newton on the Taylor polynomial.
    fn locate_ss(&self, k: usize, a: f64, b: f64, a_above: bool, signal: Signal, level: f64) -> (f64, f64) {
        let mut x = self.state(k).to_vec();
        let mut lo = 0.0;
        let mut len = self.h;
        {
            let mut xm = vec![0.0; self.n];
            for (phi, gamma) in &self.ladder {
                let half = 0.5 * len;
                let mid = lo + half;
                let go_right = if mid <= a {
                    affine_step(phi, gamma, self.u, &x, &mut xm);
                    true
                } else if mid >= b {
                    false
                } else {
                    affine_step(phi, gamma, self.u, &x, &mut xm);
                    let v = self.signal_at(&xm, signal);
                    (v > level) == a_above
                };
                if go_right {
                    std::mem::swap(&mut x, &mut xm);
                    lo = mid;
                }
                len = half;
            }
        }
        let cy = self.taylor_coeffs(&x);
        let mut cf = [0.0; TAYLOR_TERMS + 1];
        match signal {
            Signal::Output => cf = cy,
            Signal::Slope => {
                for j in 0..TAYLOR_TERMS {
                    cf[j] = (j + 1) as f64 * cy[j + 1];
                }
            }
        }
        cf[0] -= level;
        let alpha = (a - lo).max(0.0);
        let beta = (b - lo).min(len);
        let tau = safeguarded_newton(&cf, alpha, beta, 4.0 * f64::EPSILON * (self.t(k) + self.h));
        (self.t(k) + lo + tau, horner(&cy, tau))
    }

    fn signal_at(&self, x: &[f64], signal: Signal) -> f64 {
        match signal {
            Signal::Output => dot(self.ss.c.as_slice(), x) + self.u * self.ss.d,
            Signal::Slope => dot(&self.ca, x) + self.cbu,
        }
    }
}

impl Sampled for Trajectory<'_> {
    fn n_int(&self) -> usize {
        self.n_int
    }

    fn t(&self, k: usize) -> f64 {
        k as f64 * self.h
    }

    fn h(&self, _k: usize) -> f64 {
        self.h
    }

    fn ys(&self) -> &[f64] {
        &self.y
    }

    fn dys(&self) -> &[f64] {
        &self.dy
    }

    fn locate(&self, k: usize, a: f64, b: f64, a_above: bool, signal: Signal, level: f64) -> (f64, f64) {
        self.locate_ss(k, a, b, a_above, signal, level)
    }

    fn horizon(&self) -> f64 {
        self.h * self.n_int as f64
    }

    fn initial_direction(&self) -> f64 {
        self.dir0
    }

    /// From the ladder's exact transition over `h/2^j` when it has that level,
    /// else from the Taylor polynomial at the start (valid there: the ladder
    /// stops where `‖M‖₁·h/2^L ≤ 1/4`).
    fn dyadic_slope(&self, j: i32) -> f64 {
        let x0 = self.state(0);
        match self.ladder.get(j as usize - 1) {
            Some((phi, gamma)) => {
                let mut x = vec![0.0; self.n];
                affine_step(phi, gamma, self.u, x0, &mut x);
                dot(&self.ca, &x) + self.cbu
            }
            None => horner_with_derivative(&self.taylor_coeffs(x0), self.h * (-j as f64).exp2()).1,
        }
    }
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

/// The modal form sampled on the graded grid (module docs).
struct ModalTrajectory<'a> {
    modal: &'a modal::Modal,
    t: Vec<f64>,
    y: Vec<f64>,
    dy: Vec<f64>,
    /// [`Sampled::initial_direction`].
    dir0: f64,
}

impl<'a> ModalTrajectory<'a> {
    /// The sample at t = 0⁺ (exact: `y = D`, `ẏ = C B`), room for `capacity`
    /// more; `dir0`: [`Sampled::initial_direction`].
    fn new(modal: &'a modal::Modal, capacity: usize, dir0: f64) -> Self {
        let (y0, dy0) = modal.initial();
        let with = |v: f64| {
            let mut out = Vec::with_capacity(capacity + 1);
            out.push(v);
            out
        };
        ModalTrajectory { modal, t: with(0.0), y: with(y0), dy: with(dy0), dir0 }
    }

    /// The sample at `t0 > 0` (from the closed form), room for `capacity` more.
    fn starting_at(modal: &'a modal::Modal, t0: f64, capacity: usize, dir0: f64) -> Self {
        let ([y0, dy0, _], _) = modal.eval(t0);
        let with = |v: f64| {
            let mut out = Vec::with_capacity(capacity + 1);
            out.push(v);
            out
        };
        ModalTrajectory { modal, t: with(t0), y: with(y0), dy: with(dy0), dir0 }
    }

    /// Samples the pieces, which continue the grid from its last sample.
    fn extend(&mut self, pieces: &[Piece]) {
        for p in pieces {
            self.modal.sample_uniform(p.start, p.end, p.n, &mut self.t, &mut self.y, &mut self.dy);
        }
    }
}

impl Sampled for ModalTrajectory<'_> {
    fn n_int(&self) -> usize {
        self.t.len() - 1
    }

    fn t(&self, k: usize) -> f64 {
        self.t[k]
    }

    fn h(&self, k: usize) -> f64 {
        self.t[k + 1] - self.t[k]
    }

    fn ys(&self) -> &[f64] {
        &self.y
    }

    fn dys(&self) -> &[f64] {
        &self.dy
    }

    /// Safeguarded Newton on the closed form (derivative: the next closed form).
    fn locate(&self, k: usize, a: f64, b: f64, _a_above: bool, signal: Signal, level: f64) -> (f64, f64) {
        let (t0, t1) = (self.t[k], self.t[k + 1]);
        let f = |t: f64| {
            let ([y, d1, d2], [e0, e1, _]) = self.modal.eval(t);
            match signal {
                Signal::Output => (y - level, d1, e0 + f64::EPSILON * level.abs()),
                Signal::Slope => (d1 - level, d2, e1 + f64::EPSILON * level.abs()),
            }
        };
        let (ta, tb) = ((t0 + a).clamp(t0, t1), (t0 + b).clamp(t0, t1));
        let t = safeguarded_newton_by(f, ta, tb, 4.0 * f64::EPSILON * t1);
        (t, self.modal.eval(t).0[0])
    }

    fn horizon(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    fn initial_direction(&self) -> f64 {
        self.dir0
    }

    fn dyadic_slope(&self, j: i32) -> f64 {
        self.modal.eval(self.t[1] * (-j as f64).exp2()).0[1]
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
mod tests {
    use super::*;

    fn tf(num: &[f64], den: &[f64]) -> TransferFunction {
        TransferFunction::new(num, den).unwrap()
    }

    fn close(a: f64, b: f64, rel: f64) -> bool {
        (a - b).abs() <= rel * b.abs().max(1e-300)
    }

    /// Bisection on an analytic function with f(a), f(b) of opposite signs.
    fn bisect(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
        let fa = f(a);
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            if (f(m) > 0.0) == (fa > 0.0) {
                a = m;
            } else {
                b = m;
            }
            if b - a < 1e-15 * b.abs().max(1.0) {
                break;
            }
        }
        0.5 * (a + b)
    }

    /// First t in (0, t_max] with f(t) ≥ 0 (fine scan then bisection).
    fn first_root(f: &dyn Fn(f64) -> f64, t_max: f64) -> f64 {
        let n = 200_000;
        let dt = t_max / n as f64;
        for i in 0..n {
            let (a, b) = (i as f64 * dt, (i + 1) as f64 * dt);
            if f(b) >= 0.0 {
                return bisect(f, a, b);
            }
        }
        panic!("no root");
    }

    /// Last t in (0, t_max] with |e(t)| = band (fine scan backward then bisection).
    fn last_exit(e: &dyn Fn(f64) -> f64, band: f64, t_max: f64) -> f64 {
        let n = 400_000;
        let dt = t_max / n as f64;
        for i in (0..n).rev() {
            let (a, b) = (i as f64 * dt, (i + 1) as f64 * dt);
            if e(a).abs() > band {
                let s = e(a).signum();
                return bisect(&|t| s * e(t) - band, a, b);
            }
        }
        0.0
    }

    #[test]
    fn given_poles_give_the_same_step_info() {
        // A closed loop T = L/(1+L) with its poles from D + N, as the design
        // evaluation passes them: the same result as computing them, and a
        // wrong count is refused.
        let l = TransferFunction::new(&[2.0, 1.0], &[1.0, 0.6, 4.0, 0.0]).unwrap();
        let t = l.unity_feedback().unwrap();
        let poles = crate::analysis::stability::closed_loop_poles(&l).unwrap();
        let opts = StepInfoOptions::default();
        assert_eq!(step_info_with_poles(&t, &opts, &poles).unwrap(), step_info_with(&t, &opts).unwrap());
        assert!(matches!(step_info_with_poles(&t, &opts, &poles[1..]), Err(PlantError::Invalid { .. })));
    }

    #[test]
    fn first_order_exact() {
        let info = step_info(&tf(&[1.0], &[1.0, 1.0])).unwrap();
        assert!(close(info.rise_time_s.unwrap(), 9f64.ln(), 1e-9), "{info:?}");
        assert!(close(info.settling_time_s.unwrap(), -(0.02f64.ln()), 1e-9), "{info:?}");
        assert_eq!(info.overshoot_pct, Some(0.0));
        assert_eq!(info.undershoot_pct, Some(0.0));
        assert_eq!(info.final_value, Some(1.0));
        assert_eq!(info.peak, Some(1.0));
        assert_eq!(info.peak_time_s, None);
        assert!(info.settles && info.not_settling_reason.is_none());
        assert!(info.horizon_s > -(0.02f64.ln()));
    }

    #[test]
    fn second_order_standard() {
        let (z, wn) = (0.5f64, 2.0f64);
        let wd = wn * (1.0 - z * z).sqrt();
        let g = tf(&[wn * wn], &[1.0, 2.0 * z * wn, wn * wn]);
        let info = step_info(&g).unwrap();
        let os = 100.0 * (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
        assert!(close(info.overshoot_pct.unwrap(), os, 1e-9), "{info:?} vs {os}");
        assert!(close(info.peak_time_s.unwrap(), std::f64::consts::PI / wd, 1e-9));
        assert!(close(info.peak.unwrap(), 1.0 + os / 100.0, 1e-9));
        // Analytic response y = 1 − e^{−ζωn t}(cos ωd t + ζ/√(1−ζ²) sin ωd t).
        let y =
            |t: f64| 1.0 - (-z * wn * t).exp() * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin());
        let ts = last_exit(&|t| y(t) - 1.0, 0.02, 20.0);
        assert!(close(info.settling_time_s.unwrap(), ts, 1e-9), "{info:?} vs {ts}");
        let tr = first_root(&|t| y(t) - 0.9, 10.0) - first_root(&|t| y(t) - 0.1, 10.0);
        assert!(close(info.rise_time_s.unwrap(), tr, 1e-9), "{info:?} vs {tr}");
        assert_eq!(info.undershoot_pct, Some(0.0));
    }

    #[test]
    fn non_minimum_phase_undershoot() {
        // (−s+1)/(s+1)²: y = 1 − e^{−t}(1 + 2t), minimum at t = 1/2.
        let info = step_info(&tf(&[-1.0, 1.0], &[1.0, 2.0, 1.0])).unwrap();
        let us = 100.0 * (2.0 * (-0.5f64).exp() - 1.0);
        assert!(close(info.undershoot_pct.unwrap(), us, 1e-9), "{info:?} vs {us}");
        assert_eq!(info.overshoot_pct, Some(0.0));
        assert_eq!(info.peak, Some(1.0));
        let y = |t: f64| 1.0 - (-t).exp() * (1.0 + 2.0 * t);
        let ts = last_exit(&|t| y(t) - 1.0, 0.02, 20.0);
        assert!(close(info.settling_time_s.unwrap(), ts, 1e-9), "{info:?} vs {ts}");
        let tr = first_root(&|t| y(t) - 0.9, 10.0) - first_root(&|t| y(t) - 0.1, 10.0);
        assert!(close(info.rise_time_s.unwrap(), tr, 1e-9), "{info:?} vs {tr}");
    }

    #[test]
    fn paper_plant_never_settles() {
        let (k, c2, c0) = (258333.33, 8809.8, 205274.0);
        let g = tf(&[k], &[1.0, 0.0, c2, 0.0, c0]);
        let info = step_info(&g).unwrap();
        assert!(!info.settles && info.settling_time_s.is_none());
        let reason = info.not_settling_reason.clone().unwrap();
        assert!(reason.contains("±j4.8335") && reason.contains("±j93.736"), "{reason}");
        let yf = k / c0;
        assert!(close(info.final_value.unwrap(), yf, 1e-15));
        assert!((1.2584..1.2586).contains(&yf));
        // y = yf [1 − (ω2² cos ω1 t − ω1² cos ω2 t)/(ω2² − ω1²)]: peak ≤ yf(2 + 2ω1²/(ω2²−ω1²)).
        let disc = (c2 * c2 - 4.0 * c0).sqrt();
        let (l1, l2) = ((c2 - disc) / 2.0, (c2 + disc) / 2.0);
        let (w1, w2) = (l1.sqrt(), l2.sqrt());
        let y = |t: f64| yf * (1.0 - (l2 * (w1 * t).cos() - l1 * (w2 * t).cos()) / (l2 - l1));
        let os = info.overshoot_pct.unwrap();
        assert!(os >= 99.9 && os <= 100.0 + 200.0 * l1 / (l2 - l1) + 1e-9, "{os}");
        let tp = info.peak_time_s.unwrap();
        assert!(close(y(tp), info.peak.unwrap(), 1e-9));
        let tr = first_root(&|t| y(t) - 0.9 * yf, 2.0) - first_root(&|t| y(t) - 0.1 * yf, 2.0);
        assert!(close(info.rise_time_s.unwrap(), tr, 1e-9), "{info:?} vs {tr}");
        assert!(info.horizon_s >= 10.0 * 2.0 * std::f64::consts::PI / w1 * 0.999);
    }

    #[test]
    fn unstable_first_order() {
        let info = step_info(&tf(&[1.0], &[1.0, -1.0])).unwrap();
        assert!(!info.settles);
        assert_eq!((info.settling_time_s, info.overshoot_pct, info.peak), (None, None, None));
        let reason = info.not_settling_reason.unwrap();
        assert!(reason.contains("unstable poles at s = 1"), "{reason}");
        assert!(close(info.horizon_s, 5.0, 1e-12));
    }

    #[test]
    fn integrator_grows() {
        let info = step_info(&tf(&[1.0], &[1.0, 0.0])).unwrap();
        assert_eq!(info.final_value, None);
        assert_eq!(info.not_settling_reason.as_deref(), Some("response grows without bound (pole at s = 0)"));
        assert!(!info.settles && info.settling_time_s.is_none());
    }

    #[test]
    fn negative_dc_gain() {
        let info = step_info(&tf(&[-2.0], &[1.0, 1.0])).unwrap();
        assert_eq!(info.final_value, Some(-2.0));
        assert!(close(info.rise_time_s.unwrap(), 9f64.ln(), 1e-9));
        assert!(close(info.settling_time_s.unwrap(), 50f64.ln(), 1e-9));
        assert_eq!((info.overshoot_pct, info.undershoot_pct), (Some(0.0), Some(0.0)));
        assert_eq!(info.peak, Some(2.0));
    }

    #[test]
    fn biproper_jumps_at_zero() {
        // (s+2)/(s+1): y = 2 − e^{−t}, y(0⁺) = 1 ≥ 10 % of 2 → t₁₀ = 0; t₉₀ = ln 5;
        // |e| = e^{−t} ≤ 0.04 → ln 25.
        let info = step_info(&tf(&[1.0, 2.0], &[1.0, 1.0])).unwrap();
        assert!(close(info.rise_time_s.unwrap(), 5f64.ln(), 1e-9), "{info:?}");
        assert!(close(info.settling_time_s.unwrap(), 25f64.ln(), 1e-9), "{info:?}");
        assert_eq!(info.overshoot_pct, Some(0.0));
    }

    #[test]
    fn stiff_loop_uses_exact_subintervals() {
        // ωn²/(s²+2ζωn s+ωn²) with a fast, insignificant real pole at −2000.
        let (z, wn) = (0.5f64, 2.0f64);
        let g = tf(
            &[wn * wn * 2000.0],
            &[1.0, 2000.0 + 2.0 * z * wn, 4000.0 * z * wn + wn * wn, 2000.0 * wn * wn],
        );
        let info = step_info(&g).unwrap();
        let reference = step_info(&tf(&[wn * wn], &[1.0, 2.0 * z * wn, wn * wn])).unwrap();
        // The fast pole shifts the times by about 1/2000 s.
        assert!((info.peak_time_s.unwrap() - reference.peak_time_s.unwrap()).abs() < 2e-3);
        assert!((info.overshoot_pct.unwrap() - reference.overshoot_pct.unwrap()).abs() < 0.05);
        // Exactness between samples: y at the located peak time has zero slope.
        let r = step_response(&g, Some(info.peak_time_s.unwrap()), Some(2)).unwrap();
        assert!(close(r.output[1], info.peak.unwrap(), 1e-12));
    }

    #[test]
    fn step_and_impulse_samples_are_exact() {
        let g = tf(&[4.0], &[1.0, 2.0, 4.0]);
        let r = step_response(&g, Some(5.0), Some(51)).unwrap();
        let wd = 3f64.sqrt();
        for (t, y) in r.time_s.iter().zip(&r.output) {
            let want = 1.0 - (-t).exp() * ((wd * t).cos() + (wd * t).sin() / wd);
            assert!((y - want).abs() < 1e-13, "{t}: {y} vs {want}");
        }
        // Impulse of (s+2)/(s+1) = δ + e^{−t}: the δ is omitted.
        let r = impulse_response(&tf(&[1.0, 2.0], &[1.0, 1.0]), Some(3.0), Some(31)).unwrap();
        for (t, y) in r.time_s.iter().zip(&r.output) {
            assert!((y - (-t).exp()).abs() < 1e-14);
        }
        let auto = impulse_response(&tf(&[1.0], &[1.0, 1.0]), None, None).unwrap();
        assert!(*auto.output.last().unwrap() < 1e-3);
        assert!(step_response(&g, Some(1.0), Some(1)).is_err());
        assert!(step_response(&tf(&[1.0, 0.0, 0.0], &[1.0, 1.0]), None, None).is_err());
    }

    #[test]
    fn static_gain_and_json_field_names() {
        let info = step_info(&TransferFunction::gain(3.0).unwrap()).unwrap();
        assert_eq!(info.rise_time_s, Some(0.0));
        assert_eq!(info.settling_time_s, Some(0.0));
        assert_eq!(info.peak, Some(3.0));
        let json = serde_json::to_value(&info).unwrap();
        for key in [
            "rise_time_s",
            "settling_time_s",
            "settles",
            "not_settling_reason",
            "overshoot_pct",
            "undershoot_pct",
            "peak",
            "peak_time_s",
            "final_value",
            "horizon_s",
        ] {
            assert!(json.get(key).is_some(), "{key}");
        }
    }

    #[test]
    fn options_are_validated() {
        let g = tf(&[1.0], &[1.0, 1.0]);
        let bad = StepInfoOptions { settling_band: 0.0, ..Default::default() };
        assert!(step_info_with(&g, &bad).is_err());
        let bad = StepInfoOptions { rise_low: 0.9, rise_high: 0.1, ..Default::default() };
        assert!(step_info_with(&g, &bad).is_err());
        let five = StepInfoOptions { settling_band: 0.05, ..Default::default() };
        let info = step_info_with(&g, &five).unwrap();
        assert!(close(info.settling_time_s.unwrap(), 20f64.ln(), 1e-9));
    }

    /// Whether `step_info` takes the modal path for `g` (its decision, replayed).
    fn uses_modal(g: &TransferFunction) -> bool {
        let poles = g.poles().unwrap();
        let yf = g.dc_gain();
        let amps = step_amplitudes(g, &poles);
        let scale = response_scale(yf, &amps);
        let horizon = auto_horizon(&poles, &classify_poles(&poles), &amps, 0.02 * scale);
        modal::Modal::new(g, &poles, yf, scale, CLUSTER_TOL, horizon).is_some()
    }

    /// The metrics of the two paths agree: times and peak to `rel` relative,
    /// percentages to `rel`·100 % of y_final; the same Nones and reasons.
    fn assert_paths_agree(name: &str, g: &TransferFunction, rel: f64) {
        let opts = StepInfoOptions::default();
        let a = step_info_by(g, &opts, Path::Auto, None).unwrap();
        let b = step_info_by(g, &opts, Path::StateSpace, None).unwrap();
        let near = |x: Option<f64>, y: Option<f64>, floor: f64| match (x, y) {
            (Some(x), Some(y)) => (x - y).abs() <= rel * x.abs().max(y.abs()).max(floor),
            (None, None) => true,
            _ => false,
        };
        let t_floor = 1e-3 * b.horizon_s;
        assert!(near(a.rise_time_s, b.rise_time_s, t_floor), "{name} rise: {a:?} vs {b:?}");
        assert!(near(a.settling_time_s, b.settling_time_s, t_floor), "{name} settling: {a:?} vs {b:?}");
        assert!(near(a.peak_time_s, b.peak_time_s, t_floor), "{name} peak time: {a:?} vs {b:?}");
        assert!(near(a.peak, b.peak, 0.0), "{name} peak: {a:?} vs {b:?}");
        assert!(near(a.overshoot_pct, b.overshoot_pct, 100.0), "{name} overshoot: {a:?} vs {b:?}");
        assert!(near(a.undershoot_pct, b.undershoot_pct, 100.0), "{name} undershoot: {a:?} vs {b:?}");
        assert_eq!(
            (a.settles, &a.not_settling_reason, a.final_value),
            (b.settles, &b.not_settling_reason, b.final_value)
        );
        // The horizons may differ (rounding at the band edge can make the
        // state-space path double it) but must cover the events.
        for i in [&a, &b] {
            let last = i.settling_time_s.unwrap_or(0.0).max(i.peak_time_s.unwrap_or(0.0));
            assert!(i.horizon_s >= last, "{name} horizon: {a:?} vs {b:?}");
        }
    }

    #[test]
    fn modal_path_agrees_with_state_space_path() {
        // Well-conditioned loops (simple, separated poles): the modal path is
        // taken, and it agrees with the independent state-space path (ZOH
        // recursion, Taylor ladder) to 1e-9.
        let mut loops = benchmark_loops();
        let (z, wn) = (0.5f64, 2.0f64);
        loops.push(("second order".into(), tf(&[wn * wn], &[1.0, 2.0 * z * wn, wn * wn])));
        loops.push(("non-minimum phase".into(), tf(&[-1.0, 2.0], &[1.0, 3.0, 2.0])));
        loops.push(("biproper".into(), tf(&[1.0, 0.5, 4.0], &[1.0, 1.0, 4.0])));
        loops.push(("negative gain".into(), tf(&[-3.0, -6.0], &[1.0, 0.4, 4.0, 1.0])));
        let arm = crate::arm::flexible_joint::FlexibleJoint::default().transfer_function().unwrap();
        loops.push(("undamped arm (marginal)".into(), arm));
        loops.push(("fast insignificant pole".into(), tf(&[8000.0], &[1.0, 2002.0, 4004.0, 8000.0])));
        for (name, g) in &loops {
            assert!(uses_modal(g), "{name}: expected the modal path");
            assert_paths_agree(name, g, 1e-9);
        }
    }

    #[test]
    fn undershoot_inside_the_first_interval() {
        // G = 1200(1 − s/50)/((s + 0.1)(s + 100)(s + 120)): relative degree 2
        // (ẏ(0⁺) = 0, ÿ(0⁺) = −1200/50 < 0), a dip of a few 1e-4 lasting ~0.05 s,
        // and a 39 s horizon whose first interval (≈ 0.1 s) contains the whole
        // dip. By hand, y = 1 + Σ rᵢ e^{pᵢ t} with rᵢ = N(pᵢ)/(pᵢ Π_{j≠i}(pᵢ − pⱼ)).
        let ps = [-0.1f64, -100.0, -120.0];
        let num = |s: f64| 1200.0 * (1.0 - s / 50.0);
        let r: Vec<f64> = (0..3)
            .map(|i| {
                let prod: f64 = (0..3).filter(|&j| j != i).map(|j| ps[i] - ps[j]).product();
                num(ps[i]) / (ps[i] * prod)
            })
            .collect();
        let dy = |t: f64| (0..3).map(|i| r[i] * ps[i] * (ps[i] * t).exp()).sum::<f64>();
        let y = |t: f64| 1.0 + (0..3).map(|i| r[i] * (ps[i] * t).exp()).sum::<f64>();
        // The minimum: ẏ < 0 just after 0, > 0 at 0.2 s.
        let t_min = bisect(&|t| dy(t), 1e-6, 0.2);
        let us = -100.0 * y(t_min);
        assert!(us > 1e-3 && t_min < 0.05, "{us} at {t_min}");
        let den = crate::model::poly::Poly::from_roots(&ps.map(|p| Complex64::new(p, 0.0)));
        let g = TransferFunction::from_polys(crate::model::poly::Poly::from_coeffs(vec![-24.0, 1200.0]), den)
            .unwrap();
        assert!(uses_modal(&g));
        for path in [Path::Auto, Path::StateSpace] {
            let info = step_info_by(&g, &StepInfoOptions::default(), path, None).unwrap();
            assert!(info.horizon_s / MIN_INTERVALS as f64 > 2.0 * t_min, "{info:?}");
            assert!(close(info.undershoot_pct.unwrap(), us, 1e-9), "{path:?}: {info:?} vs {us} at {t_min}");
        }
    }

    #[test]
    fn modal_path_agrees_on_random_loops() {
        // Random stable systems (xorshift, fixed seed): orders 1–10, real poles
        // and pairs with ζ in 0.02–1 over 0.1–100 rad/s, random zeros (either
        // half-plane), strictly proper or biproper. Wherever the modal path is
        // taken it agrees with the state-space path. (It found the first-
        // interval undershoot that both paths used to miss: see
        // `undershoot_inside_the_first_interval`.)
        let mut uniform = crate::test_util::uniform(0x9E37_79B9_7F4A_7C15);
        let (mut modal_count, mut total) = (0, 0);
        for case in 0..300 {
            let mut poles = Vec::new();
            let order = 1 + (uniform() * 10.0) as usize;
            while poles.len() < order {
                let w = 0.1 * 1000f64.powf(uniform());
                if poles.len() + 2 <= order && uniform() < 0.6 {
                    let z = 0.02 + 0.98 * uniform();
                    let wd = w * (1.0 - z * z).sqrt();
                    poles.extend([Complex64::new(-z * w, wd), Complex64::new(-z * w, -wd)]);
                } else {
                    poles.push(Complex64::new(-w, 0.0));
                }
            }
            let n_zeros = (uniform() * (order + 1) as f64) as usize;
            let zeros: Vec<Complex64> = (0..n_zeros.min(order))
                .map(|_| {
                    Complex64::new(
                        if uniform() < 0.2 { 1.0 } else { -1.0 } * 0.1 * 1000f64.powf(uniform()),
                        0.0,
                    )
                })
                .collect();
            let den = crate::model::poly::Poly::from_roots(&poles);
            let num = crate::model::poly::Poly::from_roots(&zeros);
            let k = den.constant_term() / num.constant_term();
            let g = TransferFunction::from_polys(num.scale(k), den).unwrap();
            total += 1;
            if uses_modal(&g) {
                modal_count += 1;
                assert_paths_agree(&format!("case {case}: {g}"), &g, 1e-9);
            }
        }
        // The rest fall back because the first-order bound (which adds the
        // residue errors without their cancellation) exceeds 1e-10: poles a few
        // per cent apart, residues of 10–1e6 (243 of these 300 are modal).
        assert!(modal_count * 4 >= total * 3, "modal path taken for only {modal_count} of {total}");
    }

    #[test]
    fn both_paths_share_the_realization_domain() {
        // A pole at −1e200: the realization's entries leave the double range,
        // which is an error (a clean one, tests/hardening_inputs.rs) whichever
        // path would evaluate the response.
        let g = tf(&[1.0], &[1e-200, 1.0]);
        let opts = StepInfoOptions::default();
        assert!(matches!(step_info_by(&g, &opts, Path::Auto, None), Err(PlantError::Numerical { .. })));
        assert!(matches!(step_info_by(&g, &opts, Path::StateSpace, None), Err(PlantError::Numerical { .. })));
    }

    #[test]
    fn modal_path_falls_back_on_clustered_poles() {
        // Repeated and nearly repeated poles: residues are ill-conditioned, the
        // state-space path is used (the results are those of Path::StateSpace).
        let near = |gap: f64| {
            let den = crate::model::poly::Poly::from_roots(&[
                Complex64::new(-1.0, 0.0),
                Complex64::new(-1.0 - gap, 0.0),
                Complex64::new(-2.0, 0.0),
            ]);
            let k = den.constant_term();
            TransferFunction::from_polys(crate::model::poly::Poly::constant(k), den).unwrap()
        };
        let opts = StepInfoOptions::default();
        for gap in [0.0, 1e-8, 1e-4, 5e-4] {
            let g = near(gap);
            assert!(!uses_modal(&g), "gap {gap}: expected the state-space path");
            let a = step_info_by(&g, &opts, Path::Auto, None).unwrap();
            assert_eq!(a, step_info_by(&g, &opts, Path::StateSpace, None).unwrap(), "gap {gap}");
        }
        // The repeated case against its hand derivation: 2/((s+1)²(s+2)) has
        // y = 1 − 2t e^{−t} − e^{−2t}.
        let info = step_info(&near(0.0)).unwrap();
        let y = |t: f64| 1.0 - 2.0 * t * (-t).exp() - (-2.0 * t).exp();
        let ts = last_exit(&|t| y(t) - 1.0, 0.02, 30.0);
        assert!(close(info.settling_time_s.unwrap(), ts, 1e-9), "{info:?} vs {ts}");
        let tr = first_root(&|t| y(t) - 0.9, 20.0) - first_root(&|t| y(t) - 0.1, 20.0);
        assert!(close(info.rise_time_s.unwrap(), tr, 1e-9), "{info:?} vs {tr}");
        assert_eq!(info.overshoot_pct, Some(0.0));
        // A conjugate pair close to the real axis is a cluster too.
        let g = tf(&[1.0 + 1e-8], &[1.0, 2.0, 1.0 + 1e-8]);
        assert!(!uses_modal(&g));
    }

    #[test]
    fn modal_path_with_close_poles() {
        // Poles −1 and −1.1: G = 1.1/((s+1)(s+1.1)) has, by hand,
        // y = 1 − 11 e^{−t} + 10 e^{−1.1 t} (residues that cancel at t = 0).
        let g = tf(&[1.1], &[1.0, 2.1, 1.1]);
        assert!(uses_modal(&g));
        assert_paths_agree("gap 0.1", &g, 1e-9);
        let y = |t: f64| 1.0 - 11.0 * (-t).exp() + 10.0 * (-1.1 * t).exp();
        let info = step_info(&g).unwrap();
        let ts = last_exit(&|t| y(t) - 1.0, 0.02, 30.0);
        assert!(close(info.settling_time_s.unwrap(), ts, 1e-9), "{info:?} vs {ts}");
        let tr = first_root(&|t| y(t) - 0.9, 20.0) - first_root(&|t| y(t) - 0.1, 20.0);
        assert!(close(info.rise_time_s.unwrap(), tr, 1e-9), "{info:?} vs {tr}");
        // Poles −1 and −1.01 are outside CLUSTER_TOL, but the pole error these
        // coefficients allow (≈ ε/gap) makes the residue error bound exceed
        // 1e-10 of the scale: the state-space path is used. By hand,
        // y = 1 − 101 e^{−t} + 100 e^{−1.01 t}.
        let g = tf(&[1.01], &[1.0, 2.01, 1.01]);
        assert!(!uses_modal(&g));
        let y = |t: f64| 1.0 - 101.0 * (-t).exp() + 100.0 * (-1.01 * t).exp();
        let info = step_info(&g).unwrap();
        let ts = last_exit(&|t| y(t) - 1.0, 0.02, 30.0);
        assert!(close(info.settling_time_s.unwrap(), ts, 1e-9), "{info:?} vs {ts}");
    }

    #[test]
    fn graded_grid_follows_the_significant_modes() {
        // Two oscillatory pairs: 40 rad/s decaying at 4/s with amplitude 0.1,
        // 2 rad/s at 0.5/s with 0.2; significance threshold 1e-3.
        let poles = [
            Complex64::new(-4.0, 40.0),
            Complex64::new(-4.0, -40.0),
            Complex64::new(-0.5, 2.0),
            Complex64::new(-0.5, -2.0),
            Complex64::new(-10.0, 0.0),
        ];
        let amps = [0.1, 0.1, 0.2, 0.2, 5.0];
        let (sig, floor) = (1e-3, 0.05);
        let (pieces, total) = graded_grid(0.0, 20.0, &poles, &amps, sig, floor);
        // The fast pair is significant until ln(100)/4 s, the slow one until ln(200)/0.5 s.
        let t_fast = 100f64.ln() / 4.0;
        let t_slow = 200f64.ln() / 0.5;
        assert_eq!(pieces.len(), 3, "{pieces:?}");
        assert!(close(pieces[0].end, t_fast, 1e-15) && close(pieces[1].end, t_slow, 1e-15));
        assert_eq!((pieces[0].start, pieces[2].end), (0.0, 20.0));
        let spacing = |p: &Piece| (p.end - p.start) / p.n as f64;
        let tau = 2.0 * std::f64::consts::PI;
        assert!(spacing(&pieces[0]) <= tau / (16.0 * poles[0].norm()));
        assert!(spacing(&pieces[0]) > 0.99 * tau / (16.0 * poles[0].norm()));
        assert!(spacing(&pieces[1]) <= tau / (16.0 * poles[2].norm()) && spacing(&pieces[1]) <= floor);
        assert!(spacing(&pieces[2]) <= floor && spacing(&pieces[2]) > 0.99 * floor);
        assert_eq!(total, pieces.iter().map(|p| p.n as f64).sum::<f64>());
        // A uniform grid at the fast spacing would need about 20 s / 9.8 ms.
        assert!(total < 0.25 * 20.0 / (tau / (16.0 * poles[0].norm())), "{total}");
    }

    /// The closed loops T = L/(1 + L) of the benchmarks (benches/README.md):
    /// `orderN` (a filtered PID times (N − 2)/2 modes ω ∈ {2, 5, 11, 23, 47}
    /// rad/s, ζ = 0.05) and the paper's arm at k = 31 with its PID2.
    fn benchmark_loops() -> Vec<(String, TransferFunction)> {
        use crate::model::poly::Poly;
        let mut out = Vec::new();
        for order in [4usize, 6, 8, 10, 12] {
            let mut num = Poly::from_coeffs(vec![0.01, 0.2, 0.1]);
            let mut den = Poly::from_coeffs(vec![0.01, 1.0, 0.0]);
            for &w in &[2.0, 5.0, 11.0, 23.0, 47.0][..(order - 2) / 2] {
                num = num.mul(&Poly::from_coeffs(vec![w * w]));
                den = den.mul(&Poly::from_coeffs(vec![1.0, 0.1 * w, w * w]));
            }
            let l = TransferFunction::from_polys(num, den).unwrap();
            out.push((format!("order{order}"), l.unity_feedback().unwrap()));
        }
        let [kp, ki, kd, wf, zf] = [
            0.013871943516996152,
            2.955570378225251,
            0.12835291331983378,
            41.451097430455235,
            1.0543816202157892,
        ];
        let w2 = wf * wf;
        let c = tf(&[kd * w2, kp * w2, ki * w2], &[1.0, 2.0 * zf * wf, w2, 0.0]);
        let arm = crate::arm::flexible_joint::FlexibleJoint::default().transfer_function().unwrap();
        out.push(("paper_pid2_k31".into(), c.series(&arm).unity_feedback().unwrap()));
        out
    }

    /// Timing note (run with `cargo test --release -p plant --lib timing -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn timing_of_step_info() {
        let sets: [(&str, Vec<Complex64>); 3] = [
            (
                "4th",
                vec![
                    Complex64::new(-1.0, 2.0),
                    Complex64::new(-1.0, -2.0),
                    Complex64::new(-3.0, 40.0),
                    Complex64::new(-3.0, -40.0),
                ],
            ),
            (
                "6th",
                vec![
                    Complex64::new(-0.8, 1.5),
                    Complex64::new(-0.8, -1.5),
                    Complex64::new(-2.0, 90.0),
                    Complex64::new(-2.0, -90.0),
                    Complex64::new(-150.0, 0.0),
                    Complex64::new(-0.5, 0.0),
                ],
            ),
            (
                "8th",
                vec![
                    Complex64::new(-0.8, 1.5),
                    Complex64::new(-0.8, -1.5),
                    Complex64::new(-2.0, 90.0),
                    Complex64::new(-2.0, -90.0),
                    Complex64::new(-150.0, 100.0),
                    Complex64::new(-150.0, -100.0),
                    Complex64::new(-0.5, 0.0),
                    Complex64::new(-30.0, 0.0),
                ],
            ),
        ];
        let mut all: Vec<(String, TransferFunction)> = sets
            .iter()
            .map(|(name, poles)| (format!("{name} order"), companion_from_poles(poles, 1.0)))
            .collect();
        all.extend(benchmark_loops());
        for (name, g) in &all {
            // Minimum over batches: the machine is shared, and the minimum is
            // the least perturbed estimate of the cost.
            let time = |f: &dyn Fn()| {
                let (batches, per_batch) = (30, 50);
                let mut us = f64::INFINITY;
                for _ in 0..batches {
                    let start = std::time::Instant::now();
                    for _ in 0..per_batch {
                        f();
                    }
                    us = us.min(start.elapsed().as_secs_f64() * 1e6 / per_batch as f64);
                }
                us
            };
            let info = step_info(g).unwrap();
            let total = time(&|| drop(std::hint::black_box(step_info(std::hint::black_box(g)))));
            let poles = time(&|| drop(std::hint::black_box(g.poles())));
            let opts = StepInfoOptions::default();
            let ss = time(&|| drop(std::hint::black_box(step_info_by(g, &opts, Path::StateSpace, None))));
            eprintln!(
                "{name:>16}: step_info {total:7.1} µs/call ({}), of which poles {poles:5.1} µs; \
                 state-space path {ss:7.1} µs (ts = {:.6} s, horizon {:.3} s)",
                if uses_modal(g) { "modal" } else { "state space" },
                info.settling_time_s.unwrap(),
                info.horizon_s
            );
        }
    }
}
