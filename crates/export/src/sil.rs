//! flexloop's own sampled-data simulation of an implemented law
//! ([`crate::law`], [`crate::fixed_law`]) on the nonlinear arm
//! ([`plant::SampledRun`]): a planned move and the step of its size, at
//! each arm of a move's report, with the metrics `flexloop move` prints.
//! This is the simulation generated code is held to (software in the loop).

use crate::fixed::FixedError;
use crate::fixed_law::{FixedLaw, FixedLawRun};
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

/// A running sampled-data law: the float law in some precision, or the
/// fixed-point one.
pub trait SampledController {
    /// Bumpless start at `u0_nm` (for a move: less its first feedforward).
    fn start(&mut self, u0_nm: f64, for_move: bool) -> Result<(), PlantError>;
    /// One sample of the step law to `r` rad: the limited output, N·m.
    fn step_sample(&mut self, r: f64, measured: (f64, f64)) -> Result<f64, PlantError>;
    /// Sample `k` (at `t_s`) of the move: the limited output, N·m.
    fn move_sample(&mut self, k: usize, t_s: f64, measured: (f64, f64)) -> Result<f64, PlantError>;
    /// The last output before the limit, N·m.
    fn unlimited_nm(&self) -> f64;
}

impl<T: Real> SampledController for LawRun<'_, T> {
    fn start(&mut self, u0_nm: f64, for_move: bool) -> Result<(), PlantError> {
        LawRun::start(self, u0_nm, for_move);
        Ok(())
    }
    fn step_sample(&mut self, r: f64, measured: (f64, f64)) -> Result<f64, PlantError> {
        Ok(self.update(r, measured))
    }
    fn move_sample(&mut self, _k: usize, t_s: f64, measured: (f64, f64)) -> Result<f64, PlantError> {
        Ok(self.move_update(t_s, measured))
    }
    fn unlimited_nm(&self) -> f64 {
        self.unlimited
    }
}

fn fixed_error(e: FixedError) -> PlantError {
    PlantError::Invalid { field: e.field, message: e.message }
}

impl SampledController for FixedLawRun<'_> {
    fn start(&mut self, u0_nm: f64, for_move: bool) -> Result<(), PlantError> {
        FixedLawRun::start(self, u0_nm, for_move).map_err(fixed_error)
    }
    fn step_sample(&mut self, r: f64, measured: (f64, f64)) -> Result<f64, PlantError> {
        self.update(r, measured).map_err(fixed_error)
    }
    fn move_sample(&mut self, k: usize, _t_s: f64, measured: (f64, f64)) -> Result<f64, PlantError> {
        self.move_update(k, measured).map_err(fixed_error)
    }
    fn unlimited_nm(&self) -> f64 {
        self.unlimited_nm
    }
}

/// What a run does: the law's move (from rest at its start), or a step of
/// `r` rad from rest at 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Run {
    /// The planned move the law holds, from rest at `from_rad`.
    Move {
        /// Its start angle, rad.
        from_rad: f64,
    },
    /// A step of the reference, rad.
    Step(f64),
}

/// Run `c` on `arm` at `ts_s` for `samples` samples: the run and the law's
/// output before the limit at each sample.
pub fn run(
    c: &mut dyn SampledController,
    arm: &FlexibleJoint,
    what: Run,
    ts_s: f64,
    samples: usize,
) -> Result<(SampledRun, Vec<f64>), PlantError> {
    let (x0, hold, is_move) = match what {
        Run::Move { from_rad } => {
            let (x0, hold) = rest_at(arm, from_rad);
            (x0, hold, true)
        }
        Run::Step(_) => ([0.0; 4], 0.0, false),
    };
    c.start(hold, is_move)?;
    let mut unlimited = Vec::with_capacity(samples + 1);
    let mut err = None;
    let out = arm.simulate_sampled(
        x0,
        ts_s,
        samples,
        |k, qa, qm| {
            let u = match what {
                Run::Move { .. } => c.move_sample(k, k as f64 * ts_s, (qa, qm)),
                Run::Step(r) => c.step_sample(r, (qa, qm)),
            };
            unlimited.push(c.unlimited_nm());
            u.unwrap_or_else(|e| {
                err.get_or_insert(e);
                0.0
            })
        },
        &sil_options(),
    )?;
    match err {
        Some(e) => Err(e),
        None => Ok((out, unlimited)),
    }
}

/// Settling (2 %), overshoot (%) and peak applied |τ| of a sampled run
/// towards `to` from `from`.
pub fn metrics(run: &SampledRun, from: f64, to: f64) -> (Option<f64>, f64, f64) {
    let shifted: Vec<f64> = run.link_angle_rad.iter().map(|v| v - from).collect();
    let (ts, os) = design::nonlinear::step_metrics(&run.time_s, &shifted, to - from, 0.02);
    let peak = run.torque_nm.iter().fold(0.0, |a: f64, v| a.max(v.abs()));
    (ts, os, peak)
}

/// `report`'s runs redone with the sampled law `new_run()` makes (sample
/// time `ts_s`; the move's span as the report's: the move's duration and
/// 15 s); the steps too for moves from 0.
fn sampled_report_with<'a>(
    ts_s: f64,
    new_run: impl Fn() -> Result<Box<dyn SampledController + 'a>, PlantError>,
    report: &MoveReport,
    base: &FlexibleJoint,
    acc: &MoveAcceptance,
) -> Result<MoveReport, PlantError> {
    let t = &report.trajectory;
    let span = (t.duration_s + 15.0).max(3.0 * t.duration_s);
    let samples = (span / ts_s).ceil() as usize;
    let mut out = report.clone();
    for r in &mut out.runs {
        let arm = FlexibleJoint { k_nm_per_rad: r.k_nm_per_rad, mass_kg: r.mass_kg, ..base.clone() };
        let (m, unlimited) =
            run(new_run()?.as_mut(), &arm, Run::Move { from_rad: t.from_rad }, ts_s, samples)?;
        let (ts, os, peak) = metrics(&m, t.from_rad, t.to_rad);
        r.settling_time_s = ts;
        r.overshoot_pct = os;
        r.peak_torque_nm = peak;
        let limit = arm.torque_limit_nm.unwrap_or(f64::INFINITY);
        r.saturated_s = unlimited.iter().take(samples).filter(|u| u.abs() > limit).count() as f64 * ts_s;
        r.step = None;
        if t.from_rad == 0.0 {
            let (s, _) = run(new_run()?.as_mut(), &arm, Run::Step(t.to_rad), ts_s, samples)?;
            let (settling_time_s, overshoot_pct, peak_torque_nm) = metrics(&s, 0.0, t.to_rad);
            r.step = Some(StepRun { settling_time_s, overshoot_pct, peak_torque_nm });
        }
        judge(acc, r);
    }
    out.pass = out.runs.iter().all(|r| r.pass);
    Ok(out)
}

/// `report`'s runs with the float law `law` in precision `T`.
pub fn sampled_report<T: Real>(
    law: &ImplementedLaw,
    report: &MoveReport,
    base: &FlexibleJoint,
    acc: &MoveAcceptance,
) -> Result<MoveReport, PlantError> {
    sampled_report_with(law.ts_s, || Ok(Box::new(LawRun::<T>::new(law))), report, base, acc)
}

/// `report`'s runs with the fixed-point law `f`.
pub fn sampled_report_fixed(
    f: &FixedLaw,
    report: &MoveReport,
    base: &FlexibleJoint,
    acc: &MoveAcceptance,
) -> Result<MoveReport, PlantError> {
    sampled_report_with(
        f.base.ts_s,
        || Ok(Box::new(FixedLawRun::new(f).map_err(fixed_error)?)),
        report,
        base,
        acc,
    )
}
