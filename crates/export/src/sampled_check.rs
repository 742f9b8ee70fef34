//! Cross-checks of the sampled-loop margins of [`plant::sampled`] against
//! export's z-domain discretizations.

#[cfg(test)]
mod tests {
    use crate::discrete::{tustin, zoh, DiscreteZpk};
    use num_complex::Complex64;
    use plant::sampled::wplane::z_polys_w;
    use plant::sampled::*;
    use plant::TransferFunction;

    #[test]
    fn w_plane_maps_the_unit_circle_to_the_axis() {
        // Ld = (0.2 z + 0.1)/(z² − 1.5 z + 0.7) from its z coefficients.
        let lw = z_polys_w(&[0.2, 0.1], &[1.0, -1.5, 0.7], 0.01);
        for k in 1..50 {
            let w = k as f64 / 50.0 * std::f64::consts::PI / 0.01;
            let z = Complex64::from_polar(1.0, w * 0.01);
            let b = (0.2 * z + 0.1) / (z * z - 1.5 * z + 0.7);
            let a = lw.freq_response(w);
            assert!((a - b).norm() < 1e-12 * b.norm(), "{a} vs {b}");
            let ww = 2.0 / 0.01 * (w * 0.01 / 2.0).tan();
            assert!((freq_from_w(ww, 0.01) - w).abs() < 1e-12 * w);
        }
    }

    /// (frequency rad/s, PM ° or GM dB) pairs.
    type Crossings = Vec<(f64, f64)>;

    /// Dense scan of Ld(e^{jωT}) for |Ld| = 1 and Im Ld = 0 (Re < 0), refined by bisection.
    fn dense_crossings(zpk: &DiscreteZpk, t: f64) -> (Crossings, Crossings) {
        let ld = |w: f64| zpk.freq_response(w, t);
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
        let mag = |w: f64| ld(w).norm().ln();
        let im = |w: f64| ld(w).im;
        let (mut gc, mut pc) = (vec![], vec![]);
        for win in grid.windows(2) {
            let (a, b) = (win[0], win[1]);
            if (mag(a) > 0.0) != (mag(b) > 0.0) {
                let w = bisect(a, b, &mag);
                gc.push((w, 180.0 + ld(w).arg().to_degrees()));
            }
            if (im(a) > 0.0) != (im(b) > 0.0) {
                let w = bisect(a, b, &im);
                let l = ld(w);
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
        let gd = zoh(&g, t).unwrap();
        for cd in [tustin(&c, t, None).unwrap(), zoh(&c, t).unwrap()] {
            let ld = cd.zpk.series(&gd.zpk);
            let lw = cd.w.series(&gd.w);
            let sm = sampled_margins(&lw).unwrap();
            let (gc, pc) = dense_crossings(&ld, t);
            // The w-plane loop and the zero-pole-gain loop are the same loop.
            for k in 1..40 {
                let w = k as f64 / 40.0 * std::f64::consts::PI / t;
                let (a, b) = (lw.freq_response(w), ld.freq_response(w, t));
                assert!((a - b).norm() < 1e-9 * b.norm(), "{w}: {a} vs {b}");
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
                    (plant::wrap_deg(*pm) - g.phase_margin_deg).abs() < 1e-7,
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
        // Ld = 0.5/(z + 0.2): Ld(−1) = −0.625, gain margin 1.6 at π/T.
        let lw = z_polys_w(&[0.5], &[1.0, 0.2], 0.1);
        let sm = sampled_margins(&lw).unwrap();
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
