//! Adaptive explicit Runge–Kutta integration: Dormand–Prince 5(4) with a PI
//! step-size controller and the DP5 continuous extension ("dense output") for
//! results at user-requested times.
//!
//! Why hand-written: flexloop's plant crate depends only on nalgebra 0.35,
//! num-complex and serde, and takes no new dependencies. The closest crate,
//! `ode_solvers` (Dopri5/Dop853 with error control and dense output), pins its
//! own nalgebra (^0.32 in 0.4.0) and adds simba and thiserror; adopting it would
//! mean a second nalgebra in the build and its state types in our interfaces.
//! DOPRI5 is about 200 lines, well documented (Hairer, Nørsett & Wanner,
//! *Solving ODEs I*, §II.4–II.6, and the Fortran code `dopri5.f`), and its
//! behaviour is pinned down by the tests below.
//!
//! The method is explicit: on stiff problems it stays stable only by taking
//! small steps (see the step-count test), and it is then slow but not wrong.

use crate::model::error::PlantError;
use serde::{Deserialize, Serialize};

/// Settings of the adaptive integrator.
///
/// A step is accepted when the RMS over components of
/// `err_i / (atol + rtol·max(|y_i(t)|, |y_i(t+h)|))` is at most 1, where `err_i`
/// is the difference between the 5th- and 4th-order solutions. The same
/// tolerances apply to every state component, so states should be of similar
/// scale (or `atol` chosen for the smallest one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OdeOptions {
    /// Relative tolerance (dimensionless), > 0. Default `1e-6`.
    pub rtol: f64,
    /// Absolute tolerance, in the units of the state, ≥ 0. Default `1e-9`.
    /// `0` means pure relative control; it then fails (non-finite error ratio)
    /// if a state component passes through zero.
    pub atol: f64,
    /// Initial step size in units of t (seconds for the plant simulations);
    /// `None` (default) chooses it automatically (Hairer's `hinit` heuristic).
    pub h_init: Option<f64>,
    /// Largest allowed step size in units of t; `None` (default) means the whole
    /// integration interval.
    pub h_max: Option<f64>,
    /// Maximum number of attempted steps (accepted + rejected) before giving up
    /// with [`PlantError::Numerical`]. Default `100_000`.
    pub max_steps: usize,
}

impl Default for OdeOptions {
    fn default() -> Self {
        OdeOptions { rtol: 1e-6, atol: 1e-9, h_init: None, h_max: None, max_steps: 100_000 }
    }
}

impl OdeOptions {
    /// Check the settings, naming the offending field.
    pub fn validate(&self) -> Result<(), PlantError> {
        crate::model::error::check_positive("rtol", self.rtol)?;
        crate::model::error::check_non_negative("atol", self.atol)?;
        if let Some(h) = self.h_init {
            crate::model::error::check_positive("h_init", h)?;
        }
        if let Some(h) = self.h_max {
            crate::model::error::check_positive("h_max", h)?;
        }
        if self.max_steps == 0 {
            return Err(PlantError::Invalid {
                field: "max_steps".into(),
                message: "must be at least 1".into(),
            });
        }
        Ok(())
    }
}

/// Work counters of one integration.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct OdeStats {
    /// Accepted steps.
    pub n_steps: usize,
    /// Rejected step attempts (error too large or non-finite trial state).
    pub n_rejected: usize,
    /// Evaluations of the right-hand side.
    pub n_fevals: usize,
}

/// Result of [`integrate`]: the solution at the requested times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OdeSolution {
    /// Output times (a copy of the requested ones), in units of t.
    pub t: Vec<f64>,
    /// State at each output time: `y[i]` belongs to `t[i]`.
    pub y: Vec<Vec<f64>>,
    /// Work counters.
    pub stats: OdeStats,
}

// Dormand–Prince 5(4) tableau (Hairer's dopri5.f).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error coefficients: 5th-order minus 4th-order weights.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Continuous extension (dense output of order 4).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

// Step-size controller (Hairer's defaults): safety factor, PI exponent beta,
// and bounds on the step ratio h_new/h ∈ [1/FAC_MAX_SHRINK, FAC_MAX_GROW].
const SAFE: f64 = 0.9;
const BETA: f64 = 0.04;
const EXPO1: f64 = 0.2 - BETA * 0.75;
const FAC_MAX_SHRINK: f64 = 5.0;
const FAC_MAX_GROW: f64 = 10.0;

/// Integrate `y' = f(t, y)` from `(t0, y0)` forward and return the solution at
/// the times `t_out` (non-decreasing, all ≥ `t0`; an output at `t0` returns `y0`).
///
/// `f(t, y, dy)` must write the derivative into `dy` (same length as `y`).
/// Values between steps come from the DP5 continuous extension (4th order,
/// same error scale as the steps), so output times do not constrain the step
/// size. The integration stops at the last output time.
///
/// Errors ([`PlantError`]): invalid options or times; a non-finite `y0` or
/// initial derivative; the state or derivative becoming non-finite (reported
/// once the step size has shrunk to round-off level without a finite trial
/// state); step-size underflow; more than `max_steps` attempted steps.
pub fn integrate<F>(
    mut f: F,
    t0: f64,
    y0: &[f64],
    t_out: &[f64],
    opts: &OdeOptions,
) -> Result<OdeSolution, PlantError>
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    opts.validate()?;
    crate::model::error::check_finite("t0", t0)?;
    if y0.is_empty() {
        return Err(PlantError::Empty { field: "y0".into() });
    }
    for (i, &v) in y0.iter().enumerate() {
        crate::model::error::check_finite(&format!("y0[{i}]"), v)?;
    }
    let mut prev = t0;
    for (i, &t) in t_out.iter().enumerate() {
        crate::model::error::check_finite(&format!("t_out[{i}]"), t)?;
        if t < prev {
            return Err(PlantError::OutOfRange {
                field: format!("t_out[{i}]"),
                value: t,
                requirement: format!("output times must be non-decreasing and >= t0 = {t0}"),
            });
        }
        prev = t;
    }

    let n = y0.len();
    let mut stats = OdeStats::default();
    let mut ys: Vec<Vec<f64>> = Vec::with_capacity(t_out.len());
    let t_end = match t_out.last() {
        Some(&t) => t,
        None => return Ok(OdeSolution { t: vec![], y: vec![], stats }),
    };
    let mut next_out = 0;
    while next_out < t_out.len() && t_out[next_out] == t0 {
        ys.push(y0.to_vec());
        next_out += 1;
    }
    if next_out == t_out.len() {
        return Ok(OdeSolution { t: t_out.to_vec(), y: ys, stats });
    }

    let span = t_end - t0;
    let h_max = opts.h_max.unwrap_or(span).min(span);
    let rtol = opts.rtol;
    let atol = opts.atol;

    let mut y = y0.to_vec();
    let mut k1 = vec![0.0; n];
    let mut k2 = vec![0.0; n];
    let mut k3 = vec![0.0; n];
    let mut k4 = vec![0.0; n];
    let mut k5 = vec![0.0; n];
    let mut k6 = vec![0.0; n];
    let mut k7 = vec![0.0; n];
    let mut ytmp = vec![0.0; n];
    let mut ynew = vec![0.0; n];
    let mut yerr = vec![0.0; n];

    f(t0, &y, &mut k1);
    stats.n_fevals += 1;
    for (i, &v) in k1.iter().enumerate() {
        if !v.is_finite() {
            return Err(PlantError::Numerical {
                what: format!("ODE right-hand side component {i} is {v} at the initial state"),
            });
        }
    }

    let mut h = match opts.h_init {
        Some(h) => h.min(h_max),
        None => {
            let h = initial_step(&mut f, t0, &y, &k1, h_max, rtol, atol, &mut ytmp, &mut k2);
            stats.n_fevals += 1;
            h
        }
    };

    let mut t = t0;
    let mut facold: f64 = 1e-4;
    let mut last_rejected = false;
    let mut nonfinite_trial = false;

    loop {
        if stats.n_steps + stats.n_rejected >= opts.max_steps {
            let why = if nonfinite_trial {
                "the state or its derivative became non-finite"
            } else {
                "the problem may be stiff or the tolerances too tight"
            };
            return Err(PlantError::Numerical {
                what: format!(
                    "ODE integration exceeded max_steps = {} at t = {t} (target {t_end}); {why}",
                    opts.max_steps
                ),
            });
        }
        // Land exactly on t_end; avoid a tiny leftover step.
        let mut last = false;
        if t + 1.01 * h >= t_end {
            h = t_end - t;
            last = true;
        }
        if h <= 10.0 * f64::EPSILON * t.abs() || h <= f64::MIN_POSITIVE {
            let why = if nonfinite_trial {
                "the state or its derivative became non-finite"
            } else {
                "step size underflow"
            };
            return Err(PlantError::Numerical {
                what: format!("ODE integration failed at t = {t}: {why} (h = {h:e})"),
            });
        }

        // Stages 2..6.
        for i in 0..n {
            ytmp[i] = y[i] + h * A21 * k1[i];
        }
        f(t + C2 * h, &ytmp, &mut k2);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        f(t + C3 * h, &ytmp, &mut k3);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
        }
        f(t + C4 * h, &ytmp, &mut k4);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
        }
        f(t + C5 * h, &ytmp, &mut k5);
        for i in 0..n {
            ytmp[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
        }
        let t_new = if last { t_end } else { t + h };
        f(t_new, &ytmp, &mut k6);
        for i in 0..n {
            ynew[i] = y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        f(t_new, &ynew, &mut k7);
        stats.n_fevals += 6;

        // Error estimate, RMS-scaled.
        let mut err = 0.0;
        for i in 0..n {
            yerr[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            let sc = atol + rtol * y[i].abs().max(ynew[i].abs());
            let r = scaled(yerr[i], sc);
            err += r * r;
        }
        err = (err / n as f64).sqrt();
        let finite = err.is_finite() && k7.iter().all(|v| v.is_finite());

        if !finite {
            // Non-finite trial (or an error scale of 0 with atol = 0): shrink hard.
            nonfinite_trial = true;
            stats.n_rejected += 1;
            last_rejected = true;
            h *= 1.0 / FAC_MAX_SHRINK;
            continue;
        }

        // PI controller (Gustafsson / Hairer): h_new = h · safe · err^-(0.2-0.75β) · facold^β.
        let fac11 = err.powf(EXPO1);
        if err <= 1.0 {
            let mut fac = fac11 / facold.powf(BETA);
            fac = (fac / SAFE).clamp(1.0 / FAC_MAX_GROW, FAC_MAX_SHRINK);
            let mut h_new = (h / fac).min(h_max);
            if last_rejected {
                h_new = h_new.min(h);
            }
            facold = err.max(1e-4);
            stats.n_steps += 1;
            last_rejected = false;
            nonfinite_trial = false;

            // Dense output for requested times in (t, t_new].
            while next_out < t_out.len() && t_out[next_out] <= t_new {
                let to = t_out[next_out];
                if to == t_new {
                    ys.push(ynew.clone());
                } else {
                    let theta = (to - t) / h;
                    let theta1 = 1.0 - theta;
                    let mut yo = vec![0.0; n];
                    for i in 0..n {
                        let ydiff = ynew[i] - y[i];
                        let bspl = h * k1[i] - ydiff;
                        let r4 = ydiff - h * k7[i] - bspl;
                        let r5 =
                            h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
                        yo[i] = y[i] + theta * (ydiff + theta1 * (bspl + theta * (r4 + theta1 * r5)));
                    }
                    ys.push(yo);
                }
                next_out += 1;
            }

            std::mem::swap(&mut y, &mut ynew);
            std::mem::swap(&mut k1, &mut k7); // FSAL: f(t_new, y_new) is the next k1
            t = t_new;
            if last || next_out == t_out.len() {
                break;
            }
            h = h_new;
        } else {
            let h_new = h / (fac11 / SAFE).min(FAC_MAX_SHRINK);
            stats.n_rejected += 1;
            last_rejected = true;
            h = h_new;
        }
    }

    Ok(OdeSolution { t: t_out.to_vec(), y: ys, stats })
}

/// Hairer's starting-step heuristic: an explicit Euler step of size h0 chosen
/// from |y|/|f|, then the second derivative estimate sets h ≈ (0.01/‖y''‖)^(1/5).
#[allow(clippy::too_many_arguments)]
fn initial_step<F>(
    f: &mut F,
    t0: f64,
    y0: &[f64],
    f0: &[f64],
    h_max: f64,
    rtol: f64,
    atol: f64,
    y1: &mut [f64],
    f1: &mut [f64],
) -> f64
where
    F: FnMut(f64, &[f64], &mut [f64]),
{
    let n = y0.len() as f64;
    let mut dnf = 0.0;
    let mut dny = 0.0;
    for i in 0..y0.len() {
        let sk = atol + rtol * y0[i].abs();
        dnf += scaled(f0[i], sk).powi(2);
        dny += scaled(y0[i], sk).powi(2);
    }
    dnf /= n;
    dny /= n;
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 { 1e-6 } else { (dny / dnf).sqrt() * 0.01 };
    h = h.min(h_max);
    for i in 0..y0.len() {
        y1[i] = y0[i] + h * f0[i];
    }
    f(t0 + h, y1, f1);
    let mut der2 = 0.0;
    for i in 0..y0.len() {
        let sk = atol + rtol * y0[i].abs();
        der2 += scaled(f1[i] - f0[i], sk).powi(2);
    }
    let der2 = (der2 / n).sqrt() / h;
    let der12 = der2.max(dnf.sqrt());
    let h1 = if !der12.is_finite() {
        h * 1e-3
    } else if der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(0.2)
    };
    let h = (100.0 * h).min(h1).min(h_max);
    if h > 0.0 && h.is_finite() {
        h
    } else {
        // Only with atol = 0 and a zero state component whose derivative is not zero.
        1e-6 * h_max
    }
}

/// `a / sc` with `0 / 0 = 0` (a component that is exactly zero, with atol = 0).
fn scaled(a: f64, sc: f64) -> f64 {
    if a == 0.0 {
        0.0
    } else {
        a / sc
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
        (0..n).map(|i| a + (b - a) * i as f64 / (n - 1) as f64).collect()
    }

    #[test]
    fn exponential_decay_within_tolerance() {
        let t_out = linspace(0.0, 5.0, 101);
        for &(rtol, atol) in &[(1e-4, 1e-7), (1e-6, 1e-9), (1e-9, 1e-12)] {
            let opts = OdeOptions { rtol, atol, ..OdeOptions::default() };
            let sol = integrate(|_, y, dy| dy[0] = -y[0], 0.0, &[1.0], &t_out, &opts).unwrap();
            let max_err =
                sol.t.iter().zip(&sol.y).map(|(&t, y)| (y[0] - (-t).exp()).abs()).fold(0.0, f64::max);
            // Global error stays at the scale of the local tolerance on this
            // contractive problem (dense outputs included).
            assert!(max_err < 10.0 * (rtol + atol), "rtol {rtol}: err {max_err}");
            assert_eq!(sol.y[0][0], 1.0);
            assert!(sol.stats.n_steps > 0);
            assert_eq!(sol.stats.n_fevals, 2 + 6 * (sol.stats.n_steps + sol.stats.n_rejected));
        }
    }

    #[test]
    fn harmonic_oscillator_ten_periods() {
        // x'' = −ω² x, x(0) = 1, x'(0) = 0 → x = cos ωt, energy ½(v² + ω² x²) = ½ω².
        let w = 3.0;
        let period = 2.0 * std::f64::consts::PI / w;
        let t_out = linspace(0.0, 10.0 * period, 1001);
        let opts = OdeOptions { rtol: 1e-9, atol: 1e-12, ..OdeOptions::default() };
        let sol = integrate(
            |_, y, dy| {
                dy[0] = y[1];
                dy[1] = -w * w * y[0];
            },
            0.0,
            &[1.0, 0.0],
            &t_out,
            &opts,
        )
        .unwrap();
        let mut max_err = 0.0_f64;
        let mut max_energy_err = 0.0_f64;
        for (&t, y) in sol.t.iter().zip(&sol.y) {
            max_err = max_err.max((y[0] - (w * t).cos()).abs());
            max_err = max_err.max((y[1] + w * (w * t).sin()).abs() / w);
            let e = 0.5 * (y[1] * y[1] + w * w * y[0] * y[0]);
            max_energy_err = max_energy_err.max((e / (0.5 * w * w) - 1.0).abs());
        }
        assert!(max_err < 1e-7, "max error {max_err}");
        assert!(max_energy_err < 1e-7, "energy drift {max_energy_err}");
        // Phase after 10 periods: back at (1, 0).
        let y_end = sol.y.last().unwrap();
        let phase = y_end[1].atan2(-w * y_end[0]) + std::f64::consts::PI;
        let phase =
            (phase + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
        assert!(phase.abs() < 1e-7, "phase error {phase}");
    }

    #[test]
    fn step_count_adapts_to_stiffness() {
        // y' = −λ (y − cos t): after a fast transient the solution is smooth
        // (≈ cos t), but explicit stability needs h ≲ 3.3/λ, so the number of
        // steps grows roughly linearly with λ even though accuracy would not need it.
        let t_out = vec![0.0, 10.0];
        let opts = OdeOptions::default();
        let mut steps = vec![];
        for &lam in &[1.0, 100.0, 1000.0] {
            let sol =
                integrate(|t, y, dy| dy[0] = -lam * (y[0] - t.cos()), 0.0, &[0.0], &t_out, &opts).unwrap();
            // Exact: y = λ(λ cos t + sin t)/(1+λ²) − λ² e^{−λt}/(1+λ²).
            let t: f64 = 10.0;
            let exact = lam * (lam * t.cos() + t.sin()) / (1.0 + lam * lam)
                - lam * lam * (-lam * t).exp() / (1.0 + lam * lam);
            assert!((sol.y[1][0] - exact).abs() < 1e-5, "λ={lam}: {} vs {exact}", sol.y[1][0]);
            steps.push(sol.stats.n_steps);
        }
        assert!(steps[1] > 5 * steps[0], "{steps:?}");
        assert!(steps[2] > 3 * steps[1], "{steps:?}");
        // Stability-limited at λ = 1000: about λ·T/3.3 ≈ 3000 steps (measured 3704;
        // at λ = 100 accuracy on the transient still adds to the ≈ 300 the
        // stability limit alone would need: measured 793; at λ = 1: 49).
        assert!(steps[2] > 2000 && steps[2] < 6000, "{steps:?}");
    }

    #[test]
    fn rejects_exhaustion_and_blow_up() {
        let opts = OdeOptions { max_steps: 10, ..OdeOptions::default() };
        let e = integrate(|_, y, dy| dy[0] = -1000.0 * y[0], 0.0, &[1.0], &[0.0, 10.0], &opts).unwrap_err();
        assert!(matches!(e, PlantError::Numerical { .. }));
        assert!(e.to_string().contains("max_steps"), "{e}");

        // y' = y², y(0) = 1 → blows up at t = 1.
        let e = integrate(|_, y, dy| dy[0] = y[0] * y[0], 0.0, &[1.0], &[2.0], &OdeOptions::default())
            .unwrap_err();
        assert!(matches!(e, PlantError::Numerical { .. }), "{e}");

        // A right-hand side that returns NaN past t = 0.5.
        let e = integrate(
            |t, _, dy| dy[0] = if t > 0.5 { f64::NAN } else { 1.0 },
            0.0,
            &[0.0],
            &[1.0],
            &OdeOptions::default(),
        )
        .unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");
    }

    #[test]
    fn validates_inputs() {
        let ok = OdeOptions::default();
        let rhs = |_: f64, y: &[f64], dy: &mut [f64]| dy[0] = -y[0];
        assert!(integrate(rhs, 0.0, &[1.0], &[1.0, 0.5], &ok).unwrap_err().to_string().contains("t_out[1]"));
        assert!(integrate(rhs, 1.0, &[1.0], &[0.5], &ok).is_err());
        assert!(integrate(rhs, 0.0, &[f64::NAN], &[1.0], &ok).unwrap_err().to_string().contains("y0[0]"));
        let bad = OdeOptions { rtol: 0.0, ..ok.clone() };
        assert!(integrate(rhs, 0.0, &[1.0], &[1.0], &bad).unwrap_err().to_string().contains("rtol"));
        let sol = integrate(rhs, 0.0, &[1.0], &[], &ok).unwrap();
        assert!(sol.y.is_empty());
        // Pure relative tolerance with a component that stays exactly zero.
        let pure_rel = OdeOptions { atol: 0.0, ..ok.clone() };
        let sol = integrate(
            |_, y, dy| {
                dy[0] = -y[0];
                dy[1] = 0.0;
            },
            0.0,
            &[1.0, 0.0],
            &[1.0],
            &pure_rel,
        )
        .unwrap();
        assert!((sol.y[0][0] - (-1.0_f64).exp()).abs() < 1e-5);
        let sol = integrate(rhs, 0.0, &[1.0], &[0.0, 0.0, 1.0, 1.0], &ok).unwrap();
        assert_eq!(sol.y.len(), 4);
        assert!((sol.y[3][0] - (-1.0_f64).exp()).abs() < 1e-6);
    }
}
