//! The disturbance responses of the time-response stage: the controlled
//! output y and the control input u after a unit disturbance d at t = 0,
//! the loop at rest and no reference ([`DisturbanceSignal`]: a step, or an
//! impulse, whose response is the step response of `s·(y/d)`).
//!
//! - **Settling** (`max_disturbance_settling_s`, objective
//!   `disturbance_settling`): the smallest T with |y(t) − y(∞)| ≤ band for
//!   every t ≥ T, the band [`DisturbanceBand`] absolute or a percentage of
//!   the peak max |y(t)|; y(∞) = (y/d)(0) for a step, 0 for an impulse.
//! - **Control effort** (`max_disturbance_control`): the peak |u(t)| over
//!   every t ≥ 0 of `u/d` ([`crate::controller::ClosedLoopPaths::disturbance_effort`]),
//!   exact in every mode (as `max_torque_nm`'s peak: no horizon cap).
//!
//! Every time and peak is located on the continuous response by the plant
//! crate's `stepinfo` kernel ([`plant::step_info_with_poles`], the closed-loop
//! poles of stage 1).

use super::{check, iae, ModelEvaluation};
use crate::controller::ClosedLoopPaths;
use crate::spec::{DisturbanceBand, DisturbanceSignal, Objective, Requirements};
use plant::fmt_input;
use plant::{Complex64, PlantError, Poly, TransferFunction};

/// The disturbance checks of one loop: the IAE of the step for objective
/// `disturbance_iae`; the settling of y for `max_disturbance_settling_s` or
/// objective `disturbance_settling` (over at most `cap` seconds, the peak
/// exact when `exact_peak`); the peak |u| for `max_disturbance_control`.
pub(super) fn disturbance_checks(
    ev: &mut ModelEvaluation,
    paths: &ClosedLoopPaths,
    req: &Requirements,
    objective: Objective,
    exact_peak: bool,
    cap: Option<f64>,
) -> Result<(), PlantError> {
    if objective == Objective::DisturbanceIae {
        ev.disturbance_iae = Some(iae(&paths.disturbance, 0.0)?);
    }
    let signal = req.disturbance_signal;
    if req.max_disturbance_settling_s.is_some() || objective == Objective::DisturbanceSettling {
        let y = disturbance_response(&paths.disturbance, signal, "y/d")?;
        let s = disturbance_settling(&y, &ev.closed_loop_poles, req.disturbance_band(), cap, exact_peak)?;
        ev.disturbance_peak_rad = s.peak;
        ev.disturbance_settling_s = s.settling_s;
        ev.disturbance_settling_upper_bound_s = s.upper_bound_s;
        if let Some(tmax) = req.max_disturbance_settling_s {
            let v = s.settling_s.or(s.upper_bound_s);
            let mut ck = check(
                "max_disturbance_settling_s",
                format!("≤ {} s {} {}", fmt_input(tmax), band_text(req), signal_text(signal)),
                s.settling_s,
                v.map_or(1.0, |v| (v - tmax) / tmax),
            );
            if s.settling_s.is_none() {
                ck.note = Some(match s.upper_bound_s {
                    Some(b) => format!("settles after the {b:.3} s examined"),
                    None => "never settles".into(),
                });
            }
            ev.checks.push(ck);
        }
    }
    if let Some(umax) = req.max_disturbance_control {
        let u = disturbance_response(&paths.disturbance_effort, signal, "u/d")?;
        let peak = exact_peak_abs(&u, &ev.closed_loop_poles)?;
        ev.disturbance_control_peak = peak;
        let mut ck = check(
            "max_disturbance_control",
            format!("≤ {} (peak |u|, controller-output units) {}", fmt_input(umax), signal_text(signal)),
            peak,
            peak.map_or(1.0, |v| (v - umax) / umax),
        );
        if peak.is_none() {
            ck.note = Some("the control input does not settle: no finite peak".into());
        }
        ev.checks.push(ck);
    }
    Ok(())
}

/// The band of the settling requirement, in words.
fn band_text(req: &Requirements) -> String {
    match req.disturbance_band() {
        DisturbanceBand::PercentOfPeak(p) => format!("to {} % of the peak", fmt_input(p)),
        DisturbanceBand::Absolute(b) => format!("to |y − y(∞)| ≤ {} (output units)", fmt_input(b)),
    }
}

/// The disturbance, in words (the step's wording is the arm's, as before).
fn signal_text(signal: DisturbanceSignal) -> &'static str {
    match signal {
        DisturbanceSignal::Step => "after a load-torque step",
        DisturbanceSignal::Impulse => "after a unit disturbance impulse",
    }
}

/// The transfer function whose step response is the response of `h` to
/// `signal`: `h` itself for a step, `s·h` for an impulse (the impulse
/// response of a strictly proper `h`, for t > 0; `what` names `h` in the
/// error otherwise, under the field `requirements.disturbance_signal`).
pub fn disturbance_response(
    h: &TransferFunction,
    signal: DisturbanceSignal,
    what: &str,
) -> Result<TransferFunction, PlantError> {
    match signal {
        DisturbanceSignal::Step => Ok(h.clone()),
        DisturbanceSignal::Impulse if h.is_strictly_proper() => {
            TransferFunction::from_polys(h.num().mul(&Poly::from_coeffs(vec![1.0, 0.0])), h.den().clone())
        }
        DisturbanceSignal::Impulse => Err(PlantError::Invalid {
            field: "requirements.disturbance_signal".into(),
            message: format!(
                "\"impulse\" needs a strictly proper {what} (numerator degree {} is not below the \
                 denominator's {}): the impulse would reach the output through the feedthrough",
                h.num().degree(),
                h.den().degree()
            ),
        }),
    }
}

/// The settling of one disturbance response ([`disturbance_settling`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Settling {
    /// Peak max |y(t)|, output units per unit of d (None: not computed).
    pub(super) peak: Option<f64>,
    /// Settling time, s (None: never settles, or withheld: see `upper_bound_s`).
    pub(super) settling_s: Option<f64>,
    /// Upper bound on the settling time when a horizon cap or the sampling
    /// budget withheld the exact time, s.
    pub(super) upper_bound_s: Option<f64>,
}

/// Settling of the disturbance response `y` (the step response of the
/// transfer function given; poles `poles`) to `band`.
///
/// A percentage band takes two passes: the peak max |y| (exact over all t
/// when `exact_peak`, else over the first settling horizon, which for a
/// response peaking early and decaying to its final value is the same to
/// within that pass's band), then the first time after which |y − y(∞)| ≤
/// the percentage of that peak for good, the band in output units. An
/// absolute band takes one pass, giving both. The horizon is capped at `cap`
/// seconds; a time withheld by the cap comes with its upper bound.
pub(super) fn disturbance_settling(
    y: &TransferFunction,
    poles: &[Complex64],
    band: DisturbanceBand,
    cap: Option<f64>,
    exact_peak: bool,
) -> Result<Settling, PlantError> {
    let bound_of = |i: &plant::StepInfo| (i.settling_time_s.is_none() && i.settles).then_some(i.horizon_s);
    let pct = match band {
        DisturbanceBand::Absolute(b) => {
            let o = plant::StepInfoOptions {
                max_horizon_s: cap,
                exact_peak,
                absolute_band: Some(b),
                ..Default::default()
            };
            let i = plant::step_info_with_poles(y, &o, poles)?;
            let peak = i.peak.filter(|p| p.is_finite());
            return Ok(Settling { peak, settling_s: i.settling_time_s, upper_bound_s: bound_of(&i) });
        }
        DisturbanceBand::PercentOfPeak(p) => p,
    };
    let first = plant::StepInfoOptions { max_horizon_s: cap, exact_peak, ..Default::default() };
    let i1 = plant::step_info_with_poles(y, &first, poles)?;
    let Some(peak) = i1.peak.filter(|p| *p > 0.0 && p.is_finite()) else {
        let bound = if i1.settles { Some(i1.horizon_s) } else { None };
        return Ok(Settling { peak: None, settling_s: None, upper_bound_s: bound });
    };
    let second = plant::StepInfoOptions {
        max_horizon_s: cap,
        exact_peak: false,
        absolute_band: Some(pct / 100.0 * peak),
        ..Default::default()
    };
    let i2 = plant::step_info_with_poles(y, &second, poles)?;
    Ok(Settling { peak: Some(peak), settling_s: i2.settling_time_s, upper_bound_s: bound_of(&i2) })
}

/// sup over t ≥ 0 of |step response of `g`| (poles `poles`), exact
/// ([`plant::StepInfoOptions::exact_peak`], no horizon cap); None when the
/// response does not settle (unstable or marginal loop) or is not computed.
pub(super) fn exact_peak_abs(g: &TransferFunction, poles: &[Complex64]) -> Result<Option<f64>, PlantError> {
    let i = plant::step_info_with_poles(g, &plant::StepInfoOptions::default(), poles)?;
    Ok(i.peak.filter(|p| p.is_finite() && i.settles))
}
