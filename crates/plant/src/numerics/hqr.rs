//! Eigenvalues of a real upper Hessenberg matrix by the Francis double-shift
//! QR iteration (the EISPACK `hqr` algorithm; Wilkinson & Reinsch, *Handbook
//! for Automatic Computation* II, 1971; Golub & Van Loan §7.5).
//!
//! Written here rather than taken from nalgebra because the root finder's
//! matrices (balanced companion matrices) are *already* Hessenberg:
//! `nalgebra::Schur` always performs a Householder Hessenberg reduction first,
//! accumulates the orthogonal factor the root finder never reads, allocates
//! several `DMatrix` buffers per call, and has no safe iteration budget for
//! the companion matrices on which its loop does not terminate (nalgebra
//! issues #611, #764, #1528). This routine works in place on one row-major
//! buffer, computes eigenvalues only (no Schur vectors: about 10·n³ flops
//! instead of 25·n³), and gives up after a fixed number of iterations per
//! eigenvalue so the caller can fall back.

use num_complex::Complex64;

/// Iterations allowed per eigenvalue (EISPACK uses 30; exceptional shifts are
/// applied every 10 iterations without convergence).
const MAX_ITS_PER_EIGENVALUE: usize = 60;

/// Eigenvalues of the `n × n` upper Hessenberg matrix stored row-major in `a`
/// (entries below the first subdiagonal are ignored and overwritten). The
/// matrix is destroyed. Returns `None` when the iteration does not converge
/// within the budget or produces non-finite values.
pub(crate) fn hessenberg_eigenvalues(a: &mut [f64], n: usize) -> Option<Vec<Complex64>> {
    assert_eq!(a.len(), n * n, "hessenberg_eigenvalues: buffer is not n×n");
    let idx = |i: usize, j: usize| i * n + j;
    let mut wr = vec![0.0; n];
    let mut wi = vec![0.0; n];
    if n == 0 {
        return Some(vec![]);
    }
    // Norm used when a diagonal pair is exactly zero in the deflation test.
    let mut anorm = 0.0;
    for i in 0..n {
        for j in i.saturating_sub(1)..n {
            anorm += a[idx(i, j)].abs();
        }
    }
    if !anorm.is_finite() {
        return None;
    }
    let mut nn = n as isize - 1;
    // Accumulated exceptional shifts.
    let mut t = 0.0;
    while nn >= 0 {
        let mut its = 0;
        loop {
            let nu = nn as usize;
            // Look for a single small subdiagonal element a[l][l-1].
            let mut l = nu;
            while l >= 1 {
                let mut s = a[idx(l - 1, l - 1)].abs() + a[idx(l, l)].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a[idx(l, l - 1)].abs() + s == s {
                    a[idx(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            let x = a[idx(nu, nu)];
            if l == nu {
                // One real eigenvalue deflated.
                wr[nu] = x + t;
                wi[nu] = 0.0;
                nn -= 1;
                break;
            }
            let y = a[idx(nu - 1, nu - 1)];
            let w = a[idx(nu, nu - 1)] * a[idx(nu - 1, nu)];
            if l + 1 == nu {
                // A 2×2 block deflated: two real eigenvalues or a conjugate pair.
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let z = q.abs().sqrt();
                let x = x + t;
                if q >= 0.0 {
                    let z = p + z.copysign(p);
                    wr[nu - 1] = x + z;
                    wr[nu] = if z != 0.0 { x - w / z } else { x + z };
                    wi[nu - 1] = 0.0;
                    wi[nu] = 0.0;
                } else {
                    wr[nu - 1] = x + p;
                    wr[nu] = x + p;
                    wi[nu - 1] = -z;
                    wi[nu] = z;
                }
                nn -= 2;
                break;
            }
            if its >= MAX_ITS_PER_EIGENVALUE {
                return None;
            }
            let (mut x, mut y, mut w) = (x, y, w);
            if its > 0 && its % 10 == 0 {
                // Exceptional shift (EISPACK's ad hoc shift after stagnation).
                t += x;
                for i in 0..=nu {
                    a[idx(i, i)] -= x;
                }
                let s = a[idx(nu, nu - 1)].abs() + a[idx(nu - 1, nu - 2)].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            // Form the double shift and look for two consecutive small
            // subdiagonal elements (start the bulge at row m).
            let mut m = nu - 2;
            let (mut p, mut q, mut r);
            loop {
                let z = a[idx(m, m)];
                let rr = x - z;
                let ss = y - z;
                p = (rr * ss - w) / a[idx(m + 1, m)] + a[idx(m, m + 1)];
                q = a[idx(m + 1, m + 1)] - z - rr - ss;
                r = a[idx(m + 2, m + 1)];
                let inv = 1.0 / (p.abs() + q.abs() + r.abs());
                p *= inv;
                q *= inv;
                r *= inv;
                if m == l {
                    break;
                }
                let u = a[idx(m, m - 1)].abs() * (q.abs() + r.abs());
                let v = p.abs() * (a[idx(m - 1, m - 1)].abs() + z.abs() + a[idx(m + 1, m + 1)].abs());
                if u + v == v {
                    break;
                }
                m -= 1;
            }
            for i in m + 2..=nu {
                a[idx(i, i - 2)] = 0.0;
                if i != m + 2 {
                    a[idx(i, i - 3)] = 0.0;
                }
            }
            // Double QR step on rows l..=nu and columns m..=nu.
            let mut k = m;
            while k < nu {
                let mut xk = 0.0;
                if k != m {
                    p = a[idx(k, k - 1)];
                    q = a[idx(k + 1, k - 1)];
                    r = if k != nu - 1 { a[idx(k + 2, k - 1)] } else { 0.0 };
                    xk = p.abs() + q.abs() + r.abs();
                    if xk != 0.0 {
                        let inv = 1.0 / xk;
                        p *= inv;
                        q *= inv;
                        r *= inv;
                    }
                }
                let s = (p * p + q * q + r * r).sqrt().copysign(p);
                if s != 0.0 {
                    if k == m {
                        if l != m {
                            a[idx(k, k - 1)] = -a[idx(k, k - 1)];
                        }
                    } else {
                        a[idx(k, k - 1)] = -s * xk;
                    }
                    p += s;
                    let inv_s = 1.0 / s;
                    let xs = p * inv_s;
                    let ys = q * inv_s;
                    let zs = r * inv_s;
                    let inv_p = 1.0 / p;
                    q *= inv_p;
                    r *= inv_p;
                    // Row modification.
                    for j in k..=nu {
                        let mut pp = a[idx(k, j)] + q * a[idx(k + 1, j)];
                        if k != nu - 1 {
                            pp += r * a[idx(k + 2, j)];
                            a[idx(k + 2, j)] -= pp * zs;
                        }
                        a[idx(k + 1, j)] -= pp * ys;
                        a[idx(k, j)] -= pp * xs;
                    }
                    // Column modification.
                    let mmin = if nu < k + 3 { nu } else { k + 3 };
                    for i in l..=mmin {
                        let mut pp = xs * a[idx(i, k)] + ys * a[idx(i, k + 1)];
                        if k != nu - 1 {
                            pp += zs * a[idx(i, k + 2)];
                            a[idx(i, k + 2)] -= pp * r;
                        }
                        a[idx(i, k + 1)] -= pp * q;
                        a[idx(i, k)] -= pp;
                    }
                }
                k += 1;
            }
        }
    }
    let out: Vec<Complex64> = wr.iter().zip(&wi).map(|(&re, &im)| Complex64::new(re, im)).collect();
    if out.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
        Some(out)
    } else {
        None
    }
}

/// Radix-2 Parlett–Reinsch balancing of the row-major `n × n` matrix `a` in
/// place (EISPACK `balanc` without permutations): row i is divided and column
/// i multiplied by a power of two until row and column 1-norms are within a
/// factor of two. Eigenvalues are unchanged exactly (powers of two). Returns
/// false, leaving `a` partly balanced, if a norm is not finite — where
/// nalgebra's loop never terminates.
pub(crate) fn balance(a: &mut [f64], n: usize) -> bool {
    const RADIX: f64 = 2.0;
    const SQRDX: f64 = RADIX * RADIX;
    for _sweep in 0..200 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[j * n + i].abs();
                    r += a[i * n + j].abs();
                }
            }
            if !(c.is_finite() && r.is_finite()) {
                return false;
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            // Bounded: each step moves c by a factor 4 towards r (both finite, non-zero).
            while c < g {
                f *= RADIX;
                c *= SQRDX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= SQRDX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                let gi = 1.0 / f;
                for j in 0..n {
                    a[i * n + j] *= gi;
                }
                for j in 0..n {
                    a[j * n + i] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut v: Vec<Complex64>) -> Vec<Complex64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    #[test]
    fn triangular_and_block_matrices_by_hand() {
        // Upper triangular: eigenvalues are the diagonal.
        let mut a = vec![3.0, 1.0, 2.0, 0.0, -1.0, 5.0, 0.0, 0.0, 7.0];
        let ev = sorted(hessenberg_eigenvalues(&mut a, 3).unwrap());
        for (z, e) in ev.iter().zip([-1.0, 3.0, 7.0]) {
            assert!((z - e).norm() < 1e-14 && z.im == 0.0, "{z}");
        }
        // Rotation block [[0, -2], [2, 0]] ⊕ [4]: ±2j and 4.
        let mut a = vec![0.0, -2.0, 1.0, 2.0, 0.0, 1.0, 0.0, 0.0, 4.0];
        let ev = sorted(hessenberg_eigenvalues(&mut a, 3).unwrap());
        let e = [Complex64::new(0.0, -2.0), Complex64::new(0.0, 2.0), Complex64::new(4.0, 0.0)];
        for (z, e) in ev.iter().zip(e) {
            assert!((z - e).norm() < 1e-14, "{z} vs {e}");
        }
    }

    #[test]
    fn companion_of_known_roots() {
        // Companion matrix of (x−1)(x−2)(x−3)(x−4)(x² + 1)(x² + 2x + 5): roots 1..4, ±j, −1 ± 2j.
        let c = [1.0, -8.0, 21.0, -38.0, 119.0, -232.0, 219.0, -202.0, 120.0];
        let n = 8;
        let mut a = vec![0.0; n * n];
        for j in 0..n {
            a[j] = -c[j + 1];
        }
        for i in 1..n {
            a[i * n + i - 1] = 1.0;
        }
        let ev = sorted(hessenberg_eigenvalues(&mut a, n).unwrap());
        let e = sorted(vec![
            Complex64::new(1.0, 0.0),
            Complex64::new(2.0, 0.0),
            Complex64::new(3.0, 0.0),
            Complex64::new(4.0, 0.0),
            Complex64::new(0.0, 1.0),
            Complex64::new(0.0, -1.0),
            Complex64::new(-1.0, 2.0),
            Complex64::new(-1.0, -2.0),
        ]);
        for (z, e) in ev.iter().zip(&e) {
            assert!((z - e).norm() < 1e-9, "{z} vs {e}");
        }
    }

    #[test]
    fn non_finite_input_is_refused() {
        let mut a = vec![f64::NAN, 1.0, 1.0, 0.0];
        assert!(hessenberg_eigenvalues(&mut a, 2).is_none());
    }
}
