//! The transfer-function type: `G(s) = num(s)/den(s)`, real coefficients in
//! descending powers of s, and block-diagram algebra on it.

use crate::model::error::PlantError;
use crate::model::fmt::fmt_g;
use crate::model::poly::Poly;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// A continuous-time SISO transfer function `num(s)/den(s)`.
///
/// Invariants: finite coefficients, non-zero numerator and denominator.
/// Improper transfer functions are representable (an ideal PID is one);
/// operations that need a proper system check with [`TransferFunction::require_proper`].
/// No common factors are ever cancelled implicitly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransferFunction {
    num: Poly,
    den: Poly,
}

/// Zero-pole-gain form: `G(s) = gain · Π(s − zᵢ) / Π(s − pᵢ)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Zpk {
    /// Zeros (rad/s, complex).
    pub zeros: Vec<Complex64>,
    /// Poles (rad/s, complex).
    pub poles: Vec<Complex64>,
    /// High-frequency gain `num[0]/den[0]`.
    pub gain: f64,
}

/// Coefficients whose largest magnitude is beyond 2^±NORMALIZE_EXP are
/// rescaled by a common power of two ([`TransferFunction::from_polys`]).
pub const NORMALIZE_EXP: i32 = 128;

impl TransferFunction {
    /// Build from numerator and denominator coefficients (descending powers of s).
    /// Rejects empty lists, NaN/∞ and all-zero polynomials, naming `num` or `den`.
    pub fn new(num: &[f64], den: &[f64]) -> Result<Self, PlantError> {
        let num = Poly::new("num", num)?;
        let den = Poly::new("den", den)?;
        Self::from_polys(num, den)
    }

    /// Build from polynomials (rejects zero numerator or denominator).
    ///
    /// Scale: numerator and denominator may be multiplied by any common
    /// factor without changing L. When the largest coefficient lies outside
    /// 2^±128 (`NORMALIZE_EXP`), both are divided by the same power of two (an
    /// exact operation) so that it lies in [1, 2): every computation on the
    /// loop (products, |N|², eigenvalues) then stays far from overflow and
    /// underflow, and gives the same numbers as for the unscaled loop.
    /// Ordinary coefficients are stored as given.
    pub fn from_polys(num: Poly, den: Poly) -> Result<Self, PlantError> {
        if den.is_zero() {
            return Err(PlantError::AllZero { field: "den".into() });
        }
        if num.is_zero() {
            return Err(PlantError::AllZero { field: "num".into() });
        }
        let mx = num.max_abs().max(den.max_abs());
        let e = if mx > 0.0 && mx.is_finite() { mx.log2().floor() as i32 } else { 0 };
        if e.abs() > NORMALIZE_EXP {
            let scale = |p: &Poly| -> Option<Poly> {
                let c: Vec<f64> =
                    p.coeffs().iter().map(|&v| crate::numerics::pow2::pow2_scale(v, -e)).collect();
                let lossless = p
                    .coeffs()
                    .iter()
                    .zip(&c)
                    .all(|(a, b)| (*a == 0.0) == (*b == 0.0) && (*a == 0.0 || b.is_normal()));
                lossless.then(|| Poly::from_coeffs(c))
            };
            if let (Some(n), Some(d)) = (scale(&num), scale(&den)) {
                return Ok(TransferFunction { num: n, den: d });
            }
        }
        Ok(TransferFunction { num, den })
    }

    /// Constant gain `k` (non-zero).
    pub fn gain(k: f64) -> Result<Self, PlantError> {
        Self::new(&[k], &[1.0])
    }

    /// Numerator polynomial.
    pub fn num(&self) -> &Poly {
        &self.num
    }

    /// Denominator polynomial.
    pub fn den(&self) -> &Poly {
        &self.den
    }

    /// Order: degree of the denominator.
    pub fn order(&self) -> usize {
        self.den.degree()
    }

    /// True when deg num ≤ deg den.
    pub fn is_proper(&self) -> bool {
        self.num.degree() <= self.den.degree()
    }

    /// True when deg num < deg den.
    pub fn is_strictly_proper(&self) -> bool {
        self.num.degree() < self.den.degree()
    }

    /// The integral action of a transfer function with a simple pole at
    /// s = 0, `G = K/s + R(s)`: `K = lim s·G(s) = N(0)/D0(0)` for
    /// `G = N/(s·D0)`, and `R = ((N − K·D0)/s)/D0`, the numerator's root at
    /// 0 removed (its constant term is zero up to rounding); `R` None when
    /// it is zero (a pure integrator). None without such a pole (no pole at
    /// 0, a double one, or a zero there too).
    pub fn integral_split(&self) -> Option<(f64, Option<TransferFunction>)> {
        let k = self.integral_residue()?;
        self.minus_integral(k).map(|r| (k, r))
    }

    /// `K = lim s·G(s)` of a simple pole at s = 0 (see
    /// [`TransferFunction::integral_split`]); None without one.
    pub fn integral_residue(&self) -> Option<f64> {
        let d = self.den().coeffs();
        let len = d.len();
        if len < 2 || d[len - 1] != 0.0 || d[len - 2] == 0.0 || self.num().constant_term() == 0.0 {
            return None;
        }
        Some(self.num().constant_term() / d[len - 2])
    }

    /// `G − k/s` for a `G = N/(s·D0)` with a simple pole at s = 0:
    /// `((N − k·D0)/s)/D0`, the numerator's constant term (zero up to
    /// rounding when `k` is the residue) dropped; None without such a pole,
    /// `Some(None)` when the difference is zero.
    pub fn minus_integral(&self, k: f64) -> Option<Option<TransferFunction>> {
        self.integral_residue()?;
        let d = self.den().coeffs();
        let d0 = Poly::from_coeffs(d[..d.len() - 1].to_vec());
        let q = self.num().sub(&d0.scale(k));
        let qc = q.coeffs();
        let q = Poly::from_coeffs(if qc.len() > 1 { qc[..qc.len() - 1].to_vec() } else { vec![0.0] });
        Some(TransferFunction::from_polys(q, d0).ok())
    }

    /// Error unless proper; `field` names the system in the message.
    pub fn require_proper(&self, field: &str) -> Result<(), PlantError> {
        if self.is_proper() {
            Ok(())
        } else {
            Err(PlantError::Improper {
                field: field.into(),
                num_degree: self.num.degree(),
                den_degree: self.den.degree(),
            })
        }
    }

    /// Value at a complex point s.
    pub fn eval(&self, s: Complex64) -> Complex64 {
        self.num.eval(s) / self.den.eval(s)
    }

    /// Frequency response `G(jω)` at ω in rad/s.
    pub fn freq_response(&self, w_rad_s: f64) -> Complex64 {
        self.eval(Complex64::new(0.0, w_rad_s))
    }

    /// DC gain `G(0)`; infinite (signed) for a pole at the origin, NaN when
    /// numerator and denominator both vanish at 0.
    pub fn dc_gain(&self) -> f64 {
        let n0 = self.num.constant_term();
        let d0 = self.den.constant_term();
        if d0 == 0.0 {
            if n0 == 0.0 {
                f64::NAN
            } else {
                f64::INFINITY.copysign(n0)
            }
        } else {
            n0 / d0
        }
    }

    /// Poles (roots of the denominator), rad/s.
    pub fn poles(&self) -> Result<Vec<Complex64>, PlantError> {
        self.den.roots()
    }

    /// Zeros (roots of the numerator), rad/s.
    pub fn zeros(&self) -> Result<Vec<Complex64>, PlantError> {
        if self.num.degree() == 0 {
            Ok(vec![])
        } else {
            self.num.roots()
        }
    }

    /// Zero-pole-gain form.
    pub fn zpk(&self) -> Result<Zpk, PlantError> {
        Ok(Zpk { zeros: self.zeros()?, poles: self.poles()?, gain: self.num.lead() / self.den.lead() })
    }

    /// Series connection `self · other`.
    pub fn series(&self, other: &TransferFunction) -> TransferFunction {
        TransferFunction { num: self.num.mul(&other.num), den: self.den.mul(&other.den) }
    }

    /// Parallel connection `self + other`.
    pub fn parallel(&self, other: &TransferFunction) -> Result<TransferFunction, PlantError> {
        let num = self.num.mul(&other.den).add(&other.num.mul(&self.den));
        Self::from_polys(num, self.den.mul(&other.den))
    }

    /// Negative-feedback connection `self / (1 + self·h)`, with no cancellation:
    /// numerator `Ng·Dh`, denominator `Dg·Dh + Ng·Nh`.
    pub fn feedback(&self, h: &TransferFunction) -> Result<TransferFunction, PlantError> {
        let num = self.num.mul(&h.den);
        let den = self.den.mul(&h.den).add(&self.num.mul(&h.num));
        Self::from_polys(num, den)
    }

    /// Unity negative feedback `T = L/(1+L)`: numerator `N`, denominator `D + N`.
    pub fn unity_feedback(&self) -> Result<TransferFunction, PlantError> {
        Self::from_polys(self.num.clone(), self.den.add(&self.num))
    }

    /// Sensitivity `S = 1/(1+L) = D/(D+N)` of the unity-feedback loop `L = self`.
    pub fn sensitivity(&self) -> Result<TransferFunction, PlantError> {
        Self::from_polys(self.den.clone(), self.den.add(&self.num))
    }

    /// Multiply by a scalar gain.
    pub fn scale(&self, k: f64) -> Result<TransferFunction, PlantError> {
        Self::from_polys(self.num.scale(k), self.den.clone())
    }

    /// Same system with the denominator made monic (leading coefficient 1).
    pub fn normalized(&self) -> TransferFunction {
        let d = self.den.lead();
        TransferFunction { num: self.num.scale(1.0 / d), den: self.den.scale(1.0 / d) }
    }
}

impl std::fmt::Display for TransferFunction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({}) / ({})", format_poly(&self.num, "s"), format_poly(&self.den, "s"))
    }
}

/// Human-readable polynomial, e.g. `1.2 s^2 + 3 s + 4`.
pub fn format_poly(p: &Poly, var: &str) -> String {
    let n = p.degree();
    let mut parts: Vec<String> = Vec::new();
    for (i, &a) in p.coeffs().iter().enumerate() {
        if a == 0.0 && n > 0 {
            continue;
        }
        let k = n - i;
        let mag = fmt_g(a.abs()).to_string();
        let term = match k {
            0 => mag,
            1 => format!("{mag} {var}"),
            _ => format!("{mag} {var}^{k}"),
        };
        if parts.is_empty() {
            parts.push(if a < 0.0 { format!("-{term}") } else { term });
        } else {
            parts.push(format!("{} {term}", if a < 0.0 { "-" } else { "+" }));
        }
    }
    parts.join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_input_with_field_names() {
        assert_eq!(
            TransferFunction::new(&[1.0], &[0.0, 0.0]).unwrap_err().to_string(),
            "den: all coefficients are zero"
        );
        let e = TransferFunction::new(&[1.0, f64::INFINITY], &[1.0, 1.0]).unwrap_err();
        assert!(e.to_string().contains("num[1]"));
        assert!(TransferFunction::new(&[], &[1.0]).is_err());
        let g = TransferFunction::new(&[1.0, 0.0, 0.0], &[1.0, 1.0]).unwrap();
        assert!(g.require_proper("plant").unwrap_err().to_string().contains("improper"));
    }

    #[test]
    fn feedback_does_not_cancel() {
        // L = (s+1)/((s+1)(s+2)) → T = (s+1)/((s+1)(s+2) + (s+1)) = (s+1)/(s²+4s+3)
        let l = TransferFunction::new(&[1.0, 1.0], &[1.0, 3.0, 2.0]).unwrap();
        let t = l.unity_feedback().unwrap();
        assert_eq!(t.den().coeffs(), &[1.0, 4.0, 3.0]);
        assert_eq!(t.num().coeffs(), &[1.0, 1.0]);
        assert_eq!(l.dc_gain(), 0.5);
    }

    #[test]
    fn formats_polynomials() {
        let p = Poly::from_coeffs(vec![1.0, -2.5, 0.0, 4.0]);
        assert_eq!(format_poly(&p, "s"), "1 s^3 - 2.5 s^2 + 4");
    }
}
