//! The `stepinfo` entry points and the choice of evaluation: the pole
//! regime, the stiff (two-scale) split, the modal path on the graded grid,
//! the two-window evaluation of long horizons and the state-space path
//! (parent module docs, "Method", "Stiff systems", "Long horizons").

use super::classification::{classify_poles, format_pole, on_axis, Regime};
use super::events::{initial_direction, Sampled};
use super::horizon::{
    auto_horizon, close_poles, graded_grid, required_intervals, response_scale, step_amplitudes,
};
use super::long_horizon::{step_info_modal_windows, WINDOW_TOL_FACTOR};
use super::metrics::{metrics, StepInfo, StepInfoOptions};
use super::modal::{self, ModalTrajectory};
use super::state_space::step_info_state_space;
use super::{Setup, CLUSTER_TOL, MIN_INTERVALS, SIGNIFICANT_FRACTION, STEPINFO_MAX_INTERVALS, STIFF_GAP};
use crate::model::error::PlantError;
use crate::model::poly::Poly;
use crate::model::ss::StateSpace;
use crate::model::tf::TransferFunction;
use num_complex::Complex64;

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
pub(super) enum Path {
    /// The modal form when it is accurate ([`modal::Modal::new`]), else the
    /// state-space realization.
    Auto,
    /// Always the state-space realization (tests compare the two).
    #[cfg(test)]
    StateSpace,
}

pub(super) fn step_info_by(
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
    if s.opts.exact_peak && s.stable && s.yf.is_finite() {
        // As in the state-space path, but the samples up to the first horizon
        // are kept and only the extension is scanned.
        if let Some(longer) = s.peak_horizon(s.peak_excess(&ext), horizon) {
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
