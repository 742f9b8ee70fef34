//! Exact root counts by half-plane (Routh–Hurwitz in its Cauchy-index form).
//!
//! Let `p(s) = Σ aᵢ sⁱ` (exact), with `m₀` roots at the origin split off
//! (trailing zero coefficients) so that `a₀ ≠ 0`, degree n. On the axis, with
//! `x = ω²`, `p(jω) = R(x) + jω·I(x)`, `R(x) = Σ (−1)ⁱ a₂ᵢ xⁱ`,
//! `I(x) = Σ (−1)ⁱ a₂ᵢ₊₁ xⁱ`.
//! 1. `h = gcd(R, I)` (the last term of the exact remainder sequence below).
//!    `h(−s²)` divides p and holds every root r of p whose mirror −r is a
//!    root too: each positive root x of h is a pair ±j√x on the axis (with
//!    h's multiplicity), every other root of h gives one root in each open
//!    half-plane. Positive roots of h are counted with multiplicity by a
//!    square-free decomposition (Yun) over the rationals.
//! 2. `q = p/h(−s²)` has no root on the axis and parts `R/h`, `I/h`. The
//!    argument of `q(jω)` turns by `(n_L − n_R)·π/2` over ω ∈ [0, ∞); counting
//!    the branch jumps of `atan(ω·I/R)` gives
//!    `n_L − n_R = E − 2·Ind₀^∞(I/R)`, with `E = sign(lc I·lc R)` for odd
//!    `deg q` and 0 for even, and the Cauchy index from the signed remainder
//!    (Sturm) sequence `R, I, −rem(R, I), …`: `Ind = V(0) − V(∞)` (sign
//!    variations; a common factor h does not change them at points where
//!    `h ≠ 0`, and `h(0) ≠ 0` since `a₀ ≠ 0`).
//!
//! A validated interval Routh array ([`super::interval`]) answers first; the
//! integer sequence is computed only when an interval of its first column
//! contains 0 (a root near or on the axis, or a singular array).

use super::interval::routh_rhp;
use super::isolate::{isolate_positive, sign_at, RootLoc};
use super::poly::{big_to_f64, sign, trim, ExactPoly};
use crate::analysis::stability::Stability;
use crate::model::error::PlantError;
use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};
use serde::Serialize;

/// A pair of roots `±jω` of the exact polynomial (ω > 0), with multiplicity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisRoot {
    /// ω, rad/s (the exact root rounded to double precision).
    pub freq_rad_s: f64,
    /// Multiplicity of each of `+jω` and `−jω`.
    pub multiplicity: usize,
}

/// Exact root counts of a polynomial by half-plane.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExactStability {
    /// Stable (every root in the open left half-plane), marginal (none in
    /// the right half-plane, at least one exactly on the jω axis) or unstable.
    pub stability: Stability,
    /// Roots in the open left half-plane (with multiplicity).
    pub lhp_roots: usize,
    /// Roots exactly on the jω axis, the origin included (with multiplicity).
    pub axis_roots: usize,
    /// Roots in the open right half-plane (with multiplicity).
    pub rhp_roots: usize,
    /// Roots exactly at s = 0.
    pub origin_roots: usize,
    /// The non-zero axis roots `±jω`, ascending in ω.
    pub axis_pairs: Vec<AxisRoot>,
}

/// Exact root counts of `p` by half-plane; an error for the zero
/// polynomial or a constant (no roots to classify).
pub fn stability(p: &ExactPoly) -> Result<ExactStability, PlantError> {
    if p.is_zero() || p.degree() == 0 {
        return Err(PlantError::Invalid {
            field: "polynomial".into(),
            message: "a constant has no roots to classify".into(),
        });
    }
    Ok(classify_ints(&p.c, true))
}

#[cfg(test)]
/// [`stability`] of descending `f64` coefficients (finite, not all zero,
/// degree ≥ 1 after leading zeros).
pub(crate) fn stability_of_coeffs(desc: &[f64]) -> Result<ExactStability, PlantError> {
    stability(&ExactPoly::from_f64_desc("characteristic polynomial", desc)?)
}

fn counts(n: usize, origin: usize, rhp: usize, axis_pairs: Vec<AxisRoot>) -> ExactStability {
    let axis = origin + 2 * axis_pairs.iter().map(|a| a.multiplicity).sum::<usize>();
    let stability = if rhp > 0 {
        Stability::Unstable
    } else if axis > 0 {
        Stability::Marginal
    } else {
        Stability::Stable
    };
    ExactStability {
        stability,
        lhp_roots: n - axis - rhp,
        axis_roots: axis,
        rhp_roots: rhp,
        origin_roots: origin,
        axis_pairs,
    }
}

/// Classify the integer polynomial `c` (ascending, trimmed, degree ≥ 1).
/// `fast`: try the interval Routh array first.
fn classify_ints(c: &[BigInt], fast: bool) -> ExactStability {
    let n = c.len() - 1;
    let origin = c.iter().take_while(|v| v.is_zero()).count();
    let core = &c[origin..];
    let nc = core.len() - 1;
    if nc == 0 {
        return counts(n, origin, 0, Vec::new());
    }
    if fast {
        if let Some(desc) = balanced_intervals(core) {
            if let Some(rhp) = routh_rhp(&desc) {
                return counts(n, origin, rhp, Vec::new());
            }
        }
    }
    // Parts in x = ω².
    let (r, im) = ExactPoly { c: core.to_vec(), e: 0 }.axis_parts();
    let (r, im) = (r.c, im.c);
    // Signed remainder sequence R, I, −rem(R, I), … (positive scalings only).
    let mut chain = vec![r.clone()];
    if !is_zero(&im) {
        chain.push(im.clone());
        loop {
            let k = chain.len();
            let rem = prem_positive(&chain[k - 2], &chain[k - 1]);
            if is_zero(&rem) {
                break;
            }
            chain.push(primitive(&rem.iter().map(|v| -v).collect::<Vec<_>>()));
        }
    }
    let h = chain.last().cloned().unwrap_or_else(|| vec![BigInt::one()]);
    let dh = h.len() - 1;
    let v_at = |signs: Vec<i32>| -> i64 {
        let s: Vec<i32> = signs.into_iter().filter(|&v| v != 0).collect();
        s.windows(2).filter(|w| w[0] != w[1]).count() as i64
    };
    let v0 = v_at(chain.iter().map(|p| sign(&p[0])).collect());
    let vinf = v_at(chain.iter().map(|p| sign(p.last().unwrap())).collect());
    let ind = v0 - vinf;
    let dq = nc - 2 * dh;
    let e = if dq % 2 == 1 { sign(im.last().unwrap()) as i64 * sign(r.last().unwrap()) as i64 } else { 0 };
    let twice_rhp_q = dq as i64 - e + 2 * ind;
    debug_assert!(twice_rhp_q >= 0 && twice_rhp_q % 2 == 0 && twice_rhp_q <= 2 * dq as i64);
    let rhp_q = (twice_rhp_q.max(0) / 2) as usize;
    // Positive roots of h with multiplicity.
    let mut pairs = Vec::new();
    let mut npos = 0;
    if dh > 0 {
        for (mult, factor) in square_free(&h) {
            if let Some(roots) = isolate_positive(&factor) {
                for root in roots {
                    npos += mult;
                    let x = refine(&factor, root);
                    pairs.push(AxisRoot { freq_rad_s: x.sqrt(), multiplicity: mult });
                }
            }
        }
    }
    pairs.sort_by(|a, b| a.freq_rad_s.total_cmp(&b.freq_rad_s));
    counts(n, origin, rhp_q + dh - npos, pairs)
}

/// The integer polynomial `c` (ascending) scaled by a power of two in value
/// and in s (which moves no root across the axis), each coefficient
/// enclosed in an f64 interval (a point when it is an f64 exactly, else
/// widened by 2 ulps each way past the rounding of [`big_to_f64`]),
/// descending; `None` when a coefficient would leave the normal range.
fn balanced_intervals(c: &[BigInt]) -> Option<Vec<(f64, f64)>> {
    let n = c.len() - 1;
    // log2 magnitude of cᵢ: its bit length. Choose s = 2^k·z so that the
    // ends match, k ≈ (log2|c₀| − log2|cₙ|)/n, and a common shift `top`.
    let lg: Vec<Option<i64>> =
        c.iter().map(|v| if v.is_zero() { None } else { Some(v.bits() as i64) }).collect();
    let k = (lg[0]? - lg[n]?).div_euclid(n as i64);
    let top = lg.iter().enumerate().filter_map(|(i, l)| l.map(|l| l + k * i as i64)).max()?;
    let mut out = Vec::with_capacity(n + 1);
    for (i, v) in c.iter().enumerate().rev() {
        if v.is_zero() {
            out.push((0.0, 0.0));
            continue;
        }
        let e = k * i as i64 - top;
        let x = big_to_f64(v, e);
        if !x.is_normal() {
            return None;
        }
        let tz = v.trailing_zeros().unwrap_or(0);
        let exact = v.bits() - tz <= 53;
        out.push(if exact { (x, x) } else { (x.next_down().next_down(), x.next_up().next_up()) });
    }
    Some(out)
}

fn is_zero(p: &[BigInt]) -> bool {
    p.iter().all(|v| v.is_zero())
}

/// Divide by the positive content.
fn primitive(p: &[BigInt]) -> Vec<BigInt> {
    let g = p.iter().fold(BigInt::zero(), |g, v| g.gcd(v));
    let mut out: Vec<BigInt> =
        if g.is_zero() || g.is_one() { p.to_vec() } else { p.iter().map(|v| v / &g).collect() };
    trim(&mut out);
    out
}

/// A positive multiple of `rem(a, b)` (pseudo-remainder with the multiplier
/// `|lc b|^(δ+1)`), then made primitive.
fn prem_positive(a: &[BigInt], b: &[BigInt]) -> Vec<BigInt> {
    let mut r = a.to_vec();
    trim(&mut r);
    let db = b.len() - 1;
    let lb = b[db].clone();
    let lb_abs = lb.abs();
    let neg = lb.is_negative();
    while r.len() > db && !is_zero(&r) {
        let dr = r.len() - 1;
        let lr = r[dr].clone();
        // r ← |lb|·r − sign(lb)·lr·x^(dr−db)·b: the leading term cancels.
        for v in r.iter_mut() {
            *v *= &lb_abs;
        }
        for (j, bj) in b.iter().enumerate() {
            let t = &lr * bj;
            if neg {
                r[dr - db + j] += t;
            } else {
                r[dr - db + j] -= t;
            }
        }
        r.pop();
        trim(&mut r);
    }
    primitive(&r)
}

// --- square-free decomposition over the rationals (rare: only when h is not constant) ---

type QPoly = Vec<BigRational>;

fn q_trim(p: &mut QPoly) {
    while p.len() > 1 && p.last().is_some_and(|v| v.is_zero()) {
        p.pop();
    }
}

fn q_from(p: &[BigInt]) -> QPoly {
    p.iter().map(|v| BigRational::from_integer(v.clone())).collect()
}

fn q_deriv(p: &QPoly) -> QPoly {
    let mut d: QPoly =
        p.iter().enumerate().skip(1).map(|(i, v)| v * BigRational::from_integer(BigInt::from(i))).collect();
    if d.is_empty() {
        d.push(BigRational::zero());
    }
    d
}

fn q_divrem(a: &QPoly, b: &QPoly) -> (QPoly, QPoly) {
    let mut r = a.clone();
    q_trim(&mut r);
    let db = b.len() - 1;
    let mut q = vec![BigRational::zero(); r.len().saturating_sub(db).max(1)];
    while r.len() > db && !(r.len() == 1 && r[0].is_zero()) {
        let dr = r.len() - 1;
        let f = &r[dr] / &b[db];
        for (j, bj) in b.iter().enumerate() {
            r[dr - db + j] -= &f * bj;
        }
        q[dr - db] = f;
        r.pop();
        q_trim(&mut r);
    }
    (q, r)
}

fn q_is_zero(p: &QPoly) -> bool {
    p.iter().all(|v| v.is_zero())
}

fn q_gcd(a: &QPoly, b: &QPoly) -> QPoly {
    let (mut a, mut b) = (a.clone(), b.clone());
    q_trim(&mut a);
    q_trim(&mut b);
    while !q_is_zero(&b) {
        let (_, r) = q_divrem(&a, &b);
        a = b;
        b = r;
    }
    let l = a.last().cloned().unwrap_or_else(BigRational::one);
    a.iter().map(|v| v / &l).collect()
}

fn q_to_int(p: &QPoly) -> Vec<BigInt> {
    let l = p.iter().fold(BigInt::one(), |l, v| l.lcm(v.denom()));
    let v: Vec<BigInt> = p.iter().map(|c| (c * BigRational::from_integer(l.clone())).to_integer()).collect();
    primitive(&v)
}

/// The square-free factors of `p` with their multiplicities (Yun's
/// algorithm over the rationals): `p = const·Π fᵢ^mᵢ`, each `fᵢ` with simple
/// roots, coprime. A constant has none.
pub fn square_free_factors(p: &ExactPoly) -> Vec<(usize, ExactPoly)> {
    if p.is_zero() || p.degree() == 0 {
        return Vec::new();
    }
    square_free(&p.c).into_iter().map(|(m, c)| (m, ExactPoly { c, e: 0 })).collect()
}

/// The distinct real roots x > 0 of `p`, to double precision (square-free
/// factors isolated exactly, then refined); `None` if the isolation gives up.
pub fn distinct_positive_roots(p: &ExactPoly) -> Option<Vec<f64>> {
    let mut out = Vec::new();
    for (_, f) in square_free_factors(p) {
        for root in isolate_positive(&f.c)? {
            out.push(refine(&f.c, root));
        }
    }
    out.sort_by(|a, b| a.total_cmp(b));
    Some(out)
}

/// Yun's square-free decomposition: `(multiplicity, factor)` with
/// `h = const·Π factorᵐ`, the factors square-free and coprime.
fn square_free(h: &[BigInt]) -> Vec<(usize, Vec<BigInt>)> {
    let f = q_from(h);
    let fp = q_deriv(&f);
    let g = q_gcd(&f, &fp);
    let (mut c, _) = q_divrem(&f, &g);
    let (mut d, _) = q_divrem(&fp, &g);
    let cp = q_deriv(&c);
    d = d.iter().zip(cp.iter().chain(std::iter::repeat(&BigRational::zero()))).map(|(a, b)| a - b).collect();
    q_trim(&mut d);
    let mut out = Vec::new();
    let mut i = 1;
    while c.len() > 1 {
        let a = q_gcd(&c, &d);
        let (c2, _) = q_divrem(&c, &a);
        let (d2, _) = q_divrem(&d, &a);
        let c2p = q_deriv(&c2);
        let len = d2.len().max(c2p.len());
        let mut nd: QPoly = (0..len)
            .map(|j| {
                d2.get(j).cloned().unwrap_or_else(BigRational::zero)
                    - c2p.get(j).cloned().unwrap_or_else(BigRational::zero)
            })
            .collect();
        q_trim(&mut nd);
        if a.len() > 1 {
            out.push((i, q_to_int(&a)));
        }
        c = c2;
        d = nd;
        i += 1;
        if i > h.len() + 1 {
            break;
        }
    }
    out
}

/// The isolated root of a square-free `p` to double precision.
fn refine(p: &[BigInt], root: RootLoc) -> f64 {
    let (mut c, mut e) = match root {
        RootLoc::Exact(..) => return root.approx(),
        RootLoc::Interval(c, e) => (c, e),
    };
    let lo_sign = |c: &BigInt, e: i64| sign_at(p, c, e);
    let mut s_lo = lo_sign(&c, e);
    // Until the interval is narrow relative to its position (c of 62 bits:
    // width 2^-62 of the value); a root far below the isolating interval's
    // scale needs as many halvings as the binary orders between them.
    for _ in 0..2200 {
        let m: BigInt = (&c << 1usize) + 1;
        let sm = sign_at(p, &m, e - 1);
        if sm == 0 {
            return RootLoc::Exact(m, e - 1).approx();
        }
        if s_lo != 0 && sm != s_lo {
            c <<= 1usize;
        } else {
            c = m;
            s_lo = sm;
        }
        e -= 1;
        if c.bits() > 62 {
            break;
        }
    }
    RootLoc::Interval(c, e).approx()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(desc: &[f64]) -> ExactStability {
        stability_of_coeffs(desc).unwrap()
    }

    fn slow(desc: &[f64]) -> ExactStability {
        let p = ExactPoly::from_f64_desc("t", desc).unwrap();
        classify_ints(&p.c, false)
    }

    #[test]
    fn hand_derived_cases() {
        // Routh: s³ + s² + s + c is stable iff c < 1 (1·1 − c > 0).
        for (c, want) in
            [(1.00000001, Stability::Unstable), (0.99999999, Stability::Stable), (1.0, Stability::Marginal)]
        {
            for r in [st(&[1.0, 1.0, 1.0, c]), slow(&[1.0, 1.0, 1.0, c])] {
                assert_eq!(r.stability, want, "c = {c}: {r:?}");
            }
        }
        // (s² + 1)³ = s⁶ + 3s⁴ + 3s² + 1: ±j, multiplicity 3.
        let r = st(&[1.0, 0.0, 3.0, 0.0, 3.0, 0.0, 1.0]);
        assert_eq!(r.axis_pairs, vec![AxisRoot { freq_rad_s: 1.0, multiplicity: 3 }]);
        assert_eq!((r.lhp_roots, r.axis_roots, r.rhp_roots), (0, 6, 0));
        // (s² + 1)²(s + 1): marginal; s²(s − 1): unstable with two origin roots.
        let r = st(&[1.0, 1.0, 2.0, 2.0, 1.0, 1.0]);
        assert_eq!((r.lhp_roots, r.axis_roots, r.rhp_roots, r.stability), (1, 4, 0, Stability::Marginal));
        let r = st(&[1.0, -1.0, 0.0, 0.0]);
        assert_eq!((r.origin_roots, r.rhp_roots, r.stability), (2, 1, Stability::Unstable));
        // Mirrored real pair (s² − 1)(s + 2): one RHP root.
        let r = st(&[1.0, 2.0, -1.0, -2.0]);
        assert_eq!((r.lhp_roots, r.axis_roots, r.rhp_roots), (2, 0, 1));
        // s⁴ + 1: roots at 45°, mirrored quadruple: two RHP.
        let r = st(&[1.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!((r.lhp_roots, r.rhp_roots), (2, 2));
        // Singular Routh array without axis roots: s⁴ + s³ + s² + s + 1 (5th roots of unity): 2 RHP.
        let r = st(&[1.0, 1.0, 1.0, 1.0, 1.0]);
        assert_eq!((r.lhp_roots, r.axis_roots, r.rhp_roots), (2, 0, 2));
        // The paper's undamped arm under unity feedback: an even polynomial, four axis roots.
        let r = st(&[
            0.03 * 0.004,
            0.0,
            0.93 + 0.6 * 9.81 * 0.135 * 0.004 + 0.124,
            0.0,
            0.6 * 9.81 * 0.135 * 31.0 + 31.0,
        ]);
        assert_eq!((r.axis_roots, r.stability), (4, Stability::Marginal));
    }

    #[test]
    fn axis_roots_far_apart_are_located() {
        // 4e-53 s⁴ + 0.127178 s² + 24.6329 (the arm with Ja = 1e-50): roots
        // ±j13.9172 and ±j5.63867e25 (hand: x = ω² from the quadratic).
        let (a, b, c) = (4.0e-53, 0.127178, 24.6329);
        let r = st(&[a, 0.0, b, 0.0, c]);
        let disc = (b * b - 4.0 * a * c).sqrt();
        let (x1, x2) = (2.0 * c / (b + disc), (b + disc) / (2.0 * a));
        let w: Vec<f64> = r.axis_pairs.iter().map(|p| p.freq_rad_s).collect();
        assert_eq!(w.len(), 2, "{r:?}");
        assert!((w[0] - x1.sqrt()).abs() <= 1e-12 * x1.sqrt(), "{w:?}");
        assert!((w[1] - x2.sqrt()).abs() <= 1e-12 * x2.sqrt(), "{w:?}");
    }

    #[test]
    fn huge_and_tiny_scales_agree() {
        for k in [1e-300, 1e-160, 1.0, 1e160, 1e300] {
            let r = st(&[k, 3.0 * k, k, 0.0]);
            assert_eq!((r.lhp_roots, r.origin_roots, r.stability), (2, 1, Stability::Marginal), "k = {k}");
        }
    }
}
