//! Modal (partial-fraction) form of a step response with simple, well-separated
//! poles: its construction with an accuracy check, its evaluation at any time
//! and on uniform grids.
//!
//! For a proper `G = N/D` whose poles `pᵢ` are simple and non-zero, the
//! partial fractions of `G(s)/s` give, for t > 0,
//! `y(t) = G(0) + Σ rᵢ e^{pᵢ t}` with `rᵢ = N(pᵢ)/(pᵢ D'(pᵢ))`; a conjugate pair
//! contributes `2 Re(rᵢ e^{pᵢ t})`. On a uniform grid each mode advances by one
//! multiplication by `e^{pᵢ h}`, so a sample costs O(n) where the state-space
//! recursion costs O(n²) after a matrix exponential, and the response and its
//! derivatives are exact closed forms at any t (no Taylor ladder). Written here
//! because it is a few dozen lines on top of the poles `step_info` has already
//! computed; no crate offers it.
//!
//! # When it is used ([`Modal::new`])
//! Residues are ill-conditioned when poles cluster, so the form is built only
//! when
//! * the poles are real (Im = 0) or pair up into conjugates (to `1e-12`
//!   relative; the pair is then made exactly conjugate);
//! * no two poles are closer than the caller's cluster tolerance (relative);
//! * a first-order bound of the error of `y(t)` over all t ≥ 0 (stable modes)
//!   or `[0, t_max]` (undamped ones) is below `MODAL_TOL = 1e-10` of the
//!   response scale. Its terms, per mode (ε the unit roundoff, `D̃`, `Ñ` the
//!   polynomials with absolute coefficients):
//!   - pole error `δpᵢ = (|D(p̂ᵢ)| + 4(n+1)ε·D̃(|p̂ᵢ|))/|D'(p̂ᵢ)|`: the residual
//!     over the derivative (one Newton correction, bounded a posteriori, so it
//!     holds whatever the root finder did);
//!   - residue error `|rᵢ|·(δpᵢ/|pᵢ| + Σ_{j≠i} (δpᵢ + δpⱼ)/|pᵢ − pⱼ|) +
//!     (4(m+1)ε·Ñ(|pᵢ|) + |N'(pᵢ)|·δpᵢ)/|pᵢ D'(pᵢ)|` (the product form
//!     `D'(pᵢ) = d₀ Π (pᵢ − pⱼ)` and the evaluation of N);
//!   - the effect of `δpᵢ` on `e^{pᵢ t}`: `|rᵢ|·(δpᵢ + ε|pᵢ|)·max t e^{Re pᵢ t}`;
//!   - rounding of the sums and of `ANCHOR` recursion steps:
//!     `(4n + 5·ANCHOR + 4)·ε·(|G(0)| + Σ|rᵢ|)`;
//! * and the identity `y(0⁺) = G(0) + Σ rᵢ = D` (the feedthrough) holds to the
//!   same tolerance — an independent check of the residues as a whole.
//!
//! Otherwise the caller uses the state-space path.

use crate::model::tf::TransferFunction;
use num_complex::Complex64;

use super::events::{Sampled, Signal};
use super::horizon::Piece;
use super::newton::safeguarded_newton_by;

/// Accepted first-order error bound of y, relative to the response scale.
const MODAL_TOL: f64 = 1e-10;
/// Conjugate partners must agree to this relative distance.
const PAIR_TOL: f64 = 1e-12;
/// Grid steps between direct evaluations of `e^{p t}`: the recursion
/// `z ← z·e^{p h}` gains at most about 5ε of relative error per step (the
/// product, and the rounding of `e^{p h}` itself, raised to the step count),
/// so re-anchoring keeps it below `5·ANCHOR·ε`.
const ANCHOR: usize = 128;

/// A real mode `r e^{p t}` with the coefficients of its first two derivatives.
#[derive(Debug, Clone, Copy)]
struct RealMode {
    p: f64,
    r: f64,
    rp: f64,
    rpp: f64,
}

/// A conjugate pair `2 Re(r e^{p t})`, `Im p > 0`; `r2 = 2r` (and `2rp`, `2rp²`).
#[derive(Debug, Clone, Copy)]
struct PairMode {
    p: Complex64,
    r2: Complex64,
    rp2: Complex64,
    rpp2: Complex64,
}

/// The step response `y(t) = y_final + Σ rᵢ e^{pᵢ t}` (module docs).
#[derive(Debug, Clone)]
pub(super) struct Modal {
    yf: f64,
    /// `y(0⁺) = D` and `ẏ(0⁺) = C B` (first Markov parameter), from the
    /// coefficients: the sample at t = 0 is exact, as in the state-space path.
    y0: f64,
    dy0: f64,
    real: Vec<RealMode>,
    pairs: Vec<PairMode>,
}

/// `Σ |c_k| x^k` for descending coefficients `c`: the scale of the rounding
/// error of [`horner_c`] at `|s| = x`.
fn abs_horner(c: &[f64], x: f64) -> f64 {
    c.iter().fold(0.0, |acc, v| acc * x + v.abs())
}

/// Value and derivative at `s` of the polynomial with descending coefficients
/// `c`, by Horner's rule (here rather than `Poly::eval` so that the
/// evaluation whose rounding the error bound assumes is this one).
fn horner_c(c: &[f64], s: Complex64) -> (Complex64, Complex64) {
    let mut p = Complex64::new(0.0, 0.0);
    let mut dp = Complex64::new(0.0, 0.0);
    for &v in c {
        dp = dp * s + p;
        p = p * s + v;
    }
    (p, dp)
}

impl Modal {
    /// The modal form of the step response of `g` with poles `poles` and final
    /// value `yf`, or None when it is not accurate to `MODAL_TOL·scale` (module
    /// docs). `cluster_tol`: smallest relative distance between poles;
    /// `t_max_s`: the longest time the undamped modes are evaluated at.
    pub(super) fn new(
        g: &TransferFunction,
        poles: &[Complex64],
        yf: f64,
        scale: f64,
        cluster_tol: f64,
        t_max_s: f64,
    ) -> Option<Modal> {
        let n = poles.len();
        let usable = n > 0 && yf.is_finite() && scale.is_finite() && scale > 0.0 && t_max_s.is_finite();
        if !usable {
            return None;
        }
        // Exactly conjugate pairs, (upper, lower) adjacent in `full`.
        let mut full: Vec<Complex64> = Vec::with_capacity(n);
        let mut is_pair: Vec<bool> = Vec::with_capacity(n);
        let mut used = vec![false; n];
        for i in 0..n {
            if used[i] {
                continue;
            }
            let p = poles[i];
            if !(p.re.is_finite() && p.im.is_finite()) || p.norm() == 0.0 {
                return None;
            }
            used[i] = true;
            if p.im == 0.0 {
                full.push(p);
                is_pair.push(false);
                continue;
            }
            let target = p.conj();
            let j = (0..n)
                .filter(|&j| !used[j])
                .min_by(|&a, &b| (poles[a] - target).norm_sqr().total_cmp(&(poles[b] - target).norm_sqr()))?;
            if (poles[j] - target).norm() > PAIR_TOL * p.norm() {
                return None;
            }
            used[j] = true;
            let up = Complex64::new(0.5 * (p.re + poles[j].re), 0.5 * (p.im.abs() + poles[j].im.abs()));
            full.extend([up, up.conj()]);
            is_pair.extend([true, false]);
        }
        // (Squared distances: this and the sums below are O(n²), and `norm`
        // is a careful `hypot`.)
        let tol2 = cluster_tol * cluster_tol;
        for i in 0..n {
            for j in i + 1..n {
                let (p, q) = (full[i], full[j]);
                if (p - q).norm_sqr() <= tol2 * p.norm_sqr().max(q.norm_sqr()) {
                    return None;
                }
            }
        }

        let (num, den) = (g.num().coeffs(), g.den().coeffs());
        let eps = f64::EPSILON;
        // D'(pᵢ) in product form and the a posteriori pole errors δpᵢ.
        let mut dprime = Vec::with_capacity(n);
        let mut dp = Vec::with_capacity(n);
        for (i, &p) in full.iter().enumerate() {
            let mut prod = Complex64::new(den[0], 0.0);
            for (j, &q) in full.iter().enumerate() {
                if j != i {
                    prod *= p - q;
                }
            }
            let d = prod.norm();
            if !(d > 0.0 && d.is_finite()) {
                return None;
            }
            let resid = horner_c(den, p).0.norm();
            dp.push((resid + 4.0 * den.len() as f64 * eps * abs_horner(den, p.norm())) / d);
            dprime.push(prod);
        }

        let mut real = Vec::new();
        let mut pairs = Vec::new();
        let (mut err, mut sum_abs, mut sum_re) = (0.0, 0.0, 0.0);
        for (i, &p) in full.iter().enumerate() {
            if p.im < 0.0 {
                continue; // the lower member of a pair
            }
            let (nv, ndv) = horner_c(num, p);
            let denom = p * dprime[i];
            let r = nv / denom;
            if !(r.re.is_finite() && r.im.is_finite()) {
                return None;
            }
            let gaps: f64 =
                (0..n).filter(|&j| j != i).map(|j| (dp[i] + dp[j]) / (p - full[j]).norm_sqr().sqrt()).sum();
            let dr = r.norm() * (dp[i] / p.norm() + gaps)
                + (4.0 * num.len() as f64 * eps * abs_horner(num, p.norm()) + ndv.norm() * dp[i])
                    / denom.norm();
            // max of t·e^{Re p·t}: over all t ≥ 0 for a stable mode, over
            // [0, t_max] for an undamped one.
            let sigma = -p.re;
            let t_weight = if sigma > 0.0 {
                1.0 / (std::f64::consts::E * sigma)
            } else {
                t_max_s * (-sigma * t_max_s).exp()
            };
            let m = if is_pair[i] { 2.0 } else { 1.0 };
            err += m * (dr + r.norm() * (dp[i] + eps * p.norm()) * t_weight);
            sum_abs += m * r.norm();
            sum_re += m * r.re;
            if is_pair[i] {
                let r2 = 2.0 * r;
                pairs.push(PairMode { p, r2, rp2: r2 * p, rpp2: r2 * p * p });
            } else {
                real.push(RealMode { p: p.re, r: r.re, rp: r.re * p.re, rpp: r.re * p.re * p.re });
            }
        }
        err += (4.0 * n as f64 + 5.0 * ANCHOR as f64 + 4.0) * eps * (yf.abs() + sum_abs);

        // y(0⁺) = D and ẏ(0⁺) = h₁ from G = D + h₁/s + …: with N padded to
        // degree n, D = n₀/d₀ and h₁ = (n₁ − D·d₁)/d₀.
        let (nd, nn) = (den.len() - 1, num.len() - 1);
        let (y0, dy0) = if nn == nd {
            let d = num[0] / den[0];
            (d, (num[1] - d * den[1]) / den[0])
        } else if nn + 1 == nd {
            (0.0, num[0] / den[0])
        } else {
            (0.0, 0.0)
        };
        let tol = MODAL_TOL * scale;
        // (NaN fails every comparison, hence the positive form.)
        let accurate = err <= tol && (yf + sum_re - y0).abs() <= tol && dy0.is_finite();
        if !accurate {
            return None;
        }
        Some(Modal { yf, y0, dy0, real, pairs })
    }

    /// `y(0⁺)` and `ẏ(0⁺)`.
    pub(super) fn initial(&self) -> (f64, f64) {
        (self.y0, self.dy0)
    }

    /// `[y(t), ẏ(t), ÿ(t)]` at t > 0 (seconds), and for each a bound of its
    /// rounding error (`4(m + 2)·ε·Σ|terms|` for m modes: each term is
    /// accurate to a few ulps, the sum adds one rounding per term).
    pub(super) fn eval(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let (mut y, mut d1, mut d2) = (self.yf, 0.0, 0.0);
        let (mut s0, mut s1, mut s2) = (self.yf.abs(), 0.0, 0.0);
        for m in &self.real {
            let e = (m.p * t).exp();
            y += m.r * e;
            d1 += m.rp * e;
            d2 += m.rpp * e;
            s0 += (m.r * e).abs();
            s1 += (m.rp * e).abs();
            s2 += (m.rpp * e).abs();
        }
        for m in &self.pairs {
            let e = (m.p * t).exp();
            let en = e.norm_sqr().sqrt();
            y += (m.r2 * e).re;
            d1 += (m.rp2 * e).re;
            d2 += (m.rpp2 * e).re;
            s0 += m.r2.norm_sqr().sqrt() * en;
            s1 += m.rp2.norm_sqr().sqrt() * en;
            s2 += m.rpp2.norm_sqr().sqrt() * en;
        }
        let k = 4.0 * (self.real.len() + self.pairs.len() + 2) as f64 * f64::EPSILON;
        ([y, d1, d2], [k * s0, k * s1, k * s2])
    }

    /// Appends `t_j`, `y(t_j)`, `ẏ(t_j)` for `t_j = t0 + j·(t1 − t0)/n`,
    /// `j = 1..=n` (the last exactly at `t1`), advancing each mode by its
    /// one-step factor and re-anchoring every `ANCHOR` steps.
    pub(super) fn sample_uniform(
        &self,
        t0: f64,
        t1: f64,
        n: usize,
        t: &mut Vec<f64>,
        y: &mut Vec<f64>,
        dy: &mut Vec<f64>,
    ) {
        if n == 0 {
            return;
        }
        let h = (t1 - t0) / n as f64;
        // Every mode as a complex lane (a real one has zero imaginary parts,
        // which stay exactly zero), with the weights of z = e^{p t} in y and ẏ.
        let modes: Vec<(Complex64, Complex64, Complex64)> = self
            .real
            .iter()
            .map(|m| (Complex64::new(m.p, 0.0), Complex64::new(m.r, 0.0), Complex64::new(m.rp, 0.0)))
            .chain(self.pairs.iter().map(|m| (m.p, m.r2, m.rp2)))
            .collect();
        let mut lanes: Vec<Lane> = modes
            .iter()
            .map(|&(p, a, b)| {
                let w = exp_mode(p, h);
                Lane { zr: 0.0, zi: 0.0, wr: w.re, wi: w.im, ar: a.re, ai: a.im, br: b.re, bi: b.im }
            })
            .collect();
        let anchor = |lanes: &mut [Lane], tj: f64| {
            for (l, &(p, _, _)) in lanes.iter_mut().zip(&modes) {
                let z = exp_mode(p, tj);
                (l.zr, l.zi) = (z.re, z.im);
            }
        };
        let base = y.len();
        t.extend((1..=n).map(|j| if j == n { t1 } else { t0 + j as f64 * h }));
        y.resize(base + n, 0.0);
        dy.resize(base + n, 0.0);
        let (ys, dys) = (&mut y[base..], &mut dy[base..]);
        let (ys_last, ys) = ys.split_last_mut().expect("n ≥ 1");
        let (dys_last, dys) = dys.split_last_mut().expect("n ≥ 1");
        for (c, (yc, dyc)) in ys.chunks_mut(ANCHOR).zip(dys.chunks_mut(ANCHOR)).enumerate() {
            anchor(&mut lanes, t0 + (c * ANCHOR + 1) as f64 * h);
            advance(&mut lanes, self.yf, yc, dyc);
        }
        anchor(&mut lanes, t1);
        advance(&mut lanes, self.yf, std::slice::from_mut(ys_last), std::slice::from_mut(dys_last));
    }
}

/// One mode on a uniform grid: `z = e^{p t}` (re, im), its one-step factor
/// `w = e^{p h}`, and the weights `a`, `b` of z in y and ẏ (`y += Re(a z)`).
/// One flat struct per mode: the loop in [`advance`] compiles to packed
/// arithmetic with y and ẏ as one two-lane vector.
#[derive(Debug, Clone, Copy)]
struct Lane {
    zr: f64,
    zi: f64,
    wr: f64,
    wi: f64,
    ar: f64,
    ai: f64,
    br: f64,
    bi: f64,
}

/// Fills `ys`, `dys` with the samples at the lanes' current z and advances
/// the lanes one step after each.
fn advance(lanes: &mut [Lane], yf: f64, ys: &mut [f64], dys: &mut [f64]) {
    for (y, dy) in ys.iter_mut().zip(dys.iter_mut()) {
        let (mut yj, mut dyj) = (yf, 0.0);
        for l in lanes.iter_mut() {
            yj += l.ar * l.zr - l.ai * l.zi;
            dyj += l.br * l.zr - l.bi * l.zi;
            let (zr, zi) = (l.zr, l.zi);
            l.zr = zr * l.wr - zi * l.wi;
            l.zi = zr * l.wi + zi * l.wr;
        }
        *y = yj;
        *dy = dyj;
    }
}

/// `e^{p t}`, with a real exponential for a real p (no `sin_cos(0)`).
fn exp_mode(p: Complex64, t: f64) -> Complex64 {
    if p.im == 0.0 {
        Complex64::new((p.re * t).exp(), 0.0)
    } else {
        (p * t).exp()
    }
}

/// The modal form sampled on the graded grid (module docs).
pub(super) struct ModalTrajectory<'a> {
    pub(super) modal: &'a Modal,
    pub(super) t: Vec<f64>,
    pub(super) y: Vec<f64>,
    pub(super) dy: Vec<f64>,
    /// [`Sampled::initial_direction`].
    pub(super) dir0: f64,
}

impl<'a> ModalTrajectory<'a> {
    /// The sample at t = 0⁺ (exact: `y = D`, `ẏ = C B`), room for `capacity`
    /// more; `dir0`: [`Sampled::initial_direction`].
    pub(super) fn new(modal: &'a Modal, capacity: usize, dir0: f64) -> Self {
        let (y0, dy0) = modal.initial();
        let with = |v: f64| {
            let mut out = Vec::with_capacity(capacity + 1);
            out.push(v);
            out
        };
        ModalTrajectory { modal, t: with(0.0), y: with(y0), dy: with(dy0), dir0 }
    }

    /// The sample at `t0 > 0` (from the closed form), room for `capacity` more.
    pub(super) fn starting_at(modal: &'a Modal, t0: f64, capacity: usize, dir0: f64) -> Self {
        let ([y0, dy0, _], _) = modal.eval(t0);
        let with = |v: f64| {
            let mut out = Vec::with_capacity(capacity + 1);
            out.push(v);
            out
        };
        ModalTrajectory { modal, t: with(t0), y: with(y0), dy: with(dy0), dir0 }
    }

    /// Samples the pieces, which continue the grid from its last sample.
    pub(super) fn extend(&mut self, pieces: &[Piece]) {
        for p in pieces {
            self.modal.sample_uniform(p.start, p.end, p.n, &mut self.t, &mut self.y, &mut self.dy);
        }
    }
}

impl Sampled for ModalTrajectory<'_> {
    fn n_int(&self) -> usize {
        self.t.len() - 1
    }

    fn t(&self, k: usize) -> f64 {
        self.t[k]
    }

    fn h(&self, k: usize) -> f64 {
        self.t[k + 1] - self.t[k]
    }

    fn ys(&self) -> &[f64] {
        &self.y
    }

    fn dys(&self) -> &[f64] {
        &self.dy
    }

    /// Safeguarded Newton on the closed form (derivative: the next closed form).
    fn locate(&self, k: usize, a: f64, b: f64, _a_above: bool, signal: Signal, level: f64) -> (f64, f64) {
        let (t0, t1) = (self.t[k], self.t[k + 1]);
        let f = |t: f64| {
            let ([y, d1, d2], [e0, e1, _]) = self.modal.eval(t);
            match signal {
                Signal::Output => (y - level, d1, e0 + f64::EPSILON * level.abs()),
                Signal::Slope => (d1 - level, d2, e1 + f64::EPSILON * level.abs()),
            }
        };
        let (ta, tb) = ((t0 + a).clamp(t0, t1), (t0 + b).clamp(t0, t1));
        let t = safeguarded_newton_by(f, ta, tb, 4.0 * f64::EPSILON * t1);
        (t, self.modal.eval(t).0[0])
    }

    fn horizon(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    fn initial_direction(&self) -> f64 {
        self.dir0
    }

    fn dyadic_slope(&self, j: i32) -> f64 {
        self.modal.eval(self.t[1] * (-j as f64).exp2()).0[1]
    }
}
