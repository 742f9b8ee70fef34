//! A floating-point reading of the characteristic polynomial's roots by
//! half-plane, used for what it finds on the way — the frequencies where
//! `Re χ(jω)` and `Im χ(jω)` vanish (seeds of the peak searches) and the
//! undamped modes of a denominator (deflated) — never for a verdict: every
//! stability verdict is exact ([`crate::exact`]).
//!
//! Closed-loop stability from the coefficients of the characteristic
//! polynomial, without computing its roots: the argument principle on the
//! imaginary axis (the Hermite–Biehler / Cauchy-index form of the
//! Routh–Hurwitz test), with a certificate that no root lies so close to the
//! axis that only the roots themselves can tell which side it is on.
//!
//! Public functions: [`classify_from_coefficients`] (the class, or `None`
//! when the roots must decide) and [`stability_from_coefficients`] (the class
//! with the right-half-plane count and the frequencies where `Re χ(jω)` and
//! `Im χ(jω)` vanish, which a lightly damped root sits close to).
//!
//! # Method
//! Let `χ(s) = Σ aₖ sᵏ` of degree n. Exact roots at the origin are its
//! trailing zero coefficients; they are on the axis (at best marginal) and
//! are split off, leaving a core of degree n' with `a₀ ≠ 0`. The variable is
//! scaled, `s = w0·z` with `w0 = |a₀/a_n'|^(1/n')` (the geometric mean of
//! the root magnitudes), and the core divided by `a_n'`, so that it is monic
//! with `|b₀| = 1`: `b(z) = Σ bₖ zᵏ`, `bₖ = (aₖ/a_n')·w0^(k−n')`.
//!
//! On the axis, with x = ω²,
//! `F(ω) = b(jω) = R(x) + jω·I(x)`, `R(x) = Σᵢ (−1)ⁱ b₂ᵢ xⁱ`,
//! `I(x) = Σᵢ (−1)ⁱ b₂ᵢ₊₁ xⁱ`.
//! If no root is on the axis, arg F increases by `(n_L − n_R)·π/2` as ω goes
//! from 0 to ∞ (each left-half-plane root contributes +π/2, each
//! right-half-plane one −π/2; the other half of the axis mirrors it since
//! `F(−ω) = conj F(ω)`). That change is read off exactly from the ordered
//! positive real roots of R and I ("events"): at a root of R, F points along
//! `sign(I)·j`; at a root of I, along `sign(R)`; at ω = 0 along `sign(b₀)`;
//! and as ω → ∞ along `jⁿ'` (b is monic). Between consecutive events neither
//! part vanishes, F stays in one open quadrant, and both events' directions
//! bound that quadrant, so the change between them is 0 or ±π/2 — the
//! difference of the two directions in quarter turns, which is never a half
//! turn (that would mean a missed sign change: the answer is then `None`).
//! Summing gives `q = n_L − n_R`, hence `n_R = (n' − q)/2` (checked to be an
//! integer in [0, n']). A root of even multiplicity of R or I (a tangency) or a
//! spurious near-root candidate is harmless: its direction also bounds the
//! quadrant F is in. Stability (`q = n'`) needs n' − 1 events each turning
//! +π/2: all roots of R and I real, positive, simple and interlacing — the
//! Hermite–Biehler theorem. So for a stable polynomial (and many others) R
//! and I have only real, positive, simple roots, and each part is first tried
//! by [`crate::numerics::real_roots::roots_if_all_real_positive`] (Laguerre's method
//! from the left, certified by as many sign changes as the degree). Where that
//! refuses, the positive roots of I are found by the certified
//! Descartes/Bernstein isolation of [`crate::numerics::real_roots`] (past its budget
//! the answer is `None`), and those of R need no second isolation when the
//! signs of R at 0, at the roots of I and at ∞ change as many times as R's
//! degree: each change then brackets exactly one simple root and there is no
//! other, found by safeguarded Newton steps; otherwise R is isolated like I.
//!
//! # Near the axis
//! [`crate::analysis::stability::classify`] calls a root p on the axis when
//! `|Re p| ≤ τ·|p|` (τ = [`AXIS_REL_TOL`]; the floor of
//! [`crate::analysis::stability::axis_floor_rad_s`] lies below every non-zero root). The argument principle counts such a root by its exact
//! side, so the coefficient test must refuse every polynomial that has one.
//! Let `p = −σ + jω_p` (ω_p > 0) with `|σ| ≤ τ'|p|`, and `b(z) = (z − p)·g(z)`;
//! on the axis `F(ω_p + t) = (σ + jt)·g(j(ω_p + t))`. Over `|t| ≤ 2|σ|` the
//! first factor turns by `2·atan 2 = 2.21` rad, and each other root pₖ at
//! distance δₖ from jω_p turns its factor by at most `5|σ|/δₖ` — in all at
//! most 0.5 rad when p is isolated at the scale of its own distance to the
//! axis (`Σₖ |σ|/δₖ ≤ 0.1`). So arg F turns by more than π/2 there: R or I
//! changes sign at some ω_e with `|ω_e − ω_p| ≤ 2|σ|`, and at that root of
//! one part the other part is
//! `|F(ω_e)| ≤ √5·|σ|·|g(jω_e)| ≤ √5·e^(1/3)·|σ|·|b'(p)| ≤ 3.2·τ'·n'·M(ω_e)`,
//! using `|b'(p)| ≤ n'·M(|p|)/|p|` with the magnitude sum `M(ω) = Σ|bₖ|ωᵏ`.
//! Hence the test: at every positive root of R, `|ω·I| ≥ θ·M(ω)`, and at
//! every positive root of I, `|R| ≥ θ·M(ω)`, with
//! `θ = CLEARANCE_PER_DEGREE·n' = 10·τ·n'`. A polynomial that passes has no
//! isolated root with `|Re p| ≤ 3.1·τ·|p|`: three times the tolerance of
//! `classify`. A root next to an event is then at least `θ/3.2·κ·|p|` from the
//! axis, where `κ = M/(|p|·|b'(p)|)` is its condition number, while an
//! eigenvalue solver places it within about `ε·κ·|p|`: a fraction `3ε/θ ≈ 1e-9`
//! of that distance, so the computed roots are classified the same way. The
//! same margin makes the decision insensitive
//! to the rounding of the coefficients: perturbing them by η relative moves F
//! by at most η·M, far below θ·M, so no event changes sign and (by the same
//! argument) no root crosses the axis.
//!
//! Roots that are not isolated at that scale form a cluster narrower than
//! ~10·n'·τ·|p| (a near-multiple root on the axis, which the coefficients
//! cannot place within τ anyway). If the cluster has more roots on one side
//! than the other, the argument above applies to it as a whole (its factor
//! turns by about π), leaving an event where |F| is of order the cluster's
//! width squared, far below θ·M. A balanced one (a mirrored pair
//! `±σ + jω_p`, as an even `q(s²)` has) need not make R or I change sign, but
//! it makes both dip to about `σ²·|g|`, relative `≲ 1e-16·|g||p|²/M` for
//! σ ≤ τ|p|: below the rounding level the Bernstein subdivision resolves
//! (4ε per degree), so the dip is reported as a tangency candidate
//! (`tangent_rel_tol = θ`), where the other part is as small, and the test
//! refuses it. (Should a dip still be certified positive, the verdict could
//! only be `Unstable` for a `Marginal` polynomial — such a cluster has a root
//! in the closed right half-plane, and `Stable` needs every root of R and I
//! real, leaving no dip to hide; a stress test of 28 000 mirrored pairs within
//! the tolerance found none decided.) Finally roots within 2e-6 of
//! the origin (relative to w0) could fall under `classify`'s absolute floor;
//! Fujiwara's bound on the reciprocal polynomial, `|z| ≥ 1/(2·maxᵢ
//! |bᵢ/b₀|^(1/i))`, excludes them, else the answer is `None`.
//!
//! Cost: for a stable polynomial a few Laguerre steps per root of R and I
//! and a few Horner evaluations, otherwise one real-root isolation of degree
//! ≈ n'/2 and a few Newton steps per root of the other part — no eigenvalue
//! problem: ≈ 10 000 instructions for a 10th-order loop (16 000 with the
//! isolation) against ≈ 95 000 for its closed-loop poles (callgrind). In the
//! randomized tests the answer is `None` for no polynomial whose roots all
//! have `|Re p| > 0.1·|p|`; by the closest root's `|Re p|/|p|`: 1 in 8 000 at
//! 1e-2…1e-1, 1 in 600 at 1e-3…1e-2 (crowded lightly damped modes), 2 % at
//! 1e-4…1e-3, 10 % at 1e-5…1e-4, 40 % at 1e-6…1e-5 and always below 1e-6.

use crate::analysis::stability::{Stability, AXIS_REL_TOL};
use crate::model::poly::Poly;
use crate::numerics::real_roots;
use num_complex::Complex64;

/// The clearance threshold θ per unit of degree, relative to the magnitude
/// sum `Σ|aₖ|ωᵏ`: ten times the axis tolerance (see the module doc: a root
/// within τ of the axis leaves at most 3.2·τ·n' there).
pub(crate) const CLEARANCE_PER_DEGREE: f64 = 10.0 * AXIS_REL_TOL;

/// Non-zero roots are certified to have |z| above this (scaled by the
/// geometric mean of the root magnitudes); a polynomial that may have a root
/// below it is left to the roots (conservative: the axis test of
/// [`crate::analysis::stability::count_poles`] is relative down to s = 0).
const MIN_ROOT_REL: f64 = 2e-6;

/// What the coefficients of a characteristic polynomial tell about its roots.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CoefficientStability {
    /// The class [`crate::analysis::stability::classify`] gives the roots, or `None` when
    /// a root may lie too close to the imaginary axis (or the origin) for the
    /// coefficients to decide, or the root isolation gave up.
    pub stability: Option<Stability>,
    /// Number of roots in the open right half-plane (`Some` with `stability`).
    pub rhp_roots: Option<usize>,
    /// Exact roots at the origin (trailing zero coefficients).
    pub origin_roots: usize,
    /// Frequencies ω > 0 where `Re χ(jω) = 0` (tangencies included), ascending, rad/s.
    pub re_zero_freqs_rad_s: Vec<f64>,
    /// Frequencies ω > 0 where `Im χ(jω) = 0` (tangencies included), ascending, rad/s.
    pub im_zero_freqs_rad_s: Vec<f64>,
    /// Smallest `|other part|/Σ|aₖ|ωᵏ` over those frequencies (infinite if there
    /// are none; 0 if it was not evaluated); the class needs it ≥
    /// `CLEARANCE_PER_DEGREE·n'`. Small values mean a root near `jω`.
    pub clearance: f64,
    /// The frequencies among those (rad/s, ascending) where the clearance is
    /// below the threshold: a root may sit next to `jω` there.
    pub suspect_freqs_rad_s: Vec<f64>,
}

/// `Some(class)` when the class of the roots of `chi` (descending
/// coefficients, finite, `chi[0] != 0`, degree ≥ 1) is decided from the
/// coefficients: it is then the class [`crate::analysis::stability::classify`] gives
/// the roots. `None` when a root may lie so close to the imaginary axis that
/// only the roots themselves can tell (the caller then computes them and uses
/// `classify`). Exact roots at the origin give `Marginal` (or `Unstable` if
/// another root is in the right half-plane).
#[cfg(test)]
pub(crate) fn classify_from_coefficients(chi: &[f64]) -> Option<Stability> {
    stability_from_coefficients(chi).stability
}

/// The class of the roots of `chi` from its coefficients (see
/// [`classify_from_coefficients`] and the module doc), with the
/// right-half-plane count and the positive frequencies where the real and
/// imaginary parts of `chi(jω)` vanish.
pub(crate) fn stability_from_coefficients(chi: &[f64]) -> CoefficientStability {
    let mut out = CoefficientStability {
        stability: None,
        rhp_roots: None,
        origin_roots: 0,
        re_zero_freqs_rad_s: Vec::new(),
        im_zero_freqs_rad_s: Vec::new(),
        clearance: 0.0,
        suspect_freqs_rad_s: Vec::new(),
    };
    let Some(first) = chi.iter().position(|&v| v != 0.0) else {
        return out;
    };
    if chi.iter().any(|v| !v.is_finite()) {
        return out;
    }
    let origin = chi.iter().rev().take_while(|&&v| v == 0.0).count();
    out.origin_roots = origin;
    let core = &chi[first..chi.len() - origin];
    let n = core.len() - 1;
    if n == 0 {
        // Only roots at the origin (or none at all: a constant).
        if origin > 0 {
            out.stability = Some(Stability::Marginal);
            out.rhp_roots = Some(0);
            out.clearance = f64::INFINITY;
        }
        return out;
    }

    // Scaled monic core b(z) = Σ bₖ zᵏ, bₖ = (aₖ/a_n')·w0^(k−n') with aₖ = core[n' − k],
    // split into R (even k) and I (odd k) with the signs of jᵏ, both descending in x = ω².
    let lead = core[0];
    let w0 = (core[n] / lead).abs().powf(1.0 / n as f64);
    if !(w0.is_finite() && w0 > 0.0) {
        return out;
    }
    let (dr, di) = (n / 2, (n - 1) / 2);
    let mut parts = vec![0.0; dr + di + 2];
    let (re, im) = parts.split_at_mut(dr + 1);
    let inv_w0 = 1.0 / w0;
    let mut scale = 1.0 / lead; // w0^(k − n')/a_n'
    for k in (0..=n).rev() {
        let bk = core[n - k] * scale;
        scale *= inv_w0;
        let bk = if (k / 2) % 2 == 0 { bk } else { -bk };
        if k % 2 == 0 {
            re[dr - k / 2] = bk;
        } else {
            im[di - k / 2] = bk;
        }
    }
    let (re, im) = (&*re, &*im);
    let b0 = re[dr];
    if b0 == 0.0 || re.iter().chain(im).any(|v| !v.is_finite()) {
        return out;
    }
    // Fujiwara's bound on the reciprocal polynomial: every root has
    // |z| ≥ 1/(2·maxₖ |bₖ/b₀|^(1/k)), above MIN_ROOT_REL when |bₖ| < (2·MIN_ROOT_REL)^(−k)·|b₀|.
    let mut bound = b0.abs();
    let clear_of_origin = (1..=n).all(|k| {
        bound *= 0.5 / MIN_ROOT_REL;
        let bk = if k % 2 == 0 { re[dr - k / 2] } else { im[di - k / 2] };
        bk.abs() < bound
    });

    let theta = CLEARANCE_PER_DEGREE * n as f64;
    // Stable polynomials (and many others) have all roots of R and I real and
    // simple: found and certified directly, without a subdivision. Otherwise I
    // (the lower degree) is isolated, and R's roots bracketed between its.
    let Some(mut xi) =
        real_roots::roots_if_all_real_positive(im).or_else(|| real_roots::positive_real_roots(im, theta))
    else {
        return out;
    };
    let Some(mut xr) = real_roots::roots_if_all_real_positive(re)
        .or_else(|| real_roots::roots_bracketed_by(re, xi.iter().copied(), &[]))
        .or_else(|| real_roots::positive_real_roots(re, theta))
    else {
        return out;
    };

    // Walk the events in order of frequency, counting quarter turns of F.
    let mut dir: u8 = if b0 > 0.0 { 0 } else { 2 }; // 0: +1, 1: +j, 2: −1, 3: −j
    let mut quarter_turns: i64 = 0;
    let mut clearance = f64::INFINITY;
    let mut consistent = true;
    let (mut i, mut j) = (0, 0);
    while i < xr.len() || j < xi.len() {
        let take_re = j == xi.len() || (i < xr.len() && xr[i] <= xi[j]);
        let x = if take_re { xr[i] } else { xi[j] };
        let w = x.sqrt();
        let (rv, _, rm) = real_roots::eval_all(re, x);
        let (iv, _, imag_m) = real_roots::eval_all(im, x);
        let m = rm + w * imag_m;
        let (other, next) = if take_re {
            i += 1;
            (w * iv, if iv > 0.0 { 1 } else { 3 })
        } else {
            j += 1;
            (rv, if rv > 0.0 { 0 } else { 2 })
        };
        let c = other.abs() / m;
        if c < theta {
            out.suspect_freqs_rad_s.push(w * w0);
        }
        clearance = clearance.min(c);
        consistent &= turn(&mut dir, next, &mut quarter_turns);
    }
    consistent &= turn(&mut dir, (n % 4) as u8, &mut quarter_turns);
    out.clearance = clearance;
    for x in xr.iter_mut().chain(xi.iter_mut()) {
        *x = x.sqrt() * w0;
    }
    out.re_zero_freqs_rad_s = xr;
    out.im_zero_freqs_rad_s = xi;

    if !(consistent && clearance >= theta && clear_of_origin) {
        return out;
    }
    let twice_rhp = n as i64 - quarter_turns;
    if twice_rhp < 0 || twice_rhp % 2 != 0 || twice_rhp > 2 * n as i64 {
        return out;
    }
    let rhp = (twice_rhp / 2) as usize;
    out.rhp_roots = Some(rhp);
    out.stability = Some(if rhp > 0 {
        Stability::Unstable
    } else if origin > 0 {
        Stability::Marginal
    } else {
        Stability::Stable
    });
    out
}

/// The frequencies ω ≥ 0 (rad/s, ascending, one per conjugate pair, each
/// root at the origin once) of the roots of `chi` (descending coefficients)
/// on the imaginary axis, classified as [`crate::analysis::stability::count_poles`]
/// classifies computed roots — without computing them all. `None` when the
/// coefficients do not settle it (the caller then computes the roots).
///
/// Method: where [`stability_from_coefficients`] refuses because a root is
/// next to the axis (the events with too little clearance, "suspects"), that
/// root is found by Newton's method from `jω` (on the polynomial deflated so
/// far, then polished on `chi` itself) and deflated with its conjugate
/// (division by the real quadratic `s² − 2·Re p·s + |p|²`, from whichever end
/// is stable: [`Poly::deflate`], whose backward error must stay below 1e-9);
/// the roots found are classified by `|Re p| ≤ τ·max(|p|, floor)` like
/// computed roots when they are clearly on one side (by a factor 3; otherwise
/// `None`), and the quotient must then be decided by the coefficient test: its
/// clearance keeps every remaining root at least 3τ from the axis, farther
/// than the deflation's rounding moves it. Typical use: the loop's own
/// undamped modes (the paper's arm has one), where the coefficient test alone
/// must refuse and all roots would otherwise be computed.
///
/// `cs` is what [`stability_from_coefficients`] said of `chi`.
pub(crate) fn axis_root_frequencies_given(chi: &[f64], cs: &CoefficientStability) -> Option<Vec<f64>> {
    let mut freqs = vec![0.0; cs.origin_roots];
    if cs.stability.is_some() {
        return Some(freqs);
    }
    if cs.suspect_freqs_rad_s.is_empty() || cs.suspect_freqs_rad_s.len() > 8 {
        return None;
    }
    let first = chi.iter().position(|&v| v != 0.0)?;
    let original = Poly::from_slice(&chi[first..chi.len() - cs.origin_roots]);
    let mut core = original.clone();
    let n = core.degree();
    // The floor of the axis test: 1e-6 of the geometric mean of the non-zero
    // root magnitudes, |a_n'/a_0|^(1/n') on the core.
    let floor = 1e-6 * (core.constant_term() / core.lead()).abs().powf(1.0 / n as f64);
    let mut last = f64::NEG_INFINITY;
    for &w in &cs.suspect_freqs_rad_s {
        // Re and Im vanish close together around one root: one deflation each.
        if w <= last * (1.0 + 1e-6) || core.degree() < 2 {
            continue;
        }
        // Found on the deflated polynomial, polished on the original (so that
        // the deflations' rounding does not accumulate into the roots), and it
        // must be the same root.
        let p0 = crate::numerics::roots::newton_polish(&core, Complex64::new(0.0, w), 50);
        let p = crate::numerics::roots::newton_polish(&original, p0, 50);
        // A simple, well-conditioned root: |p(r)| at the rounding level of
        // the evaluation, and |r·p′(r)| not small beside it (condition number
        // below 1e6, so r is placed to ≈ 1e-10 relative). A near-double root
        // (a mirrored pair ±σ + jω) is left to the roots.
        let mag = real_roots::eval_all(original.coeffs(), p.norm()).2;
        let (v, dv) = original.eval_with_derivative(p);
        if !(p.im > 0.0
            && (p - p0).norm() <= 1e-6 * p.norm()
            && (p.im - w).abs() <= 1e-3 * w
            && v.norm() <= 1e-10 * mag
            && dv.norm() * p.norm() >= 1e-6 * mag)
        {
            return None;
        }
        // The quotient must be the exact one of a polynomial within 1e-9
        // (coefficient-wise, relative) of `core`: far below the coefficient
        // test's clearance, so its verdict on the remaining roots holds for
        // those of `core` (see the module doc, "Near the axis").
        let (quotient, backward_error) =
            core.deflate(&Poly::from_coeffs(vec![1.0, -2.0 * p.re, p.norm_sqr()]));
        if !(backward_error <= 1e-9) {
            return None;
        }
        core = quotient;
        last = w;
        // Classified only when clearly on one side of the tolerance: within a
        // factor 3 of it, computed roots (eigenvalues or these) may fall
        // either way, and the roots must decide.
        let reach = AXIS_REL_TOL * p.norm().max(floor);
        if p.re.abs() <= reach / 3.0 {
            freqs.push(p.im);
        } else if p.re.abs() < 3.0 * reach {
            return None;
        }
    }
    let rest = stability_from_coefficients(core.coeffs());
    if rest.stability.is_none() || rest.origin_roots > 0 {
        return None;
    }
    freqs.sort_by(|a, b| a.total_cmp(b));
    Some(freqs)
}

/// Move from direction `dir` to `next` (quarter turns mod 4) through one open
/// quadrant, adding the signed quarter turns; false for a half turn (the two
/// directions do not bound one quadrant: a sign change was missed).
fn turn(dir: &mut u8, next: u8, quarter_turns: &mut i64) -> bool {
    let d = (next + 4 - *dir) % 4;
    *dir = next;
    match d {
        0 => true,
        1 => {
            *quarter_turns += 1;
            true
        }
        3 => {
            *quarter_turns -= 1;
            true
        }
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::stability::{classify, count_poles};
    use crate::model::poly::Poly;
    use crate::test_util::mul;
    use num_complex::Complex64;

    fn product(factors: &[&[f64]]) -> Vec<f64> {
        factors.iter().fold(vec![1.0], |acc, f| mul(&acc, f))
    }

    /// The class of the eigenvalue solver's roots.
    fn eig_class(chi: &[f64]) -> Stability {
        classify(&Poly::from_coeffs(chi.to_vec()).roots().unwrap())
    }

    fn class(chi: &[f64]) -> Option<Stability> {
        classify_from_coefficients(chi)
    }

    #[test]
    fn first_order() {
        assert_eq!(class(&[1.0, 1.0]), Some(Stability::Stable));
        assert_eq!(class(&[1.0, -1.0]), Some(Stability::Unstable));
        assert_eq!(class(&[-2.0, -3.0]), Some(Stability::Stable));
        assert_eq!(class(&[-2.0, 3.0]), Some(Stability::Unstable));
        assert_eq!(stability_from_coefficients(&[1.0, -1.0]).rhp_roots, Some(1));
    }

    #[test]
    fn roots_on_the_axis_are_never_stable() {
        // s² + 1, s³ + 3s² + 3s + 9 = (s + 3)(s² + 3), (s² + 1)(s² + 4), s⁴ + 5s² + 4 scaled.
        for chi in [
            &[1.0, 0.0, 1.0][..],
            &[1.0, 3.0, 3.0, 9.0],
            &[1.0, 0.0, 5.0, 0.0, 4.0],
            &[3e-4, 0.0, 5.0, 0.0, 4e3],
            &product(&[&[1.0, 0.0, 1.0], &[1.0, 2.0, 5.0], &[1.0, 7.0]]),
        ] {
            let c = class(chi);
            assert!(c.is_none() || c == Some(Stability::Marginal), "{chi:?}: {c:?}");
            assert_eq!(eig_class(chi), Stability::Marginal, "{chi:?}");
        }
    }

    #[test]
    fn routh_cases() {
        // s³ + 3s² + 3s + 11: Routh 3·3 < 11, two roots in the RHP.
        let r = stability_from_coefficients(&[1.0, 3.0, 3.0, 11.0]);
        assert_eq!(r.stability, Some(Stability::Unstable));
        assert_eq!(r.rhp_roots, Some(2));
        // s³ + 3s² + 3s + 7: 9 > 7, stable.
        assert_eq!(class(&[1.0, 3.0, 3.0, 7.0]), Some(Stability::Stable));
        // s⁴ + s³ + s² + s + 1 = (s⁵ − 1)/(s − 1): roots at ±72°, ±144° → two in the RHP.
        let r = stability_from_coefficients(&[1.0, 1.0, 1.0, 1.0, 1.0]);
        assert_eq!((r.stability, r.rhp_roots), (Some(Stability::Unstable), Some(2)));
        // s⁴ − 5s² + 4 = (s² − 1)(s² − 4): roots ±1, ±2; s⁴ + 1: roots at ±45°, ±135°.
        let r = stability_from_coefficients(&[1.0, 0.0, -5.0, 0.0, 4.0]);
        assert_eq!((r.stability, r.rhp_roots), (Some(Stability::Unstable), Some(2)));
        let r = stability_from_coefficients(&[1.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!((r.stability, r.rhp_roots), (Some(Stability::Unstable), Some(2)));
    }

    #[test]
    fn repeated_roots_and_butterworth() {
        // (s + 1)⁶ and (s + 1)⁶ at 1e3 rad/s.
        let p6 = (0..6).fold(vec![1.0], |acc, _| mul(&acc, &[1.0, 1.0]));
        assert_eq!(class(&p6), Some(Stability::Stable));
        let p6k = (0..6).fold(vec![1.0], |acc, _| mul(&acc, &[1.0, 1e3]));
        assert_eq!(class(&p6k), Some(Stability::Stable));
        // (s − 1)⁶: all six in the RHP.
        let m6 = (0..6).fold(vec![1.0], |acc, _| mul(&acc, &[1.0, -1.0]));
        assert_eq!(stability_from_coefficients(&m6).rhp_roots, Some(6));
        // 12th-order Butterworth, ωc = 1 and 50 rad/s; the mirrored s → −s one has all 12 in the RHP.
        for wc in [1.0, 50.0] {
            let n = 12;
            let b = (0..n / 2).fold(vec![1.0], |acc, k| {
                let th = std::f64::consts::PI * (2 * k + 1) as f64 / (2 * n) as f64;
                mul(&acc, &[1.0, 2.0 * th.sin() * wc, wc * wc])
            });
            let r = stability_from_coefficients(&b);
            assert_eq!((r.stability, r.rhp_roots), (Some(Stability::Stable), Some(0)));
            // Hermite–Biehler: 6 positive roots of R and 5 of I, interlacing.
            assert_eq!((r.re_zero_freqs_rad_s.len(), r.im_zero_freqs_rad_s.len()), (6, 5));
            let mirrored: Vec<f64> =
                b.iter().enumerate().map(|(i, &v)| if (n - i) % 2 == 1 { -v } else { v }).collect();
            assert_eq!(stability_from_coefficients(&mirrored).rhp_roots, Some(12));
        }
    }

    #[test]
    fn negative_leading_coefficient() {
        // −(s + 1)(s + 2), −(s − 1)(s + 2), −3·(s² + 0.2s + 4)(s + 5).
        assert_eq!(class(&[-1.0, -3.0, -2.0]), Some(Stability::Stable));
        assert_eq!(stability_from_coefficients(&[-1.0, -1.0, 2.0]).rhp_roots, Some(1));
        let p: Vec<f64> = product(&[&[1.0, 0.2, 4.0], &[1.0, 5.0]]).iter().map(|v| -3.0 * v).collect();
        assert_eq!(class(&p), Some(Stability::Stable));
    }

    #[test]
    fn roots_at_the_origin() {
        // s(s + 1), s²(s + 1)(s + 2), s³, s(s − 1), s²(s² + 1).
        assert_eq!(class(&[1.0, 1.0, 0.0]), Some(Stability::Marginal));
        let r = stability_from_coefficients(&[1.0, 3.0, 2.0, 0.0, 0.0]);
        assert_eq!((r.stability, r.origin_roots), (Some(Stability::Marginal), 2));
        assert_eq!(class(&[1.0, 0.0, 0.0, 0.0]), Some(Stability::Marginal));
        assert_eq!(class(&[-2.0, 0.0]), Some(Stability::Marginal));
        assert_eq!(class(&[1.0, -1.0, 0.0]), Some(Stability::Unstable));
        let c = class(&[1.0, 0.0, 1.0, 0.0, 0.0]);
        assert!(c.is_none() || c == Some(Stability::Marginal));
    }

    #[test]
    fn widely_spread_scales() {
        // Roots at −1e-3, −1e4, a pair at 1e2 rad/s (ζ 0.3) and one at 1e-2 (ζ 0.01).
        let f: [&[f64]; 4] =
            [&[1.0, 1e-3], &[1.0, 1e4], &[1.0, 2.0 * 0.3 * 1e2, 1e4], &[1.0, 2.0 * 0.01 * 1e-2, 1e-4]];
        let chi = product(&f);
        assert_eq!(class(&chi), Some(Stability::Stable));
        assert_eq!(eig_class(&chi), Stability::Stable);
        // The same with the slow real root in the RHP, and with the fast pair in the RHP.
        let chi = product(&[&[1.0, -1e-3], f[1], f[2], f[3]]);
        assert_eq!(stability_from_coefficients(&chi).rhp_roots, Some(1));
        let chi = product(&[f[0], f[1], &[1.0, -2.0 * 0.3 * 1e2, 1e4], f[3]]);
        assert_eq!(stability_from_coefficients(&chi).rhp_roots, Some(2));
    }

    #[test]
    fn frequencies_of_the_parts() {
        // (s + 1)³ = s³ + 3s² + 3s + 1: Re = 1 − 3ω² (ω = 1/√3), Im = ω(3 − ω²) (ω = √3).
        let r = stability_from_coefficients(&[1.0, 3.0, 3.0, 1.0]);
        assert_eq!(r.re_zero_freqs_rad_s.len(), 1);
        assert!((r.re_zero_freqs_rad_s[0] - 1.0 / 3f64.sqrt()).abs() < 1e-14);
        assert!((r.im_zero_freqs_rad_s[0] - 3f64.sqrt()).abs() < 1e-14);
        // A lightly damped pair at 50 rad/s (ζ = 0.01) puts a root of one part within
        // about ζ·50 of 50 rad/s, where |χ(jω)| dips.
        let chi = product(&[&[1.0, 1.0, 50.0f64.powi(2)], &[1.0, 3.0], &[1.0, 200.0]]);
        let r = stability_from_coefficients(&chi);
        assert_eq!(r.stability, Some(Stability::Stable));
        let near = r.re_zero_freqs_rad_s.iter().chain(&r.im_zero_freqs_rad_s).any(|w| (w - 50.0).abs() < 1.0);
        assert!(near, "{r:?}");
    }

    /// xorshift64*: a deterministic generator for the randomized tests.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn uniform(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * self.next()
        }
    }

    /// What a random polynomial was built with.
    #[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Debug)]
    enum Kind {
        /// Every root at least 1e-2 (relative) off the axis.
        Clear,
        /// Closest root 1e-4 … 1e-2 off the axis.
        LightlyDamped,
        /// Closest root 1e-6 … 1e-4 off the axis.
        VeryLightlyDamped,
        /// Closest root 1e-8 … 1e-6 off the axis (σ = ±1e-7 included).
        NearAxis,
        /// A root within the tolerance of `classify` (σ = ±1e-9), not exactly on it.
        WithinTolerance,
        /// A mirrored pair ±σ + jω (same ω, σ relative 1e-10 … 1e-2).
        Mirrored,
        /// Two pairs closer than 1e-3 (relative) to each other.
        NearDouble,
        /// A pair exactly on the axis.
        OnAxis,
    }

    /// A polynomial of degree 1–16 built from known roots: its coefficients, the roots,
    /// what it was built with, whether it has a root at the origin, and the smallest
    /// `|Re p|/|p|` over its non-zero roots.
    fn random_case(rng: &mut Rng) -> (Vec<f64>, Vec<Complex64>, Kind, bool, f64) {
        let degree = 1 + (rng.next() * 16.0) as usize;
        let center = 10f64.powf(rng.uniform(-2.0, 3.0));
        let span = rng.uniform(0.0, 2.5);
        let mut chi = vec![1.0];
        let mut roots: Vec<Complex64> = Vec::new();
        let mut special: Option<Kind> = None;
        let mut origin = false;
        let mark = |k: Kind, s: &mut Option<Kind>| *s = Some(s.map_or(k, |o| o.max(k)));
        while roots.len() < degree {
            let m = center * 10f64.powf(rng.uniform(-span, span));
            let left = degree - roots.len();
            let r = rng.next();
            let pair = |chi: &mut Vec<f64>, roots: &mut Vec<Complex64>, m: f64, zeta: f64| {
                // p = m(−ζ ± j√(1 − ζ²)), ζ < 0 in the RHP.
                *chi = mul(chi, &[1.0, 2.0 * zeta * m, m * m]);
                let wd = m * (1.0 - zeta * zeta).max(0.0).sqrt();
                roots.push(Complex64::new(-zeta * m, wd));
                roots.push(Complex64::new(-zeta * m, -wd));
            };
            if r < 0.25 || left == 1 && r < 0.9 {
                chi = mul(&chi, &[1.0, m]);
                roots.push(Complex64::new(-m, 0.0));
            } else if r < 0.30 || left == 1 && r < 0.97 {
                chi = mul(&chi, &[1.0, -m]);
                roots.push(Complex64::new(m, 0.0));
            } else if r < 0.32 || left == 1 {
                chi = mul(&chi, &[1.0, 0.0]);
                roots.push(Complex64::new(0.0, 0.0));
                origin = true;
            } else if r < 0.67 {
                pair(&mut chi, &mut roots, m, 10f64.powf(rng.uniform(-6.0, 0.0)));
            } else if r < 0.72 {
                pair(&mut chi, &mut roots, m, -(10f64.powf(rng.uniform(-6.0, 0.0))));
            } else if r < 0.76 {
                pair(&mut chi, &mut roots, m, 0.0);
                mark(Kind::OnAxis, &mut special);
            } else if r < 0.82 {
                pair(&mut chi, &mut roots, m, if rng.next() < 0.5 { 1e-7 } else { -1e-7 });
            } else if r < 0.88 {
                pair(&mut chi, &mut roots, m, if rng.next() < 0.5 { 1e-9 } else { -1e-9 });
            } else if r < 0.92 && left >= 4 {
                let zeta = 10f64.powf(rng.uniform(-10.0, -2.0));
                pair(&mut chi, &mut roots, m, zeta);
                pair(&mut chi, &mut roots, m, -zeta);
                mark(Kind::Mirrored, &mut special);
            } else if r < 0.96 && left >= 4 {
                let zeta = 10f64.powf(rng.uniform(-9.0, 0.0)) * if rng.next() < 0.2 { -1.0 } else { 1.0 };
                let d = 10f64.powf(rng.uniform(-8.0, -3.0));
                pair(&mut chi, &mut roots, m, zeta);
                pair(&mut chi, &mut roots, m * (1.0 + d), zeta * (1.0 + rng.uniform(-1.0, 1.0) * d));
                mark(Kind::NearDouble, &mut special);
            } else if left >= 2 {
                // An exact double real root.
                chi = mul(&chi, &[1.0, 2.0 * m, m * m]);
                roots.push(Complex64::new(-m, 0.0));
                roots.push(Complex64::new(-m, 0.0));
            }
        }
        let k = 10f64.powf(rng.uniform(-3.0, 3.0)) * if rng.next() < 0.3 { -1.0 } else { 1.0 };
        for c in &mut chi {
            *c *= k;
        }
        let closest =
            roots.iter().filter(|p| p.norm() > 0.0).map(|p| p.re.abs() / p.norm()).fold(1.0, f64::min);
        let kind = special.unwrap_or(if closest > 1e-2 {
            Kind::Clear
        } else if closest > 1e-4 {
            Kind::LightlyDamped
        } else if closest > 1e-6 {
            Kind::VeryLightlyDamped
        } else if closest > 1e-8 {
            Kind::NearAxis
        } else {
            Kind::WithinTolerance
        });
        (chi, roots, kind, origin, closest)
    }

    /// Counts of polynomials: (total, undecided, eigenvalue solver disagreeing with the known roots).
    #[derive(Default)]
    struct Tally {
        /// By kind and presence of a root at the origin.
        by_kind: std::collections::BTreeMap<(Kind, bool), [usize; 3]>,
        /// Polynomials of the damping kinds, by decade of the smallest |Re p|/|p|.
        by_decade: std::collections::BTreeMap<i32, [usize; 3]>,
    }

    /// Run `count` random polynomials; panics on a wrong `Some`.
    fn random_run(seed: u64, count: usize) -> Tally {
        let mut rng = Rng(seed);
        let mut tally = Tally::default();
        for trial in 0..count {
            let (chi, roots, kind, origin, closest) = random_case(&mut rng);
            let known = classify(&roots);
            let eig = eig_class(&chi);
            let r = stability_from_coefficients(&chi);
            let none = r.stability.is_none();
            let decade = if closest > 0.0 { closest.log10().floor().max(-12.0) as i32 } else { -99 };
            let mut counts = vec![tally.by_kind.entry((kind, origin)).or_insert([0; 3])];
            if kind <= Kind::WithinTolerance {
                counts.push(tally.by_decade.entry(decade).or_insert([0; 3]));
            }
            for t in counts {
                t[0] += 1;
                t[1] += usize::from(none);
                t[2] += usize::from(eig != known);
            }
            if let Some(s) = r.stability {
                assert_eq!(s, known, "trial {trial} ({kind:?}): {chi:?}\nroots {roots:?}\n{r:?}");
                assert_eq!(s, eig, "trial {trial} ({kind:?}): {chi:?}\nroots {roots:?}\n{r:?}");
                assert_eq!(r.rhp_roots, Some(count_poles(&roots).rhp), "trial {trial}: {chi:?}");
                check_part_frequencies(&chi, &r);
            } else if std::env::var("HURWITZ_DUMP").is_ok() && kind <= Kind::LightlyDamped {
                eprintln!("undecided {kind:?} origin {origin}: {chi:?}\n  roots {roots:?}\n  {r:?}");
            }
        }
        tally
    }

    /// The frequencies where Re χ(jω) and Im χ(jω) change sign agree with the
    /// positive roots of the two parts isolated directly by
    /// [`real_roots::positive_real_roots`] (for R, the bracketing shortcut is
    /// usually taken instead). Tangency candidates, which depend on rounding, are
    /// left out of the comparison.
    fn check_part_frequencies(chi: &[f64], r: &CoefficientStability) {
        let core = &chi[..chi.len() - r.origin_roots];
        let n = core.len() - 1;
        let w0 = (core[n] / core[0]).abs().powf(1.0 / n as f64);
        for (parity, got) in [(0, &r.re_zero_freqs_rad_s), (1, &r.im_zero_freqs_rad_s)] {
            // Part of χ(j·w0·ω) with powers k ≡ parity (mod 2), in x = ω², descending.
            let part: Vec<f64> = (0..=n)
                .rev()
                .filter(|k| k % 2 == parity)
                .map(|k| core[n - k] * w0.powi(k as i32) * if (k / 2) % 2 == 0 { 1.0 } else { -1.0 })
                .collect();
            let eval = |x: f64| part.iter().fold(0.0, |p, &c| p * x + c);
            let crossing = |x: &f64| (eval(x * (1.0 - 1e-6)) < 0.0) != (eval(x * (1.0 + 1e-6)) < 0.0);
            let reference: Vec<f64> = real_roots::positive_real_roots(&part, 1e-10)
                .unwrap()
                .into_iter()
                .filter(crossing)
                .map(|x| x.sqrt() * w0)
                .collect();
            let got: Vec<f64> = got.iter().copied().filter(|w| crossing(&(w / w0).powi(2))).collect();
            assert_eq!(got.len(), reference.len(), "{chi:?}: {got:?} vs {reference:?}");
            for (g, e) in got.iter().zip(&reference) {
                assert!((g - e).abs() <= 1e-9 * e, "{chi:?}: {got:?} vs {reference:?}");
            }
        }
    }

    fn report(tally: &Tally) {
        let line = |name: String, [n, none, eig]: [usize; 3]| {
            eprintln!(
                "{name:>26}: {n:7} polynomials, {none:7} undecided, {eig:5} eigenvalue-solver disagreements"
            );
        };
        for ((k, origin), t) in &tally.by_kind {
            line(format!("{k:?}{}", if *origin { " + origin" } else { "" }), *t);
        }
        for (d, t) in &tally.by_decade {
            let name = if *d == 0 {
                "real roots only".into()
            } else {
                format!("min |Re p|/|p| in 1e{d}…1e{}", d + 1)
            };
            line(name, *t);
        }
    }

    /// 6000 polynomials from known roots: every `Some` is the known class (and the
    /// eigenvalue solver's); polynomials with every root at least 1e-2 off the axis are
    /// always decided.
    #[test]
    fn random_polynomials_from_known_roots() {
        let tally = random_run(0x9E37_79B9_7F4A_7C15, 6000);
        report(&tally);
        let clear = tally.by_kind[&(Kind::Clear, false)][1] + tally.by_kind[&(Kind::Clear, true)][1];
        assert_eq!(clear, 0, "undecided polynomials with all roots clear of the axis");
    }

    /// `axis_root_frequencies` against the roots' own classification
    /// (eigenvalues, `is_on_axis` with the floor of `count_poles`): on random
    /// polynomials from known roots, including exact axis pairs, whenever it
    /// answers, the same axis roots at the same frequencies.
    #[test]
    fn axis_root_frequencies_match_the_roots() {
        let mut rng = Rng(0x51_7CC1_B727_220A);
        let (mut decided, mut decided_with_pair, mut with_pair) = (0, 0, 0);
        let cases = 4000;
        for case in 0..cases {
            let (chi, exact, kind, _, _) = random_case(&mut rng);
            let pair = kind == Kind::OnAxis;
            with_pair += usize::from(pair);
            let Some(got) = axis_root_frequencies_given(&chi, &stability_from_coefficients(&chi)) else {
                continue;
            };
            decided += 1;
            decided_with_pair += usize::from(pair);
            let poles = Poly::from_coeffs(chi.clone()).roots().unwrap();
            let floor = crate::analysis::stability::axis_floor_rad_s(&poles);
            let mut want: Vec<f64> = poles
                .iter()
                .filter(|p| crate::analysis::stability::is_on_axis(**p, floor) && p.im >= 0.0)
                .map(|p| p.im)
                .collect();
            want.sort_by(|a, b| a.total_cmp(b));
            assert_eq!(got.len(), want.len(), "case {case}: {got:?} vs {want:?} ({exact:?})");
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() <= 1e-6 * w.max(floor), "case {case}: {got:?} vs {want:?}");
            }
        }
        eprintln!("decided {decided} of {cases}; with an exact axis pair {decided_with_pair} of {with_pair}");
        assert!(decided_with_pair * 2 > with_pair, "{decided_with_pair} of {with_pair}");
    }

    /// Mirrored pairs ±σ + jω (σ within the axis tolerance, or just outside it) among
    /// other roots, including even polynomials q(s²) with q's complex roots near the
    /// negative axis: never `Stable`, and `Unstable` only if the pair is outside.
    #[test]
    #[ignore = "stress test of balanced clusters (50k polynomials, ~5 s release)"]
    fn mirrored_pairs_within_tolerance() {
        let mut rng = Rng(0x5EED_0FA1_1BA1_A5ED);
        let (mut decided, mut total) = ([0; 2], [0; 2]);
        for trial in 0..50_000 {
            let w0 = 10f64.powf(rng.uniform(-2.0, 2.0));
            let sigma = 10f64.powf(rng.uniform(-11.0, -7.0));
            let mut chi = mul(&[1.0, 2.0 * sigma * w0, w0 * w0], &[1.0, -2.0 * sigma * w0, w0 * w0]);
            let mut roots = vec![
                Complex64::new(-sigma * w0, w0),
                Complex64::new(-sigma * w0, -w0),
                Complex64::new(sigma * w0, w0),
                Complex64::new(sigma * w0, -w0),
            ];
            let even = rng.next() < 0.3;
            let extra = (rng.next() * 6.0) as usize;
            for _ in 0..extra {
                let m = w0 * 10f64.powf(rng.uniform(-1.0, 1.0));
                if even {
                    // Another mirrored quadruple or a real pair ±m: χ stays even.
                    let z = 10f64.powf(rng.uniform(-3.0, 0.0));
                    chi = mul(&chi, &mul(&[1.0, 2.0 * z * m, m * m], &[1.0, -2.0 * z * m, m * m]));
                    let wd = m * (1.0 - z * z).sqrt();
                    for (re, im) in [(-z * m, wd), (-z * m, -wd), (z * m, wd), (z * m, -wd)] {
                        roots.push(Complex64::new(re, im));
                    }
                } else {
                    let z = 10f64.powf(rng.uniform(-3.0, 0.0));
                    chi = mul(&chi, &[1.0, 2.0 * z * m, m * m]);
                    let wd = m * (1.0 - z * z).sqrt();
                    roots.push(Complex64::new(-z * m, wd));
                    roots.push(Complex64::new(-z * m, -wd));
                }
            }
            let known = classify(&roots);
            let k = usize::from(known == Stability::Unstable);
            total[k] += 1;
            if let Some(s) = classify_from_coefficients(&chi) {
                decided[k] += 1;
                assert_eq!(s, known, "trial {trial}: σ {sigma:e} {chi:?}\n{roots:?}");
            }
        }
        eprintln!(
            "mirrored pairs: marginal {} of {} decided, unstable {} of {} decided",
            decided[0], total[0], decided[1], total[1]
        );
    }

    #[test]
    #[ignore = "exhaustive variant of random_polynomials_from_known_roots (300k polynomials, ~15 s release)"]
    fn random_polynomials_from_known_roots_exhaustive() {
        let tally = random_run(0xD1B5_4A32_D192_ED03, 300_000);
        report(&tally);
    }
}
