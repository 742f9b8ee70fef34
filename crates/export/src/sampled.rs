//! Stability margins of the sampled loop `Ld(z) = Cd(z)·Gd(z)` (controller
//! discretized by the chosen method, plant by ZOH, which already contains the
//! hold's half-sample delay), and the sample-time limit.
//!
//! The margins reuse the continuous kernel `plant::margins::margins` through
//! the bilinear w-transform `z = (1 + v)/(1 − v)` (v = wT/2): it maps the unit
//! circle exactly onto the imaginary v-axis (`e^{jωT}` ↔ `v = j·tan(ωT/2)`)
//! and the inside of the circle onto the left half-plane. So `Lv(v) =
//! Ld(z(v))`, obtained by polynomial substitution
//! `P(z(v))·(1 − v)^N = Σ p_k (1 + v)^k (1 − v)^{N−k}`, takes on the imaginary
//! axis exactly the values Ld takes on the unit circle: every gain and phase
//! crossover, gain and phase margin, Ms, Mt, disk margin and the closed-loop
//! stability (roots of `Dv + Nv` in the LHP ⇔ roots of `Dd + Nd` inside the
//! circle) are the discrete ones. Frequencies map back by
//! `ω = (2/T)·atan(ω_v)`; delay margins are recomputed from the physical
//! crossover frequency (seconds, = MATLAB's value in samples × T). The point
//! z = −1 (ω = π/T) is v = ∞, where the continuous kernel looks for no phase
//! crossover, so a real negative `Ld(−1)` is added as one by hand.

use crate::discrete::{DiscreteTf, DiscreteZpk};
use num_complex::Complex64;
use plant::margins::{self, Margins, PhaseCrossover};
use plant::{PlantError, Poly, TransferFunction};
use serde::Serialize;

/// `P(z(v))·(1 − v)^N` for `z = (1 + v)/(1 − v)`, descending powers of v.
pub fn w_substitute(p: &Poly, big_n: usize) -> Poly {
    let deg = p.degree();
    let plus = Poly::from_coeffs(vec![1.0, 1.0]); // 1 + v
    let minus = Poly::from_coeffs(vec![-1.0, 1.0]); // 1 − v
    let mut acc = Poly::constant(0.0);
    for (i, &c) in p.coeffs().iter().enumerate() {
        if c == 0.0 {
            continue;
        }
        let k = deg - i;
        let mut term = Poly::constant(c);
        for _ in 0..k {
            term = term.mul(&plus);
        }
        for _ in 0..(big_n - k) {
            term = term.mul(&minus);
        }
        acc = acc.add(&term);
    }
    acc
}

/// The loop in the normalized w-plane, `Lv(v) = Ld((1 + v)/(1 − v))`.
pub fn w_transform(ld: &DiscreteTf) -> Result<TransferFunction, PlantError> {
    let big_n = ld.num().degree().max(ld.den().degree());
    TransferFunction::from_polys(w_substitute(ld.num(), big_n), w_substitute(ld.den(), big_n))
}

/// `Lv(v) = Ld((1 + v)/(1 − v))` from the zero-pole-gain form (module docs):
/// each factor `z − a = ((1 + a) v − (a − 1))/(1 − v)`, so
/// `Lv = k·Π(1 + zᵢ)/Π(1 + pⱼ) · (1 − v)^{n−m} · Π(v − νᵢ)/Π(v − πⱼ)` over the
/// roots a ≠ −1 (a root at −1 contributes only its factor 2, resp. 1/2).
pub fn w_transform_zpk(ld: &DiscreteZpk) -> Result<TransferFunction, PlantError> {
    let mut k = Complex64::new(ld.gain, 0.0);
    let mut map = |roots: &[Complex64], is_pole: bool| -> Result<Vec<Complex64>, PlantError> {
        let mut out = Vec::new();
        for &a in roots {
            let f = a + 1.0;
            if f.norm() == 0.0 {
                if is_pole {
                    k /= 2.0;
                } else {
                    k *= 2.0;
                }
                continue;
            }
            if is_pole {
                k /= f;
            } else {
                k *= f;
            }
            out.push(if a == Complex64::new(1.0, 0.0) { Complex64::new(0.0, 0.0) } else { (a - 1.0) / f });
        }
        Ok(out)
    };
    let mut zeros = map(&ld.zeros, false)?;
    let poles = map(&ld.poles, true)?;
    let n = ld.poles.len();
    let m = ld.zeros.len();
    if m > n {
        return Err(PlantError::Invalid { field: "loop".into(), message: "more zeros than poles".into() });
    }
    zeros.extend(std::iter::repeat_n(Complex64::new(1.0, 0.0), n - m)); // (1 − v) = −(v − 1)
    let sign = if (n - m) % 2 == 1 { -1.0 } else { 1.0 };
    TransferFunction::from_polys(Poly::from_roots(&zeros).scale(sign * k.re), Poly::from_roots(&poles))
}

/// Physical frequency (rad/s) of a normalized w-plane frequency: `(2/T)·atan(ω_v)`.
pub fn freq_from_w(w_v: f64, ts_s: f64) -> f64 {
    2.0 / ts_s * w_v.atan()
}

/// Margins of the sampled loop, frequencies in rad/s of the physical signal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SampledMargins {
    /// Sample time, s.
    pub ts_s: f64,
    /// All margins of `Ld(e^{jωT})`, ω ∈ [0, π/T] (module docs).
    pub margins: Margins,
}

/// Margins of the sampled loop `ld` with sample time `ts_s` (module docs).
pub fn sampled_margins(ld: &DiscreteZpk, ts_s: f64) -> Result<SampledMargins, PlantError> {
    let t = ts_s;
    let lv = w_transform_zpk(ld)?;
    let mut m = margins::margins(&lv)?;
    let f = |w: f64| freq_from_w(w, t);
    for g in m.gain_crossovers.iter_mut() {
        g.freq_rad_s = f(g.freq_rad_s);
        g.delay_margin_s = margins::delay_margin_s(g.phase_margin_deg, g.freq_rad_s);
    }
    for p in m.phase_crossovers.iter_mut() {
        p.freq_rad_s = f(p.freq_rad_s);
    }
    for b in m.real_negative_bands.iter_mut() {
        *b = [f(b[0]), f(b[1])];
    }
    for b in m.band_gain_margins.iter_mut() {
        b.from_rad_s = f(b.from_rad_s);
        b.to_rad_s = f(b.to_rad_s);
        b.max_gain_margin_freq_rad_s = b.max_gain_margin_freq_rad_s.map(f);
    }
    m.gain_margin_freq_rad_s = m.gain_margin_freq_rad_s.map(f);
    m.phase_margin_freq_rad_s = m.phase_margin_freq_rad_s.map(f);
    m.ms_freq_rad_s = m.ms_freq_rad_s.map(f);
    m.mt_freq_rad_s = m.mt_freq_rad_s.map(f);
    if let Some(d) = m.disk_margin.as_mut() {
        d.freq_rad_s = f(d.freq_rad_s);
    }
    m.delay_margin_s = m.gain_crossovers.iter().map(|g| g.delay_margin_s).min_by(|a, b| a.total_cmp(b));
    // z = −1 (Nyquist): a phase crossover when Ld(−1) is finite and negative.
    let on_minus1 = |r: &Complex64| (r + 1.0).norm() == 0.0;
    if !ld.poles.iter().any(on_minus1) && !ld.zeros.iter().any(on_minus1) {
        let l = ld.eval(Complex64::new(-1.0, 0.0)).re;
        if l < 0.0 {
            let pc = PhaseCrossover {
                freq_rad_s: std::f64::consts::PI / t,
                gain_margin_db: -20.0 * l.abs().log10(),
                gain_margin: 1.0 / l.abs(),
            };
            m.phase_crossovers.push(pc);
            if m.gain_margin_db.is_none_or(|g| pc.gain_margin_db.abs() < g.abs()) {
                m.gain_margin_db = Some(pc.gain_margin_db);
                m.gain_margin_freq_rad_s = Some(pc.freq_rad_s);
            }
        }
    }
    Ok(SampledMargins { ts_s: t, margins: m })
}

/// The largest admissible sample time: `π / ω_max`, ω_max the largest
/// magnitude of any finite pole or zero of the controller and the plants
/// (sampling slower aliases that dynamics). Returns `(ts_max_s, ω_max_rad_s,
/// which system)`; `ts_max_s` is infinite when every pole and zero is at the origin.
pub fn max_sample_time(
    controller: &TransferFunction,
    plants: &[(String, TransferFunction)],
) -> Result<(f64, f64, String), PlantError> {
    let mut best = (0.0, "controller".to_string());
    let mut consider = |g: &TransferFunction, what: &str| -> Result<(), PlantError> {
        for r in g.poles()?.into_iter().chain(g.zeros()?) {
            if r.norm() > best.0 {
                best = (r.norm(), what.to_string());
            }
        }
        Ok(())
    };
    consider(controller, "controller")?;
    for (label, g) in plants {
        consider(g, &format!("plant {label}"))?;
    }
    let ts = if best.0 > 0.0 { std::f64::consts::PI / best.0 } else { f64::INFINITY };
    Ok((ts, best.0, best.1))
}

/// How far, as `|s|·Ts`, the slowest non-zero pole or zero must move a
/// discrete pole or zero from z = 1 in one sample: below 1e-12 fewer than
/// four significant digits of `z − 1 ≈ s·Ts` survive double-precision
/// rounding (ε ≈ 2.2e-16), and the sampled loop's poles, zeros and margins
/// are rounding noise.
pub const MIN_SLOWEST_STEP: f64 = 1e-12;

/// The smallest admissible sample time: `MIN_SLOWEST_STEP / ω_min`, ω_min the
/// smallest magnitude of any non-zero pole or zero of the controller and the
/// plants (see [`MIN_SLOWEST_STEP`]). Returns `(ts_min_s, ω_min_rad_s, which
/// system)`; `ts_min_s` is 0 when every pole and zero is at the origin.
pub fn min_sample_time(
    controller: &TransferFunction,
    plants: &[(String, TransferFunction)],
) -> Result<(f64, f64, String), PlantError> {
    let mut best = (f64::INFINITY, "controller".to_string());
    let mut consider = |g: &TransferFunction, what: &str| -> Result<(), PlantError> {
        for r in g.poles()?.into_iter().chain(g.zeros()?) {
            if r.norm() > 0.0 && r.norm() < best.0 {
                best = (r.norm(), what.to_string());
            }
        }
        Ok(())
    };
    consider(controller, "controller")?;
    for (label, g) in plants {
        consider(g, &format!("plant {label}"))?;
    }
    if best.0.is_finite() {
        Ok((MIN_SLOWEST_STEP / best.0, best.0, best.1))
    } else {
        Ok((0.0, 0.0, best.1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discrete::{tustin, zoh};

    #[test]
    fn w_substitution_maps_the_unit_circle_to_the_axis() {
        let ld =
            DiscreteTf::new(Poly::from_coeffs(vec![0.2, 0.1]), Poly::from_coeffs(vec![1.0, -1.5, 0.7]), 0.01)
                .unwrap();
        let lv = w_transform(&ld).unwrap();
        for k in 1..50 {
            let w = k as f64 / 50.0 * std::f64::consts::PI / 0.01;
            let wv = (w * 0.01 / 2.0).tan();
            let (a, b) = (lv.freq_response(wv), ld.freq_response(w));
            assert!((a - b).norm() < 1e-12 * b.norm(), "{a} vs {b}");
            assert!((freq_from_w(wv, 0.01) - w).abs() < 1e-12 * w);
        }
    }

    /// Dense scan of Ld(e^{jωT}) for |Ld| = 1 and Im Ld = 0 (Re < 0), refined by bisection.
    fn dense_crossings(zpk: &DiscreteZpk, t: f64) -> (Vec<(f64, f64)>, Vec<(f64, f64)>) {
        struct Ld<'a>(&'a DiscreteZpk, f64);
        impl Ld<'_> {
            fn freq_response(&self, w: f64) -> Complex64 {
                self.0.freq_response(w, self.1)
            }
        }
        let ld = Ld(zpk, t);
        let n = 200_000;
        let wn = std::f64::consts::PI / t;
        let grid: Vec<f64> = (1..n).map(|k| wn * k as f64 / n as f64).collect();
        let bisect = |mut a: f64, mut b: f64, f: &dyn Fn(f64) -> f64| {
            let fa0 = f(a);
            for _ in 0..100 {
                let mid = 0.5 * (a + b);
                if (f(mid) > 0.0) == (fa0 > 0.0) {
                    a = mid;
                } else {
                    b = mid;
                }
            }
            0.5 * (a + b)
        };
        let mag = |w: f64| ld.freq_response(w).norm().ln();
        let im = |w: f64| ld.freq_response(w).im;
        let (mut gc, mut pc) = (vec![], vec![]);
        for win in grid.windows(2) {
            let (a, b) = (win[0], win[1]);
            if (mag(a) > 0.0) != (mag(b) > 0.0) {
                let w = bisect(a, b, &mag);
                gc.push((w, 180.0 + ld.freq_response(w).arg().to_degrees()));
            }
            if (im(a) > 0.0) != (im(b) > 0.0) {
                let w = bisect(a, b, &im);
                let l = ld.freq_response(w);
                if l.re < 0.0 && l.norm() < 1e6 {
                    pc.push((w, -20.0 * l.norm().log10()));
                }
            }
        }
        (gc, pc)
    }

    #[test]
    fn sampled_margins_match_a_dense_scan() {
        let c = TransferFunction::new(
            &[220.53513857270832, 23.83468288071025, 5078.241748195495],
            &[1.0, 87.41055053689185, 1718.1934781890925, 0.0],
        )
        .unwrap();
        let g = TransferFunction::new(&[31.0], &[0.00012, 0.0, 1.05717844, 0.2, 24.63291]).unwrap();
        let t = 0.004;
        for cd in [tustin(&c, t, None).unwrap(), zoh(&c, t).unwrap()] {
            let ld = cd.zpk.series(&zoh(&g, t).unwrap().zpk);
            let sm = sampled_margins(&ld, t).unwrap();
            let (gc, pc) = dense_crossings(&ld, t);
            // The polynomial substitution gives the same loop, to the digits it keeps
            // (expanded polynomials lose ~6 near z = 1 at this sample rate).
            let lp = w_transform(&cd.tf.series(&zoh(&g, t).unwrap().tf)).unwrap();
            let lz = w_transform_zpk(&ld).unwrap();
            for wv in [0.01, 0.1, 0.5, 2.0] {
                let (a, b) = (lp.freq_response(wv), lz.freq_response(wv));
                assert!((a - b).norm() < 1e-5 * b.norm(), "{a} vs {b}");
            }
            assert_eq!(
                gc.len(),
                sm.margins.gain_crossovers.len(),
                "{gc:?} vs {:?}",
                sm.margins.gain_crossovers
            );
            for ((w, pm), g) in gc.iter().zip(&sm.margins.gain_crossovers) {
                assert!((w - g.freq_rad_s).abs() < 1e-9 * w, "{w} vs {}", g.freq_rad_s);
                assert!(
                    (margins::wrap_deg(*pm) - g.phase_margin_deg).abs() < 1e-7,
                    "{pm} vs {}",
                    g.phase_margin_deg
                );
            }
            assert_eq!(
                pc.len(),
                sm.margins.phase_crossovers.len(),
                "{pc:?} vs {:?}",
                sm.margins.phase_crossovers
            );
            for ((w, gm), p) in pc.iter().zip(&sm.margins.phase_crossovers) {
                assert!((w - p.freq_rad_s).abs() < 1e-9 * w);
                assert!((gm - p.gain_margin_db).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn nyquist_phase_crossover_is_added() {
        // Ld = −0.5/(z + 0.2)... at z = −1: −0.5/−0.8 > 0; use 0.5/(z + 0.2) → Ld(−1) = −0.625.
        let ld = DiscreteZpk { zeros: vec![], poles: vec![Complex64::new(-0.2, 0.0)], gain: 0.5 };
        let sm = sampled_margins(&ld, 0.1).unwrap();
        let last = sm.margins.phase_crossovers.last().unwrap();
        assert!((last.freq_rad_s - std::f64::consts::PI / 0.1).abs() < 1e-12);
        assert!((last.gain_margin - 1.6).abs() < 1e-12);
        assert_eq!(sm.margins.gain_margin_db, Some(last.gain_margin_db));
    }

    #[test]
    fn sample_time_limit_from_fastest_dynamics() {
        let c = TransferFunction::new(&[1.0, 1.0], &[1.0, 20.0, 0.0]).unwrap();
        let g = TransferFunction::new(&[1.0], &[1.0, 0.0, 2500.0]).unwrap();
        let (ts, w, what) = max_sample_time(&c, &[("k".into(), g)]).unwrap();
        assert!((w - 50.0).abs() < 1e-12 && what == "plant k");
        assert!((ts - std::f64::consts::PI / 50.0).abs() < 1e-15);
    }
}
