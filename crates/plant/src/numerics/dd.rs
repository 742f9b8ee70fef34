//! Double-double arithmetic (`hi + lo`, about 106 bits, unit roundoff
//! u ≈ 2⁻¹⁰⁴ ≈ 4.9e-32): [`Dd`] for the accurate evaluation of a polynomial
//! on the imaginary axis ([`crate::Poly::eval_jw_accurate`]), and [`Tv`], a
//! double-double with a running magnitude bound, for the sampled-loop
//! computations of [`crate::analysis::sampled::wplane`].
//!
//! [`Tv`] ("tracked value") carries a double-double value `v` and `m`, the sum
//! of the magnitudes of everything that was added up to make it (`m(a ± b) =
//! m(a) + m(b)`, `m(a·b) = m(a)·m(b)`, an input's `m` is its |value|). The
//! rounding error of `v` is then a small multiple of `u·m`, so a result with
//! `|v| ≤` [`NOISE`]`·m` is rounding residue of an exact cancellation and is
//! set to zero by [`Tv::clean`]. Algorithms: Knuth's two-sum and the
//! fused-multiply-add two-product (Dekker/Bailey double-double).

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A double-double number `hi + lo`, |lo| ≤ ulp(hi)/2.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Dd {
    /// Leading part (the value rounded to f64).
    pub hi: f64,
    /// Trailing part.
    pub lo: f64,
}

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

impl Dd {
    /// Zero.
    pub const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };
    /// One.
    pub const ONE: Dd = Dd { hi: 1.0, lo: 0.0 };

    /// Exact conversion of an f64.
    pub fn from_f64(v: f64) -> Dd {
        Dd { hi: v, lo: 0.0 }
    }

    /// The nearest f64.
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    /// True when not NaN or infinite.
    pub fn is_finite(self) -> bool {
        self.hi.is_finite() && self.lo.is_finite()
    }

    /// `self / k` for a small integer k.
    pub fn div_f64(self, k: f64) -> Dd {
        self / Dd::from_f64(k)
    }

    /// `a·b` exactly (the fused-multiply-add two-product).
    pub fn product(a: f64, b: f64) -> Dd {
        let p = a * b;
        Dd { hi: p, lo: a.mul_add(b, -p) }
    }

    /// `self + b` for an f64 `b`: the two-sum of the leading parts, then the
    /// trailing part (one renormalization fewer than `self + Dd::from_f64(b)`).
    pub fn add_f64(self, b: f64) -> Dd {
        let (s, e) = two_sum(self.hi, b);
        let (hi, lo) = quick_two_sum(s, e + self.lo);
        Dd { hi, lo }
    }
}

impl Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd { hi: -self.hi, lo: -self.lo }
    }
}

impl Add for Dd {
    type Output = Dd;
    fn add(self, o: Dd) -> Dd {
        let (s, e) = two_sum(self.hi, o.hi);
        let (t, f) = two_sum(self.lo, o.lo);
        let (s, e) = quick_two_sum(s, e + t);
        let (hi, lo) = quick_two_sum(s, e + f);
        Dd { hi, lo }
    }
}

impl Sub for Dd {
    type Output = Dd;
    fn sub(self, o: Dd) -> Dd {
        self + (-o)
    }
}

impl Mul for Dd {
    type Output = Dd;
    fn mul(self, o: Dd) -> Dd {
        let p = self.hi * o.hi;
        let e = self.hi.mul_add(o.hi, -p);
        let (hi, lo) = quick_two_sum(p, e + (self.hi * o.lo + self.lo * o.hi));
        Dd { hi, lo }
    }
}

impl Div for Dd {
    type Output = Dd;
    fn div(self, o: Dd) -> Dd {
        let q1 = self.hi / o.hi;
        let r = self - o * Dd::from_f64(q1);
        let q2 = r.hi / o.hi;
        let r = r - o * Dd::from_f64(q2);
        let q3 = r.hi / o.hi;
        let (hi, lo) = quick_two_sum(q1, q2);
        Dd { hi, lo } + Dd::from_f64(q3)
    }
}

/// Results with `|v| ≤ NOISE·m` are taken as exact zeros (module docs): about
/// 2·10⁸ times the unit roundoff, room for the few hundred operations of the
/// longest sum in [`crate::analysis::sampled::wplane`].
pub(crate) const NOISE: f64 = 1e-23;

/// A double-double value with the magnitude bound of its terms (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Tv {
    /// The value.
    pub v: Dd,
    /// Sum of the magnitudes of its terms (≥ |v|).
    pub m: f64,
}

impl Tv {
    /// Zero.
    pub const ZERO: Tv = Tv { v: Dd::ZERO, m: 0.0 };

    /// An exact input.
    pub fn exact(x: f64) -> Tv {
        Tv { v: Dd::from_f64(x), m: x.abs() }
    }

    /// An input known to double-double precision.
    pub fn from_dd(v: Dd) -> Tv {
        Tv { v, m: v.to_f64().abs() }
    }

    /// Zero when the value is rounding residue (`|v| ≤ NOISE·m`), else itself.
    pub fn clean(self) -> Tv {
        if self.v.to_f64().abs() <= NOISE * self.m {
            Tv { v: Dd::ZERO, m: self.m }
        } else {
            self
        }
    }

    /// The nearest f64.
    pub fn to_f64(self) -> f64 {
        self.v.to_f64()
    }

    /// `self / k`, k an exact positive constant.
    pub fn div_exact(self, k: f64) -> Tv {
        Tv { v: self.v.div_f64(k), m: self.m / k.abs() }
    }

    /// True when exactly zero.
    pub fn is_zero(self) -> bool {
        self.v.hi == 0.0 && self.v.lo == 0.0
    }
}

impl Neg for Tv {
    type Output = Tv;
    fn neg(self) -> Tv {
        Tv { v: -self.v, m: self.m }
    }
}

impl Add for Tv {
    type Output = Tv;
    fn add(self, o: Tv) -> Tv {
        Tv { v: self.v + o.v, m: self.m + o.m }
    }
}

impl Sub for Tv {
    type Output = Tv;
    fn sub(self, o: Tv) -> Tv {
        Tv { v: self.v - o.v, m: self.m + o.m }
    }
}

impl Mul for Tv {
    type Output = Tv;
    fn mul(self, o: Tv) -> Tv {
        Tv { v: self.v * o.v, m: self.m * o.m }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_keeps_106_bits() {
        // (1 + 2⁻⁶⁰)² − 1 = 2⁻⁵⁹ + 2⁻¹²⁰: 0 in f64, 2⁻⁵⁹ to 2⁻¹⁰⁶ of 1 in double-double.
        let a = Dd::ONE + Dd::from_f64(2f64.powi(-60));
        let d = a * a - Dd::ONE;
        assert_eq!(d.hi, 2f64.powi(-59));
        assert!(d.lo.abs() <= 2f64.powi(-106));
        // (1 + 2⁻⁴⁰)·(1 − 2⁻⁴⁰) − 1 = −2⁻⁸⁰ exactly.
        let p = (Dd::ONE + Dd::from_f64(2f64.powi(-40))) * (Dd::ONE - Dd::from_f64(2f64.powi(-40))) - Dd::ONE;
        assert_eq!(p.to_f64(), -(2f64.powi(-80)));
        // 1/3·3 = 1 to 1e-31.
        let t = Dd::ONE / Dd::from_f64(3.0);
        let e = t * Dd::from_f64(3.0) - Dd::ONE;
        assert!(e.to_f64().abs() < 1e-31, "{e:?}");
    }

    #[test]
    fn cancellation_residue_is_cleaned() {
        let third = Tv::from_dd(Dd::ONE / Dd::from_f64(3.0));
        let z = (third * Tv::exact(3.0) - Tv::exact(1.0)).clean();
        assert!(z.is_zero());
        let small = (Tv::exact(1.0) + Tv::exact(1e-20) - Tv::exact(1.0)).clean();
        assert_eq!(small.to_f64(), 1e-20);
    }
}
