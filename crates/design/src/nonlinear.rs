//! Acceptance on the nonlinear arm: reference steps of the link angle on
//! eqs. 4–5 (with `sin qa` and the motor torque limit) under the designed
//! controller, judged with the MATLAB `stepinfo` definitions applied to the
//! simulated link angle qa, the final value being the reference r:
//! - settling time: the first time after which |qa − r| ≤ 2 % of |r| for good
//!   (located by linear interpolation between output samples; a response
//!   outside the band at the end of the simulated span never settles);
//! - overshoot: 100·max(0, max sign(r)·qa − |r|)/|r|, percent.
//!
//! The span simulated is three times the settling bound (at least 15 s), so
//! "for good" is judged on a tail twice as long as the bound itself.

use crate::controller::{Controller, ReferencePath};
use crate::spec::NonlinearAcceptance;
use plant::FlexibleJoint;
use plant::OdeOptions;
use serde::Serialize;

/// Relative tightening of the bounds in the optimizer's screen: five times
/// what its coarser simulation moves the metrics by (about 0.1 %).
pub const SCREEN_SLACK: f64 = 0.005;

/// Output samples of each simulation.
const SAMPLES: usize = 6000;

/// One reference step on the nonlinear arm.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NonlinearRun {
    /// Joint stiffness of the simulated arm, N·m/rad.
    pub k_nm_per_rad: f64,
    /// Payload mass of the simulated arm, kg.
    pub mass_kg: f64,
    /// Reference step of the link angle, rad.
    pub step_rad: f64,
    /// 2 % settling time of qa, seconds (None: not settled within the span).
    pub settling_time_s: Option<f64>,
    /// Overshoot of qa, percent (None: the simulation failed).
    pub overshoot_pct: Option<f64>,
    /// Peak |applied torque|, N·m.
    pub peak_torque_nm: Option<f64>,
    /// The gravity stiffness M·g·l·cos q along the move from 0 to the step
    /// (the linearizations it passes through, see
    /// [`gravity_stiffness_of_move_nm_per_rad`]): [least, largest], N·m/rad.
    pub gravity_stiffness_nm_per_rad: [f64; 2],
    /// Both bounds hold.
    pub pass: bool,
    /// Why it failed or could not be simulated.
    pub note: Option<String>,
}

/// Every run of the acceptance.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NonlinearCheck {
    /// The acceptance checked.
    pub acceptance: NonlinearAcceptance,
    /// Simulated span of each run, seconds.
    pub horizon_s: f64,
    /// One run per stiffness, mass and step, stiffness-major, then mass.
    pub runs: Vec<NonlinearRun>,
    /// Every run passes.
    pub pass: bool,
}

impl NonlinearRun {
    /// The simulated arm in words: "k = 10 N·m/rad", with ", M = 0.3 kg" when
    /// the acceptance lists masses.
    pub fn arm_label(&self, masses_listed: bool) -> String {
        self.arm_label_aligned(masses_listed, 0, 0)
    }

    /// [`Self::arm_label`] with the stiffness and the mass right-aligned in
    /// `k_width` and `m_width` characters (for tables).
    pub fn arm_label_aligned(&self, masses_listed: bool, k_width: usize, m_width: usize) -> String {
        let mut s = format!("k = {:>k_width$} N·m/rad", plant::fmt_g(self.k_nm_per_rad));
        if masses_listed {
            s.push_str(&format!(", M = {:>m_width$} kg", plant::fmt_g(self.mass_kg)));
        }
        s
    }
}

impl NonlinearCheck {
    /// The arms of the acceptance in words: "k = [10.0, 31.0, 55.0] N·m/rad",
    /// with " × M = [0.3, 1.2] kg" when it lists masses.
    pub fn arms_text(&self) -> String {
        let a = &self.acceptance;
        let mut s = format!("k = {:?} N·m/rad", a.k_nm_per_rad);
        if let Some(m) = &a.mass_kg {
            s.push_str(&format!(" × M = {m:?} kg"));
        }
        s
    }

    /// True when the acceptance lists payload masses.
    pub fn masses_listed(&self) -> bool {
        self.acceptance.mass_kg.is_some()
    }

    /// Notes, on every run whose move's gravity stiffness M·g·l·cos q leaves
    /// `checked` (the range of the models the design was checked on,
    /// N·m/rad, see [`outside_checked`]), where it went. Verdicts are
    /// unchanged: this says why a run may fail, not whether it does.
    pub fn mark_outside(&mut self, checked: (f64, f64)) {
        for run in &mut self.runs {
            if let Some(why) = outside_checked(run.gravity_stiffness_nm_per_rad, checked) {
                run.note = Some(match run.note.take() {
                    Some(n) => format!("{n}; {why}"),
                    None => why,
                });
            }
        }
    }

    /// Worst settling time over the runs, seconds (None if any never settles).
    pub fn worst_settling_s(&self) -> Option<f64> {
        self.runs.iter().try_fold(0.0_f64, |a, r| r.settling_time_s.map(|t| a.max(t)))
    }

    /// Worst overshoot over the runs, percent (None if any run failed).
    pub fn worst_overshoot_pct(&self) -> Option<f64> {
        self.runs.iter().try_fold(0.0_f64, |a, r| r.overshoot_pct.map(|o| a.max(o)))
    }
}

/// Run the acceptance for controller `c` on the arms of `acc` around `base`
/// ([`NonlinearAcceptance::arms`]: each listed stiffness and mass, the
/// acceptance's torque limit). Runs in parallel.
pub fn check_nonlinear(c: &Controller, base: &FlexibleJoint, acc: &NonlinearAcceptance) -> NonlinearCheck {
    use rayon::prelude::*;
    let horizon = (3.0 * acc.max_settling_time_s).max(15.0);
    let t_out: Vec<f64> = (0..=SAMPLES).map(|i| horizon * i as f64 / SAMPLES as f64).collect();
    let arms = acc.arms(base);
    let jobs: Vec<(&FlexibleJoint, f64)> =
        arms.iter().flat_map(|a| acc.steps_rad.iter().map(move |&r| (a, r))).collect();
    let runs: Vec<NonlinearRun> = jobs.par_iter().map(|&(arm, r)| run_one(c, arm, r, &t_out, acc)).collect();
    let pass = runs.iter().all(|r| r.pass);
    NonlinearCheck { acceptance: acc.clone(), horizon_s: horizon, runs, pass }
}

fn run_one(
    c: &Controller,
    arm: &FlexibleJoint,
    r: f64,
    t_out: &[f64],
    acc: &NonlinearAcceptance,
) -> NonlinearRun {
    let opts = OdeOptions { rtol: 1e-8, atol: 1e-10, ..Default::default() };
    let mut run = NonlinearRun {
        k_nm_per_rad: arm.k_nm_per_rad,
        mass_kg: arm.mass_kg,
        step_rad: r,
        settling_time_s: None,
        overshoot_pct: None,
        peak_torque_nm: None,
        gravity_stiffness_nm_per_rad: gravity_stiffness_of_move_nm_per_rad(arm, r),
        pass: false,
        note: None,
    };
    let traj = match simulate(c, arm, r, t_out, &opts) {
        Ok(t) => t,
        Err(e) => {
            run.note = Some(format!("simulation failed: {e}"));
            return run;
        }
    };
    let (settle, overshoot) = step_metrics(&traj.time_s, &traj.link_angle_rad, r, 0.02);
    run.settling_time_s = settle;
    run.overshoot_pct = Some(overshoot);
    run.peak_torque_nm = Some(traj.torque_nm.iter().fold(0.0_f64, |a, v| a.max(v.abs())));
    let mut why = Vec::new();
    match settle {
        None => why.push("does not settle to 2 % within the simulated span".to_string()),
        Some(t) if t > acc.max_settling_time_s => {
            why.push(format!("settles in {t:.3} s > {} s", acc.max_settling_time_s))
        }
        _ => {}
    }
    if overshoot > acc.max_overshoot_pct {
        why.push(format!("overshoot {overshoot:.2} % > {} %", acc.max_overshoot_pct));
    }
    run.pass = why.is_empty();
    if !why.is_empty() {
        run.note = Some(why.join("; "));
    }
    run
}

/// The nonlinear arm `arm` under the controller `k` for a reference step of
/// `r` rad: every channel on its measured angle, the reference through the
/// reference path.
pub fn simulate(
    k: &Controller,
    arm: &FlexibleJoint,
    r: f64,
    t_out: &[f64],
    opts: &OdeOptions,
) -> Result<plant::Trajectory, plant::PlantError> {
    match (k.as_single(), k.reference()) {
        (Some(c), _) => arm.simulate_closed_loop(c, r, t_out, opts),
        (None, ReferencePath::Error) => arm.simulate_control_law(k.feedback(), None, r, t_out, opts),
        (None, ReferencePath::Filter(cr)) => arm.simulate_control_law(k.feedback(), Some(cr), r, t_out, opts),
    }
}

/// The optimizer's screen of the acceptance: every step on each arm of the
/// acceptance (listed stiffness and mass; no step size can be left out: the
/// smallest follows the linear loop, the largest leaves it and overshoots
/// most, and one between them may settle slowest) simulated with a coarser
/// tolerance (relative 1e-5) over
/// twice the settling bound (at least 10 s) on 1500 samples, against bounds
/// tightened by [`SCREEN_SLACK`] (the coarse simulation and the sparser
/// samples move the metrics by up to ~0.1 %). Returns the sum of normalized
/// violations (0 when every screened run passes): settling (t − bound)/bound
/// (1 when it does not settle or the simulation fails) plus overshoot
/// (os − bound)/max(bound, 1). The final certification runs
/// [`check_nonlinear`] on every step with tight tolerances.
pub fn screen_nonlinear(c: &Controller, base: &FlexibleJoint, acc: &NonlinearAcceptance) -> f64 {
    let ts_max = (1.0 - SCREEN_SLACK) * acc.max_settling_time_s;
    let os_max = (1.0 - SCREEN_SLACK) * acc.max_overshoot_pct;
    let horizon = (2.0 * acc.max_settling_time_s).max(10.0);
    let n = 1500;
    let t_out: Vec<f64> = (0..=n).map(|i| horizon * i as f64 / n as f64).collect();
    let opts = OdeOptions { rtol: 1e-5, atol: 1e-7, ..Default::default() };
    use rayon::prelude::*;
    // The arms in parallel (the polish that calls this refines one point at
    // a time, so the simulations are where the cores go).
    let steps = &acc.steps_rad;
    let arms = acc.arms(base);
    let jobs: Vec<(&FlexibleJoint, f64)> =
        arms.iter().flat_map(|a| steps.iter().map(move |&r| (a, r))).collect();
    jobs.par_iter()
        .map(|&(arm, r)| {
            let Ok(traj) = simulate(c, arm, r, &t_out, &opts) else {
                return 2.0;
            };
            let (ts, os) = step_metrics(&traj.time_s, &traj.link_angle_rad, r, 0.02);
            let vt = match ts {
                Some(t) => ((t - ts_max) / ts_max).max(0.0),
                None => 1.0,
            };
            vt + ((os - os_max) / os_max.max(1.0)).max(0.0)
        })
        .sum()
}

/// The gravity stiffness M·g·l·cos q of `arm` along the move of a reference
/// step from rest at 0 to `step_rad` (every q between them, rad): [least,
/// largest], N·m/rad. Linearized about q, the arm is eq. 6 with this gravity
/// stiffness, so this is the range of linear models the move passes through,
/// whatever the response (a failing run goes further).
pub fn gravity_stiffness_of_move_nm_per_rad(arm: &FlexibleJoint, step_rad: f64) -> [f64; 2] {
    let mgl = arm.gravity_stiffness_nm_per_rad();
    let far = step_rad.abs();
    let least_cos = if far >= std::f64::consts::PI { -1.0 } else { far.cos() };
    let [a, b] = [mgl * least_cos, mgl];
    [a.min(b), a.max(b)]
}

/// Relative tolerance of [`outside_checked`].
const OUTSIDE_REL_TOL: f64 = 1e-3;

/// When the gravity stiffness range of a move `visited` ([least, largest],
/// N·m/rad) reaches more than 0.1 % beyond `checked` ((least, largest),
/// N·m/rad), where it goes, in words; else None.
pub fn outside_checked(visited: [f64; 2], checked: (f64, f64)) -> Option<String> {
    let (lo, hi) = checked;
    let tol = OUTSIDE_REL_TOL * hi.abs().max(lo.abs());
    let mut out = Vec::new();
    if visited[0] < lo - tol {
        out.push(format!("down to {}", plant::fmt_g(visited[0])));
    }
    if visited[1] > hi + tol {
        out.push(format!("up to {}", plant::fmt_g(visited[1])));
    }
    (!out.is_empty()).then(|| {
        format!(
            "the move leaves the models checked: M·g·l·cos q goes {} N·m/rad, outside {}–{} N·m/rad",
            out.join(" and "),
            plant::fmt_g(lo),
            plant::fmt_g(hi)
        )
    })
}

/// Settling time (band `band` × |r| about r, for good; None if the last
/// sample is outside) and overshoot (percent) of samples `y` at times `t`
/// of a step to `r` (module doc).
pub fn step_metrics(t: &[f64], y: &[f64], r: f64, band: f64) -> (Option<f64>, f64) {
    let tol = band * r.abs();
    let s = r.signum();
    let peak = y.iter().fold(f64::NEG_INFINITY, |a, &v| a.max(s * v));
    let overshoot = 100.0 * (peak - r.abs()).max(0.0) / r.abs();
    let outside = |v: f64| !((v - r).abs() <= tol);
    let n = y.len();
    if n == 0 || outside(y[n - 1]) {
        return (None, overshoot);
    }
    let Some(last) = (0..n).rev().find(|&i| outside(y[i])) else {
        return (Some(0.0), overshoot);
    };
    // Crossing of the band edge between samples `last` and `last + 1`.
    let (e0, e1) = ((y[last] - r).abs() - tol, (y[last + 1] - r).abs() - tol);
    let f = if e0 > e1 { e0 / (e0 - e1) } else { 0.0 };
    (Some(t[last] + f * (t[last + 1] - t[last])), overshoot)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_metrics_by_hand() {
        // y = 1 − e^{−t}: settles to 2 % at t = ln 50 (hand), no overshoot.
        let t: Vec<f64> = (0..=20000).map(|i| i as f64 * 1e-3).collect();
        let y: Vec<f64> = t.iter().map(|&t| 1.0 - (-t).exp()).collect();
        let (ts, os) = step_metrics(&t, &y, 1.0, 0.02);
        assert!((ts.unwrap() - 50f64.ln()).abs() < 1e-6, "{ts:?}");
        assert_eq!(os, 0.0);
        // A response that ends outside the band never settles.
        let (ts, _) = step_metrics(&t[..3000], &y[..3000], 1.0, 0.02);
        assert!(ts.is_none());
        // Negative step y = −(1 + 0.5·t·e^{−t}): the peak at t = 1 is 1 + 0.5/e,
        // an overshoot of 50/e % (hand), measured towards the reference's sign.
        let y2: Vec<f64> = t.iter().map(|&t| -(1.0 + 0.5 * t * (-t).exp())).collect();
        let (_, os2) = step_metrics(&t, &y2, -1.0, 0.02);
        assert!((os2 - 50.0 / std::f64::consts::E).abs() < 1e-6, "{os2}");
    }

    #[test]
    fn listed_masses_are_simulated_at_every_stiffness() {
        // PD with a second-order roll-off, stabilizing for Table 1's arm.
        let wf: f64 = 50.0;
        let c = plant::TransferFunction::new(&[0.5, 5.0], &[1.0 / (wf * wf), 2.0 * 0.5 / wf, 1.0]).unwrap();
        let c = Controller::single(c);
        let acc = NonlinearAcceptance {
            steps_rad: vec![0.5],
            k_nm_per_rad: vec![10.0, 55.0],
            mass_kg: Some(vec![0.3, 1.2]),
            ..Default::default()
        };
        assert!(acc.validate().is_ok());
        let base = FlexibleJoint::default();
        let check = check_nonlinear(&c, &base, &acc);
        let order: Vec<(f64, f64)> = check.runs.iter().map(|r| (r.k_nm_per_rad, r.mass_kg)).collect();
        assert_eq!(order, vec![(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (55.0, 1.2)]);
        // Each run is the arm with that mass: the same as an acceptance
        // without a mass list on a base plant of that mass.
        let light = FlexibleJoint { mass_kg: 0.3, ..base.clone() };
        let single = NonlinearAcceptance { mass_kg: None, k_nm_per_rad: vec![10.0], ..acc.clone() };
        let one = check_nonlinear(&c, &light, &single);
        assert_eq!(one.runs[0].overshoot_pct, check.runs[0].overshoot_pct);
        assert_eq!(one.runs[0].settling_time_s, check.runs[0].settling_time_s);
        assert_ne!(check.runs[0].overshoot_pct, check.runs[1].overshoot_pct);
        // Bad lists are refused with the field named.
        for bad in [vec![], vec![0.0], vec![f64::NAN]] {
            let e =
                NonlinearAcceptance { mass_kg: Some(bad), ..acc.clone() }.validate().unwrap_err().to_string();
            assert!(e.contains("requirements.nonlinear.mass_kg"), "{e}");
        }
    }

    #[test]
    fn a_move_leaves_the_models_checked_below_their_least_gravity_stiffness() {
        // Table 1 with M = 0.3 kg: M·g·l = 0.3·9.81·0.135; a 1 rad move passes
        // through M·g·l·cos q for q ∈ [0, 1], down to M·g·l·cos 1 (hand).
        let arm = FlexibleJoint { mass_kg: 0.3, ..FlexibleJoint::default() };
        let mgl = 0.3 * 9.81 * 0.135;
        let [lo, hi] = gravity_stiffness_of_move_nm_per_rad(&arm, 1.0);
        assert!((lo - mgl * 1f64.cos()).abs() < 1e-12 && (hi - mgl).abs() < 1e-12);
        assert_eq!(gravity_stiffness_of_move_nm_per_rad(&arm, -1.0), [lo, hi]);
        // Past π the arm passes the upright position: cos q reaches −1.
        assert!((gravity_stiffness_of_move_nm_per_rad(&arm, 4.0)[0] + mgl).abs() < 1e-12);
        // Checked on M from 0.3 to 1.2 kg at q0 = 0: the move leaves it.
        let checked = (mgl, 4.0 * mgl);
        let why = outside_checked([lo, hi], checked).expect("below the least");
        assert!(why.contains("down to 0.214665"), "{why}");
        assert!(outside_checked([mgl * (1.0 - 1e-4), hi], checked).is_none(), "within the tolerance");
        assert!(outside_checked([mgl, 5.0 * mgl], checked).unwrap().contains("up to"));
    }
}
