//! Events of an exactly sampled response: level crossings, band exits and
//! extrema bracketed on the samples (with the tangent-line screen between
//! them) and located by root finding on the continuous response, the same
//! scans for the modal and the state-space paths.

use crate::model::tf::TransferFunction;

/// A value of the response and when it occurs (None: as t → ∞).
#[derive(Debug, Clone, Copy)]
pub(super) struct Extremum {
    pub(super) value: f64,
    pub(super) time: Option<f64>,
}

/// Which function of the state a root is sought for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Signal {
    /// `y = C x + D u`.
    Output,
    /// `ẏ = C (A x + B u)`.
    Slope,
}

/// A response sampled exactly at `t_0 = 0 < t_1 < … < t_N` (the horizon),
/// with `y` and `ẏ` kept at every sample and an exact evaluation between
/// samples; the scans below are the same for both paths.
pub(super) trait Sampled {
    /// Number of intervals N.
    fn n_int(&self) -> usize;
    /// Sample time `t_k`, s.
    fn t(&self, k: usize) -> f64;
    /// Length of interval k, `t_{k+1} − t_k`, s.
    fn h(&self, k: usize) -> f64;
    /// `y(t_k)`.
    fn ys(&self) -> &[f64];
    /// `ẏ(t_k)`.
    fn dys(&self) -> &[f64];
    /// Root of `signal(t_k + τ) = level` for τ in `[a, b] ⊂ [0, h_k]`, where the
    /// function changes sign on `[a, b]` with `signal(t_k + a) > level` iff
    /// `a_above`. Returns the absolute time and the output y there.
    fn locate(&self, k: usize, a: f64, b: f64, a_above: bool, signal: Signal, level: f64) -> (f64, f64);

    /// The last sample time, s.
    fn horizon(&self) -> f64;
    /// Sign of `y(t) − y(0⁺)` for small t > 0 (see [`initial_direction`]); 0
    /// when unknown.
    fn initial_direction(&self) -> f64;
    /// `ẏ(h_0/2^j)`, j ≥ 1: the slope at a dyadic point of the first interval.
    fn dyadic_slope(&self, j: i32) -> f64;

    /// The slopes at the ends of interval k, and whether the tangent bound may
    /// screen the interval. When ẏ(0⁺) = 0 (relative degree ≥ 2) the response
    /// starts like `c·t^r`, not locally concave, so the bound does not hold in
    /// the first interval; the initial direction stands in for the zero slope
    /// there, and an interval whose end slope opposes it holds a critical point
    /// (one the bound would have missed: an undershoot within the first
    /// interval).
    fn slopes(&self, k: usize) -> (f64, f64, bool) {
        let dy = self.dys();
        if k == 0 && dy[0] == 0.0 {
            (self.initial_direction(), dy[1], false)
        } else {
            (dy[k], dy[k + 1], true)
        }
    }

    /// True when the last 10 % of the samples lie within `band` of `yf`.
    fn tail_within(&self, yf: f64, band: f64) -> bool {
        let start = self.n_int() - self.n_int() / 10;
        self.ys()[start..].iter().all(|v| (v - yf).abs() <= band)
    }

    /// The critical point of y inside interval k (ẏ changes sign there):
    /// local time τ* and y(τ*).
    fn critical_point(&self, k: usize) -> (f64, f64) {
        let dir = self.initial_direction();
        if k == 0 && self.dys()[0] == 0.0 && dir != 0.0 {
            // ẏ vanishes at the start too: bracket the root by halving towards
            // 0 until ẏ has the initial direction again.
            let h = self.h(0);
            for j in 1..=60 {
                if self.dyadic_slope(j) * dir > 0.0 {
                    let a = h * (-j as f64).exp2();
                    let (t, y) = self.locate(0, a, 2.0 * a, dir > 0.0, Signal::Slope, 0.0);
                    return (t - self.t(0), y);
                }
            }
            return (0.0, self.ys()[0]);
        }
        let (t, y) = self.locate(k, 0.0, self.h(k), self.dys()[k] > 0.0, Signal::Slope, 0.0);
        (t - self.t(k), y)
    }

    /// First time t ≥ 0 with `s·(y(t) − level) ≥ 0`, or None within the horizon.
    fn first_reach(&self, level: f64, s: f64) -> Option<f64> {
        if s * (self.ys()[0] - level) >= 0.0 {
            return Some(0.0);
        }
        for k in 0..self.n_int() {
            let f0 = s * (self.ys()[k] - level);
            let f1 = s * (self.ys()[k + 1] - level);
            if f1 >= 0.0 {
                // f0 < 0 ≤ f1 with at most one critical point: exactly one crossing.
                return Some(self.locate(k, 0.0, self.h(k), s < 0.0, Signal::Output, level).0);
            }
            let (d0, d1, screen) = self.slopes(k);
            let (g0, g1) = (s * d0, s * d1);
            if g0 > 0.0 && g1 < 0.0 && (!screen || guarded_tangent_max(f0, f1, g0, g1, self.h(k)) >= 0.0) {
                let (tc, yc) = self.critical_point(k);
                if s * (yc - level) >= 0.0 {
                    return Some(self.locate(k, 0.0, tc, s < 0.0, Signal::Output, level).0);
                }
            }
        }
        None
    }

    /// First time after which `|y − yf| ≤ band` for good, scanning backward
    /// from the end of the horizon (see module docs); None if the last sample
    /// is outside the band.
    fn settling_time(&self, yf: f64, band: f64) -> Option<f64> {
        if (self.ys()[self.n_int()] - yf).abs() > band {
            return None;
        }
        for k in (0..self.n_int()).rev() {
            let (e0, e1) = (self.ys()[k] - yf, self.ys()[k + 1] - yf);
            let (g0, g1, screen) = self.slopes(k);
            if g0 * g1 < 0.0 {
                // Interior extremum: a maximum of s·e with s = sign(g0).
                let s = g0.signum();
                if !screen
                    || guarded_tangent_max(s * e0 - band, s * e1 - band, s * g0, s * g1, self.h(k)) > 0.0
                {
                    let (tc, yc) = self.critical_point(k);
                    let ec = yc - yf;
                    if s * ec > band {
                        let level = yf + s * band;
                        return Some(self.locate(k, tc, self.h(k), s > 0.0, Signal::Output, level).0);
                    }
                }
            }
            if e0.abs() > band {
                let s = e0.signum();
                return Some(self.locate(k, 0.0, self.h(k), s > 0.0, Signal::Output, yf + s * band).0);
            }
        }
        Some(0.0)
    }

    /// Suprema of `y` and of `−y` (in that order) over the samples and
    /// intervals from `k0` on, and over t → ∞ when `limit` is the final value
    /// of a stable response: the best sample, then every interior maximum that
    /// the tangent bound cannot exclude, located exactly. The limit takes part
    /// from the start (time None; a sample or maximum replaces it only when
    /// strictly larger), so maxima below it are not located: a response
    /// approaching y_final from below with ripple would otherwise locate every
    /// ripple. `seed`: the suprema over the part before `k0` (the scan
    /// continues them, so that extending a trajectory does not rescan it). One
    /// pass for both signs: an interval holds a maximum of y or of −y, never both.
    fn extrema(&self, k0: usize, seed: Option<[Extremum; 2]>, limit: Option<f64>) -> [Extremum; 2] {
        let y = self.ys();
        let start = |s: f64| {
            let sample = Extremum { value: s * y[k0], time: Some(self.t(k0)) };
            match limit {
                Some(yf) if s * yf >= sample.value => Extremum { value: s * yf, time: None },
                _ => sample,
            }
        };
        let mut best = seed.unwrap_or([start(1.0), start(-1.0)]);
        for (k, &v) in y.iter().enumerate().skip(k0) {
            if v > best[0].value {
                best[0] = Extremum { value: v, time: Some(self.t(k)) };
            }
            if -v > best[1].value {
                best[1] = Extremum { value: -v, time: Some(self.t(k)) };
            }
        }
        for k in k0..self.n_int() {
            let (d0, d1, screen) = self.slopes(k);
            let (idx, s) = match (d0, d1) {
                (g0, g1) if g0 > 0.0 && g1 < 0.0 => (0, 1.0),
                (g0, g1) if g0 < 0.0 && g1 > 0.0 => (1, -1.0),
                _ => continue,
            };
            let b = &mut best[idx];
            let (f0, f1) = (s * y[k] - b.value, s * y[k + 1] - b.value);
            if !screen || guarded_tangent_max(f0, f1, s * d0, s * d1, self.h(k)) > 0.0 {
                let (tc, yc) = self.critical_point(k);
                if s * yc > b.value {
                    *b = Extremum { value: s * yc, time: Some(self.t(k) + tc) };
                }
            }
        }
        best
    }
}

/// The supremum of `s·y` from [`Sampled::extrema`] (`s = ±1`).
pub(super) fn supremum(ext: &[Extremum; 2], s: f64) -> Extremum {
    if s > 0.0 {
        ext[0]
    } else {
        ext[1]
    }
}

/// Sign of `y(t) − y(0⁺)` for small t > 0, i.e. of the first non-zero
/// Markov parameter `h_j` of `G = D + Σ_{j≥1} h_j s^{−j}` (0 if all vanish):
/// with N padded to the degree n of the denominator and `D = n₀/d₀`, the
/// residual `N − D·den` has the coefficients `n_j − D·d_j`, j ≥ 1, the first
/// non-zero of which is `h_j·d₀`. Exact from the coefficients (for a
/// strictly proper G it is the sign of `n_lead/d_lead`).
pub(super) fn initial_direction(g: &TransferFunction) -> f64 {
    let (den, nc) = (g.den().coeffs(), g.num().coeffs());
    let n = den.len() - 1;
    if n == 0 || nc.len() > n + 1 {
        return 0.0;
    }
    let mut num = vec![0.0; n + 1];
    num[n + 1 - nc.len()..].copy_from_slice(nc);
    let d = num[0] / den[0];
    (1..=n).map(|j| num[j] - d * den[j]).find(|&c| c != 0.0).map_or(0.0, |c| (c / den[0]).signum())
}

/// Upper bound of the maximum of f on `[0, h]` from the tangent lines at the
/// ends (`g0 > 0 > g1`), exact for concave f, with the excess over the larger
/// endpoint doubled as a guard.
fn guarded_tangent_max(f0: f64, f1: f64, g0: f64, g1: f64, h: f64) -> f64 {
    let tx = ((f1 - f0 - g1 * h) / (g0 - g1)).clamp(0.0, h);
    let ub = f0 + g0 * tx;
    let base = f0.max(f1);
    base + 2.0 * (ub - base).max(0.0)
}
