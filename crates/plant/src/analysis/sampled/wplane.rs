//! Discrete systems in the w-plane, computed without the z-domain polynomials
//! whose coefficients cannot hold the loop at small sample times.
//!
//! # Why
//! A pole or zero `s` of a continuous system sampled every `T` seconds lands
//! at `z = e^{sT} ≈ 1 + sT`. Its information is the offset `x = z − 1`, of
//! size `|s|·T`, which a polynomial in z keeps only in its last
//! `−log10(|s|T)` digits per root; a cluster of k roots near 1 is determined
//! by its coefficients only to `ε^{1/k}`-ish. Rooting the ZOH numerator in z
//! (and then mapping `a → (a − 1)/(a + 1)`) therefore gave phase margins off
//! by 6° at `Ts = 1e-8` s and "unstable" closed loops below — for the PID2 on
//! the k = 31 arm (tests/reference/sampled_fixtures.json).
//!
//! # Definitions
//! - `x = z − 1` (the δ-operator variable times T) and the scaled w-plane
//!   `w = (2/T)·(z − 1)/(z + 1)`, i.e. `z = (1 + wT/2)/(1 − wT/2)`,
//!   `x = wT/(1 − wT/2)`. The unit circle `z = e^{jωT}` is the imaginary
//!   axis `w = j·(2/T)·tan(ωT/2)` (≈ jω for ωT ≪ 1), the inside of the circle
//!   is the open left half-plane, z = 1 is w = 0, z = −1 (ω = π/T) is w = ∞
//!   and z = ∞ is w = 2/T. So a sampled loop `Ld(z)` as `Lw(w) = Ld(z(w))`
//!   has, on the imaginary axis, exactly the values of Ld on the unit circle,
//!   its poles and zeros near the continuous ones, and can be analysed by the
//!   continuous margins kernel (see [`super`]).
//! - ZOH of a proper `G = N/D` of order n: `Gd(z) = Nx(x)/Dx(x)` with
//!   `Dx = Π(x − (e^{pᵢT} − 1))` and `Nx = Dx·(h₀ + Σ_{k≥1} ĥ_k x^{−k})`
//!   truncated to a polynomial (Cayley–Hamilton), where `ĥ₀ = D(∞)` and
//!   `ĥ_k = T^k·C A^{k−1} φ₁(AT)^k B` are the Markov parameters in x
//!   (`Φ − I = AT·φ₁(AT)`, `Γ = T·φ₁(AT)·B`, `φ₁(y) = (e^y − 1)/y`).
//!   Both are computed from the transfer-function coefficients alone, with
//!   no root finding and no matrix exponential:
//!   `ĥ_k = Σ_m c_{k,m} ν_{k+m}`, `ν_j = T^j·μ_j` the continuous Markov
//!   parameters (long division of N by D), `c_{k,m}` the Taylor coefficients
//!   of `φ₁^k`; and Dx from its power sums `Σᵢ (e^{pᵢT} − 1)^k = Σ_m c_{k,m}
//!   σ_{k+m}`, `σ_j = Σᵢ (pᵢT)^j` (Newton's identities on the coefficients
//!   of D, and back). Exact poles at s = 0 are factored out first, so an
//!   integrator is exactly x = 0 (z = 1).
//! - Tustin `s = K(z − 1)/(z + 1)` is `s = (KT/2)·w`: `Cw(w) = C(KT/2·w)`,
//!   exactly C for K = 2/T.
//! - Second-order sections and z-polynomials with given (rounded) f64
//!   coefficients: Taylor shift to x (`p(1 + x)`), then to w — exact up to
//!   the double-double rounding, so the margins and responses of *what an
//!   export prints* can be compared with the exact discretization.
//!
//! # Precision and limits
//! Everything above runs in double-double (≈ 32 digits, the crate's `numerics::dd`) with
//! a running magnitude bound per coefficient; a coefficient smaller than
//! `NOISE` = 1e-23 times the magnitudes summed into it is
//! rounding residue of an exact cancellation and is set to zero (for the
//! undamped even plants of the paper `Gd(−1) = 0` exactly: the w-numerator's
//! leading coefficient). Results are rounded to f64 once, at the end. The
//! series terms are summed until below 1e-36 of the sum's magnitude; with
//! `|pT| ≤ π` (the Nyquist limit enforced by the export) their cancellation
//! costs at most `≈ 11^k` for `φ₁^k`, i.e. ≤ 13 digits for order n ≤ 12 at
//! the limit and nothing for `|pT| ≪ 1`. The remaining error is that of the
//! continuous data (f64 coefficients and roots) — the same as the continuous
//! margins. The polynomial sums underflow only for `|s|·T` below ~1e-30
//! per order, far below any sample time whose coefficients an export could
//! print (see `export::ExportModel::build`).

use crate::numerics::dd::{Dd, Tv};
use crate::{PlantError, Poly, TransferFunction};
use num_complex::Complex64;

/// Coefficients `c_{k,m}` of `φ₁(y)^k = Σ_m c_{k,m} y^m`, `φ₁(y) = (e^y − 1)/y`,
/// for k = 1..=kmax and m = 0..len.
struct Phi1Powers {
    c: Vec<Vec<Dd>>,
}

impl Phi1Powers {
    fn new(kmax: usize, len: usize) -> Phi1Powers {
        let mut base = vec![Dd::ONE; len];
        for m in 1..len {
            base[m] = base[m - 1].div_f64((m + 1) as f64);
        }
        let mut c = vec![base.clone()];
        for _ in 1..kmax {
            let prev = c.last().unwrap();
            let mut next = vec![Dd::ZERO; len];
            for (m, slot) in next.iter_mut().enumerate() {
                let mut acc = Dd::ZERO;
                for i in 0..=m {
                    acc = acc + prev[i] * base[m - i];
                }
                *slot = acc;
            }
            c.push(next);
        }
        Phi1Powers { c }
    }

    fn get(&self, k: usize, m: usize) -> Dd {
        self.c[k - 1].get(m).copied().unwrap_or(Dd::ZERO)
    }
}

/// Upper bound of `log(k^m/m!)`, the size of `c_{k,m}` (`φ₁ ≤ e^y` term by term).
fn log_ck_bound(k: usize, m: usize) -> f64 {
    let mut lf = 0.0;
    for i in 2..=m {
        lf += (i as f64).ln();
    }
    m as f64 * (k as f64).ln() - lf
}

/// Number of series terms m for `Σ_m c_{k,m} s_{k+m}` with `|s_j| ≲ R^j·(j+1)^{n}`:
/// until the bound is below 1e-36 of the first term's bound (at least 2n + 4).
fn series_len(k: usize, r: f64, n: usize) -> usize {
    let lr = r.max(1e-300).ln();
    let bound = |m: usize| log_ck_bound(k, m) + m as f64 * lr + n as f64 * ((k + m + 1) as f64).ln();
    let b0 = bound(0);
    let mut peak = b0;
    let mut m = 1;
    loop {
        let b = bound(m);
        peak = peak.max(b);
        if m >= 2 * n + 4 && b < peak - 36.0 * std::f64::consts::LN_10 {
            return m + 1;
        }
        m += 1;
        if m > 20_000 {
            return m;
        }
    }
}

/// A polynomial with tracked double-double coefficients, descending powers.
#[derive(Debug, Clone, PartialEq)]
pub struct TPoly(pub(crate) Vec<Tv>);

impl TPoly {
    /// From exact f64 coefficients.
    pub fn exact(c: &[f64]) -> TPoly {
        TPoly(c.iter().map(|&v| Tv::exact(v)).collect())
    }

    /// Product.
    pub fn mul(&self, o: &TPoly) -> TPoly {
        let mut out = vec![Tv::ZERO; self.0.len() + o.0.len() - 1];
        for (i, a) in self.0.iter().enumerate() {
            for (j, b) in o.0.iter().enumerate() {
                out[i + j] = out[i + j] + *a * *b;
            }
        }
        TPoly(out)
    }

    /// Sum (descending powers, aligned at the constant term).
    pub fn add(&self, o: &TPoly) -> TPoly {
        let n = self.0.len().max(o.0.len());
        let mut out = vec![Tv::ZERO; n];
        for p in [self, o] {
            let off = n - p.0.len();
            for (i, v) in p.0.iter().enumerate() {
                out[off + i] = out[off + i] + *v;
            }
        }
        TPoly(out)
    }

    /// Residue of exact cancellations set to zero, rounded to f64, leading zeros dropped.
    pub fn to_poly(&self) -> Poly {
        Poly::from_coeffs(self.0.iter().map(|v| v.clean().to_f64()).collect())
    }

    /// Taylor shift `q(x) = p(1 + x)` (repeated synthetic division, exact
    /// additions in double-double).
    pub fn shift_one(&self) -> TPoly {
        let mut a = self.0.clone();
        let n = a.len();
        for i in 0..n {
            for j in 1..n - i {
                a[j] = a[j] + a[j - 1];
            }
        }
        TPoly(a)
    }
}

/// A discrete system as polynomials in `x = z − 1`, both of the same length
/// n + 1 (descending powers; `den[0] = 1`, leading zeros of `num` are zeros
/// at z = ∞, i.e. pure delays).
#[derive(Debug, Clone, PartialEq)]
pub struct XForm {
    /// Numerator in x.
    pub num: TPoly,
    /// Denominator in x.
    pub den: TPoly,
}

/// A discrete system in the scaled w-plane (module docs), descending powers
/// of w (rad/s), with its sample time.
#[derive(Debug, Clone, PartialEq)]
pub struct WTf {
    /// Numerator in w.
    pub num: TPoly,
    /// Denominator in w.
    pub den: TPoly,
    /// Sample time, s.
    pub ts_s: f64,
}

/// `T^i` in double-double, i = 0..len.
fn powers(t: f64, len: usize) -> Vec<Dd> {
    let mut p = vec![Dd::ONE; len];
    for i in 1..len {
        p[i] = p[i - 1] * Dd::from_f64(t);
    }
    p
}

/// ZOH equivalent of a proper `g` in x (module docs).
pub fn zoh_x(g: &TransferFunction, ts_s: f64) -> Result<XForm, PlantError> {
    g.require_proper("g")?;
    crate::model::error::check_positive("ts_s", ts_s)?;
    let d = g.den().coeffs();
    let n = d.len() - 1;
    let mut b = vec![0.0; n + 1 - g.num().coeffs().len()];
    b.extend_from_slice(g.num().coeffs());
    if n == 0 {
        return Ok(XForm {
            num: TPoly(vec![Tv::from_dd(Dd::from_f64(b[0]) / Dd::from_f64(d[0]))]),
            den: TPoly::exact(&[1.0]),
        });
    }
    let tp = powers(ts_s, n + 1);
    let lead = Dd::from_f64(d[0]);
    // Monic, scaled: â_i = (d_i/d_0)·T^i, b̂_j = (b_j/d_0)·T^j.
    let ahat: Vec<Tv> = (0..=n).map(|i| Tv::from_dd(Dd::from_f64(d[i]) / lead * tp[i])).collect();
    let bhat: Vec<Tv> = (0..=n).map(|j| Tv::from_dd(Dd::from_f64(b[j]) / lead * tp[j])).collect();
    let q = d.iter().rev().take_while(|&&v| v == 0.0).count();
    let nr = n - q;

    // Spectral radius of A·T, for the series lengths (from the f64 poles, 10 % margin).
    let r = 1.1 * g.poles()?.iter().map(|p| p.norm()).fold(0.0, f64::max) * ts_s;
    let lens: Vec<usize> = (1..=n).map(|k| series_len(k, r, n)).collect();
    let need = lens.iter().enumerate().map(|(i, &l)| i + 1 + l).max().unwrap_or(1) + 1;
    let c = Phi1Powers::new(n, lens.iter().copied().max().unwrap_or(1) + 1);

    // Scaled Markov parameters ν_j = T^j μ_j: ν_j = b̂_j − Σ_i â_i ν_{j−i}.
    let mut nu = vec![Tv::ZERO; need];
    for j in 0..need {
        let mut acc = if j <= n { bhat[j] } else { Tv::ZERO };
        for i in 1..=n.min(j) {
            acc = acc - ahat[i] * nu[j - i];
        }
        nu[j] = acc;
    }
    let series = |seq: &[Tv], k: usize| -> Tv {
        let mut acc = Tv::ZERO;
        for m in 0..lens[k - 1] {
            if k + m >= seq.len() {
                break;
            }
            acc = acc + Tv::from_dd(c.get(k, m)) * seq[k + m];
        }
        acc
    };
    let mut h = vec![nu[0]];
    for k in 1..=n {
        h.push(series(&nu, k));
    }

    // Dx: power sums σ_j of the non-zero roots pT (Newton's identities on the
    // reduced monic denominator), P_k = Σ (e^{pT} − 1)^k, then back to coefficients.
    let mut alpha = vec![Tv::exact(1.0)];
    if nr > 0 {
        let mut sigma = vec![Tv::exact(nr as f64)];
        for m in 1..need {
            // s_m = −m·a_m [m ≤ n] − Σ_{i=1}^{min(m−1, n)} a_i s_{m−i}.
            let mut acc = if m <= nr { -(ahat[m] * Tv::exact(m as f64)) } else { Tv::ZERO };
            for i in 1..=nr.min(m - 1) {
                acc = acc - ahat[i] * sigma[m - i];
            }
            sigma.push(acc);
        }
        let p: Vec<Tv> = (1..=nr).map(|k| series(&sigma, k)).collect();
        let mut e = vec![Tv::exact(1.0)];
        for k in 1..=nr {
            let mut acc = Tv::ZERO;
            for i in 1..=k {
                let t = e[k - i] * p[i - 1];
                acc = if i % 2 == 1 { acc + t } else { acc - t };
            }
            e.push(acc.div_exact(k as f64));
        }
        for (k, ek) in e.iter().enumerate().skip(1) {
            alpha.push(if k % 2 == 1 { -*ek } else { *ek });
        }
    }
    alpha.extend(std::iter::repeat_n(Tv::ZERO, q));

    // Nx = Dx · (ĥ₀ + Σ ĥ_k x^{−k}), truncated: β_k = Σ_{j≤k} α_j ĥ_{k−j}.
    let beta: Vec<Tv> = (0..=n)
        .map(|k| {
            let mut acc = Tv::ZERO;
            for j in 0..=k {
                acc = acc + alpha[j] * h[k - j];
            }
            acc.clean()
        })
        .collect();
    let alpha: Vec<Tv> = alpha.into_iter().map(Tv::clean).collect();
    for v in beta.iter().chain(&alpha) {
        if !v.v.is_finite() {
            return Err(PlantError::Numerical {
                what: format!("ZOH at Ts = {ts_s} s: a coefficient overflowed in the x = z − 1 form"),
            });
        }
    }
    Ok(XForm { num: TPoly(beta), den: TPoly(alpha) })
}

impl XForm {
    /// The same system in the w-plane: `P(x(w))·(1 − wT/2)^n`.
    pub fn to_w(&self, ts_s: f64) -> WTf {
        let n = self.den.0.len().max(self.num.0.len()) - 1;
        let sub = |p: &TPoly| -> TPoly {
            let mut pi = vec![Tv::ZERO; n + 1 - p.0.len()];
            pi.extend_from_slice(&p.0);
            let tp = powers(ts_s, n + 1);
            // Σ_i π_i u^{n−i} (1 − u/2)^i, u = wT; coefficient of u^j.
            let mut out = vec![Tv::ZERO; n + 1];
            for (i, &c) in pi.iter().enumerate() {
                if c.is_zero() && c.m == 0.0 {
                    continue;
                }
                let mut binom = 1.0f64;
                for l in 0..=i {
                    let j = n - i + l;
                    let coef = binom * (-0.5f64).powi(l as i32);
                    out[n - j] = out[n - j] + c * Tv::exact(coef);
                    binom = binom * (i - l) as f64 / (l + 1) as f64;
                }
            }
            for (idx, v) in out.iter_mut().enumerate() {
                let j = n - idx;
                *v = *v * Tv::from_dd(tp[j]);
            }
            TPoly(out)
        };
        WTf { num: sub(&self.num), den: sub(&self.den), ts_s }
    }

    /// Zeros of the numerator, as offsets x = z − 1 (leading zeros are zeros at z = ∞, not listed).
    pub fn zeros_x(&self) -> Result<Vec<Complex64>, PlantError> {
        let p = self.num.to_poly();
        if p.is_zero() {
            return Err(PlantError::Numerical { what: "ZOH equivalent has a zero numerator".into() });
        }
        if p.degree() == 0 {
            Ok(vec![])
        } else {
            p.roots()
        }
    }

    /// Leading coefficient of the numerator (the z-domain gain, `den` is monic).
    pub fn gain(&self) -> f64 {
        self.num.to_poly().lead()
    }
}

/// ZOH equivalent of a proper `g` in the w-plane (module docs).
pub fn zoh_w(g: &TransferFunction, ts_s: f64) -> Result<WTf, PlantError> {
    Ok(zoh_x(g, ts_s)?.to_w(ts_s))
}

/// Tustin equivalent of `c` with constant K in the w-plane: `C(K·T/2·w)` (module docs).
pub fn tustin_w(c: &TransferFunction, ts_s: f64, k: f64) -> WTf {
    let lambda = Dd::from_f64(k) * Dd::from_f64(ts_s) / Dd::from_f64(2.0);
    let lambda = if k == 2.0 / ts_s { Dd::ONE } else { lambda };
    let scale = |p: &Poly| -> TPoly {
        let n = p.degree();
        let lp = {
            let mut v = vec![Dd::ONE; n + 1];
            for i in 1..=n {
                v[i] = v[i - 1] * lambda;
            }
            v
        };
        TPoly(p.coeffs().iter().enumerate().map(|(i, &a)| Tv::exact(a) * Tv::from_dd(lp[n - i])).collect())
    };
    WTf { num: scale(c.num()), den: scale(c.den()), ts_s }
}

/// A z-domain system given by f64 polynomials in z (descending powers, as
/// printed) in the w-plane, exactly up to double-double rounding.
pub fn z_polys_w(num: &[f64], den: &[f64], ts_s: f64) -> WTf {
    let n = num.len().max(den.len());
    let pad = |p: &[f64]| {
        let mut v = vec![0.0; n - p.len()];
        v.extend_from_slice(p);
        TPoly::exact(&v).shift_one()
    };
    XForm { num: pad(num), den: pad(den) }.to_w(ts_s)
}

impl WTf {
    /// Series connection (same sample time).
    pub fn series(&self, o: &WTf) -> WTf {
        WTf { num: self.num.mul(&o.num), den: self.den.mul(&o.den), ts_s: self.ts_s }
    }

    /// As an f64 transfer function in w (residue cleaned, one rounding).
    pub fn to_tf(&self) -> Result<TransferFunction, PlantError> {
        TransferFunction::from_polys(self.num.to_poly(), self.den.to_poly())
    }

    /// `Ld(e^{jωT})` at ω in rad/s, i.e. `Lw(j·(2/T)·tan(ωT/2))`.
    pub fn freq_response(&self, w_rad_s: f64) -> Complex64 {
        let wv = 2.0 / self.ts_s * (0.5 * w_rad_s * self.ts_s).tan();
        let s = Complex64::new(0.0, wv);
        self.num.to_poly().eval(s) / self.den.to_poly().eval(s)
    }
}

/// Largest relative deviation `|H(e^{jωT}) − R(e^{jωT})|/|R(e^{jωT})|` over
/// `freqs` (rad/s), and where it occurs.
pub fn max_rel_deviation(h: &WTf, reference: &WTf, freqs: &[f64]) -> (f64, f64) {
    let (hn, hd, rn, rd) =
        (h.num.to_poly(), h.den.to_poly(), reference.num.to_poly(), reference.den.to_poly());
    let mut worst = (0.0, f64::NAN);
    for &w in freqs {
        let wv = 2.0 / h.ts_s * (0.5 * w * h.ts_s).tan();
        let s = Complex64::new(0.0, wv);
        let (a, b) = (hn.eval(s) / hd.eval(s), rn.eval(s) / rd.eval(s));
        let dev = if b.norm() > 0.0 && b.norm().is_finite() { (a - b).norm() / b.norm() } else { 0.0 };
        let dev = if dev.is_nan() { f64::INFINITY } else { dev };
        if dev > worst.0 || worst.1.is_nan() {
            worst = (dev, w);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(n: &[f64], d: &[f64]) -> TransferFunction {
        TransferFunction::new(n, d).unwrap()
    }

    fn coeffs(p: &TPoly) -> Vec<f64> {
        p.0.iter().map(|v| v.clean().to_f64()).collect()
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1e-300)
    }

    #[test]
    fn zoh_integrators_by_hand() {
        // 1/s → T/(z − 1) = T/x; in w: (1 − wT/2)/w.
        for t in [1e-2, 1e-9] {
            let x = zoh_x(&tf(&[1.0], &[1.0, 0.0]), t).unwrap();
            assert_eq!(coeffs(&x.den), vec![1.0, 0.0]);
            assert_eq!(coeffs(&x.num)[0], 0.0);
            assert!(close(coeffs(&x.num)[1], t, 1e-15));
            let w = x.to_w(t);
            let (n, d) = (w.num.to_poly(), w.den.to_poly());
            let k = d.lead();
            assert!(
                close(n.coeffs()[0] / k, -t / 2.0, 1e-15) && close(n.coeffs()[1] / k, 1.0, 1e-15),
                "{n:?} {d:?}"
            );
            assert_eq!(d.degree(), 1);
            assert_eq!(d.coeffs()[1], 0.0);
        }
        // 1/s² → T²/2·(z + 1)/(z − 1)² = T²/2·(x + 2)/x²; in w: (1 − wT/2)/w².
        for t in [0.1, 1e-7] {
            let x = zoh_x(&tf(&[1.0], &[1.0, 0.0, 0.0]), t).unwrap();
            assert_eq!(coeffs(&x.den), vec![1.0, 0.0, 0.0]);
            let b = coeffs(&x.num);
            assert!(b[0] == 0.0 && close(b[1], t * t / 2.0, 1e-15) && close(b[2], t * t, 1e-15), "{b:?}");
            let w = x.to_w(t).to_tf().unwrap().normalized();
            let n = w.num().coeffs();
            assert_eq!(w.den().coeffs(), &[1.0, 0.0, 0.0]);
            assert!(close(n[0], -t / 2.0, 1e-14) && close(n[1], 1.0, 1e-14), "{n:?}");
        }
    }

    #[test]
    fn zoh_first_order_by_hand_at_tiny_ts() {
        // a/(s + a) → (1 − e^{−aT})/(z − e^{−aT}) = −expm1(−aT)/(x − expm1(−aT)).
        let a = 3.0f64;
        for t in [0.05f64, 1e-6, 1e-12] {
            let e = (-a * t).exp_m1();
            let x = zoh_x(&tf(&[a], &[1.0, a]), t).unwrap();
            let (n, d) = (coeffs(&x.num), coeffs(&x.den));
            assert!(n[0] == 0.0 && close(n[1], -e, 1e-15), "{n:?} vs {}", -e);
            assert!(close(d[1], -e, 1e-15), "{d:?}");
            // w-pole (2/T)·tanh(−aT/2).
            let w = x.to_w(t).to_tf().unwrap();
            let p = w.poles().unwrap()[0].re;
            assert!(close(p, 2.0 / t * (-a * t / 2.0).tanh(), 1e-14), "{p}");
        }
    }

    #[test]
    fn even_undamped_plant_has_gd_minus_one_exactly_zero() {
        // Step response of an even undamped plant is a sum of cosines with y(0) = 0,
        // so Gd(−1) = y(0) = 0 for every T: the w-numerator has one degree less.
        let g = tf(&[31.0], &[0.00012, 0.0, 1.05717844, 0.0, 24.632910000000003]);
        for t in [0.03, 1e-3, 1e-9] {
            let w = zoh_w(&g, t).unwrap();
            assert!(w.num.0[0].clean().is_zero(), "{t}: {:?}", w.num.0[0]);
            assert!(!w.num.0[1].clean().is_zero());
        }
    }

    #[test]
    fn taylor_shift_by_hand() {
        // p(z) = z² − 3z + 2 = (z − 1)(z − 2) → p(1 + x) = x² − x.
        let q = TPoly::exact(&[1.0, -3.0, 2.0]).shift_one();
        assert_eq!(coeffs(&q), vec![1.0, -1.0, 0.0]);
    }

    #[test]
    fn tustin_w_is_the_continuous_controller() {
        let c = tf(&[1.0, 2.0], &[1.0, 3.0, 0.0]);
        let w = tustin_w(&c, 1e-3, 2.0 / 1e-3).to_tf().unwrap();
        assert_eq!(w, c);
    }
}
