//! The exact pair test of the box proof: two polynomials whose values on the
//! jω axis never point in opposite directions (nor vanish).
//!
//! For complex polynomials p, q write `p(jω) = P_r(ω) + j·P_i(ω)` (real
//! polynomials in ω). Then `Im(p·conj q) = P_i Q_r − P_r Q_i =: f` and
//! `Re(p·conj q) = P_r Q_r + P_i Q_i =: g`, and p(jω), q(jω) point in
//! opposite directions or one vanishes exactly when `f(ω) = 0` and
//! `g(ω) ≤ 0`. The test is [`super::positive_at_nonneg_roots`] on (f, g) —
//! for real p, q on `x·F(x)` and `G(x)` in `x = ω²` (f is odd and g even).

use super::isolate::positive_at_nonneg_roots;
use super::poly::{trim, ExactPoly};
use num_bigint::BigInt;
use num_traits::Zero;

/// A polynomial with exact complex coefficients `re + j·im`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ComplexExactPoly {
    /// Real part of each coefficient.
    pub re: ExactPoly,
    /// Imaginary part of each coefficient.
    pub im: ExactPoly,
}

impl ComplexExactPoly {
    /// The real polynomial `p` as a complex one.
    pub fn real(p: ExactPoly) -> ComplexExactPoly {
        ComplexExactPoly { re: p, im: ExactPoly::zero() }
    }

    /// Degree (of the larger part).
    pub fn degree(&self) -> usize {
        let d = |p: &ExactPoly| if p.is_zero() { 0 } else { p.degree() };
        d(&self.re).max(d(&self.im))
    }

    /// Both parts as integers at one exponent, padded to one length (ascending).
    fn ints(&self) -> (Vec<BigInt>, Vec<BigInt>) {
        let e = if self.im.is_zero() {
            self.re.e
        } else if self.re.is_zero() {
            self.im.e
        } else {
            self.re.e.min(self.im.e)
        };
        let n = self.re.c.len().max(self.im.c.len());
        let al = |p: &ExactPoly| {
            let mut v: Vec<BigInt> =
                p.c.iter()
                    .map(|c| if c.is_zero() { BigInt::zero() } else { c << ((p.e - e) as usize) })
                    .collect();
            v.resize(n, BigInt::zero());
            v
        };
        (al(&self.re), al(&self.im))
    }

    /// `p(jω) = P_r(ω) + j·P_i(ω)`: the two real polynomials in ω (ascending).
    fn jw_parts(&self) -> (Vec<BigInt>, Vec<BigInt>) {
        let (a, b) = self.ints();
        let mut pr = Vec::with_capacity(a.len());
        let mut pi = Vec::with_capacity(a.len());
        for (i, (x, y)) in a.into_iter().zip(b).enumerate() {
            let (r, m) = match i % 4 {
                0 => (x, y),
                1 => (-y, x),
                2 => (-x, -y),
                _ => (y, -x),
            };
            pr.push(r);
            pi.push(m);
        }
        (pr, pi)
    }

    /// The leading coefficients `(re, im)` as integers at one exponent.
    fn lead(&self, n: usize) -> (BigInt, BigInt) {
        let (a, b) = self.ints();
        (a.get(n).cloned().unwrap_or_default(), b.get(n).cloned().unwrap_or_default())
    }
}

fn mul(a: &[BigInt], b: &[BigInt]) -> Vec<BigInt> {
    let mut out = vec![BigInt::zero(); a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        if x.is_zero() {
            continue;
        }
        for (j, y) in b.iter().enumerate() {
            if !y.is_zero() {
                out[i + j] += x * y;
            }
        }
    }
    out
}

/// `Some(true)` when `p(jω)` and `q(jω)` never point in opposite directions
/// and never vanish for ω ≥ 0, `Some(false)` when they do at some ω ≥ 0,
/// `None` when the exact isolation gives up (never a guess).
pub fn never_opposite_on_axis(p: &ComplexExactPoly, q: &ComplexExactPoly) -> Option<bool> {
    let (pr, pi) = p.jw_parts();
    let (qr, qi) = q.jw_parts();
    let sub = |a: Vec<BigInt>, b: Vec<BigInt>, plus: bool| -> Vec<BigInt> {
        let n = a.len().max(b.len());
        let mut out = vec![BigInt::zero(); n];
        for (i, v) in a.into_iter().enumerate() {
            out[i] += v;
        }
        for (i, v) in b.into_iter().enumerate() {
            if plus {
                out[i] += v;
            } else {
                out[i] -= v;
            }
        }
        trim(&mut out);
        out
    };
    let f = sub(mul(&pi, &qr), mul(&pr, &qi), false);
    let g = sub(mul(&pr, &qr), mul(&pi, &qi), true);
    if p.im.is_zero() && q.im.is_zero() {
        // f = ω·F(ω²), g = G(ω²).
        let mut fx: Vec<BigInt> = vec![BigInt::zero()];
        fx.extend(f.iter().skip(1).step_by(2).cloned());
        trim(&mut fx);
        let gx: Vec<BigInt> = g.iter().step_by(2).cloned().collect();
        debug_assert!(f.iter().step_by(2).all(|v| v.is_zero()));
        debug_assert!(g.iter().skip(1).step_by(2).all(|v| v.is_zero()));
        return positive_at_nonneg_roots(&fx, &gx);
    }
    positive_at_nonneg_roots(&f, &g)
}

/// Every polynomial of `ps` has the same degree and their leading
/// coefficients lie in one open half-plane (`Re(lᵢ·conj l₀) > 0`), exactly.
pub fn leading_in_open_half_plane(ps: &[ComplexExactPoly]) -> bool {
    let Some(first) = ps.first() else { return true };
    let n = first.degree();
    if ps.iter().any(|p| p.degree() != n) {
        return false;
    }
    let (r0, i0) = first.lead(n);
    ps.iter().all(|p| {
        let (r, i) = p.lead(n);
        (&r * &r0 + &i * &i0) > BigInt::zero()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn real(desc: &[f64]) -> ComplexExactPoly {
        ComplexExactPoly::real(ExactPoly::from_f64_desc("t", desc).unwrap())
    }

    #[test]
    fn segments_of_stable_polynomials() {
        // (s + 1)² and (s + 2)²: the segment is stable (both values turn together).
        assert_eq!(never_opposite_on_axis(&real(&[1.0, 2.0, 1.0]), &real(&[1.0, 4.0, 4.0])), Some(true));
        // s² + 0.1 s + 1 and s² + 0.1 s + 4: Im(p·conj q) = 0.3ω, never opposite for ω > 0.
        assert_eq!(never_opposite_on_axis(&real(&[1.0, 0.1, 1.0]), &real(&[1.0, 0.1, 4.0])), Some(true));
        // s² + s + 1 and s² − s + 1: j and −j at ω = 1.
        assert_eq!(never_opposite_on_axis(&real(&[1.0, 1.0, 1.0]), &real(&[1.0, -1.0, 1.0])), Some(false));
        // A vertex with an axis root: s² + 1 vanishes at ω = 1.
        assert_eq!(never_opposite_on_axis(&real(&[1.0, 0.0, 1.0]), &real(&[1.0, 1.0, 1.0])), Some(false));
        // Opposite constants at ω = 0.
        assert_eq!(never_opposite_on_axis(&real(&[1.0, 1.0]), &real(&[1.0, -1.0])), Some(false));
        // Complex: q = j·p points 90° away at every ω: never opposite.
        let p = real(&[1.0, 3.0, 2.0]);
        let q = ComplexExactPoly { re: ExactPoly::zero(), im: p.re.clone() };
        assert_eq!(never_opposite_on_axis(&p, &q), Some(true));
        let q = ComplexExactPoly { re: p.re.neg(), im: ExactPoly::zero() };
        assert_eq!(never_opposite_on_axis(&p, &q), Some(false));
    }

    #[test]
    fn leading_coefficients() {
        assert!(leading_in_open_half_plane(&[real(&[1.0, 2.0]), real(&[3.0, 1.0])]));
        assert!(!leading_in_open_half_plane(&[real(&[1.0, 2.0]), real(&[-3.0, 1.0])]));
        assert!(!leading_in_open_half_plane(&[real(&[1.0, 2.0]), real(&[1.0, 0.0, 1.0])]));
    }
}
