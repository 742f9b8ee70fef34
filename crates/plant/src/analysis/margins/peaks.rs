//! The peaks of |S|, |T| and |S − 1/2| (Ms, Mt and the balanced disk
//! margin) by a certified level-set search, and the peak gain of a transfer
//! function above a frequency.

use super::{
    mag2_in_x, stationary_points_x, ClFacts, DiskMargin, GainCrossover, MarginPeaks, Scaled, TANGENT_REL_TOL,
};
use crate::analysis::stability::Stability;
use crate::model::error::PlantError;
use crate::model::poly::Poly;
use crate::model::tf::TransferFunction;
use crate::numerics::real_roots::{self, Variable};
use num_complex::Complex64;

/// Peak of |F(jω)| over ω ≥ 0 (value may be `inf` for a pole on the axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Peak {
    /// Peak magnitude (absolute, not dB).
    pub(super) value: f64,
    /// Frequency of the peak, rad/s (`inf` when approached as ω → ∞).
    pub(super) freq_rad_s: f64,
}

/// Ms, Mt and the balanced disk margin, each None when not computed.
pub(super) type LoopPeaks = (Option<Peak>, Option<Peak>, Option<DiskMargin>);

/// Ms, Mt and the balanced disk margin of a loop whose closed loop is
/// stable or marginal (infinite peaks, at the frequency of a closed-loop pole
/// on the axis), as `peaks` selects: each the certified maximum over ω of
/// |F(jω)|² = a(ω²)/b(ω²) ([`peak_in_x`]) for F = S, T and S − 1/2, its ascent
/// started from the seed where that |F| is highest.
pub(super) fn loop_peaks(
    sc: &Scaled,
    cl: &ClFacts,
    ol_mode_x: &[f64],
    gain_crossovers: &[GainCrossover],
    peaks: MarginPeaks,
) -> Result<LoopPeaks, PlantError> {
    let w0 = sc.w0;
    let marginal_cl = cl.stability == Stability::Marginal;
    let d = &sc.den;
    let n = &sc.num;
    let dn = d.add(n);
    // Peaks sit near lightly damped closed-loop poles or near crossover.
    let seeds: Vec<f64> = cl
        .peak_seeds_rad_s
        .iter()
        .chain(gain_crossovers.iter().map(|g| &g.freq_rad_s))
        .map(|w| w / w0)
        .collect();
    // Where the certificate polynomials may dip towards zero: beside the
    // lightly damped closed-loop and open-loop modes.
    let mut hints: Vec<f64> = seeds.iter().map(|w| w * w).chain(ol_mode_x.iter().copied()).collect();
    hints.sort_by(|a, b| a.total_cmp(b));
    // |F(jω)|² = a(ω²)/b(ω²) for F = S, T and S − 1/2 (denominator |D + N|²,
    // times 4 for the last), with the limit of |F| as ω → ∞.
    let chi2 = mag2_in_x(&dn);
    // D and N at the seeds, evaluated once for the three peaks; each peak's
    // ascent starts from its highest seed.
    let at_seeds: Vec<(f64, Complex64, Complex64)> = seeds
        .iter()
        .filter(|w| **w > 0.0 && w.is_finite())
        .map(|&w| {
            let s = Complex64::new(0.0, w);
            (w * w, d.eval(s), n.eval(s))
        })
        .collect();
    let start = |f: fn(Complex64, Complex64) -> f64| {
        at_seeds
            .iter()
            .map(|&(x, dv, nv)| (f(dv, nv), x))
            .filter(|(v, _)| v.is_finite())
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, x)| x)
    };
    let peak = |a: &Poly, b: &Poly, num: &Poly, den: &Poly, x0: Option<f64>| -> Result<Peak, PlantError> {
        if marginal_cl {
            Ok(Peak { value: f64::INFINITY, freq_rad_s: cl.axis_freq_rad_s })
        } else {
            let lim = if num.degree() == den.degree() { (num.lead() / den.lead()).abs() } else { 0.0 };
            let (v, w) = peak_in_x(&Ratio { a, b, num, den }, lim * lim, x0, &hints)?;
            Ok(Peak { value: v.sqrt(), freq_rad_s: w * w0 })
        }
    };
    let ms = peak(&sc.den2, &chi2, d, &dn, start(|dv, nv| (dv / (dv + nv)).norm_sqr()))?;
    if peaks == MarginPeaks::Ms {
        Ok((Some(ms), None, None))
    } else {
        let mt = peak(&sc.num2, &chi2, n, &dn, start(|dv, nv| (nv / (dv + nv)).norm_sqr()))?;
        let d_minus_n = d.sub(n);
        let half = peak(
            &mag2_in_x(&d_minus_n),
            &chi2.scale(4.0),
            &d_minus_n,
            &dn.scale(2.0),
            start(|dv, nv| ((dv - nv) / (dv + nv)).norm_sqr()),
        )?;
        let alpha = if half.value.is_finite() && half.value > 0.0 { 1.0 / half.value } else { 0.0 };
        let disk = DiskMargin::from_alpha(alpha, half.freq_rad_s);
        Ok((Some(ms), Some(mt), Some(disk)))
    }
}

/// Peak gain `max |H(jω)|` over `ω ≥ from_rad_s` (rad/s) of a proper `h`,
/// with its frequency (rad/s; infinite when the supremum is the limit at
/// ω → ∞). Exact: the candidates are ω = `from_rad_s`, the limit and every
/// stationary point of |H(jω)|² above it (the positive real roots in x = ω²
/// of a′b − ab′, a = |N|², b = |D|², by certified real-root isolation), each
/// evaluated on the factors N(jω)/D(jω). Used for bounds on the controller
/// gain and on C·S over a noise band. Errors for an improper `h`; a pole of
/// `h` on the axis inside the band gives an infinite peak.
pub fn peak_gain_above(h: &TransferFunction, from_rad_s: f64) -> Result<(f64, f64), PlantError> {
    crate::model::error::check_non_negative("from_rad_s", from_rad_s)?;
    h.require_proper("h")?;
    let (num, den) = (h.num(), h.den());
    let at = |w: f64| (num.eval(Complex64::new(0.0, w)) / den.eval(Complex64::new(0.0, w))).norm();
    let f_inf = if num.degree() == den.degree() { (num.lead() / den.lead()).abs() } else { 0.0 };
    let mut best = (at(from_rad_s), from_rad_s);
    if !best.0.is_finite() {
        return Ok((f64::INFINITY, from_rad_s));
    }
    if f_inf > best.0 {
        best = (f_inf, f64::INFINITY);
    }
    if num.is_zero() {
        return Ok(best);
    }
    let (a, b) = (mag2_in_x(num), mag2_in_x(den));
    let x0 = from_rad_s * from_rad_s;
    for x in stationary_points_x(&a, &b)? {
        if x >= x0 {
            let w = x.sqrt();
            let v = at(w);
            if !v.is_finite() {
                return Ok((f64::INFINITY, w));
            }
            if v > best.0 {
                best = (v, w);
            }
        }
    }
    Ok(best)
}

/// Relative slack of the peak certificate: no frequency has |F|² above
/// (1 + PEAK_CERT_REL)·(reported peak)², so the reported ‖F‖∞ is within
/// 5e-10 relative of the true one (it is itself a polished local maximum,
/// exact to rounding at its frequency).
const PEAK_CERT_REL: f64 = 1e-9;

/// Rounds of the level-set iteration before the stationary-point method is
/// used instead (each round raises the level past a new, higher peak; two or
/// three suffice in practice).
const PEAK_MAX_ROUNDS: usize = 12;

/// f(x) = |num(jω)/den(jω)|² at x = ω², as the ratio a(x)/b(x) of the
/// polynomials in x (for the certificate) and, for values and derivatives,
/// from the factors themselves: the expanded a and b lose about twice as many
/// digits as num(jω) and den(jω) near a lightly damped root (the rounding of
/// |χ|² relative to Σ|cₖ|²ω²ᵏ instead of that of χ relative to Σ|cₖ|ωᵏ),
/// enough to make up a spurious peak next to a closed-loop pole at ζ ≈ 1e-7.
pub(super) struct Ratio<'a> {
    pub(super) a: &'a Poly,
    pub(super) b: &'a Poly,
    pub(super) num: &'a Poly,
    pub(super) den: &'a Poly,
}

impl Ratio<'_> {
    fn at(&self, x: f64) -> f64 {
        let s = Complex64::new(0.0, x.sqrt());
        let v = (self.num.eval(s) / self.den.eval(s)).norm_sqr();
        if v.is_finite() {
            v
        } else {
            0.0
        }
    }

    /// Local maximum of f reached by ascent from x0 > 0, in u = ln x (peaks
    /// decades apart converge alike): Newton on (ln f)′ where ln f is concave,
    /// a bounded gradient step elsewhere, each step halved until f does not
    /// decrease. Returns (x, f(x)) at a converged interior maximum, or None
    /// when the ascent runs towards 0 or ∞ (f monotone there: those limits
    /// are candidates of their own) or does not converge.
    ///
    /// With g(ω) = ln f = 2·Re ln F(jω) and r = N′/N − D′/D at s = jω:
    /// g′ = −2·Im r, g″ = −2·Re(N″/N − (N′/N)² − D″/D + (D′/D)²); in u = 2 ln ω,
    /// g_u = ω·g′/2 and g_uu = ω·g′/4 + ω²·g″/4.
    fn ascend(&self, x0: f64) -> Option<(f64, f64)> {
        let mut x = x0;
        let mut fx = self.at(x);
        for _ in 0..60 {
            let w = x.sqrt();
            let s = Complex64::new(0.0, w);
            let (n0, n1, n2) = self.num.eval_with_two_derivatives(s);
            let (d0, d1, d2) = self.den.eval_with_two_derivatives(s);
            if n0.norm_sqr() == 0.0 || d0.norm_sqr() == 0.0 {
                return None;
            }
            let (rn, rd) = (n1 / n0, d1 / d0);
            let g1 = -2.0 * (rn - rd).im;
            let g2 = -2.0 * (n2 / n0 - rn * rn - d2 / d0 + rd * rd).re;
            let gu = 0.5 * w * g1;
            let huu = 0.25 * w * g1 + 0.25 * w * w * g2;
            let newton = huu < 0.0;
            let mut step = if newton { -gu / huu } else { 0.5 * gu.signum() };
            if !step.is_finite() {
                return None;
            }
            if newton && step.abs() <= 1e-12 {
                return Some((x, fx));
            }
            if newton && step.abs() <= 1e-8 {
                // Newton converges quadratically: after this step the error
                // in u is of order step² (times the ratio of the third to the
                // second derivative, ≲ 1/ζ), at the rounding level. f is flat
                // to rounding there, so comparing values would only see noise
                // (and halve the step down to nothing): take the step and
                // keep the better point.
                let cand = x * step.exp();
                let fc = self.at(cand);
                return Some(if fc >= fx && cand.is_finite() { (cand, fc) } else { (x, fx) });
            }
            step = step.clamp(-1.0, 1.0);
            let mut moved = false;
            while step.abs() > 1e-15 {
                let cand = x * step.exp();
                let fc = self.at(cand);
                if fc >= fx && cand.is_finite() && cand > 0.0 {
                    x = cand;
                    fx = fc;
                    moved = true;
                    break;
                }
                step *= 0.5;
            }
            if !moved {
                // Rounding level: converged if Newton was in charge.
                return newton.then_some((x, fx));
            }
            if !(1e-30..=1e30).contains(&x) {
                return None;
            }
        }
        None
    }
}

/// Maximum over x = ω² ∈ [0, ∞] of f = a/b (b > 0 on x ≥ 0; `f_inf` the limit
/// x → ∞), returned as (f, ω) with ω = ∞ for the limit. The ascent starts
/// from `start` (x, where a peak is likely; x = 1 without one); `hints` are
/// where the certificate polynomial may dip ([`real_roots::Search`]).
///
/// Level-set method in the spirit of Bruinsma & Steinbuch (1990), on
/// polynomials in x instead of Hamiltonian eigenvalues: take the best of f at
/// 0, ∞ and the local maximum ascended from the start as the level γ; the
/// polynomial (1 + ε)·γ·b − a (degree ≤ deg b, not the 2·deg b − 1 of the
/// stationary-point equation) then has no positive real root exactly when no
/// frequency exceeds the level, which the certified real-root isolation of
/// [`real_roots`] decides. Otherwise f exceeds the level between two of its
/// roots; ascending from there raises γ, and the test is repeated. Falls back
/// to all the stationary points (roots of a′b − ab′) if that does not settle.
pub(super) fn peak_in_x(
    ratio: &Ratio,
    f_inf: f64,
    start: Option<f64>,
    hints: &[f64],
) -> Result<(f64, f64), PlantError> {
    let (a, b) = (ratio.a, ratio.b);
    let mut best = (ratio.at(0.0), 0.0); // (f, x), x = ∞ for the limit
    if f_inf > best.0 {
        best = (f_inf, f64::INFINITY);
    }
    if a.is_zero() {
        return Ok((best.0, best.1.sqrt()));
    }
    // A local maximum ascended from x0 (or x0 itself, if the ascent does
    // not settle on one) replaces the best when higher — than the value at
    // 0 or ∞ by more than the certificate's slack, since far out f flattens
    // onto its limit and rounding can put a "maximum" a few ulps above it.
    let consider = |best: &mut (f64, f64), x0: f64| {
        let (x, v) = ratio.ascend(x0).unwrap_or((x0, ratio.at(x0)));
        let end = best.1 == 0.0 || best.1.is_infinite();
        if v > best.0 * if end { 1.0 + PEAK_CERT_REL } else { 1.0 } {
            *best = (v, x);
        }
    };
    // Ascend from the start (the other seeds only matter when they lead to
    // a higher peak, which the certificate would find anyway).
    consider(&mut best, start.unwrap_or(1.0));
    for _ in 0..PEAK_MAX_ROUNDS {
        let level = (1.0 + PEAK_CERT_REL) * best.0;
        let q = b.scale(level).sub(a);
        let Some(roots) = level_crossings(&q, best.1, hints) else {
            break;
        };
        // Where f exceeds the level: between consecutive roots (and, against
        // rounding, at the roots themselves).
        let mut above: Option<(f64, f64)> = None;
        let mut check = |x: f64| {
            let v = ratio.at(x);
            if v > level && above.is_none_or(|(av, _)| v > av) {
                above = Some((v, x));
            }
        };
        for (i, &r) in roots.iter().enumerate() {
            check(r);
            if let Some(&next) = roots.get(i + 1) {
                check(0.5 * (r + next));
            }
        }
        match above {
            None => return Ok((best.0, best.1.sqrt())),
            Some((_, x)) => consider(&mut best, x),
        }
    }
    // Not settled: every stationary point.
    peak_by_stationary_points(ratio, f_inf)
}

/// max f over x ∈ [0, ∞] from f(0), the limit and every stationary point
/// (positive real roots of a′b − ab′, degree up to 2·deg b − 1), as (f, ω).
pub(super) fn peak_by_stationary_points(ratio: &Ratio, f_inf: f64) -> Result<(f64, f64), PlantError> {
    let mut best = (ratio.at(0.0), 0.0);
    if f_inf > best.0 {
        best = (f_inf, f64::INFINITY);
    }
    for x in stationary_points_x(ratio.a, ratio.b)? {
        let v = ratio.at(x);
        if v > best.0 {
            best = (v, x);
        }
    }
    Ok((best.0, best.1.sqrt()))
}

/// Candidate positive roots of q = (1 + ε)·γ·b − a, the polynomial whose
/// sign says whether f = a/b exceeds the level (1 + ε)·γ, where γ = f(x*) at a
/// polished local maximum x* (0 or ∞ for a limit). None when the root
/// isolation gives up.
///
/// At an interior x*, q has a near-double root (its minimum, ε·γ·b(x*) above
/// zero), which bisection resolves only down to a width of about √ε: the
/// costly part of a plain search. That neighbourhood is excluded by Taylor's
/// theorem instead: with q(x* + h) = Σ tₖhᵏ,
/// q ≥ t₀ − |t₁|·r + h²·(t₂ − Σ_{k≥3} |tₖ|·r^(k−2)) for |h| ≤ r, positive when
/// t₂ ≥ Σ_{k≥3} |tₖ|·r^(k−2) and t₀ > |t₁|·r (t₁ is at rounding level at a
/// maximum) with t₀ above the rounding level of the evaluation. Only
/// [0, x* − r] and [x* + r, ∞) are then searched, each mapped onto (0, 1] by
/// scaling alone (x = (x* − r)·t, and x = (x* + r)/t on the reversed
/// polynomial), which keeps the coefficients' rounding exact in relative
/// terms. When no r ≥ x*/64 qualifies, the whole half-line is searched.
fn level_crossings(q: &Poly, x_star: f64, hints: &[f64]) -> Option<Vec<f64>> {
    let c = q.coeffs();
    let d = q.degree();
    let search = real_roots::Search { tangent_rel_tol: TANGENT_REL_TOL, hints };
    let whole_half_line = || {
        let mut out = Vec::new();
        real_roots::positive_real_roots_with(c, &search, &mut out).then_some(out)
    };
    if !(x_star > 0.0 && x_star.is_finite()) || d < 2 {
        return whole_half_line();
    }
    // Taylor coefficients at x* (ascending), by repeated synthetic division,
    // and the magnitude Σ|cᵢ|x*ⁱ the rounding of t₀ is relative to.
    let mut t: Vec<f64> = c.to_vec();
    for k in 0..d {
        for i in 1..=d - k {
            t[i] += x_star * t[i - 1];
        }
    }
    t.reverse();
    let mag = c.iter().fold(0.0, |acc, &v| acc * x_star + v.abs());
    let noise = 8.0 * f64::EPSILON * (d as f64 + 2.0) * mag;
    let mut r = 0.5 * x_star;
    for _ in 0..6 {
        let tail: f64 = r * t[3..].iter().rev().fold(0.0, |acc, &v| acc * r + v.abs());
        if t[2] >= tail && t[0] - t[1].abs() * r > noise {
            let lo = x_star - r;
            let hi = x_star + r;
            // p(lo·t) and t^d·p(hi/t): descending coefficients in t.
            let mut low: Vec<f64> = c.to_vec();
            let mut high: Vec<f64> = c.iter().rev().copied().collect();
            let (mut pl, mut ph) = (1.0, 1.0);
            for i in 0..=d {
                low[d - i] *= pl;
                high[i] *= ph;
                pl *= lo;
                ph *= hi;
            }
            if low.iter().chain(&high).all(|v| v.is_finite()) {
                let mut out: Vec<f64> =
                    real_roots::roots_in_unit_interval(&low, &search, Variable::Scaled(lo))?
                        .into_iter()
                        .map(|y| y * lo)
                        .collect();
                let mut up: Vec<f64> =
                    real_roots::roots_in_unit_interval(&high, &search, Variable::Reciprocal(hi))?
                        .into_iter()
                        .filter(|&y| y > 0.0)
                        .map(|y| hi / y)
                        .collect();
                up.reverse();
                out.extend(up);
                return Some(out);
            }
            break;
        }
        r *= 0.5;
    }
    whole_half_line()
}
