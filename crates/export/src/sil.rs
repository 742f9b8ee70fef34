//! flexloop's own sampled-data simulation of an implemented law
//! ([`crate::law`]) on the nonlinear arm ([`plant::SampledRun`]): a planned
//! move and the step of its size, at each arm of a move's report, with the
//! metrics `flexloop move` prints. This is the simulation generated code is
//! held to (software in the loop).

use crate::law::{ImplementedLaw, LawRun};
use crate::sos::Real;
use design::moves::{judge, MoveAcceptance, MoveReport, StepRun};
use plant::{FlexibleJoint, OdeOptions, PlantError, SampledRun};

/// Solver tolerances between samples.
pub fn sil_options() -> OdeOptions {
    OdeOptions { rtol: 1e-9, atol: 1e-11, max_steps: 2_000_000, ..Default::default() }
}

/// The arm at rest at `q0` rad (the spring holding it against gravity):
/// `[q0, 0, q0 + M·g·l·sin q0 / k, 0]`, and the torque that holds it, N·m.
pub fn rest_at(arm: &FlexibleJoint, q0: f64) -> ([f64; 4], f64) {
    let hold = arm.gravity_stiffness_nm_per_rad() * q0.sin();
    ([q0, 0.0, q0 + hold / arm.k_nm_per_rad, 0.0], hold)
}

/// The planned move of `law` (which holds it) on `arm` for `samples`
/// samples, started bumplessly at rest at the move's start.
pub fn move_run<T: Real>(
    law: &ImplementedLaw,
    arm: &FlexibleJoint,
    samples: usize,
) -> Result<SampledRun, PlantError> {
    move_run_unlimited::<T>(law, arm, samples).map(|(r, _)| r)
}

/// As [`move_run`], with the law's output before the limit at each sample.
pub fn move_run_unlimited<T: Real>(
    law: &ImplementedLaw,
    arm: &FlexibleJoint,
    samples: usize,
) -> Result<(SampledRun, Vec<f64>), PlantError> {
    let plan = law.motion.as_ref().ok_or_else(|| PlantError::Invalid {
        field: "move".into(),
        message: "the law holds no planned move".into(),
    })?;
    let (x0, hold) = rest_at(arm, plan.trajectory.from_rad);
    let mut run = LawRun::<T>::new(law);
    run.start(hold, true);
    let ts = law.ts_s;
    let mut unlimited = Vec::with_capacity(samples + 1);
    let out = arm.simulate_sampled(
        x0,
        ts,
        samples,
        |k, qa, qm| {
            let u = run.move_update(k as f64 * ts, (qa, qm));
            unlimited.push(run.unlimited);
            u
        },
        &sil_options(),
    )?;
    Ok((out, unlimited))
}

/// A step of `r` rad from rest at 0 through the law's reference path.
pub fn step_run<T: Real>(
    law: &ImplementedLaw,
    arm: &FlexibleJoint,
    r: f64,
    samples: usize,
) -> Result<SampledRun, PlantError> {
    let mut run = LawRun::<T>::new(law);
    arm.simulate_sampled([0.0; 4], law.ts_s, samples, |_, qa, qm| run.update(r, (qa, qm)), &sil_options())
}

/// Settling (2 %), overshoot (%) and peak applied |τ| of a sampled run
/// towards `to` from `from`.
pub fn metrics(run: &SampledRun, from: f64, to: f64) -> (Option<f64>, f64, f64) {
    let shifted: Vec<f64> = run.link_angle_rad.iter().map(|v| v - from).collect();
    let (ts, os) = design::nonlinear::step_metrics(&run.time_s, &shifted, to - from, 0.02);
    let peak = run.torque_nm.iter().fold(0.0, |a: f64, v| a.max(v.abs()));
    (ts, os, peak)
}

/// `report`'s runs redone with the sampled law `law` in precision `T` (the
/// move's span as the report's: the move's duration and 15 s); the steps
/// too for moves from 0.
pub fn sampled_report<T: Real>(
    law: &ImplementedLaw,
    report: &MoveReport,
    base: &FlexibleJoint,
    acc: &MoveAcceptance,
) -> Result<MoveReport, PlantError> {
    let t = &report.trajectory;
    let span = (t.duration_s + 15.0).max(3.0 * t.duration_s);
    let samples = (span / law.ts_s).ceil() as usize;
    let mut out = report.clone();
    for run in &mut out.runs {
        let arm = FlexibleJoint { k_nm_per_rad: run.k_nm_per_rad, mass_kg: run.mass_kg, ..base.clone() };
        let (m, unlimited) = move_run_unlimited::<T>(law, &arm, samples)?;
        let (ts, os, peak) = metrics(&m, t.from_rad, t.to_rad);
        run.settling_time_s = ts;
        run.overshoot_pct = os;
        run.peak_torque_nm = peak;
        let limit = arm.torque_limit_nm.unwrap_or(f64::INFINITY);
        run.saturated_s =
            unlimited.iter().take(samples).filter(|u| u.abs() > limit).count() as f64 * law.ts_s;
        run.step = None;
        if t.from_rad == 0.0 {
            let s = step_run::<T>(law, &arm, t.to_rad, samples)?;
            let (settling_time_s, overshoot_pct, peak_torque_nm) = metrics(&s, 0.0, t.to_rad);
            run.step = Some(StepRun { settling_time_s, overshoot_pct, peak_torque_nm });
        }
        judge(acc, run);
    }
    out.pass = out.runs.iter().all(|r| r.pass);
    Ok(out)
}

/// [`sampled_report`] for the fixed-point law `f`.
pub fn sampled_report_fixed(
    f: &crate::fixed_law::FixedLaw,
    report: &MoveReport,
    base: &FlexibleJoint,
    acc: &MoveAcceptance,
) -> Result<MoveReport, PlantError> {
    use crate::fixed_law::FixedLawRun;
    let law = &f.base;
    let bad = |e: crate::fixed::FixedError| PlantError::Invalid { field: e.field, message: e.message };
    let t = &report.trajectory;
    let span = (t.duration_s + 15.0).max(3.0 * t.duration_s);
    let samples = (span / law.ts_s).ceil() as usize;
    let mut out = report.clone();
    for run in &mut out.runs {
        let arm = FlexibleJoint { k_nm_per_rad: run.k_nm_per_rad, mass_kg: run.mass_kg, ..base.clone() };
        let (x0, hold) = rest_at(&arm, t.from_rad);
        let mut r = FixedLawRun::new(f).map_err(bad)?;
        r.start(hold, true).map_err(bad)?;
        let mut unlimited = Vec::with_capacity(samples + 1);
        let mut err = None;
        let m = arm.simulate_sampled(
            x0,
            law.ts_s,
            samples,
            |k, qa, qm| {
                let u = r.move_update(k, (qa, qm)).unwrap_or_else(|e| {
                    err.get_or_insert(e);
                    0.0
                });
                unlimited.push(r.unlimited_nm);
                u
            },
            &sil_options(),
        )?;
        if let Some(e) = err {
            return Err(bad(e));
        }
        let (ts, os, peak) = metrics(&m, t.from_rad, t.to_rad);
        run.settling_time_s = ts;
        run.overshoot_pct = os;
        run.peak_torque_nm = peak;
        let limit = arm.torque_limit_nm.unwrap_or(f64::INFINITY);
        run.saturated_s =
            unlimited.iter().take(samples).filter(|u| u.abs() > limit).count() as f64 * law.ts_s;
        run.step = None;
        if t.from_rad == 0.0 {
            let mut r = FixedLawRun::new(f).map_err(bad)?;
            r.start(0.0, false).map_err(bad)?;
            let mut err = None;
            let sr = arm.simulate_sampled(
                [0.0; 4],
                law.ts_s,
                samples,
                |_, qa, qm| {
                    r.update(t.to_rad, (qa, qm)).unwrap_or_else(|e| {
                        err.get_or_insert(e);
                        0.0
                    })
                },
                &sil_options(),
            )?;
            if let Some(e) = err {
                return Err(bad(e));
            }
            let (settling_time_s, overshoot_pct, peak_torque_nm) = metrics(&sr, 0.0, t.to_rad);
            run.step = Some(StepRun { settling_time_s, overshoot_pct, peak_torque_nm });
        }
        judge(acc, run);
    }
    out.pass = out.runs.iter().all(|r| r.pass);
    Ok(out)
}
