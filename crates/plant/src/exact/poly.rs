//! [`ExactPoly`]: a polynomial with exact dyadic-rational coefficients.

use crate::model::error::PlantError;
use crate::model::poly::Poly;
use crate::numerics::pow2::ldexp;
pub use crate::numerics::pow2::pow2_scale;
use num_bigint::BigInt;
use num_traits::{Signed, ToPrimitive, Zero};

/// A real polynomial `Σ cᵢ·2^e·sⁱ` with big-integer `cᵢ` (ascending powers
/// internally; constructors and [`ExactPoly::to_f64_desc`] use the crate's
/// descending convention). Sums and products of `f64` coefficients are
/// represented without rounding.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExactPoly {
    /// Integer coefficients, ascending powers, no trailing (high) zeros
    /// except for the zero polynomial `[0]`.
    pub(crate) c: Vec<BigInt>,
    /// Common binary exponent.
    pub(crate) e: i64,
}

/// `v = m·2^e` exactly (v finite).
pub(crate) fn decode(v: f64) -> (i64, i64) {
    if v == 0.0 {
        return (0, 0);
    }
    let bits = v.to_bits();
    let sign = if bits >> 63 == 1 { -1 } else { 1 };
    let eb = ((bits >> 52) & 0x7ff) as i64;
    let frac = (bits & ((1u64 << 52) - 1)) as i64;
    let (m, e) = if eb == 0 { (frac, -1074) } else { (frac | (1i64 << 52), eb - 1075) };
    (sign * m, e)
}

/// `c·2^e` rounded to the nearest f64 (for printing; ±∞ past the range).
pub(crate) fn big_to_f64(c: &BigInt, e: i64) -> f64 {
    if c.is_zero() {
        return 0.0;
    }
    let bits = c.bits() as i64;
    let (m, e) = if bits > 64 { (c >> ((bits - 64) as usize), e + bits - 64) } else { (c.clone(), e) };
    ldexp(m.to_f64().unwrap_or(0.0), e)
}

pub(crate) fn trim(c: &mut Vec<BigInt>) {
    while c.len() > 1 && c.last().is_some_and(|v| v.is_zero()) {
        c.pop();
    }
    if c.is_empty() {
        c.push(BigInt::zero());
    }
}

impl ExactPoly {
    /// The exact polynomial with the given descending `f64` coefficients;
    /// a non-finite coefficient is an error naming `field` and the index.
    pub fn from_f64_desc(field: &str, coeffs: &[f64]) -> Result<ExactPoly, PlantError> {
        let mut dec = Vec::with_capacity(coeffs.len());
        for (i, &v) in coeffs.iter().rev().enumerate() {
            if !v.is_finite() {
                return Err(PlantError::NonFinite {
                    field: format!("{field}[{}]", coeffs.len() - 1 - i),
                    value: v,
                });
            }
            dec.push(decode(v));
        }
        let e = dec.iter().filter(|(m, _)| *m != 0).map(|(_, e)| *e).min().unwrap_or(0);
        let mut c: Vec<BigInt> = dec
            .iter()
            .map(|&(m, ei)| if m == 0 { BigInt::zero() } else { BigInt::from(m) << ((ei - e) as usize) })
            .collect();
        trim(&mut c);
        Ok(ExactPoly { c, e })
    }

    /// The exact polynomial of a [`Poly`] (whose coefficients are finite).
    pub fn from_poly(p: &Poly) -> ExactPoly {
        ExactPoly::from_f64_desc("poly", p.coeffs()).unwrap_or_else(|_| ExactPoly::zero())
    }

    /// The constant `v` (finite).
    pub fn constant(v: f64) -> ExactPoly {
        ExactPoly::from_f64_desc("constant", &[v]).unwrap_or_else(|_| ExactPoly::zero())
    }

    /// The zero polynomial.
    pub fn zero() -> ExactPoly {
        ExactPoly { c: vec![BigInt::zero()], e: 0 }
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.c.iter().all(|v| v.is_zero())
    }

    /// Degree (0 for constants and the zero polynomial).
    pub fn degree(&self) -> usize {
        self.c.len() - 1
    }

    fn aligned(&self, e: i64) -> Vec<BigInt> {
        let sh = (self.e - e) as usize;
        self.c.iter().map(|v| v << sh).collect()
    }

    /// `self + other`, exactly.
    pub fn add(&self, other: &ExactPoly) -> ExactPoly {
        let e = self.e.min(other.e);
        let (a, b) = (self.aligned(e), other.aligned(e));
        let mut c = vec![BigInt::zero(); a.len().max(b.len())];
        for (i, v) in a.into_iter().enumerate() {
            c[i] += v;
        }
        for (i, v) in b.into_iter().enumerate() {
            c[i] += v;
        }
        trim(&mut c);
        ExactPoly { c, e }
    }

    /// `−self`.
    pub fn neg(&self) -> ExactPoly {
        ExactPoly { c: self.c.iter().map(|v| -v).collect(), e: self.e }
    }

    /// `self − other`, exactly.
    pub fn sub(&self, other: &ExactPoly) -> ExactPoly {
        self.add(&other.neg())
    }

    /// `self · other`, exactly.
    pub fn mul(&self, other: &ExactPoly) -> ExactPoly {
        let mut c = vec![BigInt::zero(); self.c.len() + other.c.len() - 1];
        for (i, a) in self.c.iter().enumerate() {
            if a.is_zero() {
                continue;
            }
            for (j, b) in other.c.iter().enumerate() {
                if !b.is_zero() {
                    c[i + j] += a * b;
                }
            }
        }
        trim(&mut c);
        ExactPoly { c, e: self.e + other.e }
    }

    /// `v · self` for a finite `f64` v, exactly.
    pub fn scale(&self, v: f64) -> ExactPoly {
        self.mul(&ExactPoly::constant(v))
    }

    /// `s^k · self`.
    pub fn shift_up(&self, k: usize) -> ExactPoly {
        if self.is_zero() {
            return self.clone();
        }
        let mut c = vec![BigInt::zero(); k];
        c.extend(self.c.iter().cloned());
        ExactPoly { c, e: self.e }
    }

    /// The coefficients rounded to `f64`, descending (for printing and for
    /// the floating-point evaluations that only compute values).
    pub fn to_f64_desc(&self) -> Vec<f64> {
        self.c.iter().rev().map(|v| big_to_f64(v, self.e)).collect()
    }

    /// `(R, I)` with `p(jω) = R(ω²) + jω·I(ω²)`: the parts on the axis as
    /// polynomials in `x = ω²`, exactly.
    pub fn axis_parts(&self) -> (ExactPoly, ExactPoly) {
        let part = |parity: usize| {
            let mut c: Vec<BigInt> = self
                .c
                .iter()
                .enumerate()
                .filter(|(i, _)| i % 2 == parity)
                .map(|(i, a)| if (i / 2) % 2 == 0 { a.clone() } else { -a })
                .collect();
            if c.is_empty() {
                c.push(BigInt::zero());
            }
            trim(&mut c);
            ExactPoly { c, e: self.e }
        };
        (part(0), part(1))
    }

    /// The sign (−1, 0, 1) of the coefficient of `sⁱ`.
    pub fn coeff_sign(&self, i: usize) -> i32 {
        self.c.get(i).map_or(0, sign)
    }
}

/// Sign of a big integer as −1, 0, 1.
pub(crate) fn sign(v: &BigInt) -> i32 {
    if v.is_zero() {
        0
    } else if v.is_negative() {
        -1
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f64_coefficients_are_exact() {
        // 0.1 + 0.2 in exact arithmetic is not the f64 0.30000000000000004 nor 0.3.
        let a = ExactPoly::constant(0.1).add(&ExactPoly::constant(0.2));
        assert_ne!(a, ExactPoly::constant(0.3));
        assert_ne!(a, ExactPoly::constant(0.1 + 0.2));
        // Subnormals, huge and tiny values combine without loss.
        let b = ExactPoly::from_f64_desc("x", &[1e300, 5e-324, -1e-300]).unwrap();
        let back = b.to_f64_desc();
        assert_eq!(back, vec![1e300, 5e-324, -1e-300]);
        let p = ExactPoly::from_f64_desc("x", &[1.0, 1.0]).unwrap();
        let q = p.mul(&p).sub(&ExactPoly::from_f64_desc("x", &[1.0, 2.0, 1.0]).unwrap());
        assert!(q.is_zero());
        assert!(ExactPoly::from_f64_desc("num", &[1.0, f64::NAN])
            .unwrap_err()
            .to_string()
            .contains("num[1]"));
    }
}
