//! Long horizons (parent module docs): a stable response whose exact
//! horizon needs more than the sampling budget, evaluated on a head window
//! from 0 and a tail window before the envelope horizon of the same modal
//! response.

use super::events::{supremum, Sampled};
use super::horizon::{graded_grid, Piece};
use super::metrics::{metrics, StepInfo};
use super::modal::{self, ModalTrajectory};
use super::{Setup, MIN_INTERVALS};
use crate::model::error::PlantError;

/// The modal form's accuracy for [`step_info_modal_windows`], relative to the
/// 1e-10 of the full scan.
pub(super) const WINDOW_TOL_FACTOR: f64 = 100.0;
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
pub(super) fn step_info_modal_windows(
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
