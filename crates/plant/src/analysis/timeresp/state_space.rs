//! The state-space path of the step response: the realization sampled
//! exactly on a uniform grid (the ZOH transition of the constant input) and
//! evaluated exactly between samples by the Taylor series of the augmented
//! exponential, narrowed by dyadic bisection where the series would not
//! converge fast enough.
//!
//! Taken where the modal form is not accurate (repeated, clustered or
//! ill-conditioned poles). The system is realized by [`StateSpace::from_tf`] and sampled on a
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

use super::classification::on_axis;
use super::events::{Sampled, Signal};
use super::horizon::{poles_cluster, required_intervals};
use super::metrics::{metrics, StepInfo};
use super::newton::{horner, horner_with_derivative, safeguarded_newton};
use super::*;

/// The state-space path: exact ZOH sampling of the realization on a uniform grid.
pub(super) fn step_info_state_space(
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
    if s.opts.exact_peak && stable && yf.is_finite() {
        // Beyond the horizon |y − yf| ≤ envelope ≤ band: the maximum found so far
        // is the supremum unless the overshoot seen (for yf = 0 the peak |y|
        // seen) is below the band. Then extend to where the envelope falls
        // below it (at most to the 1 %-of-band tail of the module docs).
        if let Some(longer) = s.peak_horizon(s.peak_excess(&ext), horizon) {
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

/// The response sampled exactly on `t_k = k·h`, with what is needed to
/// evaluate it exactly between samples.
pub(super) struct Trajectory<'a> {
    pub(super) ss: &'a StateSpace,
    pub(super) n: usize,
    /// Input held after t = 0 (1 for the step, 0 for the impulse).
    pub(super) u: f64,
    pub(super) h: f64,
    pub(super) n_int: usize,
    /// States, `x_k = x[k·n .. (k+1)·n]`.
    pub(super) x: Vec<f64>,
    pub(super) y: Vec<f64>,
    pub(super) dy: Vec<f64>,
    /// `C A` and `C B u`: the slope is `ẏ = C A x + C B u`.
    pub(super) ca: Vec<f64>,
    pub(super) cbu: f64,
    /// Exact ZOH transitions over `h/2^j`, j = 1..=L, as (Φ_j column-major, Γ_j).
    pub(super) ladder: Vec<(Vec<f64>, Vec<f64>)>,
    /// [`Sampled::initial_direction`] (set by `step_info`; 0 = unknown).
    pub(super) dir0: f64,
}

/// `out = Φ x + u Γ` for a column-major n × n `phi`.
pub(super) fn affine_step(phi: &[f64], gamma: &[f64], u: f64, x: &[f64], out: &mut [f64]) {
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
pub(super) fn mat_vec(a: &[f64], x: &[f64], out: &mut [f64]) {
    let n = x.len();
    out.fill(0.0);
    for (col, &xj) in a.chunks_exact(n).zip(x) {
        for (o, &aij) in out.iter_mut().zip(col) {
            *o += aij * xj;
        }
    }
}

pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p * q).sum()
}

impl<'a> Trajectory<'a> {
    pub(super) fn sample(ss: &'a StateSpace, input: Input, h: f64, n_int: usize) -> Result<Self, PlantError> {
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

    pub(super) fn state(&self, k: usize) -> &[f64] {
        &self.x[k * self.n..(k + 1) * self.n]
    }

    /// Taylor coefficients `c_j = y^{(j)}(t)/j!` of the output at state `x`,
    /// `j = 0..TAYLOR_TERMS`, from the Krylov vectors `A^{j−1}(A x + B u)`.
    pub(super) fn taylor_coeffs(&self, x: &[f64]) -> [f64; TAYLOR_TERMS + 1] {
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
    pub(super) fn locate_ss(
        &self,
        k: usize,
        a: f64,
        b: f64,
        a_above: bool,
        signal: Signal,
        level: f64,
    ) -> (f64, f64) {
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

    pub(super) fn signal_at(&self, x: &[f64], signal: Signal) -> f64 {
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
