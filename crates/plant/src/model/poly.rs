//! Real polynomials in descending powers of the variable (MATLAB / python-control order).

use crate::model::error::PlantError;
use crate::numerics::dd::Dd;
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use smallvec::{smallvec, SmallVec};

/// Coefficients kept inline (no heap allocation) up to this count: the
/// crossing and peak polynomials of an n-th order loop (|P(jω)|², products of
/// jω parts) have up to 2n + 1 coefficients, so loops up to order 11 never
/// touch the heap; longer polynomials spill to it transparently.
pub(crate) const INLINE_COEFFS: usize = 24;

/// Coefficient storage: a vector that lives inline up to [`INLINE_COEFFS`].
type Coeffs = SmallVec<[f64; INLINE_COEFFS]>;

/// A real polynomial `c[0]·x^n + c[1]·x^(n-1) + … + c[n]`, coefficients in
/// descending powers. Leading zeros are removed on construction, so `c[0] != 0`
/// unless the polynomial is the zero polynomial `[0.0]`. Serialized as the
/// plain list of coefficients.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Poly {
    c: Coeffs,
}

/// The coefficients from the first non-zero one on, `[0.0]` when there is none:
/// what construction keeps.
fn strip_leading_zeros(c: &[f64]) -> &[f64] {
    match c.iter().position(|&v| v != 0.0) {
        Some(i) => &c[i..],
        None => &[0.0],
    }
}

/// `n` zeros in a vector that lives inline up to `M` entries.
#[inline(always)]
fn zeros<const M: usize>(n: usize) -> SmallVec<[f64; M]> {
    if n <= M {
        SmallVec::from_buf_and_len([0.0; M], n)
    } else {
        smallvec![0.0; n]
    }
}

/// Accumulate the product `x·x` into `out` (length 2·len − 1, zeros on entry)
/// as [`Poly::mul`] does: `out[i + j] += x[i]·x[j]`, rows in increasing i.
#[inline(always)]
fn square_into(x: &[f64], out: &mut [f64]) {
    for (i, &a) in x.iter().enumerate() {
        for (o, &b) in out[i..i + x.len()].iter_mut().zip(x) {
            *o += a * b;
        }
    }
}

/// Add `f(b)` to `out` term by term, aligned at the constant term
/// (`out` at least as long as `b`).
#[inline(always)]
fn add_aligned(out: &mut [f64], b: &[f64], f: impl Fn(f64) -> f64) {
    let n = out.len();
    for (o, &y) in out[n - b.len()..].iter_mut().zip(b) {
        *o += f(y);
    }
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
        Ok(Poly::from_slice(coeffs))
    }

    /// Build from coefficients known to be finite (internal use); strips leading zeros.
    pub fn from_coeffs(c: Vec<f64>) -> Poly {
        let kept = strip_leading_zeros(&c).len();
        if kept <= INLINE_COEFFS {
            return Poly::from_slice(&c);
        }
        // Too long to live inline: keep the vector's own buffer.
        let mut c = Coeffs::from_vec(c);
        let first = c.len() - kept;
        c.drain(..first);
        Poly { c }
    }

    /// As [`Poly::from_coeffs`], copying from a slice (no heap allocation for
    /// up to 24 kept coefficients).
    pub fn from_slice(c: &[f64]) -> Poly {
        Poly { c: Coeffs::from_slice(strip_leading_zeros(c)) }
    }

    /// `n` zero coefficients, to be filled and then stripped in place.
    #[inline(always)]
    fn zeroed(n: usize) -> Poly {
        Poly { c: zeros(n) }
    }

    /// Remove leading zeros (`[0.0]` when nothing is left), as construction does.
    #[inline(always)]
    fn strip_in_place(&mut self) {
        match self.c.iter().position(|&v| v != 0.0) {
            Some(0) => {}
            Some(i) => {
                self.c.drain(..i);
            }
            None => {
                self.c.clear();
                self.c.push(0.0);
            }
        }
    }

    /// `f(i, cᵢ)` for every coefficient, stripped.
    #[inline(always)]
    fn map_coeffs(&self, f: impl Fn(usize, f64) -> f64) -> Poly {
        let mut p = Poly::zeroed(self.c.len());
        for (i, (o, &a)) in p.c.iter_mut().zip(&self.c).enumerate() {
            *o = f(i, a);
        }
        p.strip_in_place();
        p
    }

    /// The constant polynomial `v`.
    pub fn constant(v: f64) -> Poly {
        Poly::from_slice(&[v])
    }

    /// The monic polynomial with the given roots (complex roots must come in
    /// conjugate pairs; the imaginary residue of the product is discarded).
    pub fn from_roots(roots: &[Complex64]) -> Poly {
        type Buf = SmallVec<[Complex64; INLINE_COEFFS]>;
        let zero = Complex64::new(0.0, 0.0);
        let mut p: Buf = smallvec![Complex64::new(1.0, 0.0)];
        let mut q: Buf = Buf::new();
        for &r in roots {
            q.clear();
            q.resize(p.len() + 1, zero);
            for (i, &a) in p.iter().enumerate() {
                q[i] += a;
                q[i + 1] -= a * r;
            }
            std::mem::swap(&mut p, &mut q);
        }
        let mut out = Poly::zeroed(p.len());
        for (o, z) in out.c.iter_mut().zip(&p) {
            *o = z.re;
        }
        out.strip_in_place();
        out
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

    /// Evaluate the polynomial and its first two derivatives at a complex point.
    pub fn eval_with_two_derivatives(&self, s: Complex64) -> (Complex64, Complex64, Complex64) {
        let zero = Complex64::new(0.0, 0.0);
        let (mut p, mut dp, mut d2p) = (zero, zero, zero);
        for &a in self.coeffs() {
            d2p = d2p * s + dp * 2.0;
            dp = dp * s + p;
            p = p * s + a;
        }
        (p, dp, d2p)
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

    /// Product of two polynomials: `out[i + j] += a[i]·b[j]`, rows in increasing i.
    pub fn mul(&self, other: &Poly) -> Poly {
        let (a, b) = (&self.c[..], &other.c[..]);
        let mut p = Poly::zeroed(a.len() + b.len() - 1);
        for (i, &x) in a.iter().enumerate() {
            for (o, &y) in p.c[i..i + b.len()].iter_mut().zip(b) {
                *o += x * y;
            }
        }
        p.strip_in_place();
        p
    }

    /// Sum of two polynomials.
    pub fn add(&self, other: &Poly) -> Poly {
        let mut p = Poly::zeroed(self.c.len().max(other.c.len()));
        add_aligned(&mut p.c, &self.c, |a| a);
        add_aligned(&mut p.c, &other.c, |b| b);
        p.strip_in_place();
        p
    }

    /// Difference `self − other` (the terms of `other` enter as `b·(−1)`, as
    /// `self + other·(−1)` would add them).
    pub fn sub(&self, other: &Poly) -> Poly {
        let mut p = Poly::zeroed(self.c.len().max(other.c.len()));
        add_aligned(&mut p.c, &self.c, |a| a);
        // `b·(−1)`, not `−b`: the same operation as before, down to a NaN's sign.
        #[allow(clippy::neg_multiply)]
        add_aligned(&mut p.c, &other.c, |b| b * -1.0);
        p.strip_in_place();
        p
    }

    /// Multiply every coefficient by `k`.
    pub fn scale(&self, k: f64) -> Poly {
        self.map_coeffs(|_, v| v * k)
    }

    /// First derivative.
    pub fn derivative(&self) -> Poly {
        let n = self.degree();
        if n == 0 {
            return Poly::constant(0.0);
        }
        let mut p = Poly::zeroed(n);
        for (i, (o, &a)) in p.c.iter_mut().zip(&self.c[..n]).enumerate() {
            *o = a * (n - i) as f64;
        }
        p.strip_in_place();
        p
    }

    /// Substitute `x = rho·z`: returns q with q(z) = p(rho·z) (frequency scaling).
    pub fn scale_variable(&self, rho: f64) -> Poly {
        let n = self.degree();
        self.map_coeffs(|i, a| a * rho.powi((n - i) as i32))
    }

    /// The coefficient of ω^(n−i) in `R(ω)` (`re`) or `I(ω)` (`!re`), where
    /// `p(jω) = R(ω) + j·I(ω)`: ±cᵢ or 0 by the power of j.
    #[inline(always)]
    fn jw_coeff(&self, i: usize, re: bool) -> f64 {
        let a = self.c[i];
        let k = self.c.len() - 1 - i; // power of s
        match (k % 4, re) {
            (0, true) => a,
            (2, true) => -a,
            (1, false) => a,
            (3, false) => -a,
            _ => 0.0,
        }
    }

    /// Real and imaginary parts of `p(jω)` as real polynomials in ω:
    /// `p(jω) = R(ω) + j·I(ω)`.
    pub fn jw_parts(&self) -> (Poly, Poly) {
        let n = self.c.len();
        let mut r = Poly::zeroed(n);
        let mut i = Poly::zeroed(n);
        for k in 0..n {
            r.c[k] = self.jw_coeff(k, true);
            i.c[k] = self.jw_coeff(k, false);
        }
        r.strip_in_place();
        i.strip_in_place();
        (r, i)
    }

    /// `|p(jω)|² = R(ω)² + I(ω)²` as a real polynomial in ω, built in place
    /// with the operations of `R·R + I·I` ([`Poly::mul`], [`Poly::add`]) on
    /// the stripped parts: R² is accumulated straight into the result (a sum
    /// from 0 needs no further `0 + …`), I² beside it, then added.
    pub fn mag2_jw(&self) -> Poly {
        let n = self.c.len();
        if n == 0 {
            // Only a deserialized `[]` is empty; its parts are zero polynomials.
            return Poly::constant(0.0);
        }
        let mut scratch = zeros::<{ 4 * INLINE_COEFFS }>(4 * n - 1);
        let (parts, ii) = scratch.split_at_mut(2 * n);
        let (r, i) = parts.split_at_mut(n);
        for (k, (x, y)) in r.iter_mut().zip(i.iter_mut()).enumerate() {
            (*x, *y) = (self.jw_coeff(k, true), self.jw_coeff(k, false));
        }
        let (r, i) = (strip_leading_zeros(r), strip_leading_zeros(i));
        let ii = &mut ii[..2 * i.len() - 1];
        square_into(i, ii);
        let mut p = Poly::zeroed((2 * r.len() - 1).max(ii.len()));
        let len = p.c.len();
        square_into(r, &mut p.c[len + 1 - 2 * r.len()..]);
        add_aligned(&mut p.c, ii, |b| b);
        p.strip_in_place();
        p
    }

    /// Polynomial long division: `self = q·d + r` with deg r < deg d.
    pub fn div_rem(&self, d: &Poly) -> (Poly, Poly) {
        let n = self.degree();
        let m = d.degree();
        if n < m || d.is_zero() {
            return (Poly::constant(0.0), self.clone());
        }
        let mut r = self.c.clone();
        long_division(&mut r, &d.c);
        let nq = n - m + 1;
        let rem = if m == 0 { Poly::constant(0.0) } else { Poly::from_slice(&r[nq..]) };
        (Poly::from_slice(&r[..nq]), rem)
    }

    /// The quotient of `self` by a factor `f` known to divide it (up to
    /// rounding: a root found numerically), the remainder dropped. Long
    /// division from the leading coefficient (forward deflation) is stable
    /// only when the factor's roots are the smallest of `self`'s; a factor
    /// with large roots (an undamped pole far above the others) must be
    /// divided out from the constant term instead (backward deflation), or the
    /// low-order coefficients, which place the small roots, are swamped
    /// (Numerical Recipes, §9.5, "Deflation of polynomials"). The forward
    /// quotient is computed first; when its backward error is above the
    /// rounding level the backward one too, and the one with the smaller
    /// backward error is kept: the largest coefficient-wise relative residual
    /// |(s·f − self)ₖ| / (|s|·|f| + |self|)ₖ, relative so that the small
    /// coefficients that place small roots count as much as the large ones
    /// (the residual is the remainder, at its places). Returns the quotient and
    /// that backward error (infinite when `f` cannot divide `self`).
    pub fn deflate(&self, f: &Poly) -> (Poly, f64) {
        let (n, m) = (self.degree(), f.degree());
        if n < m || f.is_zero() {
            return (Poly::constant(0.0), f64::INFINITY);
        }
        let nq = n - m + 1;
        // Long division on `work` (descending): the quotient ends up in
        // work[..nq] and the remainder in work[nq..], where the residual
        // s·f − self is −remainder (and rounding elsewhere).
        let divide = |a: &[f64], b: &[f64], work: &mut Coeffs| -> f64 {
            work.clear();
            work.extend_from_slice(a);
            long_division(work, b);
            // Coefficient-wise relative residual at the remainder's places.
            (nq..=n)
                .map(|k| {
                    let mag = a[k].abs()
                        + (k.saturating_sub(nq - 1)..=m.min(k))
                            .map(|j| (work[k - j] * b[j]).abs())
                            .sum::<f64>();
                    if mag > 0.0 {
                        work[k].abs() / mag
                    } else {
                        0.0
                    }
                })
                .fold(0.0, f64::max)
        };
        let mut work = Coeffs::new();
        let forward_error = divide(&self.c, &f.c, &mut work);
        let forward = Poly::from_slice(&work[..nq]);
        // At the rounding level already (the usual case: the factor's roots
        // are not far above the others), or no backward division possible.
        if forward_error <= 64.0 * f64::EPSILON
            || m == 0
            || f.constant_term() == 0.0
            || self.constant_term() == 0.0
        {
            return (forward, forward_error);
        }
        // Backward: the same division of the reversed polynomials.
        let rev = |c: &[f64]| -> Coeffs { c.iter().rev().copied().collect() };
        let backward_error = divide(&rev(&self.c), &rev(&f.c), &mut work);
        if backward_error < forward_error {
            (Poly::from_coeffs(work[..nq].iter().rev().copied().collect()), backward_error)
        } else {
            (forward, forward_error)
        }
    }

    /// p(jω) as accurately as if evaluated in twice the working precision
    /// (Horner's rule in double-double arithmetic, error-free products by
    /// fused multiply-add), rounded once at the end: where p(jω) cancels
    /// (ω within 1e-11 relative of a root on the axis, so the plain Horner
    /// value keeps only a few digits) the result is still correct to about
    /// ε·Σ|cₖ|ωᵏ·ε/|p(jω)| relative. Written here because the field's crates
    /// offer no compensated complex polynomial evaluation; used only next to
    /// poles on the axis (rare, and ~10× the cost of [`Poly::eval`]).
    pub fn eval_jw_accurate(&self, w: f64) -> Complex64 {
        let x = Dd::product(w, w);
        let (mut re, mut im) = (Dd::ZERO, Dd::ZERO);
        // Descending k: cₖ (jω)ᵏ adds (−1)^(k/2)·cₖ·xᵏᐟ² to the real part
        // (even k) or (−1)^((k−1)/2)·cₖ·x^((k−1)/2)·ω to the imaginary part.
        let n = self.c.len();
        for (i, &c) in self.c.iter().enumerate() {
            let k = n - 1 - i;
            let signed = if (k / 2).is_multiple_of(2) { c } else { -c };
            if k.is_multiple_of(2) {
                re = (re * x).add_f64(signed);
            } else {
                im = (im * x).add_f64(signed);
            }
        }
        let im = im * Dd::from_f64(w);
        Complex64::new(re.to_f64(), im.to_f64())
    }
}

/// Long division in place of `work` (descending coefficients of degree n) by
/// `d` (degree m ≤ n, d[0] ≠ 0): afterwards work[..n − m + 1] holds the
/// quotient and work[n − m + 1..] the remainder.
fn long_division(work: &mut [f64], d: &[f64]) {
    let m = d.len() - 1;
    for i in 0..work.len() - m {
        let q = work[i] / d[0];
        work[i] = q;
        for j in 1..=m {
            work[i + j] -= q * d[j];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// p(s) = (s² + 9)(s + 1)⁶ (integer coefficients, exact) at ω = 3 + 1.234567e-12
    /// (rounded to a double with a full mantissa): p(jω) = (9 − ω²)(1 + jω)⁶,
    /// where ω² = h + l exactly (h = fl(ω²), l = fma(ω, ω, −h)), 9 − h is
    /// exact (Sterbenz), so 9 − ω² = (9 − h) − l to one rounding, and
    /// (1 + jω)⁶ is well conditioned. The expanded terms are ~1e13 times the
    /// value: plain Horner keeps a few digits, the double-double evaluation
    /// must be correct to rounding.
    #[test]
    fn accurate_evaluation_next_to_an_axis_root() {
        let w: f64 = 3.0 + 1.234567e-12;
        let p = (0..6)
            .fold(Poly::from_coeffs(vec![1.0, 0.0, 9.0]), |p, _| p.mul(&Poly::from_coeffs(vec![1.0, 1.0])));
        let h = w * w;
        let factor = (9.0 - h) - w.mul_add(w, -h);
        let reference = Complex64::new(1.0, w).powi(6) * factor;
        let rel = |v: Complex64| (v - reference).norm() / reference.norm();
        let accurate = p.eval_jw_accurate(w);
        assert!(rel(accurate) <= 1e-14, "{accurate:?} vs {reference:?} (rel {:e})", rel(accurate));
        let plain = p.eval(Complex64::new(0.0, w));
        assert!(rel(plain) > 1e-6, "plain Horner was accurate ({:e}): the test shows nothing", rel(plain));
    }

    /// Deflating a large root: (x − 1e4/3)(x − 0.1)(x − 0.2)(x − 0.3) by its
    /// large factor must leave (x − 0.1)(x − 0.2)(x − 0.3) (coefficients
    /// 1, −0.6, 0.11, −0.006 by hand) to rounding, where long division from
    /// the leading coefficient amplifies the rounding by r ≈ 3333 per step;
    /// and a small factor is divided out as well as by long division.
    #[test]
    fn deflation_is_stable_for_large_and_small_roots() {
        let r = 1e4 / 3.0;
        let small = Poly::from_coeffs(vec![1.0, -0.6, 0.11, -0.006]);
        let q = small.mul(&Poly::from_coeffs(vec![1.0, -r]));
        let worst = |p: &Poly| {
            p.coeffs().iter().zip(small.coeffs()).map(|(a, b)| ((a - b) / b).abs()).fold(0.0, f64::max)
        };
        let (quot, err) = q.deflate(&Poly::from_coeffs(vec![1.0, -r]));
        assert!(worst(&quot) <= 1e-14 && err <= 1e-15, "{:?}, backward error {err:e}", quot.coeffs());
        let long = q.div_rem(&Poly::from_coeffs(vec![1.0, -r])).0;
        assert!(worst(&long) > 1e-10, "long division happened to be exact: {:?}", long.coeffs());
        // The small factor (x − 0.1): the quotient is (x − 1e4/3)(x − 0.2)(x − 0.3).
        let big = Poly::from_coeffs(vec![1.0, -0.5, 0.06]).mul(&Poly::from_coeffs(vec![1.0, -r]));
        let (quot, err) = q.deflate(&Poly::from_coeffs(vec![1.0, -0.1]));
        let rel =
            quot.coeffs().iter().zip(big.coeffs()).map(|(a, b)| ((a - b) / b).abs()).fold(0.0, f64::max);
        assert!(
            rel <= 1e-13 && err <= 1e-15,
            "{:?} vs {:?}, backward error {err:e}",
            quot.coeffs(),
            big.coeffs()
        );
        // A factor that does not divide: a large backward error.
        assert!(q.deflate(&Poly::from_coeffs(vec![1.0, -1.0])).1 > 1e-3);
    }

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

    fn bits(p: &Poly) -> Vec<u64> {
        p.coeffs().iter().map(|v| v.to_bits()).collect()
    }

    /// Pseudo-random polynomials of 1…40 coefficients (past the inline
    /// capacity), with zero and leading-zero coefficients mixed in.
    fn random_polys() -> Vec<Poly> {
        let mut rnd = crate::test_util::uniform(0x9E37_79B9_7F4A_7C15);
        (0..300)
            .map(|k| {
                let len = 1 + (rnd() * 40.0) as usize;
                let c: Vec<f64> = (0..len)
                    .map(|i| match (rnd() * 8.0) as usize {
                        0 => 0.0,
                        _ if i == 0 && k % 5 == 0 => 0.0,
                        _ => (rnd() - 0.5) * 10f64.powf(6.0 * rnd() - 3.0),
                    })
                    .collect();
                Poly::from_coeffs(c)
            })
            .collect()
    }

    #[test]
    fn in_place_arithmetic_matches_its_composition_bit_for_bit() {
        let ps = random_polys();
        for (a, b) in ps.iter().zip(ps.iter().skip(1)) {
            let (r, i) = a.jw_parts();
            assert_eq!(bits(&a.mag2_jw()), bits(&r.mul(&r).add(&i.mul(&i))), "{a:?}");
            assert_eq!(bits(&a.sub(b)), bits(&a.add(&b.scale(-1.0))), "{a:?} − {b:?}");
            assert_eq!(bits(a), bits(&Poly::from_slice(a.coeffs())));
            assert!(a.is_zero() || a.lead() != 0.0);
        }
    }

    #[test]
    fn construction_strips_like_a_vector_would() {
        let mut long = vec![0.0; 3];
        long.extend((1..=40).map(f64::from));
        let p = Poly::from_coeffs(long.clone());
        assert_eq!(p.coeffs(), &long[3..]);
        assert_eq!(Poly::from_slice(&long).coeffs(), &long[3..]);
        assert_eq!(Poly::from_coeffs(vec![0.0; 30]).coeffs(), &[0.0]);
        assert_eq!(Poly::from_coeffs(vec![]).coeffs(), &[0.0]);
        assert_eq!(Poly::constant(-0.0).coeffs(), &[0.0]);
        assert!(Poly::constant(-0.0).coeffs()[0].is_sign_positive());
    }

    #[test]
    fn serializes_as_a_plain_list() {
        for p in random_polys() {
            let json = serde_json::to_string(&p).unwrap();
            assert_eq!(json, serde_json::to_string(&p.coeffs().to_vec()).unwrap());
            // (serde_json's default float parsing is not always correctly
            // rounded: compare with what a plain vector reads back.)
            let back: Poly = serde_json::from_str(&json).unwrap();
            let back_vec: Vec<f64> = serde_json::from_str(&json).unwrap();
            assert_eq!(bits(&back), back_vec.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        }
        let err = serde_json::from_str::<Poly>("\"x\"").unwrap_err().to_string();
        let err_vec = serde_json::from_str::<Vec<f64>>("\"x\"").unwrap_err().to_string();
        assert_eq!(err, err_vec);
    }
}
