//! Roots of real polynomials.
//!
//! nalgebra's eigenvalue routines are used on the companion matrix, but not
//! naively: `complex_eigenvalues()` can loop forever on companion matrices of
//! polynomials like s⁴+1 (nalgebra issues #611, #764, #1528) and, without
//! balancing, loses accuracy for widely scaled coefficients. So the variable is
//! first rescaled by a characteristic frequency, the companion matrix is
//! balanced (Parlett–Reinsch), and the real Schur form is computed with an
//! iteration cap; on failure the matrix is shifted and retried, and as a last
//! resort the Aberth–Ehrlich iteration is used (written here because it is a
//! dozen lines and the `aberth` crate uses an absolute stopping tolerance,
//! unsuitable for roots spanning many decades). Every root is then polished
//! by Newton's method on the original polynomial.
//!
//! Roots spanning a gap of at least [`SPLIT_GAP`] = 1e6 in magnitude (a
//! parasitic pole 1e6–1e30 times faster than the rest), read off the Newton
//! polygon of the coefficients, are found group by group at each group's own
//! scale, the groups separated by deflation in the stable direction
//! ([`newton_polygon_split`]): one characteristic frequency cannot serve both,
//! and the small roots would otherwise come out with errors of ε times the
//! large ones (a double root at −1 beside −1e35 came out as 0, 0).

use crate::model::error::PlantError;
use crate::model::poly::Poly;
use crate::numerics::hqr;
use nalgebra::{linalg::balancing, linalg::Schur, DMatrix};
use num_complex::Complex64;

/// The root finder is a method of [`Poly`], defined here beside its kernel
/// (the polynomial type below, the root finder above it).
impl Poly {
    /// All complex roots, with multiplicity, sorted by real part then
    /// imaginary part, complex ones in exact conjugate pairs: eigenvalues of
    /// the balanced companion matrix of the rescaled variable, found group by
    /// group at each group's own scale when the magnitudes span a gap of 1e6
    /// or more, each polished by Newton's method on the polynomial. Errors for
    /// the zero polynomial.
    pub fn roots(&self) -> Result<Vec<Complex64>, PlantError> {
        poly_roots(self)
    }
}

/// All complex roots of `p`, with multiplicity, sorted by real part then
/// imaginary part. Complex roots of a real polynomial are returned in exact
/// conjugate pairs. Errors for the zero polynomial.
pub(crate) fn poly_roots(p: &Poly) -> Result<Vec<Complex64>, PlantError> {
    if p.is_zero() {
        return Err(PlantError::AllZero { field: "polynomial".into() });
    }
    let c = p.coeffs();
    // Roots at the origin are exact: strip trailing zeros.
    let nz = c.iter().rev().take_while(|&&v| v == 0.0).count();
    let core = monic_scale(&c[..c.len() - nz]);
    let mut roots = vec![Complex64::new(0.0, 0.0); nz];
    roots.extend(nonzero_roots(&core)?);
    sort_roots(&mut roots);
    Ok(roots)
}

/// The polynomial divided by the power of two nearest its leading
/// coefficient (an exact operation that moves no root): its coefficients
/// are then, up to sign, the elementary symmetric functions of the roots,
/// the scale at which deflation neither overflows nor underflows, whatever
/// common factor the input carried. Left as given when the scaling would
/// lose a coefficient to the range.
fn monic_scale(c: &[f64]) -> Poly {
    let e = c[0].abs().log2().floor() as i32;
    if e != 0 {
        let s: Vec<f64> = c.iter().map(|&v| crate::numerics::pow2::pow2_scale(v, -e)).collect();
        if c.iter().zip(&s).all(|(a, b)| (*a == 0.0) == (*b == 0.0) && (*a == 0.0 || b.is_normal())) {
            return Poly::from_coeffs(s);
        }
    }
    Poly::from_coeffs(c.to_vec())
}

fn sort_roots(r: &mut [Complex64]) {
    r.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
}

/// Roots closer than 1e-3 (relative) are treated as one cluster (not polished);
/// compared as squares (no `hypot` in the O(n²) test).
const CLUSTER_REL_SQR: f64 = 1e-6;

/// Root magnitudes separated by at least this factor (read off the Newton
/// polygon of the coefficients) are found in separate groups: one companion
/// matrix scaled by one characteristic frequency cannot resolve roots that
/// far apart (the small ones come out with absolute errors of ε times the
/// large ones: a double root at −1 beside a parasitic pole at −1e20 was
/// returned as −1 ± j1.6e-8, one at −1 beside −1e35 as 0, 0).
pub(crate) const SPLIT_GAP: f64 = 1e6;

/// Where the Newton polygon of `c` (descending coefficients, non-zero
/// constant term) has its widest gap between consecutive root-magnitude
/// groups, when that gap is at least [`SPLIT_GAP`]: returns `v`, the number
/// of small roots (those below the gap), 0 < v < degree.
///
/// The Newton polygon is the upper convex hull of the points
/// `(i, ln|aᵢ|)` over the non-zero ascending coefficients `aᵢ` (aᵢ = c[n−i]);
/// a hull segment from i to j stands for j − i roots of magnitude about
/// `(|aᵢ|/|aⱼ|)^{1/(j−i)}` (Ostrowski; the estimate becomes sharp as the gaps
/// widen), so the ratio of consecutive segments' magnitudes is the gap.
pub(crate) fn newton_polygon_split(c: &[f64]) -> Option<usize> {
    let n = c.len().checked_sub(1)?;
    let pts: Vec<(usize, f64)> =
        (0..=n).filter(|&i| c[n - i] != 0.0).map(|i| (i, c[n - i].abs().ln())).collect();
    if pts.len() < 2 || pts[0].0 != 0 || pts[pts.len() - 1].0 != n {
        return None;
    }
    // Upper hull (monotone chain, x ascending).
    let mut hull: Vec<(usize, f64)> = Vec::with_capacity(pts.len());
    for &q in &pts {
        while hull.len() >= 2 {
            let (a, b) = (hull[hull.len() - 2], hull[hull.len() - 1]);
            // Drop b when it lies on or below the chord a–q.
            let cross = (b.0 as f64 - a.0 as f64) * (q.1 - a.1) - (b.1 - a.1) * (q.0 as f64 - a.0 as f64);
            if cross >= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(q);
    }
    // Segment k from hull[k] to hull[k+1]: ln of its roots' magnitude is −slope.
    let ln_mag: Vec<f64> = hull.windows(2).map(|w| -(w[1].1 - w[0].1) / (w[1].0 - w[0].0) as f64).collect();
    let mut best: Option<(usize, f64)> = None;
    for k in 0..ln_mag.len().saturating_sub(1) {
        let gap = ln_mag[k + 1] - ln_mag[k];
        if gap.is_finite() && best.is_none_or(|(_, g)| gap > g) {
            best = Some((hull[k + 1].0, gap));
        }
    }
    best.filter(|&(_, g)| g >= SPLIT_GAP.ln()).map(|(v, _)| v)
}

/// The roots of `p` in two groups split at the Newton-polygon gap `v`
/// ([`newton_polygon_split`]): the n − v large roots first from the top of
/// the polynomial (`c₀ sⁿ⁻ᵛ + … + c_{n−v}`, relative error about 1/gap) and
/// polished by Newton on `p`; then the small roots from `p` with the large
/// ones divided out from the constant term (backward deflation, stable for
/// large roots); then the large roots again from `p` with the small ones
/// divided out from the leading coefficient (forward deflation, stable for
/// small roots), which resolves a cluster of large roots as well. Each group
/// is found by [`nonzero_roots`] at its own scale (and may split again).
/// None when a deflation fails (non-finite factor, roots not in conjugate
/// pairs): the caller then uses the single-scale method.
fn split_roots(p: &Poly, v: usize) -> Result<Option<Vec<Complex64>>, PlantError> {
    let c = p.coeffs();
    let n = p.degree();
    let top = Poly::from_coeffs(c[..=n - v].to_vec());
    let mut large = nonzero_roots(&top)?;
    polish_isolated(p, &mut large);
    let Some(small_poly) = divide_out(p, &large) else { return Ok(None) };
    let small = nonzero_roots(&small_poly)?;
    let Some(large_poly) = divide_out(p, &small) else { return Ok(None) };
    let mut large = nonzero_roots(&large_poly)?;
    polish_isolated(p, &mut large);
    if small.len() != v || large.len() != n - v {
        return Ok(None);
    }
    let mut out = small;
    out.extend(large);
    enforce_conjugate_pairs(&mut out);
    Ok(Some(out))
}

/// `p` with the factor `Π (s − rᵢ)` divided out ([`Poly::deflate`] picks the
/// stable direction); None when the factor is not finite or the roots are
/// not closed under conjugation.
fn divide_out(p: &Poly, roots: &[Complex64]) -> Option<Poly> {
    let upper = roots.iter().filter(|z| z.im > 0.0).count();
    let lower = roots.iter().filter(|z| z.im < 0.0).count();
    if upper != lower {
        return None;
    }
    let f = Poly::from_roots(roots);
    if !f.coeffs().iter().all(|v| v.is_finite()) {
        return None;
    }
    let (q, err) = p.deflate(&f);
    (err.is_finite() && q.coeffs().iter().all(|v| v.is_finite()) && !q.is_zero()).then_some(q)
}

/// Newton polish on `p` of the roots in `z` that are isolated (further apart
/// than the cluster tolerance from every other root of `z`).
fn polish_isolated(p: &Poly, z: &mut [Complex64]) {
    let isolated: Vec<bool> = (0..z.len())
        .map(|i| {
            (0..z.len()).all(|j| {
                j == i || (z[i] - z[j]).norm_sqr() > CLUSTER_REL_SQR * z[i].norm_sqr().max(z[j].norm_sqr())
            })
        })
        .collect();
    for (zi, iso) in z.iter_mut().zip(isolated) {
        if iso {
            *zi = newton_polish(p, *zi, 8);
        }
    }
}

/// Roots of a polynomial whose constant term is non-zero.
fn nonzero_roots(p: &Poly) -> Result<Vec<Complex64>, PlantError> {
    let n = p.degree();
    match n {
        0 => return Ok(vec![]),
        1 => return Ok(vec![Complex64::new(-p.coeffs()[1] / p.coeffs()[0], 0.0)]),
        2 => return Ok(quadratic_roots(p.coeffs())),
        _ => {}
    }
    if let Some(v) = newton_polygon_split(p.coeffs()) {
        if let Some(r) = split_roots(p, v)? {
            return Ok(r);
        }
    }
    // Characteristic frequency: geometric mean of the root magnitudes.
    let rho = (p.constant_term().abs() / p.lead().abs()).powf(1.0 / n as f64);
    let rho = if rho.is_finite() && rho > 0.0 { rho } else { 1.0 };
    let q = p.scale_variable(rho);
    let lead = q.lead();
    let a: Vec<f64> = q.coeffs().iter().map(|v| v / lead).collect();
    let mut z = companion_eigenvalues(&a)?.unwrap_or_else(|| aberth(&a));
    // Newton polish only isolated roots: inside a cluster (a multiple root
    // split by rounding) single-root Newton steps wander within the cluster's
    // ε^(1/m) radius and spoil its centroid, which the eigenvalues get right.
    polish_isolated(&q, &mut z);
    let mut out: Vec<Complex64> = z.into_iter().map(|zi| zi * rho).collect();
    enforce_conjugate_pairs(&mut out);
    Ok(out)
}

/// Roots of `a x² + b x + c` by the cancellation-free formula.
fn quadratic_roots(c: &[f64]) -> Vec<Complex64> {
    let (a, b, cc) = (c[0], c[1], c[2]);
    let disc = b * b - 4.0 * a * cc;
    if disc >= 0.0 {
        let q = -0.5 * (b + b.signum_nonzero() * disc.sqrt());
        let r1 = q / a;
        let r2 = if q != 0.0 { cc / q } else { 0.0 };
        vec![Complex64::new(r1, 0.0), Complex64::new(r2, 0.0)]
    } else {
        let re = -b / (2.0 * a);
        let im = (-disc).sqrt() / (2.0 * a.abs());
        vec![Complex64::new(re, -im), Complex64::new(re, im)]
    }
}

trait SignumNonzero {
    fn signum_nonzero(self) -> f64;
}
impl SignumNonzero for f64 {
    fn signum_nonzero(self) -> f64 {
        if self < 0.0 {
            -1.0
        } else {
            1.0
        }
    }
}

/// Refuse matrices whose entries (or row/column norms, ≈ amax·√n) leave
/// double precision's safe range: balancing loops forever on such norms.
fn check_entry_range<'a>(entries: impl Iterator<Item = &'a f64>, n: usize) -> Result<(), PlantError> {
    let amax = entries.fold(0.0_f64, |m, v| if v.is_finite() { m.max(v.abs()) } else { f64::INFINITY });
    if amax * (n.max(1) as f64).sqrt() < 1e150 {
        return Ok(());
    }
    Err(PlantError::Numerical {
        what: format!(
            "matrix entries reach {amax:e}: the coefficients span more orders of magnitude than double precision can handle here"
        ),
    })
}

/// Parlett–Reinsch balancing of `m` in place, returning the diagonal scaling —
/// but only for matrices it can handle: nalgebra's loop never ends once a
/// column or row norm² overflows (entries beyond ~1e150, or non-finite),
/// which fuzzing found from coefficients as ordinary as 1e78 once squared.
/// Such a matrix is an error naming the size reached, never a hang.
pub(crate) fn balance_guarded(m: &mut DMatrix<f64>) -> Result<nalgebra::DVector<f64>, PlantError> {
    check_entry_range(m.iter(), m.nrows())?;
    Ok(balancing::balance_parlett_reinsch(m))
}

/// Eigenvalues of the balanced companion matrix of the monic polynomial `a`
/// (descending, a[0] = 1), or None if the QR iterations fail even after shifting.
///
/// First the in-place Hessenberg QR of [`crate::numerics::hqr`] (the companion matrix is
/// already Hessenberg); if it does not converge, nalgebra's capped Schur
/// iteration on shifted copies.
fn companion_eigenvalues(a: &[f64]) -> Result<Option<Vec<Complex64>>, PlantError> {
    let n = a.len() - 1;
    let mut h = vec![0.0; n * n];
    for j in 0..n {
        h[j] = -a[j + 1];
    }
    for i in 1..n {
        h[i * n + i - 1] = 1.0;
    }
    check_entry_range(h.iter(), n)?;
    if hqr::balance(&mut h, n) {
        let mut work = h.clone();
        if let Some(ev) = hqr::hessenberg_eigenvalues(&mut work, n) {
            return Ok(Some(ev));
        }
    }
    let mut m = DMatrix::<f64>::from_row_slice(n, n, &h);
    balance_guarded(&mut m)?;
    let cap = 60 * n.max(4);
    for &shift in &[0.0, 0.37, -0.71, 1.3] {
        let mut ms = m.clone();
        for i in 0..n {
            ms[(i, i)] += shift;
        }
        if let Some(schur) = Schur::try_new(ms, f64::EPSILON, cap) {
            let ev = schur.complex_eigenvalues();
            let ev: Vec<Complex64> = ev.iter().map(|z| z - shift).collect();
            if ev.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
                return Ok(Some(ev));
            }
        }
    }
    Ok(None)
}

/// Aberth–Ehrlich simultaneous iteration on the monic polynomial `a`.
fn aberth(a: &[f64]) -> Vec<Complex64> {
    let p = Poly::from_coeffs(a.to_vec());
    let n = p.degree();
    // Initial guesses on a circle of radius ~1 (the polynomial is rescaled).
    let mut z: Vec<Complex64> = (0..n)
        .map(|k| Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * (k as f64 + 0.25) / n as f64))
        .collect();
    for _ in 0..500 {
        let mut max_step: f64 = 0.0;
        for i in 0..n {
            let (pv, dp) = p.eval_with_derivative(z[i]);
            if pv == Complex64::new(0.0, 0.0) {
                continue;
            }
            let ratio = pv / dp;
            let mut sum = Complex64::new(0.0, 0.0);
            for j in 0..n {
                if j != i {
                    sum += 1.0 / (z[i] - z[j]);
                }
            }
            let w = ratio / (1.0 - ratio * sum);
            if w.re.is_finite() && w.im.is_finite() {
                z[i] -= w;
                max_step = max_step.max(w.norm() / z[i].norm().max(1e-300));
            }
        }
        if max_step < 1e-15 {
            break;
        }
    }
    z
}

/// Up to `steps` Newton steps on `p` from `z`, kept only while they reduce
/// |p|, stopping once a step is a few ulps of |z| (one evaluation of p and p′
/// per step).
pub(crate) fn newton_polish(p: &Poly, mut z: Complex64, steps: usize) -> Complex64 {
    let (mut pv, mut dp) = p.eval_with_derivative(z);
    let mut fz = pv.norm_sqr();
    for _ in 0..steps {
        if dp.norm_sqr() == 0.0 {
            break;
        }
        let step = pv / dp;
        let cand = z - step;
        let (pc, dc) = p.eval_with_derivative(cand);
        let fc = pc.norm_sqr();
        if !(fc.is_finite() && fc < fz) {
            break;
        }
        (z, fz, pv, dp) = (cand, fc, pc, dc);
        if step.norm() <= 4.0 * f64::EPSILON * z.norm() {
            break;
        }
    }
    z
}

/// Make nearly-real roots exactly real and pair the rest as exact conjugates.
fn enforce_conjugate_pairs(r: &mut [Complex64]) {
    let n = r.len();
    let mut used = vec![false; n];
    for i in 0..n {
        if used[i] {
            continue;
        }
        let zi = r[i];
        let scale = zi.norm().max(f64::MIN_POSITIVE);
        if zi.im.abs() <= 1e-13 * scale {
            r[i] = Complex64::new(zi.re, 0.0);
            used[i] = true;
            continue;
        }
        // Find the best conjugate partner.
        let mut best: Option<(usize, f64)> = None;
        for j in 0..n {
            if j == i || used[j] {
                continue;
            }
            let d2 = (r[j] - zi.conj()).norm_sqr();
            if best.is_none_or(|(_, bd)| d2 < bd) {
                best = Some((j, d2));
            }
        }
        if let Some((j, d2)) = best {
            if d2.sqrt() <= 1e-6 * scale {
                let re = 0.5 * (zi.re + r[j].re);
                let im = 0.5 * (zi.im.abs() + r[j].im.abs());
                r[i] = Complex64::new(re, im.copysign(zi.im));
                r[j] = Complex64::new(re, -im.copysign(zi.im));
                used[i] = true;
                used[j] = true;
                continue;
            }
        }
        used[i] = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_roots(p: &[f64], expected: &[Complex64], tol: f64) {
        let mut r = poly_roots(&Poly::from_coeffs(p.to_vec())).unwrap();
        let mut e = expected.to_vec();
        sort_roots(&mut r);
        sort_roots(&mut e);
        assert_eq!(r.len(), e.len());
        for (a, b) in r.iter().zip(e.iter()) {
            assert!((a - b).norm() <= tol * b.norm().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn hard_cases_for_plain_qr() {
        // s⁴ + 1: roots e^{jπ(2k+1)/4}; nalgebra's unguarded QR loops on this one.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let e: Vec<Complex64> =
            [(h, h), (h, -h), (-h, h), (-h, -h)].iter().map(|&(a, b)| Complex64::new(a, b)).collect();
        assert_roots(&[1.0, 0.0, 0.0, 0.0, 1.0], &e, 1e-12);
        // s⁸ − 1 and s⁴ + 1e4.
        let e8: Vec<Complex64> =
            (0..8).map(|k| Complex64::from_polar(1.0, std::f64::consts::PI * k as f64 / 4.0)).collect();
        assert_roots(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0], &e8, 1e-12);
        let e4: Vec<Complex64> = (0..4)
            .map(|k| Complex64::from_polar(10.0, std::f64::consts::PI * (2 * k + 1) as f64 / 4.0))
            .collect();
        assert_roots(&[1.0, 0.0, 0.0, 0.0, 1e4], &e4, 1e-12);
    }

    #[test]
    fn butterworth_10th_order_at_1000_rad_s() {
        // Poles on a circle of radius 1000 at angles π/2 + π(2k+1)/20.
        let wc = 1000.0;
        let poles: Vec<Complex64> = (0..10)
            .map(|k| {
                let th = std::f64::consts::PI * (0.5 + (2 * k + 1) as f64 / 20.0);
                Complex64::from_polar(wc, th)
            })
            .collect();
        let p = Poly::from_roots(&poles);
        assert_roots(p.coeffs(), &poles, 1e-9);
    }

    #[test]
    fn flexible_joint_undamped_modes() {
        // 0.00012 s⁴ + (0.93 + 0.0031779 + 0.124) s² + 24.6330...; check via the quadratic in s².
        let (ja, jm, k, mgl): (f64, f64, f64, f64) = (0.03, 0.004, 31.0, 0.6 * 9.81 * 0.135);
        let a = ja * jm;
        let b = ja * k + mgl * jm + k * jm;
        let c = mgl * k;
        let disc = (b * b - 4.0 * a * c).sqrt();
        let w1 = ((b - disc) / (2.0 * a)).sqrt();
        let w2 = ((b + disc) / (2.0 * a)).sqrt();
        let e = [
            Complex64::new(0.0, w1),
            Complex64::new(0.0, -w1),
            Complex64::new(0.0, w2),
            Complex64::new(0.0, -w2),
        ];
        let r = poly_roots(&Poly::from_coeffs(vec![a, 0.0, b, 0.0, c])).unwrap();
        for z in &r {
            assert!(z.re.abs() < 1e-9 * z.norm(), "{z}");
        }
        assert_roots(&[a, 0.0, b, 0.0, c], &e, 1e-12);
        assert!((w1 - 4.8335).abs() < 1e-4 && (w2 - 93.736).abs() < 1e-3);
    }

    #[test]
    fn zeros_at_origin_and_repeated_roots() {
        // s²(s+1)³
        let r = poly_roots(&Poly::from_coeffs(vec![1.0, 3.0, 3.0, 1.0, 0.0, 0.0])).unwrap();
        assert_eq!(r.iter().filter(|z| z.norm() == 0.0).count(), 2);
        for z in r.iter().filter(|z| z.norm() != 0.0) {
            assert!((z + 1.0).norm() < 1e-4);
        }
    }

    /// (s + 1)²·(1 + s/g) for a parasitic pole g = 1e6 … 1e30 (hand: the
    /// roots are −g and a double −1); single-scale companion eigenvalues gave
    /// −1 ± j1.6e-8 at g = 1e20 and 0, 0 at g = 1e35.
    #[test]
    fn parasitic_pole_beside_a_double_root() {
        for e in [6, 10, 15, 20, 25, 30, 35] {
            let g = 10f64.powi(e);
            let c = [1.0 / g, 1.0 + 2.0 / g, 2.0 + 1.0 / g, 1.0];
            // (At 1e6 the polygon sees the double root as magnitudes 0.5 and
            // 2: a gap of 5e5, below SPLIT_GAP; one scale still suffices.)
            if e >= 10 {
                assert_eq!(newton_polygon_split(&c), Some(2), "g = 1e{e}");
            }
            let r = poly_roots(&Poly::from_coeffs(c.to_vec())).unwrap();
            assert!((r[0].re + g).abs() <= 1e-9 * g && r[0].im == 0.0, "g = 1e{e}: {r:?}");
            for z in &r[1..] {
                // A double root is defined to √ε of the coefficients' rounding.
                assert!((z + 1.0).norm() < 1e-7, "g = 1e{e}: {r:?}");
            }
        }
        // No gap, no split: the single-scale path keeps its numbers.
        assert_eq!(newton_polygon_split(&[1.0, 3.0, 3.0, 1.0]), None);
    }

    #[test]
    fn aberth_fallback_agrees() {
        let a = [1.0, 0.0, 0.0, 0.0, 1.0];
        let mut z = aberth(&a);
        sort_roots(&mut z);
        for zi in &z {
            assert!((zi.norm() - 1.0).abs() < 1e-12);
        }
    }
}
