//! The convex-concave procedure for one fixed filter (Hast et al. 2013,
//! §III–IV): phase 1 and phase 2, the stable step, and the grid refinement
//! after the exact check.

use super::affine_loop::{loop_coeffs, pid_filter_tf};
use super::error::ConvexError;
use super::exact_check::{exact_check, unstable_pole_freqs};
use super::grid::{add_points, densify_controller_zeros, design_grid, finish_grid, resonances};
use super::result::ConvexPidResult;
use super::socp::{solve_socp_active, violations, Spec};
use super::specification::{forbidden_disk, ConvexPidSettings};
use plant::Stability;
use plant::TransferFunction;
use std::time::Instant;

/// Number of grid-refinement rounds after an exact check finds a violation
/// between grid points.
pub const MAX_REFINEMENTS: usize = 6;

fn validate(plants: &[TransferFunction], wf: f64, zf: f64, s: &ConvexPidSettings) -> Result<(), ConvexError> {
    let inv =
        |field: &str, message: &str| ConvexError::Invalid { field: field.into(), message: message.into() };
    if plants.is_empty() {
        return Err(inv("plants", "the model set is empty"));
    }
    for (i, g) in plants.iter().enumerate() {
        if !g.is_proper() {
            return Err(inv(&format!("plants[{i}]"), "the plant must be proper"));
        }
    }
    if !(wf.is_finite() && wf > 0.0) {
        return Err(inv("wf_rad_s", "must be finite and > 0"));
    }
    if !(zf.is_finite() && zf > 0.0) {
        return Err(inv("zf", "must be finite and > 0"));
    }
    if !(s.ms_max.is_finite() && s.ms_max > 0.0) {
        return Err(inv("ms_max", "must be finite and > 0"));
    }
    if !(s.mt_max > 0.0) {
        return Err(inv("mt_max", "must be > 0 (infinity disables it)"));
    }
    if let Some(g) = s.gm_db {
        if !(g.is_finite() && g >= 0.0) {
            return Err(inv("gm_db", "must be finite and ≥ 0"));
        }
    }
    if let Some(p) = s.pm_deg {
        if !(p.is_finite() && (0.0..180.0).contains(&p)) {
            return Err(inv("pm_deg", "must be in [0, 180)"));
        }
    }
    if let Some(n) = s.max_noise_gain {
        if !(n.is_finite() && n > 0.0) {
            return Err(inv("max_noise_gain", "must be finite and > 0"));
        }
    }
    if !(s.tol.is_finite() && s.tol > 0.0) {
        return Err(inv("tol", "must be finite and > 0"));
    }
    if s.max_iterations == 0 {
        return Err(inv("max_iterations", "must be ≥ 1"));
    }
    Ok(())
}

/// Design the PID gains for a fixed filter (ωf rad/s, ζf) by the
/// convex-concave procedure of Hast et al. (2013), starting from `x0 =
/// [Kp, Ki, Kd]`, which must stabilize every plant exactly (Ki > 0 is needed:
/// with Ki = 0 the controller zero cancels its own integrator and the exact
/// check reports the loop marginal). Maximizes Ki subject to the gridded
/// specification of `s` and Kp, Ki, Kd ≥ 0.
///
/// Returns Ok with `within_constraints = false` when the iteration ends on a
/// point that the exact checks do not confirm; returns Err when the SOCP fails or
/// phase 1 cannot reach the specification.
pub fn design_pid_fixed_filter(
    plants: &[TransferFunction],
    wf_rad_s: f64,
    zf: f64,
    x0: [f64; 3],
    s: &ConvexPidSettings,
) -> Result<ConvexPidResult, ConvexError> {
    let start = Instant::now();
    validate(plants, wf_rad_s, zf, s)?;
    let kd_max = check_initial_point(plants, wf_rad_s, zf, x0, s)?;
    let sp = Spec {
        inv_ms: 1.0 / s.ms_max,
        mt: if s.mt_max.is_finite() { Some(s.mt_max) } else { None },
        disk: forbidden_disk(s.gm_db, s.pm_deg),
        kd_max,
    };
    let res = resonances(plants)?;
    let grid = design_grid(plants, wf_rad_s, s.grid_points)?;
    let mut it = Iteration {
        plants,
        wf: wf_rad_s,
        zf,
        sp,
        res,
        grid,
        x: x0,
        iterations: 0,
        solver_time: 0.0,
        stalled_phase1: 0,
        last_slack: f64::INFINITY,
    };
    let mut round = 0usize;
    let (converged, checks) = loop {
        let converged = it.run(s)?;
        let (checks, bad) = exact_check(plants, it.x, wf_rad_s, zf, s)?;
        let all_ok = checks.iter().all(|m| m.within_constraints);
        if all_ok || round >= MAX_REFINEMENTS || it.iterations >= s.max_iterations {
            break (converged, checks);
        }
        // Refine the grid at the frequencies where the exact check failed.
        round += 1;
        let before = it.grid.len();
        for w in bad {
            add_points(&mut it.grid, w);
        }
        finish_grid(&mut it.grid, &it.res);
        if it.grid.len() == before {
            break (converged, checks);
        }
    };
    let per_model_stable: Vec<bool> = checks.iter().map(|m| m.stability == Stability::Stable).collect();
    let within_constraints = checks.iter().all(|m| m.within_constraints);
    Ok(ConvexPidResult {
        kp: it.x[0],
        ki: it.x[1],
        kd: it.x[2],
        wf_rad_s,
        zf,
        iterations: it.iterations,
        solver_time_s: it.solver_time,
        wall_time_s: start.elapsed().as_secs_f64(),
        converged,
        per_model_stable,
        per_model: checks,
        within_constraints,
        grid_size: it.grid.len(),
    })
}

/// Check the initial point `x0` (finite gains ≥ 0, Kd within the noise
/// bound, every loop clearly stable: `plant::closed_loop_clearly_stable`); returns the Kd bound implied by
/// `max_noise_gain` (Kd·ωf² ≤ it).
fn check_initial_point(
    plants: &[TransferFunction],
    wf_rad_s: f64,
    zf: f64,
    x0: [f64; 3],
    s: &ConvexPidSettings,
) -> Result<Option<f64>, ConvexError> {
    if x0.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(ConvexError::Invalid {
            field: "x0".into(),
            message: "gains must be finite and ≥ 0".into(),
        });
    }
    let kd_max = s.max_noise_gain.map(|n| n / (wf_rad_s * wf_rad_s));
    if let Some(kdm) = kd_max {
        if x0[2] > kdm {
            return Err(ConvexError::Invalid {
                field: "x0".into(),
                message: "the initial Kd violates max_noise_gain".into(),
            });
        }
    }
    let c0 = pid_filter_tf(x0, wf_rad_s, zf)?;
    for (i, g) in plants.iter().enumerate() {
        if !plant::closed_loop_clearly_stable(&c0.series(g))? {
            return Err(ConvexError::InitialPointNotStabilizing { model: i });
        }
    }
    Ok(kd_max)
}

/// The state of the convex-concave procedure for one filter: the current
/// iterate, the frequency grid, and the phase-1 progress.
struct Iteration<'a> {
    plants: &'a [TransferFunction],
    wf: f64,
    zf: f64,
    sp: Spec,
    /// The plants' lightly damped poles ([`resonances`]): frequency, rad/s,
    /// and whether the pole is on the jω axis.
    res: Vec<(f64, bool)>,
    grid: Vec<f64>,
    /// Current [Kp, Ki, Kd].
    x: [f64; 3],
    /// SOCP solves so far.
    iterations: usize,
    /// Solver time so far, seconds.
    solver_time: f64,
    /// Consecutive phase-1 steps without slack progress.
    stalled_phase1: usize,
    last_slack: f64,
}

impl Iteration<'_> {
    /// Convex-concave steps on the current grid until Ki changes by less
    /// than `tol` relative (true), the solver fails after progress or no
    /// stable step is found, or the SOCP budget ends (false).
    fn run(&mut self, s: &ConvexPidSettings) -> Result<bool, ConvexError> {
        // Phase-1 slacks must beat the spec by this much before phase 2 starts.
        let d1 = 1e-3 * self.sp.inv_ms;
        let d2 = 1e-3;
        while self.iterations < s.max_iterations {
            // The grid of this iteration: base grid plus points around the
            // controller's zero pair, where a near-cancellation of a plant
            // mode could otherwise slip between grid points.
            let mut g_it = self.grid.clone();
            densify_controller_zeros(&mut g_it, &self.x, &self.res);
            let coeffs = loop_coeffs(self.plants, self.wf, self.zf, &g_it);
            let (v1, v2) = violations(&coeffs, &self.x, &self.sp);
            // Residual violations at solver accuracy do not need phase 1.
            let phase1 = v1 > 1e-7 || v2 > 1e-7;
            if phase1 {
                self.phase1_progress(v1, v2)?;
            }
            self.iterations += 1;
            let slack = if phase1 {
                // t1 ≤ current |S|-row violation < 1/Ms keeps −1 excluded.
                Some((v1.max(0.0) + 1e-9, v2.max(0.0) + 1e-9, -d1, -d2))
            } else {
                None
            };
            let out = match solve_socp_active(&coeffs, &self.x, &self.sp, slack, self.iterations) {
                Ok(o) => o,
                // A numerical failure after progress: keep the last iterate.
                Err(_) if !phase1 && self.iterations > 1 => return Ok(false),
                Err(e) => return Err(e),
            };
            self.solver_time += out.time;
            let xn = [out.x[0].max(0.0), out.x[1].max(0.0), out.x[2].max(0.0)];
            // No stable point on the step: x is the last exactly stable iterate.
            let Some((xt, theta)) = self.stable_step(xn)? else { return Ok(false) };
            let dk = (xt[1] - self.x[1]).abs();
            self.x = xt;
            if !phase1 && theta == 1.0 && dk <= s.tol * self.x[1].abs().max(1e-300) {
                return Ok(true);
            }
        }
        Ok(false)
    }

    /// Phase-1 bookkeeping at the violations `v1` (|S| rows) and `v2` (the
    /// other rows): an error when −1 is no longer excluded, or when the slack
    /// has not decreased for three steps (the specification looks infeasible).
    fn phase1_progress(&mut self, v1: f64, v2: f64) -> Result<(), ConvexError> {
        if v1 >= self.sp.inv_ms {
            return Err(ConvexError::InitialPointNotStabilizing { model: 0 });
        }
        let slack = v1.max(0.0) + v2.max(0.0);
        if slack >= self.last_slack - 1e-6 * (1.0 + self.last_slack) {
            self.stalled_phase1 += 1;
        } else {
            self.stalled_phase1 = 0;
        }
        self.last_slack = slack;
        if self.stalled_phase1 >= 3 {
            return Err(ConvexError::SpecificationInfeasible {
                iterations: self.iterations,
                slack_ms: v1.max(0.0),
                slack_other: v2.max(0.0),
            });
        }
        Ok(())
    }

    /// The step from x toward the solution `xn`, with exact stability:
    /// backtracked along the segment (every point of it is feasible for this
    /// convex problem), halving at most 8 times, the frequencies of the
    /// offending closed-loop poles added to the grid. The stable point and
    /// its fraction θ of the step, or None when no tried point is stable.
    fn stable_step(&mut self, xn: [f64; 3]) -> Result<Option<([f64; 3], f64)>, ConvexError> {
        let x = self.x;
        let mut theta = 1.0;
        let mut accepted = None;
        for _ in 0..8 {
            let xt =
                [x[0] + theta * (xn[0] - x[0]), x[1] + theta * (xn[1] - x[1]), x[2] + theta * (xn[2] - x[2])];
            let bad = unstable_pole_freqs(self.plants, xt, self.wf, self.zf)?;
            if bad.is_empty() {
                accepted = Some((xt, theta));
                break;
            }
            for w in bad {
                add_points(&mut self.grid, w);
            }
            theta *= 0.5;
        }
        finish_grid(&mut self.grid, &self.res);
        Ok(accepted)
    }
}
