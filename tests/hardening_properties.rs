//! Hardening: property tests (proptest) on invariants of the margin, step and
//! closed-loop kernels, and certification checked against an independent
//! dense-grid evaluation on the paper's arm. Case counts are modest (64–128)
//! so the file runs in seconds.

use design::evaluate::certify;
use design::spec::{Objective, Requirements};
use plant::closed_loop;
use plant::margins;
use plant::{step_info, step_response};
use plant::{Complex64, Poly, TransferFunction};
use proptest::prelude::*;

/// Relative closeness.
fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-300)
}

/// Angle difference in degrees, wrapped to [0, 180].
fn ang_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// A random real polynomial from roots: `nr` real roots and `nc` complex pairs,
/// magnitudes 10^[-1, 2], real parts of sign `sign` (−1: stable).
fn poly_from(real: &[f64], pairs: &[(f64, f64)]) -> Poly {
    let mut roots: Vec<Complex64> = real.iter().map(|&r| Complex64::new(r, 0.0)).collect();
    for &(re, im) in pairs {
        roots.push(Complex64::new(re, im));
        roots.push(Complex64::new(re, -im));
    }
    Poly::from_roots(&roots)
}

fn mag() -> impl Strategy<Value = f64> {
    (-1.0f64..2.0).prop_map(|e| 10f64.powf(e))
}

/// A stable strictly proper loop with 1–5 poles and up to deg−1 zeros, and a gain.
fn stable_loop() -> impl Strategy<Value = TransferFunction> {
    (
        prop::collection::vec(mag(), 0..3),
        prop::collection::vec((mag(), mag()), 0..2),
        prop::collection::vec((mag(), any::<bool>()), 0..3),
        (-1.0f64..2.5).prop_map(|e| 10f64.powf(e)),
    )
        .prop_filter_map("need a pole", |(rp, cp, zs, k)| {
            let real: Vec<f64> = rp.iter().map(|r| -r).collect();
            let pairs: Vec<(f64, f64)> = cp.iter().map(|&(a, b)| (-a, b)).collect();
            let den = poly_from(&real, &pairs);
            if den.degree() == 0 {
                return None;
            }
            let nz = zs.len().min(den.degree() - 1);
            let zr: Vec<f64> = zs[..nz].iter().map(|&(z, s)| if s { -z } else { z }).collect();
            let num = poly_from(&zr, &[]).scale(k);
            TransferFunction::from_polys(num, den).ok()
        })
}

/// Any proper loop with poles anywhere (stable or not) in 10^[-1, 2].
fn any_loop() -> impl Strategy<Value = TransferFunction> {
    (
        prop::collection::vec((mag(), any::<bool>()), 0..3),
        prop::collection::vec((mag(), mag(), any::<bool>()), 0..2),
        prop::collection::vec((mag(), any::<bool>()), 0..3),
        (-1.0f64..2.5).prop_map(|e| 10f64.powf(e)),
    )
        .prop_filter_map("need a pole", |(rp, cp, zs, k)| {
            let real: Vec<f64> = rp.iter().map(|&(r, s)| if s { -r } else { r }).collect();
            let pairs: Vec<(f64, f64)> = cp.iter().map(|&(a, b, s)| (if s { -a } else { a }, b)).collect();
            let den = poly_from(&real, &pairs);
            if den.degree() == 0 {
                return None;
            }
            let nz = zs.len().min(den.degree() - 1);
            let zr: Vec<f64> = zs[..nz].iter().map(|&(z, s)| if s { -z } else { z }).collect();
            TransferFunction::from_polys(poly_from(&zr, &[]).scale(k), den).ok()
        })
}

fn scaled(l: &TransferFunction, c: f64) -> TransferFunction {
    TransferFunction::from_polys(l.num().scale(c), l.den().scale(c)).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, failure_persistence: None, ..ProptestConfig::default() })]

    /// Scaling num and den by the same factor changes no margin.
    #[test]
    fn common_scaling_changes_no_margin(l in any_loop(), e in -6.0f64..6.0, neg in any::<bool>()) {
        let c = if neg { -1.0 } else { 1.0 } * 10f64.powf(e);
        let (Ok(a), Ok(b)) = (margins(&l), margins(&scaled(&l, c))) else { return Ok(()) };
        prop_assert_eq!(a.gain_crossovers.len(), b.gain_crossovers.len(), "{} vs ×{}", l, c);
        prop_assert_eq!(a.phase_crossovers.len(), b.phase_crossovers.len(), "{} vs ×{}", l, c);
        for (x, y) in a.gain_crossovers.iter().zip(&b.gain_crossovers) {
            prop_assert!(close(x.freq_rad_s, y.freq_rad_s, 1e-9), "{x:?} {y:?}");
            prop_assert!(ang_diff(x.phase_margin_deg, y.phase_margin_deg) < 1e-7, "{x:?} {y:?}");
        }
        for (x, y) in a.phase_crossovers.iter().zip(&b.phase_crossovers) {
            prop_assert!(close(x.freq_rad_s, y.freq_rad_s, 1e-9) || (x.freq_rad_s - y.freq_rad_s).abs() < 1e-12, "{x:?} {y:?}");
            prop_assert!((x.gain_margin_db - y.gain_margin_db).abs() < 1e-7, "{x:?} {y:?}");
        }
        prop_assert_eq!(a.closed_loop_stability, b.closed_loop_stability);
    }

    /// Scaling the loop gain by K shifts every phase-crossover GM by −20·log10 K
    /// and leaves the phase-crossover frequencies in place.
    #[test]
    fn loop_gain_shifts_gain_margins(l in any_loop(), e in -2.0f64..2.0) {
        let k = 10f64.powf(e);
        let (Ok(a), Ok(b)) = (margins(&l), margins(&l.scale(k).unwrap())) else { return Ok(()) };
        prop_assert_eq!(a.phase_crossovers.len(), b.phase_crossovers.len(), "{} ×{}", l, k);
        for (x, y) in a.phase_crossovers.iter().zip(&b.phase_crossovers) {
            prop_assert!(close(x.freq_rad_s, y.freq_rad_s, 1e-8) || (x.freq_rad_s - y.freq_rad_s).abs() < 1e-12, "{x:?} {y:?}");
            let shift = y.gain_margin_db - x.gain_margin_db;
            prop_assert!((shift + 20.0 * k.log10()).abs() < 1e-7 * (1.0 + x.gain_margin_db.abs()), "shift {shift} for K = {k}: {x:?} {y:?}");
        }
    }

    /// |L| = 1 at every reported gain crossover; Im L = 0 and Re L < 0 at every phase crossover.
    #[test]
    fn crossovers_satisfy_their_definitions(l in any_loop()) {
        let Ok(m) = margins(&l) else { return Ok(()) };
        for g in &m.gain_crossovers {
            let v = l.freq_response(g.freq_rad_s);
            prop_assert!((v.norm() - 1.0).abs() < 1e-7, "|L(j{})| = {} for {}", g.freq_rad_s, v.norm(), l);
            let pm = (180.0 + v.arg().to_degrees()).rem_euclid(360.0);
            prop_assert!(ang_diff(pm, g.phase_margin_deg) < 1e-6, "{g:?} vs {pm}");
        }
        for p in &m.phase_crossovers {
            let v = l.freq_response(p.freq_rad_s);
            prop_assert!(v.im.abs() <= 1e-7 * v.norm(), "Im L(j{}) = {} (|L| {}) for {}", p.freq_rad_s, v.im, v.norm(), l);
            prop_assert!(v.re < 0.0, "Re L(j{}) = {} for {}", p.freq_rad_s, v.re, l);
            prop_assert!(close(p.gain_margin, 1.0 / v.norm(), 1e-7), "{p:?} vs {}", 1.0 / v.norm());
        }
    }

    /// Closed-loop poles are roots of den + num: |P(p)| small relative to Σ|cᵢ||p|ⁱ.
    #[test]
    fn closed_loop_poles_are_roots_of_the_characteristic_polynomial(l in any_loop()) {
        let Ok(cl) = closed_loop(&l) else { return Ok(()) };
        let p = l.den().add(l.num());
        prop_assert_eq!(cl.poles.len(), p.degree());
        for z in &cl.poles {
            let v = p.eval(*z).norm();
            let scale: f64 = p.coeffs().iter().rev().enumerate().map(|(i, c)| c.abs() * z.norm().powi(i as i32)).sum();
            prop_assert!(v <= 1e-9 * scale, "|P({z})| = {v}, scale {scale}, P = {:?}", p.coeffs());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// The step response of a stable system ends at the DC gain.
    #[test]
    fn step_final_value_is_the_dc_gain(g in stable_loop()) {
        let si = step_info(&g).unwrap();
        let dc = g.dc_gain();
        prop_assert!(si.settles);
        prop_assert_eq!(si.final_value, Some(dc));
        let r = step_response(&g, None, None).unwrap();
        let last = *r.output.last().unwrap();
        // The horizon is chosen where the modal envelope is within the 2 % band.
        prop_assert!((last - dc).abs() <= 0.021 * dc.abs().max(1e-300) + 1e-12, "y(T) = {last}, G(0) = {dc}, T = {} for {}", r.time_s.last().unwrap(), g);
    }
}

// ---------------------------------------------------------------- certification vs an independent grid

/// The paper's arm, Table 1.
fn arm(k: f64) -> TransferFunction {
    let (ja, jm, g, l, m) = (0.03, 0.004, 9.81, 0.135, 0.6);
    TransferFunction::new(&[k], &[ja * jm, 0.0, ja * k + m * g * l * jm + k * jm, 0.0, m * g * l * k])
        .unwrap()
}

/// PID2: (Kp + Ki/s + Kd s)/(s²/ωf² + 2ζ s/ωf + 1).
fn pid2(kp: f64, ki: f64, kd: f64, wf: f64, z: f64) -> TransferFunction {
    let w2 = wf * wf;
    TransferFunction::new(&[kd * w2, kp * w2, ki * w2], &[1.0, 2.0 * z * wf, w2, 0.0]).unwrap()
}

/// Routh–Hurwitz: true when every root of p is in the open left half-plane.
fn routh_stable(p: &[f64]) -> bool {
    let n = p.len() - 1;
    if p.iter().any(|c| c.signum() != p[0].signum() || *c == 0.0) {
        return false;
    }
    let mut r0: Vec<f64> = p.iter().step_by(2).copied().collect();
    let mut r1: Vec<f64> = p.iter().skip(1).step_by(2).copied().collect();
    let mut first = vec![r0[0], r1[0]];
    for _ in 2..=n {
        let mut r2 = Vec::new();
        for j in 0..r0.len().saturating_sub(1) {
            let a = r0.get(j + 1).copied().unwrap_or(0.0);
            let b = r1.get(j + 1).copied().unwrap_or(0.0);
            r2.push((r1[0] * a - r0[0] * b) / r1[0]);
        }
        if r2.is_empty() {
            r2.push(0.0);
        }
        if r2[0] == 0.0 {
            return false;
        }
        first.push(r2[0]);
        r0 = r1;
        r1 = r2;
    }
    first.iter().all(|v| v.signum() == first[0].signum())
}

/// Independent margins on a dense log grid: (worst |GM| over phase crossovers,
/// worst |PM| over gain crossovers), each crossing refined by bisection.
fn grid_margins(l: &TransferFunction) -> (Option<f64>, Option<f64>) {
    let n = 40_000;
    let (lo, hi) = (-3.0f64, 5.0f64);
    let w = |i: usize| 10f64.powf(lo + (hi - lo) * i as f64 / n as f64);
    let bisect = |mut a: f64, mut b: f64, f: &dyn Fn(f64) -> f64| {
        let fa0 = f(a);
        for _ in 0..80 {
            let m = 0.5 * (a + b);
            if (f(m) > 0.0) == (fa0 > 0.0) {
                a = m;
            } else {
                b = m;
            }
        }
        0.5 * (a + b)
    };
    let mag = |w: f64| l.freq_response(w).norm().ln();
    let im = |w: f64| l.freq_response(w).im;
    let (mut gm, mut pm): (Option<f64>, Option<f64>) = (None, None);
    for i in 0..n {
        let (a, b) = (w(i), w(i + 1));
        if (mag(a) > 0.0) != (mag(b) > 0.0) {
            let wc = bisect(a, b, &mag);
            let v = l.freq_response(wc);
            let p = (180.0 + v.arg().to_degrees()).rem_euclid(360.0);
            let p = if p > 180.0 { 360.0 - p } else { p };
            pm = Some(pm.map_or(p, |q: f64| q.min(p)));
        }
        if (im(a) > 0.0) != (im(b) > 0.0) {
            let wp = bisect(a, b, &im);
            let v = l.freq_response(wp);
            // A sign change through a pole (|L| → ∞) is not a crossover; a real one has Re L < 0.
            if v.re < 0.0 && v.im.abs() < 1e-6 * v.norm() {
                let g = (20.0 * (1.0 / v.norm()).log10()).abs();
                gm = Some(gm.map_or(g, |q: f64| q.min(g)));
            }
        }
    }
    (gm, pm)
}

fn achieved(ev: &design::evaluate::ModelEvaluation, name: &str) -> (bool, Option<f64>) {
    let c = ev.checks.iter().find(|c| c.requirement == name).unwrap_or_else(|| panic!("no check {name}"));
    (c.pass, c.achieved)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

    /// certify agrees with an independent evaluation on random PID2 controllers
    /// around a certified design for the k = 31 arm (each gain ×/÷ 3, ζ ∈ [0.3, 1]).
    #[test]
    fn certify_agrees_with_an_independent_grid(
        a in -0.48f64..0.48, b in -0.48f64..0.48, c in -0.48f64..0.48, d in -0.3f64..0.3, z in 0.3f64..1.0,
        k in prop::sample::select(vec![10.0, 20.0, 25.0, 31.0, 33.0, 55.0]),
    ) {
        let f = |e: f64| 10f64.powf(e);
        let ctrl = pid2(0.296 * f(a), 0.0397 * f(b), 0.1214 * f(c), 38.1 * f(d), z);
        let g = arm(k);
        let req = Requirements::default();
        let cert = certify(&ctrl, std::slice::from_ref(&g), &req, Objective::SettlingTime).unwrap();
        let ev = &cert.models[0];
        let l = ctrl.series(&g);
        let char_poly = l.den().add(l.num());
        let stable = routh_stable(char_poly.coeffs());
        let (st_pass, _) = achieved(ev, "closed_loop_stable");
        prop_assert_eq!(st_pass, stable, "stability: certify {} vs Routh {} for C = {}", st_pass, stable, ctrl);
        let (gm_grid, pm_grid) = grid_margins(&l);
        let (gm_pass, gm_ach) = achieved(ev, "gain_margin_db");
        let (pm_pass, pm_ach) = achieved(ev, "phase_margin_deg");
        if !stable {
            // A margin is only a margin of a stable loop: no value, and the requirement fails.
            prop_assert!(gm_ach.is_none() && !gm_pass, "GM of an unstable loop: {:?} for C = {}", gm_ach, ctrl);
            prop_assert!(pm_ach.is_none() && !pm_pass, "PM of an unstable loop: {:?} for C = {}", pm_ach, ctrl);
        } else {
            // Worst values agree (both None = no crossing).
            match (gm_ach, gm_grid) {
                (Some(x), Some(y)) => prop_assert!((x - y).abs() < 1e-3 * (1.0 + y), "GM {x} vs grid {y} for C = {ctrl}"),
                (x, y) => prop_assert_eq!(x, y, "GM presence for C = {}", ctrl),
            }
            match (pm_ach, pm_grid) {
                (Some(x), Some(y)) => prop_assert!((x - y).abs() < 1e-3 * (1.0 + y), "PM {x} vs grid {y} for C = {ctrl}"),
                (x, y) => prop_assert_eq!(x, y, "PM presence for C = {}", ctrl),
            }
            // Pass/fail agrees away from the thresholds.
            if let Some(y) = gm_grid {
                if (y - req.gain_margin_db).abs() > 0.01 {
                    prop_assert_eq!(gm_pass, y >= req.gain_margin_db);
                }
            }
            if let Some(y) = pm_grid {
                if (y - req.phase_margin_deg).abs() > 0.01 {
                    prop_assert_eq!(pm_pass, y >= req.phase_margin_deg);
                }
            }
        }
        // Certified ⇔ every check passes; for the default requirements: stable, GM, PM, integral action.
        let indep = stable
            && gm_grid.is_none_or(|y| y >= req.gain_margin_db)
            && pm_grid.is_none_or(|y| y >= req.phase_margin_deg);
        let near = gm_grid.is_some_and(|y| (y - req.gain_margin_db).abs() < 0.01)
            || pm_grid.is_some_and(|y| (y - req.phase_margin_deg).abs() < 0.01);
        if !near {
            prop_assert_eq!(cert.certified, indep, "certified {} vs independent {} for C = {}", cert.certified, indep, ctrl);
        }
    }
}
