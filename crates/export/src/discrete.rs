//! Discrete-time transfer functions `H(z) = num(z)/den(z)` (descending powers
//! of z) and the discretization of a continuous one: Tustin (bilinear, with
//! optional prewarping) and the exact zero-order hold.
//!
//! Both work on poles and zeros, so that a pole at s = 0 (integral action)
//! becomes the pole z = 1 *exactly*, as does every mapped pole of a Tustin or
//! ZOH equivalent (`(K+p)/(K−p)` and `e^{pT}` are 1 for p = 0 in floating
//! point):
//! - Tustin, `s = K (z − 1)/(z + 1)` with `K = 2/T`, or `K = ω_p / tan(ω_p T/2)`
//!   when prewarped at ω_p (then `H(e^{jω_p T}) = C(jω_p)` exactly). Each factor
//!   `s − a` becomes `(K − a)(z − (K + a)/(K − a))/(z + 1)`, so zeros and poles
//!   map one to one and the relative degree adds zeros at z = −1.
//! - ZOH, `H(z) = (1 − z⁻¹)·Z{G(s)/s}`: poles `e^{pT}`; the numerator from
//!   the Markov parameters in `x = z − 1` and Cayley–Hamilton, computed in
//!   double-double from the transfer-function coefficients (see
//!   [`crate::wplane`]: the z-domain Markov parameters of the transition pair
//!   lose `|s·T|` digits per root near z = 1).

use num_complex::Complex64;
use plant::sampled::wplane::{self, WTf};
use plant::{PlantError, Poly, TransferFunction};
use serde::Serialize;

/// A discrete-time SISO transfer function `num(z)/den(z)`, descending powers
/// of z, sample time in seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteTf {
    num: Poly,
    den: Poly,
    ts_s: f64,
}

impl DiscreteTf {
    /// From polynomials in z (descending powers) and the sample time.
    pub fn new(num: Poly, den: Poly, ts_s: f64) -> Result<DiscreteTf, PlantError> {
        plant::check_positive("ts_s", ts_s)?;
        if den.is_zero() {
            return Err(PlantError::AllZero { field: "den".into() });
        }
        Ok(DiscreteTf { num, den, ts_s })
    }

    /// Numerator in z.
    pub fn num(&self) -> &Poly {
        &self.num
    }

    /// Denominator in z.
    pub fn den(&self) -> &Poly {
        &self.den
    }

    /// Sample time, s.
    pub fn ts_s(&self) -> f64 {
        self.ts_s
    }

    /// Value at a complex point z.
    pub fn eval(&self, z: Complex64) -> Complex64 {
        self.num.eval(z) / self.den.eval(z)
    }

    /// Frequency response `H(e^{jωT})` at ω in rad/s.
    pub fn freq_response(&self, w_rad_s: f64) -> Complex64 {
        self.eval(Complex64::from_polar(1.0, w_rad_s * self.ts_s))
    }

    /// Series connection `self · other` (same sample time assumed).
    pub fn series(&self, other: &DiscreteTf) -> DiscreteTf {
        DiscreteTf { num: self.num.mul(&other.num), den: self.den.mul(&other.den), ts_s: self.ts_s }
    }

    /// Same system with a monic denominator.
    pub fn normalized(&self) -> DiscreteTf {
        let d = self.den.lead();
        DiscreteTf { num: self.num.scale(1.0 / d), den: self.den.scale(1.0 / d), ts_s: self.ts_s }
    }
}

/// Zero-pole-gain form in z: `H(z) = gain · Π(z − zᵢ) / Π(z − pᵢ)`.
#[derive(Debug, Clone, PartialEq)]
pub struct DiscreteZpk {
    /// Zeros (complex, conjugate pairs exact).
    pub zeros: Vec<Complex64>,
    /// Poles (complex, conjugate pairs exact; an integrator is exactly 1).
    pub poles: Vec<Complex64>,
    /// Gain (leading coefficient ratio of the z-polynomials).
    pub gain: f64,
}

impl DiscreteZpk {
    /// Value at a complex point z, in product form (accurate near clustered roots).
    pub fn eval(&self, z: Complex64) -> Complex64 {
        let n: Complex64 = self.zeros.iter().map(|r| z - r).product();
        let d: Complex64 = self.poles.iter().map(|r| z - r).product();
        self.gain * n / d
    }

    /// Frequency response `H(e^{jωT})` at ω in rad/s.
    pub fn freq_response(&self, w_rad_s: f64, ts_s: f64) -> Complex64 {
        self.eval(Complex64::from_polar(1.0, w_rad_s * ts_s))
    }

    /// Series connection: zeros and poles joined, gains multiplied (no cancellation).
    pub fn series(&self, other: &DiscreteZpk) -> DiscreteZpk {
        let mut zeros = self.zeros.clone();
        zeros.extend_from_slice(&other.zeros);
        let mut poles = self.poles.clone();
        poles.extend_from_slice(&other.poles);
        DiscreteZpk { zeros, poles, gain: self.gain * other.gain }
    }

    /// The same system as polynomials in z.
    pub fn to_tf(&self, ts_s: f64) -> Result<DiscreteTf, PlantError> {
        DiscreteTf::new(Poly::from_roots(&self.zeros).scale(self.gain), Poly::from_roots(&self.poles), ts_s)
    }
}

/// How the controller is discretized.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "method", rename_all = "lowercase")]
pub enum Method {
    /// Bilinear transform, optionally prewarped at `prewarp_rad_s`.
    Tustin {
        /// Frequency (rad/s) at which the discrete response equals the continuous one.
        prewarp_rad_s: Option<f64>,
    },
    /// Zero-order hold (step invariance).
    Zoh,
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Method::Tustin { prewarp_rad_s: None } => write!(f, "Tustin"),
            Method::Tustin { prewarp_rad_s: Some(w) } => write!(f, "Tustin prewarped at {w} rad/s"),
            Method::Zoh => write!(f, "ZOH"),
        }
    }
}

/// A discretized system in three forms.
#[derive(Debug, Clone, PartialEq)]
pub struct Discretized {
    /// Polynomial form in z (expanded from `zpk`; at small sample times its
    /// f64 coefficients no longer hold the roots near z = 1, see
    /// [`crate::CoefficientAccuracy`]).
    pub tf: DiscreteTf,
    /// Zero-pole-gain form (the one the second-order sections are built from).
    pub zpk: DiscreteZpk,
    /// The w-plane form computed without z-polynomials ([`crate::wplane`]):
    /// the accurate one, used for the sampled-loop margins.
    pub w: WTf,
}

/// Discretize a proper `c` with sample time `ts_s` by `method`.
pub fn discretize(c: &TransferFunction, ts_s: f64, method: Method) -> Result<Discretized, PlantError> {
    match method {
        Method::Tustin { prewarp_rad_s } => tustin(c, ts_s, prewarp_rad_s),
        Method::Zoh => zoh(c, ts_s),
    }
}

/// Tustin constant `K` of `s = K (z − 1)/(z + 1)`: `2/T`, or `ω_p / tan(ω_p T/2)`
/// when prewarped (requires 0 < ω_p < π/T).
pub fn tustin_constant(ts_s: f64, prewarp_rad_s: Option<f64>) -> Result<f64, PlantError> {
    plant::check_positive("ts_s", ts_s)?;
    match prewarp_rad_s {
        None => Ok(2.0 / ts_s),
        Some(wp) => {
            plant::check_positive("prewarp_rad_s", wp)?;
            if wp * ts_s >= std::f64::consts::PI {
                return Err(PlantError::OutOfRange {
                    field: "prewarp_rad_s".into(),
                    value: wp,
                    requirement: format!(
                        "must be below the Nyquist frequency π/Ts = {} rad/s",
                        std::f64::consts::PI / ts_s
                    ),
                });
            }
            Ok(wp / (0.5 * wp * ts_s).tan())
        }
    }
}

/// Tustin (bilinear) equivalent of a proper `c` (module docs).
pub fn tustin(
    c: &TransferFunction,
    ts_s: f64,
    prewarp_rad_s: Option<f64>,
) -> Result<Discretized, PlantError> {
    c.require_proper("controller")?;
    let k = tustin_constant(ts_s, prewarp_rad_s)?;
    let zpk = c.zpk()?;
    let mut gain = Complex64::new(zpk.gain, 0.0);
    let mut map = |a: Complex64, is_pole: bool| -> Result<Complex64, PlantError> {
        let km = Complex64::new(k, 0.0) - a;
        if km.norm() == 0.0 {
            return Err(PlantError::Invalid {
                field: "controller".into(),
                message: format!(
                    "a {} at s = {k} maps to z = ∞ under Tustin",
                    if is_pole { "pole" } else { "zero" }
                ),
            });
        }
        if is_pole {
            gain /= km;
        } else {
            gain *= km;
        }
        Ok(exact_one((Complex64::new(k, 0.0) + a) / km, a))
    };
    let mut zeros = Vec::new();
    for &z in &zpk.zeros {
        zeros.push(map(z, false)?);
    }
    let mut poles = Vec::new();
    for &p in &zpk.poles {
        poles.push(map(p, true)?);
    }
    zeros.extend(std::iter::repeat_n(Complex64::new(-1.0, 0.0), poles.len() - zpk.zeros.len()));
    let zpk = DiscreteZpk { zeros, poles, gain: gain.re };
    Ok(Discretized { tf: zpk.to_tf(ts_s)?, zpk, w: wplane::tustin_w(c, ts_s, k) })
}

/// A mapped point of an s-plane point at the origin is exactly 1.
fn exact_one(mapped: Complex64, original: Complex64) -> Complex64 {
    if original.norm() == 0.0 {
        Complex64::new(1.0, 0.0)
    } else {
        mapped
    }
}

/// Exact zero-order-hold equivalent of a proper `g` (module docs): poles
/// `e^{pT}`, zeros and gain from the x = z − 1 form of [`wplane::zoh_x`]
/// (each zero to full relative precision of its offset from z = 1).
pub fn zoh(g: &TransferFunction, ts_s: f64) -> Result<Discretized, PlantError> {
    g.require_proper("g")?;
    plant::check_positive("ts_s", ts_s)?;
    let poles: Vec<Complex64> = g.poles()?.into_iter().map(|p| exact_one((p * ts_s).exp(), p)).collect();
    let x = wplane::zoh_x(g, ts_s)?;
    let zeros: Vec<Complex64> = x.zeros_x()?.into_iter().map(|r| r + 1.0).collect();
    let zpk = DiscreteZpk { zeros, poles, gain: x.gain() };
    Ok(Discretized { tf: zpk.to_tf(ts_s)?, zpk, w: x.to_w(ts_s) })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tf(n: &[f64], d: &[f64]) -> TransferFunction {
        TransferFunction::new(n, d).unwrap()
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * b.abs().max(1e-300)
    }

    #[test]
    fn zoh_first_order_by_hand() {
        // 1/(s + a) → ((1 − e^{−aT})/a) / (z − e^{−aT}).
        let (a, t) = (3.0, 0.05);
        let d = zoh(&tf(&[1.0], &[1.0, a]), t).unwrap().tf.normalized();
        let e = (-a * t).exp();
        assert_eq!(d.num().degree(), 0);
        assert!(close(d.num().coeffs()[0], (1.0 - e) / a, 1e-14), "{:?}", d.num());
        assert!(close(d.den().coeffs()[1], -e, 1e-15));
    }

    #[test]
    fn zoh_double_integrator_by_hand() {
        // 1/s² → T²/2 · (z + 1)/(z − 1)²; the poles are exactly 1.
        let t = 0.1;
        let d = zoh(&tf(&[1.0], &[1.0, 0.0, 0.0]), t).unwrap();
        assert!(d.zpk.poles.iter().all(|p| *p == Complex64::new(1.0, 0.0)));
        let n = d.tf.normalized();
        assert_eq!(n.den().coeffs(), &[1.0, -2.0, 1.0]);
        let b = n.num().coeffs();
        assert!(close(b[0], t * t / 2.0, 1e-13) && close(b[1], t * t / 2.0, 1e-13), "{b:?}");
    }

    #[test]
    fn tustin_by_hand() {
        // 1/(s + a), K = 2/T: (z + 1)/((K + a) z − (K − a)).
        let (a, t) = (3.0, 0.05);
        let k = 2.0 / t;
        let d = tustin(&tf(&[1.0], &[1.0, a]), t, None).unwrap().tf.normalized();
        let want_num = [1.0 / (k + a), 1.0 / (k + a)];
        let want_den = [1.0, -(k - a) / (k + a)];
        for i in 0..2 {
            assert!(close(d.num().coeffs()[i], want_num[i], 1e-14));
            assert!(close(d.den().coeffs()[i], want_den[i], 1e-14));
        }
        // Integrator Ki/s → Ki T/2 (z + 1)/(z − 1), pole exactly 1.
        let d = tustin(&tf(&[2.0], &[1.0, 0.0]), t, None).unwrap();
        assert_eq!(d.zpk.poles, vec![Complex64::new(1.0, 0.0)]);
        let n = d.tf.normalized();
        assert_eq!(n.den().coeffs(), &[1.0, -1.0]);
        assert!(close(n.num().coeffs()[0], 2.0 * t / 2.0, 1e-15) && close(n.num().coeffs()[1], t, 1e-15));
    }

    /// Tustin by direct polynomial substitution, N(s)(z+1)^n at s = K(z−1)/(z+1).
    fn tustin_substitution(c: &TransferFunction, k: f64) -> (Poly, Poly) {
        let n = c.den().degree();
        let sub = |p: &Poly| {
            let deg = p.degree();
            let mut acc = Poly::constant(0.0);
            for (i, &a) in p.coeffs().iter().enumerate() {
                let pow = deg - i;
                let mut term = Poly::constant(a * k.powi(pow as i32));
                for _ in 0..pow {
                    term = term.mul(&Poly::from_coeffs(vec![1.0, -1.0]));
                }
                for _ in 0..(n - pow) {
                    term = term.mul(&Poly::from_coeffs(vec![1.0, 1.0]));
                }
                acc = acc.add(&term);
            }
            acc
        };
        (sub(c.num()), sub(c.den()))
    }

    #[test]
    fn tustin_zpk_equals_substitution() {
        let c = tf(&[220.5, 23.8, 5078.2], &[1.0, 87.4, 1718.2, 0.0]);
        let t = 0.002;
        let d = tustin(&c, t, None).unwrap().tf.normalized();
        let (n, m) = tustin_substitution(&c, 2.0 / t);
        let (n, m) = (n.scale(1.0 / m.lead()), m.scale(1.0 / m.lead()));
        for (a, b) in d.num().coeffs().iter().zip(n.coeffs()) {
            assert!((a - b).abs() <= 1e-12 * n.max_abs(), "{a} vs {b}");
        }
        for (a, b) in d.den().coeffs().iter().zip(m.coeffs()) {
            assert!((a - b).abs() <= 1e-12 * m.max_abs(), "{a} vs {b}");
        }
    }

    #[test]
    fn prewarp_matches_gain_and_phase_at_the_prewarp_frequency() {
        let c = tf(&[1.0, 2.0, 400.0], &[1.0, 4.0, 100.0, 0.0]);
        let t = 0.02;
        let wp = 60.0; // ω_p T = 1.2 rad: plain Tustin is visibly warped there
        let d = tustin(&c, t, Some(wp)).unwrap();
        let want = c.freq_response(wp);
        let got = d.tf.freq_response(wp);
        assert!((got - want).norm() <= 1e-12 * want.norm(), "{got} vs {want}");
        let plain = tustin(&c, t, None).unwrap().tf.freq_response(wp);
        assert!((plain - want).norm() > 1e-3 * want.norm());
        assert!(tustin(&c, t, Some(200.0)).is_err());
    }

    #[test]
    fn zoh_matches_sampled_step_response() {
        // Step invariance: the discrete step response equals the continuous one at t = kT.
        let g = tf(&[4.0, 8.0], &[1.0, 0.6, 4.0, 0.0]);
        let t = 0.1;
        let d = zoh(&g, t).unwrap().tf.normalized();
        // Continuous step response of 4(s+2)/(s(s²+0.6s+4)) by the plant crate.
        let resp = plant::step_response(&g, Some(2.0), Some(21)).unwrap();
        let (b, a) = (d.num().coeffs().to_vec(), d.den().coeffs().to_vec());
        let n = a.len() - 1;
        let mut bb = vec![0.0; n + 1 - b.len()];
        bb.extend(b);
        let mut y = [0.0; 21];
        for k in 0..21 {
            let mut acc = 0.0;
            for j in 0..=n {
                if k >= j {
                    acc += bb[j]; // u = 1 for k ≥ 0
                    if j > 0 {
                        acc -= a[j] * y[k - j];
                    }
                }
            }
            y[k] = acc;
        }
        for (k, (yk, ok)) in y.iter().zip(&resp.output).enumerate() {
            assert!((yk - ok).abs() < 1e-12 * resp.output[20].abs(), "{k}: {yk} vs {ok}");
        }
    }
}
