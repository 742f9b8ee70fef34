//! Exact isolation of positive real roots of integer polynomials (Descartes'
//! rule of signs with bisection: Vincent–Collins–Akritas, as in Collins &
//! Akritas 1976, Rouillier & Zimmermann 2004) and the exact sign of a second
//! polynomial at each root.
//!
//! Polynomials are `&[BigInt]`, ascending powers. Only signs matter, so every
//! transformation may multiply by a positive constant. Written here rather
//! than taken from a crate: the field's Rust crates offer no real-root
//! isolation over big integers (malachite, which might, is LGPL-3.0).

use super::poly::{sign, trim};
use num_bigint::BigInt;
use num_traits::{One, Zero};

/// Most Descartes tests one isolation may spend before giving up (undecided).
const MAX_NODES: usize = 20_000;
/// Most bisections spent separating a root of f from the roots of g.
const MAX_REFINE: usize = 200;

/// Sign variations of a coefficient list (zeros skipped).
pub(crate) fn sign_variations(p: &[BigInt]) -> usize {
    let mut last = 0;
    let mut v = 0;
    for c in p {
        let s = sign(c);
        if s != 0 {
            if last != 0 && s != last {
                v += 1;
            }
            last = s;
        }
    }
    v
}

/// `p(x + 1)` in place (ascending coefficients).
fn taylor_shift_one(p: &mut [BigInt]) {
    let n = p.len();
    for i in 0..n.saturating_sub(1) {
        for j in (i..n - 1).rev() {
            let (lo, hi) = p.split_at_mut(j + 1);
            lo[j] += &hi[0];
        }
    }
}

/// The halves of a polynomial on (0, 1): `q_L(y) = 2^d·q(y/2)` on the left
/// half and `q_R(y) = q_L(y + 1)` on the right one.
fn halves(q: &[BigInt]) -> (Vec<BigInt>, Vec<BigInt>) {
    let d = q.len() - 1;
    let left: Vec<BigInt> = q.iter().enumerate().map(|(i, v)| v << (d - i)).collect();
    let mut right = left.clone();
    taylor_shift_one(&mut right);
    (left, right)
}

/// `p(x + c)` in place.
fn taylor_shift(p: &mut [BigInt], c: &BigInt) {
    if c.is_zero() {
        return;
    }
    if c.is_one() {
        return taylor_shift_one(p);
    }
    let n = p.len();
    for i in 0..n.saturating_sub(1) {
        for j in (i..n - 1).rev() {
            let t = &p[j + 1] * c;
            p[j] += t;
        }
    }
}

/// A positive multiple of `p(2^e·x)`.
fn scale_var_pow2(p: &[BigInt], e: i64) -> Vec<BigInt> {
    let d = p.len() - 1;
    p.iter()
        .enumerate()
        .map(|(i, c)| if e >= 0 { c << (e as usize * i) } else { c << ((-e) as usize * (d - i)) })
        .collect()
}

/// Descartes' bound on the number of roots in the open interval (0, 1):
/// the sign variations of `(1 + x)^d·p(1/(1 + x))`.
fn descartes_unit(p: &[BigInt]) -> usize {
    let mut r: Vec<BigInt> = p.iter().rev().cloned().collect();
    taylor_shift_one(&mut r);
    sign_variations(&r)
}

/// `p` on the interval `(c·2^e, (c+1)·2^e)` as a positive multiple of
/// `y ↦ p(2^e·(c + y))`, y ∈ (0, 1).
fn on_interval(p: &[BigInt], c: &BigInt, e: i64) -> Vec<BigInt> {
    let mut q = scale_var_pow2(p, e);
    taylor_shift(&mut q, c);
    q
}

/// Sign of `p(a·2^e)` (a an integer), exactly.
pub(crate) fn sign_at(p: &[BigInt], a: &BigInt, e: i64) -> i32 {
    // Positive multiple of p(a·2^e): with e ≥ 0, Σ pᵢ (a·2^e)^i; with e < 0,
    // Σ pᵢ aⁱ 2^{−e(d−i)} (times 2^{−e·d} > 0). Horner in either case.
    let d = p.len() - 1;
    if e >= 0 {
        let x = a << (e as usize);
        let mut acc = p[d].clone();
        for i in (0..d).rev() {
            acc = acc * &x + &p[i];
        }
        sign(&acc)
    } else {
        let k = (-e) as usize;
        let mut acc = p[d].clone();
        for (step, i) in (0..d).rev().enumerate() {
            acc = acc * a + (&p[i] << (k * (step + 1)));
        }
        sign(&acc)
    }
}

/// Binary exponent b with every root of p below 2^b in magnitude (Fujiwara's
/// bound through bit lengths); p trimmed, degree ≥ 1.
fn root_bound_exp(p: &[BigInt]) -> i64 {
    let d = p.len() - 1;
    let lb = p[d].bits() as i64;
    let mut b: i64 = 0;
    for k in 1..=d {
        let c = &p[d - k];
        if c.is_zero() {
            continue;
        }
        let num = c.bits() as i64 - lb + 1;
        let kk = k as i64;
        b = b.max(-((-num).div_euclid(kk)));
    }
    b + 1
}

/// Where a positive real root of a polynomial is: exactly at a dyadic point,
/// or alone (simple) in an open dyadic interval.
#[derive(Debug, Clone)]
pub(crate) enum RootLoc {
    /// The root `a·2^e`.
    Exact(BigInt, i64),
    /// The only root in `(c·2^e, (c+1)·2^e)`, simple.
    Interval(BigInt, i64),
}

impl RootLoc {
    /// Midpoint as `(a, e)` with value `a·2^e`.
    pub(crate) fn midpoint(&self) -> (BigInt, i64) {
        match self {
            RootLoc::Exact(a, e) => (a.clone(), *e),
            RootLoc::Interval(c, e) => ((c << 1usize) + 1, e - 1),
        }
    }

    /// Approximate value (for printing).
    pub(crate) fn approx(&self) -> f64 {
        let (a, e) = self.midpoint();
        super::poly::big_to_f64(&a, e)
    }
}

/// Strip the factor x^k (roots at 0) and trim; `None` for the zero polynomial.
fn core(p: &[BigInt]) -> Option<Vec<BigInt>> {
    let mut q = p.to_vec();
    trim(&mut q);
    let lo = q.iter().position(|v| !v.is_zero())?;
    Some(q[lo..].to_vec())
}

/// The positive real roots of `p` (not the zero polynomial), in ascending
/// order, each exactly located or isolated. A root of multiplicity above one
/// never isolates: `None` (undecided) past the node budget, which is the
/// answer for such polynomials; callers pass square-free ones or accept it.
pub(crate) fn isolate_positive(p: &[BigInt]) -> Option<Vec<RootLoc>> {
    let p = core(p)?;
    if p.len() <= 1 {
        return Some(Vec::new());
    }
    let b = root_bound_exp(&p);
    enum Item {
        Node(Vec<BigInt>, BigInt, i64),
        Root(BigInt, i64),
    }
    // Node (q, c, depth): q a positive multiple of p(2^b·(c + y)/2^depth), y ∈ (0, 1).
    let mut stack = vec![Item::Node(scale_var_pow2(&p, b), BigInt::zero(), 0)];
    let mut out = Vec::new();
    let mut nodes = 0;
    while let Some(item) = stack.pop() {
        let (q, c, depth) = match item {
            Item::Root(a, e) => {
                out.push(RootLoc::Exact(a, e));
                continue;
            }
            Item::Node(q, c, depth) => (q, c, depth),
        };
        nodes += 1;
        if nodes > MAX_NODES {
            return None;
        }
        let v = descartes_unit(&q);
        if v == 0 {
            continue;
        }
        if v == 1 {
            out.push(RootLoc::Interval(c, b - depth));
            continue;
        }
        let (left, mut right) = halves(&q);
        let c2: BigInt = &c << 1usize;
        let mid_root = right[0].is_zero();
        if mid_root {
            right.remove(0);
            right.push(BigInt::zero());
            trim(&mut right);
        }
        stack.push(Item::Node(right, &c2 + 1, depth + 1));
        if mid_root {
            stack.push(Item::Root(&c2 + 1, b - depth - 1));
        }
        stack.push(Item::Node(left, c2, depth + 1));
    }
    Some(out)
}

/// Number of distinct positive real roots of `p`, or `None` if undecided.
pub(crate) fn count_positive(p: &[BigInt]) -> Option<usize> {
    isolate_positive(p).map(|r| r.len())
}

/// `Some(true)` when `g(x) > 0` at every real root `x ≥ 0` of `f` (for
/// `f ≡ 0`: at every `x ≥ 0`), `Some(false)` when `g(x) ≤ 0` at one of them,
/// `None` when the exact isolation gives up (a multiple root of f, or a root
/// shared with g that the budget cannot separate) — never a guess.
/// Polynomials: integer coefficients, ascending powers.
pub fn positive_at_nonneg_roots(f: &[num_bigint::BigInt], g: &[num_bigint::BigInt]) -> Option<bool> {
    let mut g = g.to_vec();
    trim(&mut g);
    if g.iter().all(|v| v.is_zero()) {
        // g ≡ 0: fails wherever f has a root in [0, ∞); f ≡ 0 fails too.
        let Some(fc) = core(f) else { return Some(false) };
        if f.first().is_some_and(|v| v.is_zero()) {
            return Some(false);
        }
        return count_positive(&fc).map(|n| n == 0);
    }
    let Some(_) = core(f) else {
        // f ≡ 0: g > 0 on [0, ∞).
        if sign(&g[0]) <= 0 {
            return Some(false);
        }
        return count_positive(&g).map(|n| n == 0);
    };
    if f[0].is_zero() && sign(&g[0]) <= 0 {
        return Some(false);
    }
    for root in isolate_positive(f)? {
        match root {
            RootLoc::Exact(a, e) => {
                if sign_at(&g, &a, e) <= 0 {
                    return Some(false);
                }
            }
            RootLoc::Interval(c, e) => {
                if !positive_on_isolated(f, &g, c, e)? {
                    return Some(false);
                }
            }
        }
    }
    Some(true)
}

/// Sign of g at the one (simple) root of f in (c·2^e, (c+1)·2^e): refine the
/// interval until g has no root in it. Both polynomials are carried on the
/// current interval as polynomials on (0, 1) and halved in place.
fn positive_on_isolated(f: &[BigInt], g: &[BigInt], c: BigInt, e: i64) -> Option<bool> {
    let mut fi = on_interval(f, &c, e);
    let mut gi = on_interval(g, &c, e);
    for _ in 0..MAX_REFINE {
        if descartes_unit(&gi) == 0 {
            // No root of g inside: its sign at the interval's midpoint is its sign at f's root.
            return Some(sign_at(&gi, &BigInt::one(), -1) > 0);
        }
        let (fl, fr) = halves(&fi);
        let (gl, gr) = halves(&gi);
        if fr[0].is_zero() {
            // The root is the midpoint itself.
            return Some(sign(&gr[0]) > 0);
        }
        // One simple root: the left half holds it iff its Descartes count is odd.
        if descartes_unit(&fl) % 2 == 1 {
            (fi, gi) = (fl, gl);
        } else {
            (fi, gi) = (fr, gr);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ip(c: &[i64]) -> Vec<BigInt> {
        c.iter().map(|&v| BigInt::from(v)).collect()
    }

    #[test]
    fn isolates_known_roots() {
        // (x − 1)(x − 2)(x − 3)(x + 5) = x⁴ − x³ − 19x² + 49x − 30 (ascending below).
        let r = isolate_positive(&ip(&[-30, 49, -19, -1, 1])).unwrap();
        assert_eq!(r.len(), 3);
        let v: Vec<f64> = r.iter().map(|l| l.approx()).collect();
        for (got, want) in v.iter().zip([1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 2.0, "{v:?}");
        }
        // Exact dyadic roots are found exactly: (x − 1/2)(x − 4) ~ 2x² − 9x + 4.
        let r = isolate_positive(&ip(&[4, -9, 2])).unwrap();
        assert_eq!(r.len(), 2);
        // Two roots 1e-12 apart are separated: (x − 1)(x − 1 − 2^-40).
        let eps = BigInt::one() << 40usize;
        let one = BigInt::one();
        let p: Vec<BigInt> = vec![&eps + &one, -((&eps << 1usize) + &one), eps.clone()];
        assert_eq!(isolate_positive(&p).unwrap().len(), 2);
        // x² + 1: none.
        assert!(isolate_positive(&ip(&[1, 0, 1])).unwrap().is_empty());
    }

    #[test]
    fn sign_at_roots() {
        // f = x − 2 (root 2), g = x − 1 > 0 there; g = 3 − x > 0; g = x − 2 = 0 there.
        assert_eq!(positive_at_nonneg_roots(&ip(&[-2, 1]), &ip(&[-1, 1])), Some(true));
        assert_eq!(positive_at_nonneg_roots(&ip(&[-2, 1]), &ip(&[3, -1])), Some(true));
        assert_eq!(positive_at_nonneg_roots(&ip(&[-2, 1]), &ip(&[5, -3])), Some(false));
        // Root at 0 of f: g(0) must be positive.
        assert_eq!(positive_at_nonneg_roots(&ip(&[0, 1]), &ip(&[-1, 1])), Some(false));
        // f = x² − 2 (root √2 ≈ 1.41421356), g = x − 1.41421356 (> 0) and x − 1.41421357 (< 0).
        let f = ip(&[-2, 0, 1]);
        assert_eq!(positive_at_nonneg_roots(&f, &ip(&[-141421356, 100000000])), Some(true));
        assert_eq!(positive_at_nonneg_roots(&f, &ip(&[-141421357, 100000000])), Some(false));
    }
}
