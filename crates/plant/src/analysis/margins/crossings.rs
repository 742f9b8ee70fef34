//! The crossings of the loop with |L(jω)| = 1 and with the negative real
//! axis: the gain crossovers, the phase crossovers (or the bands on which an
//! everywhere-real L(jω) is negative) and the headline gain margin. Each is a
//! positive real root of a polynomial in x = ω², polished by Newton's method
//! on L itself.

use super::{
    delay_margin_s, even_in_x, odd_over_w_in_x, positive_real_roots, stationary_points_x, wrap_deg,
    BandGainMargins, GainCrossover, PhaseCrossover, Scaled,
};
use crate::model::error::PlantError;
use crate::model::poly::Poly;
use crate::model::tf::TransferFunction;
use num_complex::Complex64;

/// `N'/N − D'/D` at s (so that d/dω ln L(jω) = j·r(jω)).
fn log_derivative(l: &TransferFunction, s: Complex64) -> (Complex64, Complex64) {
    let (n, dn) = l.num().eval_with_derivative(s);
    let (d, dd) = l.den().eval_with_derivative(s);
    (n / d, dn / n - dd / d)
}

/// Newton on f(ω) with f' given, keeping only improving steps; returns ω.
/// The start is a root of the crossing polynomial, already accurate to a few
/// ulps of the polynomial's conditioning, so a handful of steps suffice.
/// `curved`: f may bend on the scale of the step itself (next to a pole of
/// L), so a small step is not taken as converged without checking it.
fn newton_1d(mut w: f64, curved: bool, f: impl Fn(f64) -> (f64, f64)) -> f64 {
    let (mut v, mut dv) = f(w);
    for _ in 0..12 {
        if v == 0.0 || dv == 0.0 || !dv.is_finite() {
            break;
        }
        let cand = w - v / dv;
        if !(cand > 0.0) {
            break;
        }
        // A step this small in the quadratic regime leaves an error of its
        // square: the result is exact to rounding without another evaluation.
        if !curved && (cand - w).abs() <= 1e-12 * w {
            return cand;
        }
        let (vc, dvc) = f(cand);
        if !(vc.abs() < v.abs()) {
            break;
        }
        let done = (cand - w).abs() <= 4.0 * f64::EPSILON * w;
        w = cand;
        v = vc;
        dv = dvc;
        if done {
            break;
        }
    }
    w
}

fn dedupe_sorted(v: &mut Vec<f64>) {
    v.sort_by(|a, b| a.total_cmp(b));
    v.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * b.abs().max(1e-300));
}

/// Every gain crossover of L.
pub(super) fn gain_crossovers(
    l: &TransferFunction,
    sc: &Scaled,
    hints: &[f64],
    axis_w: &[f64],
) -> Result<Vec<GainCrossover>, PlantError> {
    let polish = |w: f64, curved: bool| {
        newton_1d(w, curved, |w| {
            let s = Complex64::new(0.0, w);
            let (lv, r) = log_derivative(l, s);
            (lv.norm().ln(), -r.im)
        })
    };
    let q = sc.num2.sub(&sc.den2);
    let mut ws: Vec<f64> = positive_real_roots(&q, hints)?
        .into_iter()
        .map(|x| polish(x.sqrt() * sc.w0, false))
        .filter(|&w| (l.freq_response(w).norm().ln()).abs() < 1e-7)
        .collect();
    dedupe_sorted(&mut ws);
    // |L| → ∞ at a pole on the axis, so it crosses 1 on both sides; when
    // |N| is small there the two crossovers are closer together than the
    // root isolation resolves (|N|²−|D|² has a near-double root), and their
    // phase margins differ by 180°. They are found from the local form
    // |L(jω)| ≈ |N(jωp)|/(|D′(jωp)|·|ω − ωp|), polished on L, and replace the
    // candidates found beside the pole; |ln|L|| there is resolved only to its
    // sensitivity to a rounding of ω, ε·ω/|ω − ωp|.
    for &wa in axis_w {
        let wp = wa * sc.w0;
        if wp <= 0.0 {
            continue;
        }
        let s = Complex64::new(0.0, wp);
        let (_, dd) = l.den().eval_with_derivative(s);
        let delta = l.num().eval(s).norm() / dd.norm();
        if !(delta.is_finite() && delta > 0.0 && delta <= 1e-6 * wp) {
            continue;
        }
        let mut beside = Vec::with_capacity(2);
        for side in [-1.0, 1.0] {
            let w = polish(wp + side * delta, true);
            let tol = 1e-7_f64.max(16.0 * f64::EPSILON * w / (w - wp).abs());
            if (w - wp) * side > 0.0
                && (w - wp).abs() <= 4.0 * delta
                && (l.freq_response(w).norm().ln()).abs() < tol
            {
                beside.push(w);
            }
        }
        if let (Some(&lo), Some(&hi)) = (beside.first(), beside.last()) {
            ws.retain(|&w| w < lo * (1.0 - 1e-9) || w > hi * (1.0 + 1e-9));
            ws.extend(beside);
            ws.sort_by(|a, b| a.total_cmp(b));
        }
    }
    Ok(ws
        .into_iter()
        .map(|w| {
            // Within 1e-5 of a pole on the axis D(jω) cancels to a few digits
            // (1e-11 relative leaves 5), so L is evaluated there as if in
            // twice the precision.
            let arg = if axis_w.iter().any(|&wa| (w - wa * sc.w0).abs() <= 1e-5 * w) {
                (l.num().eval_jw_accurate(w) / l.den().eval_jw_accurate(w)).arg()
            } else {
                l.freq_response(w).arg()
            };
            let pm = wrap_deg(180.0 + arg.to_degrees());
            GainCrossover { freq_rad_s: w, phase_margin_deg: pm, delay_margin_s: delay_margin_s(pm, w) }
        })
        .collect())
}

/// Every phase crossover of L, or the real-negative bands when L(jω) is real
/// at all frequencies. `axis_w` are the scaled frequencies (≥ 0) of jω-axis poles.
pub(super) fn phase_crossovers(
    l: &TransferFunction,
    sc: &Scaled,
    axis_w: &[f64],
) -> Result<(Vec<PhaseCrossover>, Vec<BandGainMargins>), PlantError> {
    let (nr, ni) = sc.num.jw_parts();
    let (dr, di) = sc.den.jw_parts();
    let a = ni.mul(&dr);
    let b = nr.mul(&di);
    let p = a.sub(&b);
    let scale = a.max_abs().max(b.max_abs());
    let mut out = Vec::new();

    // ω = 0: a phase crossover when L(0) is finite and negative.
    let d0 = l.den().constant_term();
    if d0 != 0.0 {
        let l0 = l.num().constant_term() / d0;
        if l0 < 0.0 {
            out.push(phase_crossover_at(0.0, l0.abs()));
        }
    }

    if p.max_abs() <= 1e-11 * scale {
        let bands = real_negative_bands(l, sc, &nr, &ni, &dr, &di, axis_w)?;
        return Ok((out, bands));
    }

    // Deflate the jω-axis poles out of q(x): each pole at ±jωp contributes (x − ωp²)
    // (a pole at the origin contributes no factor to q: P = ω·q).
    let mut q = odd_over_w_in_x(&p);
    for &wp in axis_w {
        if wp > 0.0 {
            q = q.deflate(&Poly::from_coeffs(vec![1.0, -wp * wp])).0;
        }
    }
    let mut ws: Vec<f64> = positive_real_roots(&q, &[])?
        .into_iter()
        .map(|x| x.sqrt() * sc.w0)
        // L is real at a root of q: where it is clearly positive there is no
        // phase crossover to polish.
        .filter(|&w| {
            let lv = l.freq_response(w);
            !(lv.re > 0.0 && lv.im.abs() <= 1e-3 * lv.re)
        })
        .map(|w| {
            newton_1d(w, false, |w| {
                let s = Complex64::new(0.0, w);
                let (lv, r) = log_derivative(l, s);
                ((-lv).arg(), r.re)
            })
        })
        .filter(|&w| {
            let lv = l.freq_response(w);
            lv.re < 0.0 && lv.norm().is_finite() && (-lv).arg().abs() < 1e-7 && phase_changes_sign(l, w)
        })
        .collect();
    dedupe_sorted(&mut ws);
    for w in ws {
        if w > 0.0 {
            out.push(phase_crossover_at(w, l.freq_response(w).norm()));
        }
    }
    Ok((out, vec![]))
}

/// True when arg(−L(jω)) changes sign across ω (relative step 1e-6): a
/// genuine crossing of the negative real axis. Far above every pole and zero
/// the phase of a loop with relative degree 2 only *approaches* −180°, and the
/// crossing polynomial, whose leading coefficients are rounding residue there,
/// can have spurious roots (seen at 1e10 rad/s); those have no sign change.
/// Tangential touches (even multiplicity) are not crossings either.
fn phase_changes_sign(l: &TransferFunction, w: f64) -> bool {
    let d = 1e-6 * w;
    let a = (-l.freq_response(w - d)).arg();
    let b = (-l.freq_response(w + d)).arg();
    a * b < 0.0
}

fn phase_crossover_at(w: f64, mag: f64) -> PhaseCrossover {
    PhaseCrossover { freq_rad_s: w, gain_margin_db: -20.0 * mag.log10(), gain_margin: 1.0 / mag }
}

/// Bands where the everywhere-real L(jω) is negative, split at the roots of
/// Re L and at jω-axis poles, each with the range of −20·log10|L| it spans.
fn real_negative_bands(
    l: &TransferFunction,
    sc: &Scaled,
    nr: &Poly,
    ni: &Poly,
    dr: &Poly,
    di: &Poly,
    axis_w: &[f64],
) -> Result<Vec<BandGainMargins>, PlantError> {
    // Re(N conj D) = Nr·Dr + Ni·Di, even in ω. Its distinct positive roots
    // come from the exact polynomial (a multiple root, as (s² + 1)³ gives,
    // is one break, not a cluster of nearby ones with spurious bands
    // between them); the floating-point isolation is the fallback.
    let exact_breaks = {
        use crate::exact::ExactPoly;
        let (rn, inum) = ExactPoly::from_poly(l.num()).axis_parts();
        let (rd, id) = ExactPoly::from_poly(l.den()).axis_parts();
        let re_x = rn.mul(&rd).add(&inum.mul(&id).shift_up(1));
        crate::exact::distinct_positive_roots(&re_x)
            .map(|xs| xs.into_iter().map(|x| x.sqrt() / sc.w0).collect::<Vec<f64>>())
    };
    let mut breaks: Vec<f64> = match exact_breaks {
        Some(b) => b,
        None => {
            let re = even_in_x(&nr.mul(dr).add(&ni.mul(di)));
            positive_real_roots(&re, &[])?.into_iter().map(|x| x.sqrt()).collect()
        }
    };
    breaks.extend(axis_w.iter().copied().filter(|&w| w > 0.0));
    dedupe_sorted(&mut breaks);
    let mut edges = vec![0.0];
    edges.extend(breaks);
    edges.push(f64::INFINITY);

    // Stationary points of |L|² in x (scaled), to find the GM extremes inside bands.
    let stat: Vec<f64> = stationary_points_x(&sc.num2, &sc.den2)?.into_iter().map(|x| x.sqrt()).collect();

    let w0 = sc.w0;
    let gm_db = |w_scaled: f64| -> f64 {
        // Limit values at the ends: a pole gives −inf, a zero of L gives +inf.
        if w_scaled.is_infinite() {
            let lead = if l.num().degree() == l.den().degree() {
                (l.num().lead() / l.den().lead()).abs()
            } else {
                0.0
            };
            return -20.0 * lead.log10();
        }
        -20.0 * l.freq_response(w_scaled * w0).norm().log10()
    };
    let mut bands = Vec::new();
    for win in edges.windows(2) {
        let (lo, hi) = (win[0], win[1]);
        let mid = if hi.is_infinite() {
            (lo.max(1.0)) * 2.0
        } else if lo == 0.0 {
            hi / 2.0
        } else {
            (lo * hi).sqrt()
        };
        if l.freq_response(mid * w0).re >= 0.0 {
            continue;
        }
        let is_pole = |w: f64| axis_w.iter().any(|&p| (p - w).abs() <= 1e-9 * w.max(1e-300));
        let end_value = |w: f64| -> f64 {
            if w.is_finite() && w > 0.0 && is_pole(w) {
                f64::NEG_INFINITY
            } else if w.is_finite() && w > 0.0 {
                f64::INFINITY // a root of Re L with L real: L = 0 there
            } else {
                gm_db(w)
            }
        };
        let mut lo_v = end_value(lo);
        if lo == 0.0 && axis_w.contains(&0.0) {
            lo_v = f64::NEG_INFINITY;
        }
        let hi_v = end_value(hi);
        let mut min_v = lo_v.min(hi_v);
        let mut max_v = lo_v.max(hi_v);
        let mut max_w: Option<f64> = None;
        for &ws in stat.iter().filter(|&&w| w > lo && w < hi) {
            let v = gm_db(ws);
            if v < min_v {
                min_v = v;
            }
            if v > max_v
                || (max_w.is_none() && !max_v.is_finite() && v.is_finite() && max_v == f64::NEG_INFINITY)
            {
                max_v = v;
                max_w = Some(ws * w0);
            }
        }
        if max_w.is_none() && max_v.is_finite() {
            max_w = None;
        }
        bands.push(BandGainMargins {
            from_rad_s: lo * w0,
            to_rad_s: hi * w0,
            min_gain_margin_db: min_v,
            max_gain_margin_db: max_v,
            max_gain_margin_freq_rad_s: max_w,
        });
    }
    Ok(bands)
}

/// Headline GM: the phase-crossover (or band) gain margin closest to 0 dB.
pub(super) fn headline_gain_margin(
    pc: &[PhaseCrossover],
    bands: &[BandGainMargins],
    gc: &[GainCrossover],
) -> (Option<f64>, Option<f64>) {
    let mut best: Option<(f64, f64)> = None;
    let mut consider = |gm: f64, w: f64| {
        if best.is_none_or(|(b, _)| gm.abs() < b.abs()) {
            best = Some((gm, w));
        }
    };
    for p in pc {
        consider(p.gain_margin_db, p.freq_rad_s);
    }
    for b in bands {
        if b.min_gain_margin_db <= 0.0 && b.max_gain_margin_db >= 0.0 {
            // |L| = 1 inside the band: a gain margin of exactly 0 dB, at the
            // band's first gain crossover (where L = −1).
            let w = gc
                .iter()
                .map(|g| g.freq_rad_s)
                .find(|&w| w > b.from_rad_s && w < b.to_rad_s)
                .unwrap_or(b.from_rad_s);
            consider(0.0, w);
        } else if b.min_gain_margin_db > 0.0 {
            consider(b.min_gain_margin_db, b.from_rad_s);
        } else {
            consider(b.max_gain_margin_db, b.max_gain_margin_freq_rad_s.unwrap_or(b.from_rad_s));
        }
    }
    (best.map(|b| b.0), best.map(|b| b.1))
}
