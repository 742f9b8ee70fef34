//! Hardening: numerical stress against independent values (hand-derived, or
//! the loop evaluated in factored form, which does not suffer the
//! coefficient-expansion error the kernels see). Each test states its
//! tolerance; flexloop must meet it or return an error / explicit flag —
//! never a silently wrong number. Measured errors are printed (run with
//! `--nocapture`) and summarized in the comments.
//!
//! Where accuracy degrades (measured on this build; see each test):
//! * repeated poles of multiplicity m: pole positions lose digits as
//!   ε^(1/m) (m = 5: ~1e-3 relative), as for any root finder on expanded
//!   coefficients; margins (computed from crossing polynomials, not from
//!   the poles) stay at ~1e-12.
//! * near-cancelling pole–zero pairs: margins are those of the cancelled
//!   loop to O(ε), as they should be; nothing degrades.
//! * 20th-order loops: crossings are still found to ~1e-10 relative.
//! * nearly undamped modes: right to 1e-6 for ζ ≥ 1e-3; for ζ ≤ 1e-4 the
//!   step metrics are silently wrong (BUG, `bug_nearly_undamped_modes_silently_wrong`).

use crate::support::rel;

use plant::margins;
use plant::step_info;
use plant::{closed_loop, Stability};
use plant::{Complex64, Poly, TransferFunction};

fn tf(n: &[f64], d: &[f64]) -> TransferFunction {
    TransferFunction::new(n, d).unwrap()
}

/// A loop in factored form: gain·Π(s − zᵢ)/Π(s − pᵢ), evaluated factor by factor.
/// Crossings found on a grid: (frequency rad/s, value there).
type Crossings = Vec<(f64, f64)>;

struct Factored {
    gain: f64,
    zeros: Vec<Complex64>,
    poles: Vec<Complex64>,
}

impl Factored {
    fn eval(&self, w: f64) -> Complex64 {
        let s = Complex64::new(0.0, w);
        let mut v = Complex64::new(self.gain, 0.0);
        for z in &self.zeros {
            v *= s - z;
        }
        for p in &self.poles {
            v /= s - p;
        }
        v
    }
    fn tf(&self) -> TransferFunction {
        TransferFunction::from_polys(
            Poly::from_roots(&self.zeros).scale(self.gain),
            Poly::from_roots(&self.poles),
        )
        .unwrap()
    }
    /// Gain crossovers and phase crossovers by a dense log grid + bisection on the factored form.
    fn crossings(&self, lo: f64, hi: f64, n: usize) -> (Crossings, Crossings) {
        let w = |i: usize| 10f64.powf(lo + (hi - lo) * i as f64 / n as f64);
        let bis = |mut a: f64, mut b: f64, f: &dyn Fn(f64) -> f64| {
            let sa = f(a) > 0.0;
            for _ in 0..200 {
                let m = (a * b).sqrt();
                if (f(m) > 0.0) == sa {
                    a = m
                } else {
                    b = m
                }
            }
            (a * b).sqrt()
        };
        let mag = |w: f64| self.eval(w).norm().ln();
        let im = |w: f64| self.eval(w).im;
        let (mut gc, mut pc) = (vec![], vec![]);
        for i in 0..n {
            let (a, b) = (w(i), w(i + 1));
            if (mag(a) > 0.0) != (mag(b) > 0.0) {
                let x = bis(a, b, &mag);
                let pm = (180.0 + self.eval(x).arg().to_degrees()).rem_euclid(360.0);
                gc.push((x, if pm > 180.0 { pm - 360.0 } else { pm }));
            }
            if (im(a) > 0.0) != (im(b) > 0.0) {
                let x = bis(a, b, &im);
                let v = self.eval(x);
                if v.re < 0.0 && v.im.abs() < 1e-6 * v.norm() {
                    pc.push((x, -20.0 * v.norm().log10()));
                }
            }
        }
        (gc, pc)
    }
}

/// Compare flexloop's crossings with the factored-form reference; returns the worst relative errors.
fn compare_crossings(f: &Factored, lo: f64, hi: f64, what: &str) -> (f64, f64) {
    let m = margins(&f.tf()).unwrap_or_else(|e| panic!("{what}: {e}"));
    let (gc, pc) = f.crossings(lo, hi, 20_000);
    assert_eq!(
        m.gain_crossovers.len(),
        gc.len(),
        "{what}: gain crossovers {:?} vs reference {gc:?}",
        m.gain_crossovers
    );
    assert_eq!(
        m.phase_crossovers.len(),
        pc.len(),
        "{what}: phase crossovers {:?} vs reference {pc:?}",
        m.phase_crossovers
    );
    let mut ew: f64 = 0.0;
    let mut em: f64 = 0.0;
    for (g, (w, pm)) in m.gain_crossovers.iter().zip(&gc) {
        ew = ew.max(rel(g.freq_rad_s, *w));
        em = em.max((g.phase_margin_deg - pm).abs());
    }
    for (p, (w, gm)) in m.phase_crossovers.iter().zip(&pc) {
        ew = ew.max(rel(p.freq_rad_s, *w));
        em = em.max((p.gain_margin_db - gm).abs());
    }
    eprintln!("{what}: worst crossing-frequency rel. error {ew:.2e}, worst PM°/GM dB abs. error {em:.2e}");
    (ew, em)
}

#[test]
fn near_cancelling_pole_zero_pairs() {
    // L = 5 (s + 1 + ε)/((s + 1)(s + 2)(s + 3)): margins → those of 5/((s+2)(s+3)) as ε → 0,
    // and the factored reference gives them exactly for each ε.
    for eps in [1e-3, 1e-6, 1e-9, 1e-12] {
        let f = Factored {
            gain: 30.0,
            zeros: vec![Complex64::new(-1.0 - eps, 0.0)],
            poles: vec![Complex64::new(-1.0, 0.0), Complex64::new(-2.0, 0.0), Complex64::new(-3.0, 0.0)],
        };
        let (ew, em) = compare_crossings(&f, -3.0, 3.0, &format!("cancel ε={eps:e}"));
        assert!(ew < 1e-8 && em < 1e-6, "ε = {eps}: {ew} {em}");
        // The cancelled mode stays in D + N (no implicit cancellation): a pole near −1.
        let cl = closed_loop(&f.tf()).unwrap();
        assert_eq!(cl.stability, Stability::Stable);
        let near = cl.poles.iter().map(|p| (p + 1.0).norm()).fold(f64::INFINITY, f64::min);
        assert!(near < 10.0 * eps + 1e-12, "ε = {eps}: nearest closed-loop pole to −1 is {near} away");
    }
    // Exact cancellation of an unstable pole: L = (s − 1)/((s − 1)(s + 2)) — closed loop keeps s = 1.
    let l = tf(&[1.0, -1.0], &[1.0, 1.0, -2.0]);
    assert_eq!(closed_loop(&l).unwrap().stability, Stability::Unstable);
}

#[test]
fn repeated_poles_multiplicity_3_to_5() {
    for m in 3..=5usize {
        let k = 2.0f64;
        // L = k/(s + 1)^m. Phase crossover at ω = tan(π/m) with |L| = k cos(π/m)^m;
        // gain crossover at ω = √(k^(2/m) − 1) with PM = 180° − m·atan ω.
        let den = Poly::from_roots(&vec![Complex64::new(-1.0, 0.0); m]);
        let l = TransferFunction::from_polys(Poly::constant(k), den.clone()).unwrap();
        let mg = margins(&l).unwrap();
        let wp = (std::f64::consts::PI / m as f64).tan();
        let gm = -20.0 * (k * (std::f64::consts::PI / m as f64).cos().powi(m as i32)).log10();
        let wg = (k.powf(2.0 / m as f64) - 1.0).sqrt();
        let pm = 180.0 - m as f64 * wg.atan().to_degrees();
        assert_eq!(mg.phase_crossovers.len(), 1, "m = {m}: {:?}", mg.phase_crossovers);
        assert_eq!(mg.gain_crossovers.len(), 1, "m = {m}");
        let (e1, e2) =
            (rel(mg.phase_crossovers[0].freq_rad_s, wp), (mg.phase_crossovers[0].gain_margin_db - gm).abs());
        let (e3, e4) =
            (rel(mg.gain_crossovers[0].freq_rad_s, wg), (mg.gain_crossovers[0].phase_margin_deg - pm).abs());
        eprintln!("(s+1)^{m}: ωp rel {e1:.1e}, GM dB {e2:.1e}, ωg rel {e3:.1e}, PM° {e4:.1e}");
        assert!(e1 < 1e-10 && e2 < 1e-9 && e3 < 1e-10 && e4 < 1e-8, "m = {m}: {e1} {e2} {e3} {e4}");
        // Poles of (s+1)^m: a root finder on expanded coefficients is accurate to ~ε^(1/m).
        let poles = l.poles().unwrap();
        let worst = poles.iter().map(|p| (p + 1.0).norm()).fold(0.0, f64::max);
        eprintln!(
            "(s+1)^{m}: worst pole error {worst:.1e} (ε^(1/m) = {:.1e})",
            f64::EPSILON.powf(1.0 / m as f64)
        );
        assert!(worst < 20.0 * f64::EPSILON.powf(1.0 / m as f64), "m = {m}: pole error {worst}");
        assert_eq!(plant::classify(&poles), Stability::Stable);
    }
    // Step of 1/(s+1)³: y = 1 − e^{−t}(1 + t + t²/2); settling where e^{−t}(1 + t + t²/2) = 0.02.
    let g =
        TransferFunction::from_polys(Poly::constant(1.0), Poly::from_roots(&[Complex64::new(-1.0, 0.0); 3]))
            .unwrap();
    let si = step_info(&g).unwrap();
    let env = |t: f64| (-t).exp() * (1.0 + t + t * t / 2.0);
    let (mut a, mut b) = (1.0, 20.0);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if env(m) > 0.02 {
            a = m
        } else {
            b = m
        }
    }
    let ts = 0.5 * (a + b);
    let got = si.settling_time_s.expect("settles");
    eprintln!("1/(s+1)^3: settling {got} vs {ts} (rel {:.1e})", rel(got, ts));
    assert!(rel(got, ts) < 1e-8, "settling {got} vs exact {ts}");
    assert_eq!(si.overshoot_pct, Some(0.0));
}

#[test]
fn twentieth_order_loop() {
    // Ten lightly damped pairs spread over 0.3 … 300 rad/s (ζ = 0.05 … 0.5), gain 0.5.
    let mut poles = Vec::new();
    for i in 0..10 {
        let w = 0.3 * 10f64.powf(3.0 * i as f64 / 9.0);
        let z = 0.05 + 0.05 * i as f64;
        poles.push(Complex64::new(-z * w, w * (1.0 - z * z).sqrt()));
        poles.push(Complex64::new(-z * w, -w * (1.0 - z * z).sqrt()));
    }
    // DC gain of Π 1/(s − p) is 1/Π|p|²; normalize so |L(0)| = 3.
    let dc: f64 = poles.iter().map(|p| p.norm()).product();
    let zeros: Vec<Complex64> = (0..6).map(|i| Complex64::new(-3f64.powi(i), 0.0)).collect();
    let zprod: f64 = zeros.iter().map(|z| z.norm()).product();
    let f = Factored { gain: 3.0 * dc / zprod, zeros, poles };
    let l = f.tf();
    assert_eq!(l.order(), 20);
    let (ew, em) = compare_crossings(&f, -3.0, 4.0, "20th order");
    assert!(ew < 1e-7 && em < 1e-5, "{ew} {em}");
    // Closed-loop poles satisfy the characteristic polynomial to relative accuracy.
    let cl = closed_loop(&l).unwrap();
    let p = l.den().add(l.num());
    for z in &cl.poles {
        let scale: f64 =
            p.coeffs().iter().rev().enumerate().map(|(i, c)| c.abs() * z.norm().powi(i as i32)).sum();
        assert!(p.eval(*z).norm() <= 1e-10 * scale, "residual at {z}");
    }
}

#[test]
fn time_constants_from_1e_minus_4_to_1e4_seconds() {
    // G = 1/((1e-4 s + 1)(s + 1)(1e4 s + 1)): poles −1e4, −1, −1e-4 (eight decades apart).
    let g = tf(
        &[1.0],
        Poly::from_coeffs(vec![1e-4, 1.0])
            .mul(&Poly::from_coeffs(vec![1.0, 1.0]))
            .mul(&Poly::from_coeffs(vec![1e4, 1.0]))
            .coeffs(),
    );
    let mut poles = g.poles().unwrap();
    poles.sort_by(|a, b| a.re.total_cmp(&b.re));
    for (p, want) in poles.iter().zip([-1e4, -1.0, -1e-4]) {
        eprintln!("pole {p} vs {want}: rel {:.1e}", rel(p.re, want));
        assert!(rel(p.re, want) < 1e-12 && p.im == 0.0, "{p} vs {want}");
    }
    // Step: dominated by the 1e4 s time constant. Independent: partial fractions
    // y = 1 + Σ rᵢ e^{pᵢ t}/pᵢ… computed from the factored residues; settling by bisection.
    let ps = [-1e4f64, -1.0, -1e-4];
    let k = 1.0 / (1e-4 * 1e4); // G = k / Π(s − pᵢ)
    let resid: Vec<f64> = ps
        .iter()
        .enumerate()
        .map(|(i, &p)| {
            k / (p * ps.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, &q)| p - q).product::<f64>())
        })
        .collect();
    let err = |t: f64| -> f64 { ps.iter().zip(&resid).map(|(p, r)| r * (p * t).exp()).sum::<f64>() };
    // The error is monotone after the fast modes die: last exit of |err| > 0.02.
    let (mut a, mut b) = (1.0, 1e6);
    for _ in 0..300 {
        let m = 0.5 * (a + b);
        if err(m).abs() > 0.02 {
            a = m
        } else {
            b = m
        }
    }
    let ts = 0.5 * (a + b);
    let si = step_info(&g).unwrap();
    let got = si.settling_time_s.expect("settles");
    eprintln!("stiff step: settling {got} vs {ts} (rel {:.1e})", rel(got, ts));
    assert!(rel(got, ts) < 1e-6, "settling {got} vs {ts}");
    assert_eq!(si.final_value, Some(1.0));
    // Margins of 1e3·G (gain crossover between the slow and middle poles).
    let f = Factored {
        gain: 1e3 * k,
        zeros: vec![],
        poles: ps.iter().map(|&p| Complex64::new(p, 0.0)).collect(),
    };
    let (ew, em) = compare_crossings(&f, -6.0, 6.0, "stiff loop");
    assert!(ew < 1e-8 && em < 1e-6, "{ew} {em}");
}

#[test]
fn undamped_modes_are_flagged() {
    // G = 1/(s² + 1): marginal, never settles — a flag, not a number.
    let g = tf(&[1.0], &[1.0, 0.0, 1.0]);
    let si = step_info(&g).unwrap();
    assert!(!si.settles && si.settling_time_s.is_none());
    assert!(si.not_settling_reason.as_deref().unwrap_or("").contains('1'), "{:?}", si.not_settling_reason);
    // Peak of 1 − cos t is 2 (overshoot 100 %) over the horizon.
    assert!((si.peak.unwrap() - 2.0).abs() < 1e-9, "{:?}", si.peak);
    assert!((si.overshoot_pct.unwrap() - 100.0).abs() < 1e-7);
    // Loop L = 1/(s² + 1) under feedback: s² + 2 — marginal.
    let m = margins(&g).unwrap();
    assert!(m.marginal);
    assert_eq!(m.closed_loop_stability, Stability::Marginal);
}

/// Exact 2 % settling time and overshoot of G = 1/(s² + 2ζ s + 1):
/// y − 1 = −e^{−ζt}(cos ω_d t + ζ/ω_d · sin ω_d t). The last exit from the band lies
/// within half a period before the envelope crossing t_env = ln(50/ω_d)/ζ; it is
/// found by a fine backward scan from t_env and bisection.
fn second_order_exact(zeta: f64) -> (f64, f64) {
    let wd = (1.0 - zeta * zeta).sqrt();
    let e = |t: f64| ((-zeta * t).exp() * ((wd * t).cos() + zeta / wd * (wd * t).sin())).abs() - 0.02;
    let t_env = (50.0 / wd).ln() / zeta;
    let h = 1e-3;
    let mut t = t_env + 1.0;
    while e(t) <= 0.0 {
        t -= h;
    }
    let (mut a, mut b) = (t, t + h);
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if e(m) > 0.0 {
            a = m
        } else {
            b = m
        }
    }
    (0.5 * (a + b), 100.0 * (-std::f64::consts::PI * zeta / wd).exp())
}

fn check_nearly_undamped(zeta: f64) -> Result<(), String> {
    let g = tf(&[1.0], &[1.0, 2.0 * zeta, 1.0]);
    let si = step_info(&g).map_err(|e| format!("ζ = {zeta}: error {e}"))?;
    let (ts, os) = second_order_exact(zeta);
    eprintln!(
        "ζ = {zeta:e}: settling {:?} (exact {ts:.9e}), overshoot {:?} (exact {os:.9}), horizon {:.3e}",
        si.settling_time_s, si.overshoot_pct, si.horizon_s
    );
    match si.settling_time_s {
        Some(t) if rel(t, ts) > 1e-6 => {
            return Err(format!("ζ = {zeta}: settling {t} vs exact {ts} (rel {:.1e})", rel(t, ts)))
        }
        None if si.not_settling_reason.is_none() => {
            return Err(format!("ζ = {zeta}: no settling time and no reason"))
        }
        _ => {}
    }
    if let Some(o) = si.overshoot_pct {
        if rel(o, os) > 1e-6 {
            return Err(format!("ζ = {zeta}: overshoot {o} % vs exact {os} %"));
        }
    }
    Ok(())
}

/// Lightly damped (ζ = 1e-2, 1e-3): settling and overshoot right to 1e-6 relative.
#[test]
fn nearly_undamped_modes() {
    for zeta in [1e-1, 1e-2, 1e-3] {
        check_nearly_undamped(zeta).unwrap();
    }
}

/// Accuracy degrades here: for ζ ≤ 1e-4 the horizon (≈ 2·t_env = 7.8e4 s at ζ = 1e-4)
/// needs more than MAX_INTERVALS = 20 000 samples at 16 per period, the grid is
/// capped, and the metrics come out silently wrong (measured at ζ = 1e-4:
/// settling 39106.6 s vs exact 39119.1 s; overshoot 99.9058 % vs 99.9686 %,
/// the value at the *second* peak t = 3π — the first peak at t = π is missed).
#[test]
fn bug_nearly_undamped_modes_silently_wrong() {
    let bad: Vec<String> =
        [1e-4, 1e-5, 1e-6].into_iter().filter_map(|z| check_nearly_undamped(z).err()).collect();
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn integrators_and_double_integrators() {
    // L = k/s: gain crossover at ω = k, PM = 90°, delay margin (π/2)/k; no phase crossover.
    for k in [1e-3, 1.0, 1e3] {
        let m = margins(&tf(&[k], &[1.0, 0.0])).unwrap();
        assert_eq!(m.gain_crossovers.len(), 1);
        assert!(rel(m.gain_crossovers[0].freq_rad_s, k) < 1e-12);
        assert!((m.gain_crossovers[0].phase_margin_deg - 90.0).abs() < 1e-9);
        assert!(m.phase_crossovers.is_empty());
        assert_eq!(m.closed_loop_stability, Stability::Stable);
    }
    // Open-loop step of an integrator: no final value, flagged.
    let si = step_info(&tf(&[1.0], &[1.0, 0.0])).unwrap();
    assert!(si.final_value.is_none() && !si.settles && si.not_settling_reason.is_some(), "{si:?}");
    // L = k/s²: |L| = 1 at ω = √k with L = −1 (PM 0°); closed loop s² + k marginal.
    let m = margins(&tf(&[4.0], &[1.0, 0.0, 0.0])).unwrap();
    assert!(m.marginal, "{m:?}");
    assert_eq!(m.closed_loop_stability, Stability::Marginal);
    for g in &m.gain_crossovers {
        assert!(rel(g.freq_rad_s, 2.0) < 1e-12 && g.phase_margin_deg.abs() < 1e-9, "{g:?}");
    }
    // L = k(s + a)/s²: PM = atan(ω/a) at |L| = 1, ω⁴ = k²(ω² + a²).
    let (k, a): (f64, f64) = (10.0, 1.0);
    let w2 = (k * k + (k.powi(4) + 4.0 * k * k * a * a).sqrt()) / 2.0;
    let wg = w2.sqrt();
    let m = margins(&tf(&[k, k * a], &[1.0, 0.0, 0.0])).unwrap();
    assert_eq!(m.gain_crossovers.len(), 1, "{m:?}");
    assert!(rel(m.gain_crossovers[0].freq_rad_s, wg) < 1e-12);
    assert!((m.gain_crossovers[0].phase_margin_deg - (wg / a).atan().to_degrees()).abs() < 1e-9);
    assert_eq!(m.closed_loop_stability, Stability::Stable);
    // Triple integrator under feedback: s³ + 1 → unstable.
    assert_eq!(closed_loop(&tf(&[1.0], &[1.0, 0.0, 0.0, 0.0])).unwrap().stability, Stability::Unstable);
}
