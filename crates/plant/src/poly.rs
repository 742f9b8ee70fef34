//! Real polynomials in descending powers of the variable (MATLAB / python-control order).

use crate::error::PlantError;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};

/// A real polynomial `c[0]·x^n + c[1]·x^(n-1) + … + c[n]`, coefficients in
/// descending powers. Leading zeros are removed on construction, so `c[0] != 0`
/// unless the polynomial is the zero polynomial `[0.0]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Poly {
    c: Vec<f64>,
}

impl Poly {
    /// Build from coefficients in descending powers, rejecting an empty list and
    /// non-finite values (the error names `field`). Leading zeros are dropped; an
    /// all-zero list gives the zero polynomial (callers decide whether that is allowed).
    pub fn new(field: &str, coeffs: &[f64]) -> Result<Poly, PlantError> {
        if coeffs.is_empty() {
            return Err(PlantError::Empty { field: field.into() });
        }
        for (i, &v) in coeffs.iter().enumerate() {
            if !v.is_finite() {
                return Err(PlantError::NonFinite { field: format!("{field}[{i}]"), value: v });
            }
        }
        Ok(Poly::from_coeffs(coeffs.to_vec()))
    }

    /// Build from coefficients known to be finite (internal use); strips leading zeros.
    pub fn from_coeffs(mut c: Vec<f64>) -> Poly {
        let first = c.iter().position(|&v| v != 0.0);
        match first {
            Some(i) => {
                c.drain(..i);
            }
            None => c = vec![0.0],
        }
        if c.is_empty() {
            c.push(0.0);
        }
        Poly { c }
    }

    /// The constant polynomial `v`.
    pub fn constant(v: f64) -> Poly {
        Poly::from_coeffs(vec![v])
    }

    /// The monic polynomial with the given roots (complex roots must come in
    /// conjugate pairs; the imaginary residue of the product is discarded).
    pub fn from_roots(roots: &[Complex64]) -> Poly {
        let mut p = vec![Complex64::new(1.0, 0.0)];
        for &r in roots {
            let mut q = vec![Complex64::new(0.0, 0.0); p.len() + 1];
            for (i, &a) in p.iter().enumerate() {
                q[i] += a;
                q[i + 1] -= a * r;
            }
            p = q;
        }
        Poly::from_coeffs(p.iter().map(|z| z.re).collect())
    }

    /// Coefficients in descending powers.
    pub fn coeffs(&self) -> &[f64] {
        &self.c
    }

    /// Degree (0 for constants, including the zero polynomial).
    pub fn degree(&self) -> usize {
        self.c.len() - 1
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.c.len() == 1 && self.c[0] == 0.0
    }

    /// Leading coefficient.
    pub fn lead(&self) -> f64 {
        self.c[0]
    }

    /// Constant term (value at 0).
    pub fn constant_term(&self) -> f64 {
        *self.c.last().unwrap()
    }

    /// Largest coefficient magnitude.
    pub fn max_abs(&self) -> f64 {
        self.c.iter().fold(0.0, |m, v| m.max(v.abs()))
    }

    /// Evaluate at a complex point (Horner).
    pub fn eval(&self, s: Complex64) -> Complex64 {
        let mut acc = Complex64::new(0.0, 0.0);
        for &a in &self.c {
            acc = acc * s + a;
        }
        acc
    }

    /// Evaluate at a real point (Horner).
    pub fn eval_real(&self, x: f64) -> f64 {
        self.c.iter().fold(0.0, |acc, &a| acc * x + a)
    }

    /// Evaluate the polynomial and its first derivative at a complex point.
    pub fn eval_with_derivative(&self, s: Complex64) -> (Complex64, Complex64) {
        let mut p = Complex64::new(0.0, 0.0);
        let mut dp = Complex64::new(0.0, 0.0);
        for &a in &self.c {
            dp = dp * s + p;
            p = p * s + a;
        }
        (p, dp)
    }

    /// Product of two polynomials.
    pub fn mul(&self, other: &Poly) -> Poly {
        let mut out = vec![0.0; self.c.len() + other.c.len() - 1];
        for (i, &a) in self.c.iter().enumerate() {
            for (j, &b) in other.c.iter().enumerate() {
                out[i + j] += a * b;
            }
        }
        Poly::from_coeffs(out)
    }

    /// Sum of two polynomials.
    pub fn add(&self, other: &Poly) -> Poly {
        let n = self.c.len().max(other.c.len());
        let mut out = vec![0.0; n];
        for (i, &a) in self.c.iter().rev().enumerate() {
            out[n - 1 - i] += a;
        }
        for (i, &b) in other.c.iter().rev().enumerate() {
            out[n - 1 - i] += b;
        }
        Poly::from_coeffs(out)
    }

    /// Difference `self − other`.
    pub fn sub(&self, other: &Poly) -> Poly {
        self.add(&other.scale(-1.0))
    }

    /// Multiply every coefficient by `k`.
    pub fn scale(&self, k: f64) -> Poly {
        Poly::from_coeffs(self.c.iter().map(|v| v * k).collect())
    }

    /// First derivative.
    pub fn derivative(&self) -> Poly {
        let n = self.degree();
        if n == 0 {
            return Poly::constant(0.0);
        }
        Poly::from_coeffs(self.c[..n].iter().enumerate().map(|(i, &a)| a * (n - i) as f64).collect())
    }

    /// Substitute `x = rho·z`: returns q with q(z) = p(rho·z) (frequency scaling).
    pub fn scale_variable(&self, rho: f64) -> Poly {
        let n = self.degree();
        Poly::from_coeffs(self.c.iter().enumerate().map(|(i, &a)| a * rho.powi((n - i) as i32)).collect())
    }

    /// Real and imaginary parts of `p(jω)` as real polynomials in ω:
    /// `p(jω) = R(ω) + j·I(ω)`.
    pub fn jw_parts(&self) -> (Poly, Poly) {
        let n = self.degree();
        let mut re = vec![0.0; n + 1];
        let mut im = vec![0.0; n + 1];
        for (i, &a) in self.c.iter().enumerate() {
            let k = n - i; // power of s
            let v = match k % 4 {
                0 => (a, 0.0),
                1 => (0.0, a),
                2 => (-a, 0.0),
                _ => (0.0, -a),
            };
            re[i] = v.0;
            im[i] = v.1;
        }
        (Poly::from_coeffs(re), Poly::from_coeffs(im))
    }

    /// `|p(jω)|²` as a real polynomial in ω.
    pub fn mag2_jw(&self) -> Poly {
        let (r, i) = self.jw_parts();
        r.mul(&r).add(&i.mul(&i))
    }

    /// Polynomial long division: `self = q·d + r` with deg r < deg d.
    pub fn div_rem(&self, d: &Poly) -> (Poly, Poly) {
        let n = self.degree();
        let m = d.degree();
        if n < m || d.is_zero() {
            return (Poly::constant(0.0), self.clone());
        }
        let mut r = self.c.clone();
        let mut q = vec![0.0; n - m + 1];
        for i in 0..=(n - m) {
            let f = r[i] / d.c[0];
            q[i] = f;
            for j in 0..=m {
                r[i + j] -= f * d.c[j];
            }
        }
        let rem = if m == 0 { vec![0.0] } else { r[n - m + 1..].to_vec() };
        (Poly::from_coeffs(q), Poly::from_coeffs(rem))
    }

    /// Roots (see [`crate::roots::poly_roots`]).
    pub fn roots(&self) -> Result<Vec<Complex64>, PlantError> {
        crate::roots::poly_roots(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_leading_zeros_and_rejects_nan() {
        let p = Poly::new("num", &[0.0, 0.0, 1.0, 2.0]).unwrap();
        assert_eq!(p.coeffs(), &[1.0, 2.0]);
        assert!(Poly::new("den", &[1.0, f64::NAN]).is_err());
        assert!(Poly::new("den", &[]).is_err());
    }

    #[test]
    fn arithmetic_by_hand() {
        let a = Poly::from_coeffs(vec![1.0, 2.0]); // s + 2
        let b = Poly::from_coeffs(vec![1.0, -3.0, 1.0]); // s² − 3s + 1
        assert_eq!(a.mul(&b).coeffs(), &[1.0, -1.0, -5.0, 2.0]);
        assert_eq!(a.add(&b).coeffs(), &[1.0, -2.0, 3.0]);
        assert_eq!(b.derivative().coeffs(), &[2.0, -3.0]);
        let (q, r) = a.mul(&b).add(&Poly::constant(4.0)).div_rem(&a);
        assert_eq!(q.coeffs(), &[1.0, -3.0, 1.0]);
        assert_eq!(r.coeffs(), &[4.0]);
    }

    #[test]
    fn jw_parts_by_hand() {
        // p(s) = s³ + 2s² + 3s + 4 → p(jω) = (4 − 2ω²) + j(3ω − ω³)
        let p = Poly::from_coeffs(vec![1.0, 2.0, 3.0, 4.0]);
        let (r, i) = p.jw_parts();
        assert_eq!(r.coeffs(), &[-2.0, 0.0, 4.0]);
        assert_eq!(i.coeffs(), &[-1.0, 0.0, 3.0, 0.0]);
        let w = 1.7;
        let z = p.eval(Complex64::new(0.0, w));
        assert!((z.re - r.eval_real(w)).abs() < 1e-12);
        assert!((z.im - i.eval_real(w)).abs() < 1e-12);
    }
}
