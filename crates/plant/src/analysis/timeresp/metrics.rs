//! The step-response metrics of MATLAB `stepinfo` (module docs of the
//! parent, "Definitions"): the result type [`StepInfo`], its thresholds
//! [`StepInfoOptions`], and the metrics read off a sampled response by its
//! event scans (rise time from the first level crossings, settling time from
//! the last band exit, overshoot, undershoot and the peak from the extrema).

use super::classification::undamped_reason;
use super::events::{supremum, Extremum, Sampled};
use super::Setup;
use crate::model::error::{check_positive, PlantError};
use serde::Serialize;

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

/// Thresholds of [`step_info_with`](super::step_info_with), as fractions (MATLAB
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
    /// Make peak and overshoot exact over all t ≥ 0 (default true; for a
    /// final value of 0 — a disturbance or impulse response — the peak
    /// `max |y|`, over both signs). When false, they are the maxima over the
    /// settling horizon only (they can be low by at most the settling band)
    /// and the response is never resampled for them: for optimizers that use
    /// only the settling time.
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
    pub(super) fn withheld(
        settles: bool,
        reason: String,
        final_value: Option<f64>,
        horizon_s: f64,
    ) -> StepInfo {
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
    pub(super) fn validate(&self) -> Result<(), PlantError> {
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

/// The metrics from a sampled response and its [`Sampled::extrema`] `ext`.
pub(super) fn metrics(
    traj: &impl Sampled,
    s: &Setup,
    undamped: Option<&[f64]>,
    ext: &[Extremum; 2],
) -> StepInfo {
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
