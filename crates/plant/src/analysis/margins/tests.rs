//! Tests of the margins against hand derivations, MATLAB's documented
//! examples, dense frequency grids and the stationary-point method.

use super::peaks::{peak_by_stationary_points, peak_in_x, Ratio};
use super::*;

fn tf(n: &[f64], d: &[f64]) -> TransferFunction {
    TransferFunction::new(n, d).unwrap()
}

#[test]
fn matlab_allmargin_doc_example() {
    // L = 25/(s³ + 10s² + 10s + 10). Hand derivation: phase crossover where
    // Im D(jω) = 10ω − ω³ = 0 → ω = √10; D(j√10) = 10 − 100 = −90 → GM = 90/25 = 3.6.
    let m = margins(&tf(&[25.0], &[1.0, 10.0, 10.0, 10.0])).unwrap();
    assert_eq!(m.phase_crossovers.len(), 1);
    let pc = m.phase_crossovers[0];
    assert!((pc.freq_rad_s - 10f64.sqrt()).abs() < 1e-12);
    assert!((pc.gain_margin - 3.6).abs() < 1e-12);
    // Gain crossover: |D(jω)|² = 625 → (10 − 10ω²)² + (10ω − ω³)² = 625; MATLAB prints
    // PM 29.1104° at 1.7844 rad/s, DM 0.2847 s.
    assert_eq!(m.gain_crossovers.len(), 1);
    let g = m.gain_crossovers[0];
    let w = g.freq_rad_s;
    let lhs = (10.0 - 10.0 * w * w).powi(2) + (10.0 * w - w * w * w).powi(2);
    assert!((lhs - 625.0).abs() < 1e-9);
    assert!((g.phase_margin_deg - 29.1104).abs() < 1e-4);
    assert!((g.delay_margin_s - 0.2847).abs() < 1e-4);
    assert_eq!(m.closed_loop_stability, Stability::Stable);
}

#[test]
fn axis_poles_are_not_phase_crossovers() {
    // L = 1/(s(s²+4)): D(jω) = j(4ω − ω³)... L(jω) = 1/(j ω (4 − ω²)) is imaginary
    // everywhere except at its poles: no phase crossover at all.
    let m = margins(&tf(&[1.0], &[1.0, 0.0, 4.0, 0.0])).unwrap();
    assert!(m.phase_crossovers.is_empty(), "{:?}", m.phase_crossovers);
    // (s+1)/(s²+1)/(s+2)... L = (s+3)/((s²+1)(s+2)): the pole at ω = 1 is deflated.
    let l = tf(&[1.0, 3.0], &[1.0, 2.0, 1.0, 2.0]);
    let m = margins(&l).unwrap();
    for p in &m.phase_crossovers {
        assert!((p.freq_rad_s - 1.0).abs() > 1e-3, "{:?}", p);
        let v = l.freq_response(p.freq_rad_s);
        assert!(v.im.abs() < 1e-9 * v.norm() && v.re < 0.0);
    }
}

#[test]
fn paper_plant_is_a_band() {
    let (ja, jm, g, ll, mm, k) = (0.03, 0.004, 9.81, 0.135, 0.6, 31.0);
    let mgl = mm * g * ll;
    let den = [ja * jm, 0.0, ja * k + mgl * jm + k * jm, 0.0, mgl * k];
    let l = tf(&[k], &den);
    let m = margins(&l).unwrap();
    assert!(m.marginal);
    assert_eq!(m.band_gain_margins.len(), 1, "{:?}", m.band_gain_margins);
    let [lo, hi] = m.real_negative_bands()[0];
    // Mode frequencies from the quadratic in s².
    let (a, b, c): (f64, f64, f64) = (den[0], den[2], den[4]);
    let disc = (b * b - 4.0 * a * c).sqrt();
    let w1 = ((b - disc) / (2.0 * a)).sqrt();
    let w2 = ((b + disc) / (2.0 * a)).sqrt();
    assert!((lo - w1).abs() < 1e-9 * w1 && (hi - w2).abs() < 1e-9 * w2);
    // Largest GM in the band: |G| minimal where D(jω) is most negative: ω² = b/(2a).
    let wstar = (b / (2.0 * a)).sqrt();
    let gmax = -20.0 * (k / (c - b * b / (4.0 * a))).abs().log10();
    let bg = m.band_gain_margins[0];
    assert!((bg.max_gain_margin_db - gmax).abs() < 1e-9, "{} vs {}", bg.max_gain_margin_db, gmax);
    assert!((bg.max_gain_margin_freq_rad_s.unwrap() - wstar).abs() < 1e-6 * wstar);
    assert!((gmax - 37.4).abs() < 0.05);
    // |G(jω)| = 1 ⇔ D(ω) = ±k: D = −k twice inside the band (L = −1, PM exactly 0,
    // the closed-loop poles ±j7.276 and ±j93.58) and D = +k once above ω2 (L = +1, PM 180°).
    assert_eq!(m.gain_crossovers.len(), 3);
    let dw = |w: f64| a * w.powi(4) - b * w * w + c;
    for (gc, (target, pm)) in m.gain_crossovers.iter().zip([(-k, 0.0), (-k, 0.0), (k, 180.0)]) {
        assert!((dw(gc.freq_rad_s) - target).abs() < 1e-9 * k, "{gc:?}");
        assert_eq!(gc.phase_margin_deg, pm);
    }
    assert!((m.gain_crossovers[0].freq_rad_s - 7.276).abs() < 1e-3);
    assert!(m.gain_crossovers[1].freq_rad_s < w2 && m.gain_crossovers[2].freq_rad_s > w2);
    assert_eq!(m.gain_margin_db, Some(0.0));
    assert_eq!(m.gain_margin_freq_rad_s, Some(m.gain_crossovers[0].freq_rad_s));
    assert_eq!(m.closed_loop_stability, Stability::Marginal);
}

#[test]
fn first_order_peaks_by_hand() {
    // L = 1/(s+1): S = (s+1)/(s+2), |S| rises to 1 as ω→∞ (Ms = 1 at ∞);
    // T = 1/(s+2): Mt = 1/2 at ω = 0. S − 1/2 = s/(2(s+2)) → peak 1/2 → α = 2.
    let m = margins(&tf(&[1.0], &[1.0, 1.0])).unwrap();
    assert!((m.ms.unwrap() - 1.0).abs() < 1e-12);
    assert!((m.mt.unwrap() - 0.5).abs() < 1e-12);
    assert!((m.disk_margin.unwrap().alpha - 2.0).abs() < 1e-12);
    assert!(m.gain_crossovers.is_empty() && m.phase_crossovers.is_empty());
}

#[test]
fn negative_dc_is_a_phase_crossover_at_zero() {
    // L = −0.5/(s+1): L(0) = −0.5 → GM = 2 (6.02 dB) at ω = 0.
    let m = margins(&tf(&[-0.5], &[1.0, 1.0])).unwrap();
    assert_eq!(m.phase_crossovers.len(), 1);
    assert_eq!(m.phase_crossovers[0].freq_rad_s, 0.0);
    assert!((m.phase_crossovers[0].gain_margin - 2.0).abs() < 1e-15);
}

/// The level-set peak search against the plain stationary-point search
/// and a dense frequency grid, on random stable loops with lightly damped
/// modes: an attained value, never below either.
#[test]
fn peaks_match_stationary_points_and_grid() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut checked = 0;
    let mut missed_by_stationary = 0;
    let mut worst_low: f64 = 0.0;
    for _ in 0..400 {
        let modes = 1 + (rnd() * 5.0) as usize;
        let mut den = Poly::from_coeffs(vec![1.0, 0.0]);
        if rnd() < 0.5 {
            den = Poly::from_coeffs(vec![1.0, 10f64.powf(rnd() * 2.0 - 1.0)]);
        }
        for _ in 0..modes {
            let w = 10f64.powf(rnd() * 3.0 - 1.0);
            let z = 10f64.powf(-3.0 * rnd());
            den = den.mul(&Poly::from_coeffs(vec![1.0, 2.0 * z * w, w * w]));
        }
        let zero = 10f64.powf(rnd() * 2.0 - 1.0);
        let num = Poly::from_coeffs(vec![1.0, zero]).scale(10f64.powf(rnd() * 4.0 - 2.0));
        let l = TransferFunction::from_polys(num, den).unwrap();
        let Ok(cl) = stability::closed_loop(&l) else { continue };
        if cl.stability != Stability::Stable {
            continue;
        }
        let sc = Scaled::new(&l, root_scale(l.num(), l.den()));
        let dn = sc.den.add(&sc.num);
        for (num, den) in
            [(sc.den.clone(), dn.clone()), (sc.num.clone(), dn.clone()), (sc.den.sub(&sc.num), dn.scale(2.0))]
        {
            let a = even_in_x(&num.mag2_jw());
            let b = even_in_x(&den.mag2_jw());
            let lim = if num.degree() == den.degree() { (num.lead() / den.lead()).abs() } else { 0.0 };
            let ratio = Ratio { a: &a, b: &b, num: &num, den: &den };
            // |F(jω)|² by complex evaluation of the factors (an independent path
            // from the expanded polynomials in x, better conditioned).
            let f_direct = |w: f64| {
                let s = Complex64::new(0.0, w);
                (num.eval(s) / den.eval(s)).norm_sqr()
            };
            let grid =
                (0..4000).map(|i| f_direct(10f64.powf(-4.0 + 8.0 * i as f64 / 3999.0))).fold(0.0, f64::max);
            let (v_level, w_level) = peak_in_x(&ratio, lim * lim, None, &[]).unwrap();
            // Hints for the root isolation change its cost, not the peak: any
            // points, on or off the modes.
            let hints: Vec<f64> = (0..12).map(|i| 10f64.powf(-3.0 + 0.55 * i as f64)).collect();
            let (v_hinted, _) = peak_in_x(&ratio, lim * lim, None, &hints).unwrap();
            assert!((v_hinted - v_level).abs() <= 1e-9 * v_level, "{v_hinted} vs {v_level}");
            let (v_stationary, _) = peak_by_stationary_points(&ratio, lim * lim).unwrap();
            // A value f attains (checked below), and never below what the
            // stationary-point search or the grid finds. Where it is higher, the
            // stationary-point search was low (a flat peak: a′b − ab′ has a
            // near-double root there, located only to √ε).
            assert!(
                v_level >= v_stationary * (1.0 - 1e-8),
                "{l:?}: level set {v_level} at {w_level} below stationary {v_stationary}"
            );
            missed_by_stationary += usize::from(v_level > v_stationary * (1.0 + 1e-8));
            worst_low = worst_low.max((v_level / v_stationary).sqrt() - 1.0);
            // Both paths agree to the conditioning of the expanded |F|² (≈ 1e-8 at worst here).
            if w_level.is_finite() {
                let d = f_direct(w_level);
                assert!((d - v_level).abs() <= 1e-7 * v_level, "{l:?}: {d} vs {v_level} at {w_level}");
            }
            assert!(grid <= v_level * (1.0 + 1e-7), "{l:?}: grid {grid} above {v_level}");
            checked += 1;
        }
    }
    assert!(checked > 300, "only {checked} peaks checked");
    eprintln!("{checked} peaks; the stationary-point search was low on {missed_by_stationary} (worst: ‖F‖∞ {worst_low:.2e} relative)");
}

#[test]
fn peak_gain_above_by_hand() {
    // H = 1/(s² + 0.2 s + 1): |H|² = 1/((1 − x)² + 0.04 x), x = ω²; the
    // stationary point is x = 1 − 0.02 = 0.98, |H| = 1/√(0.04·0.99) (hand).
    let h = tf(&[1.0], &[1.0, 0.2, 1.0]);
    let (v, w) = peak_gain_above(&h, 0.0).unwrap();
    assert!((w - 0.98f64.sqrt()).abs() < 1e-12, "{w}");
    assert!((v - 1.0 / (0.04f64 * 0.99).sqrt()).abs() < 1e-12 * v, "{v}");
    // Above the resonance the gain falls: the peak is at the band's start.
    let (v2, w2) = peak_gain_above(&h, 2.0).unwrap();
    assert_eq!(w2, 2.0);
    assert!((v2 - 1.0 / (9.0f64 + 0.16).sqrt()).abs() < 1e-14, "{v2}");
    // A biproper high-pass: the supremum is the limit at ∞.
    let hp = tf(&[2.0, 0.0], &[1.0, 1.0]);
    let (v3, w3) = peak_gain_above(&hp, 1.0).unwrap();
    assert!(w3.is_infinite() && (v3 - 2.0).abs() < 1e-15);
}

#[test]
fn mag2_in_x_by_hand_and_against_parts() {
    // p = s² + 3s + 2: p(jω) = (2 − ω²) + 3jω → |p|² = ω⁴ + 5ω² + 4.
    let p = Poly::from_coeffs(vec![1.0, 3.0, 2.0]);
    assert_eq!(mag2_in_x(&p).coeffs(), &[1.0, 5.0, 4.0]);
    let q = Poly::from_coeffs(vec![0.3, -1.7, 2.9, 0.4, -5.0, 1.1, 0.25]);
    let (a, b) = (mag2_in_x(&q), even_in_x(&q.mag2_jw()));
    for (x, y) in a.coeffs().iter().zip(b.coeffs()) {
        assert!((x - y).abs() <= 1e-13 * y.abs().max(1.0), "{a:?} vs {b:?}");
    }
}

#[test]
fn ms_only_is_margins_without_mt_and_disk() {
    let l = tf(&[500.0], &[1.0, 1.4, 100.4, 100.0, 0.0]);
    let ms_only = MarginOptions { peaks: MarginPeaks::Ms, ..Default::default() };
    let (a, b) = (margins(&l).unwrap(), margins_opts(&l, &ms_only).unwrap());
    assert_eq!(a.gain_crossovers, b.gain_crossovers);
    assert_eq!(a.phase_crossovers, b.phase_crossovers);
    assert_eq!((a.ms, a.ms_freq_rad_s), (b.ms, b.ms_freq_rad_s));
    assert_eq!(a.closed_loop_stability, b.closed_loop_stability);
    assert!(a.mt.is_some() && b.mt.is_none() && b.disk_margin.is_none());
}

/// A |T| peak ≈ 1e-6 rad/s wide: the paper's arm (k = 31) under a PID
/// with a second-order filter from the convex design (kp ≈ 0), whose
/// closed loop keeps a pole at ζ ≈ 3.4e-7 next to the undamped pendulum
/// mode. The stationary-point search reported Mt = 1.0058 at 93.7 rad/s
/// (a 200 000-point log grid finds 1.0 too); an independent fine scan of
/// |T(jω)| by complex evaluation around the reported frequency confirms
/// the peak of 1.1823.
/// Both gain crossovers beside an undamped pole, 7e-10 relative from it
/// (the root isolation alone resolves neither: |N|² − |D|² has a
/// near-double root there). L = K/((s² + 1)(s + 1)), K = 1e-9: by hand,
/// x = ω² solves (1 − x)²(x + 1) = K², x ≈ 1 ± K/√2; the phase of L is
/// −atan ω below the pole and 180° more above it, PM 135° and −45°.
#[test]
fn crossovers_beside_a_pole_on_the_axis() {
    let k = 1e-9;
    let l = tf(&[k], &[1.0, 1.0, 1.0, 1.0]);
    let m = margins(&l).unwrap();
    let root = |x0: f64| {
        let mut x: f64 = x0;
        for _ in 0..50 {
            let f = (1.0 - x).powi(2) * (x + 1.0) - k * k;
            let df = -2.0 * (1.0 - x) * (x + 1.0) + (1.0 - x).powi(2);
            x -= f / df;
        }
        x.sqrt()
    };
    let want = [root(1.0 - k / 2f64.sqrt()), root(1.0 + k / 2f64.sqrt())];
    assert!(want[0] < 1.0 && want[1] > 1.0 && want[1] - want[0] < 2e-9);
    let got: Vec<f64> = m.gain_crossovers.iter().map(|g| g.freq_rad_s).collect();
    assert_eq!(got.len(), 2, "{got:?}");
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() <= 1e-13, "{got:?} vs {want:?}");
    }
    let pm: Vec<f64> = m.gain_crossovers.iter().map(|g| g.phase_margin_deg).collect();
    assert!((pm[0] - 135.0).abs() < 1e-4 && (pm[1] + 45.0).abs() < 1e-4, "{pm:?}");
    assert!((m.phase_margin_deg.unwrap() + 45.0).abs() < 1e-4);
}

#[test]
fn narrow_t_peak_next_to_an_undamped_mode() {
    let (ja, jm, g, ll, mm, k) = (0.03, 0.004, 9.81, 0.135, 0.6, 31.0);
    let plant = tf(&[k], &[ja * jm, 0.0, ja * k + mm * g * ll * jm + k * jm, 0.0, mm * g * ll * k]);
    let (ki, kd, wf, zf) = (1.580219, 0.067639, 10.0, 0.5);
    let w2 = wf * wf;
    let c = tf(&[kd * w2, 0.0, ki * w2], &[1.0, 2.0 * zf * wf, w2, 0.0]);
    let l = c.series(&plant);
    let m = margins(&l).unwrap();
    assert_eq!(m.closed_loop_stability, Stability::Stable);
    let (mt, w) = (m.mt.unwrap(), m.mt_freq_rad_s.unwrap());
    let t_at = |w: f64| {
        let v = l.freq_response(w);
        (v / (1.0 + v)).norm()
    };
    let scan = (-2000..=2000).map(|i| t_at(w * (1.0 + i as f64 * 1e-9))).fold(0.0, f64::max);
    assert!(scan > 1.18 && (mt - scan).abs() <= 1e-8 * scan, "Mt {mt} at {w} vs scan {scan}");
    assert!((w - 4.833485).abs() < 1e-5, "{w}");
}
