use super::horizon::{graded_grid, Piece};
use super::step_info::{step_info_by, Path};
use super::*;
use crate::model::poly::Poly;

fn tf(num: &[f64], den: &[f64]) -> TransferFunction {
    TransferFunction::new(num, den).unwrap()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

/// Bisection on an analytic function with f(a), f(b) of opposite signs.
fn bisect(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa = f(a);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if (f(m) > 0.0) == (fa > 0.0) {
            a = m;
        } else {
            b = m;
        }
        if b - a < 1e-15 * b.abs().max(1.0) {
            break;
        }
    }
    0.5 * (a + b)
}

/// First t in (0, t_max] with f(t) ≥ 0 (fine scan then bisection).
fn first_root(f: &dyn Fn(f64) -> f64, t_max: f64) -> f64 {
    let n = 200_000;
    let dt = t_max / n as f64;
    for i in 0..n {
        let (a, b) = (i as f64 * dt, (i + 1) as f64 * dt);
        if f(b) >= 0.0 {
            return bisect(f, a, b);
        }
    }
    panic!("no root");
}

/// Last t in (0, t_max] with |e(t)| = band (fine scan backward then bisection).
fn last_exit(e: &dyn Fn(f64) -> f64, band: f64, t_max: f64) -> f64 {
    let n = 400_000;
    let dt = t_max / n as f64;
    for i in (0..n).rev() {
        let (a, b) = (i as f64 * dt, (i + 1) as f64 * dt);
        if e(a).abs() > band {
            let s = e(a).signum();
            return bisect(&|t| s * e(t) - band, a, b);
        }
    }
    0.0
}

#[test]
fn given_poles_give_the_same_step_info() {
    // A closed loop T = L/(1+L) with its poles from D + N, as the design
    // evaluation passes them: the same result as computing them, and a
    // wrong count is refused.
    let l = TransferFunction::new(&[2.0, 1.0], &[1.0, 0.6, 4.0, 0.0]).unwrap();
    let t = l.unity_feedback().unwrap();
    let poles = crate::analysis::stability::closed_loop_poles(&l).unwrap();
    let opts = StepInfoOptions::default();
    assert_eq!(step_info_with_poles(&t, &opts, &poles).unwrap(), step_info_with(&t, &opts).unwrap());
    assert!(matches!(step_info_with_poles(&t, &opts, &poles[1..]), Err(PlantError::Invalid { .. })));
}

/// The exact peak of a response decaying to 0 (a disturbance or impulse
/// response) whose largest value comes after the first horizon: y(t) =
/// A·(e^{−10t} − e^{−10.02t}) + e^{−0.1t} − e^{−0.2t}, A = 50, i.e. the step
/// response of H = s·(A·0.02·(s + 0.1)(s + 0.2) + 0.1·(s + 10)(s + 10.02)) /
/// ((s + 10)(s + 10.02)(s + 0.1)(s + 0.2)). The nearly cancelling fast pair
/// makes the band (2 % of the summed mode amplitudes, 2.04) larger than every
/// value of y, so the first horizon (≈ 0.5 s) ends long before the peak of
/// the slow pair: by hand, at t* = ln 2/0.1 = 6.9315 s, y(t*) = 1/4 (the fast
/// pair is e^{−69} there). Both evaluation paths find it when exact_peak is
/// set; without, the peak is that of the first horizon, low by less than the band.
#[test]
fn exact_peak_of_a_response_decaying_to_zero() {
    let a = 50.0;
    let fast = Poly::from_coeffs(vec![1.0, 20.02, 100.2]);
    let slow = Poly::from_coeffs(vec![1.0, 0.3, 0.02]);
    let n = slow.scale(0.02 * a).add(&fast.scale(0.1)).mul(&Poly::from_coeffs(vec![1.0, 0.0]));
    let g = TransferFunction::from_polys(n, fast.mul(&slow)).unwrap();
    assert_eq!(g.dc_gain(), 0.0);
    let t_star = std::f64::consts::LN_2 / 0.1;
    for path in [Path::Auto, Path::StateSpace] {
        let i = step_info_by(&g, &StepInfoOptions::default(), path, None).unwrap();
        let p = i.peak.unwrap();
        assert!((p - 0.25).abs() <= 1e-9, "{path:?}: peak {p} (want 1/4)");
        assert!((i.peak_time_s.unwrap() - t_star).abs() <= 1e-6, "{path:?}: {i:?}");
        let quick = StepInfoOptions { exact_peak: false, ..Default::default() };
        let q = step_info_by(&g, &quick, path, None).unwrap();
        assert!(q.peak.unwrap() < 0.1 && q.horizon_s < t_star, "{path:?}: {q:?}");
    }
}

#[test]
fn first_order_exact() {
    let info = step_info(&tf(&[1.0], &[1.0, 1.0])).unwrap();
    assert!(close(info.rise_time_s.unwrap(), 9f64.ln(), 1e-9), "{info:?}");
    assert!(close(info.settling_time_s.unwrap(), -(0.02f64.ln()), 1e-9), "{info:?}");
    assert_eq!(info.overshoot_pct, Some(0.0));
    assert_eq!(info.undershoot_pct, Some(0.0));
    assert_eq!(info.final_value, Some(1.0));
    assert_eq!(info.peak, Some(1.0));
    assert_eq!(info.peak_time_s, None);
    assert!(info.settles && info.not_settling_reason.is_none());
    assert!(info.horizon_s > -(0.02f64.ln()));
}

#[test]
fn second_order_standard() {
    let (z, wn) = (0.5f64, 2.0f64);
    let wd = wn * (1.0 - z * z).sqrt();
    let g = tf(&[wn * wn], &[1.0, 2.0 * z * wn, wn * wn]);
    let info = step_info(&g).unwrap();
    let os = 100.0 * (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
    assert!(close(info.overshoot_pct.unwrap(), os, 1e-9), "{info:?} vs {os}");
    assert!(close(info.peak_time_s.unwrap(), std::f64::consts::PI / wd, 1e-9));
    assert!(close(info.peak.unwrap(), 1.0 + os / 100.0, 1e-9));
    // Analytic response y = 1 − e^{−ζωn t}(cos ωd t + ζ/√(1−ζ²) sin ωd t).
    let y = |t: f64| 1.0 - (-z * wn * t).exp() * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin());
    let ts = last_exit(&|t| y(t) - 1.0, 0.02, 20.0);
    assert!(close(info.settling_time_s.unwrap(), ts, 1e-9), "{info:?} vs {ts}");
    let tr = first_root(&|t| y(t) - 0.9, 10.0) - first_root(&|t| y(t) - 0.1, 10.0);
    assert!(close(info.rise_time_s.unwrap(), tr, 1e-9), "{info:?} vs {tr}");
    assert_eq!(info.undershoot_pct, Some(0.0));
}

#[test]
fn non_minimum_phase_undershoot() {
    // (−s+1)/(s+1)²: y = 1 − e^{−t}(1 + 2t), minimum at t = 1/2.
    let info = step_info(&tf(&[-1.0, 1.0], &[1.0, 2.0, 1.0])).unwrap();
    let us = 100.0 * (2.0 * (-0.5f64).exp() - 1.0);
    assert!(close(info.undershoot_pct.unwrap(), us, 1e-9), "{info:?} vs {us}");
    assert_eq!(info.overshoot_pct, Some(0.0));
    assert_eq!(info.peak, Some(1.0));
    let y = |t: f64| 1.0 - (-t).exp() * (1.0 + 2.0 * t);
    let ts = last_exit(&|t| y(t) - 1.0, 0.02, 20.0);
    assert!(close(info.settling_time_s.unwrap(), ts, 1e-9), "{info:?} vs {ts}");
    let tr = first_root(&|t| y(t) - 0.9, 10.0) - first_root(&|t| y(t) - 0.1, 10.0);
    assert!(close(info.rise_time_s.unwrap(), tr, 1e-9), "{info:?} vs {tr}");
}

#[test]
fn paper_plant_never_settles() {
    let (k, c2, c0) = (258333.33, 8809.8, 205274.0);
    let g = tf(&[k], &[1.0, 0.0, c2, 0.0, c0]);
    let info = step_info(&g).unwrap();
    assert!(!info.settles && info.settling_time_s.is_none());
    let reason = info.not_settling_reason.clone().unwrap();
    assert!(reason.contains("±j4.8335") && reason.contains("±j93.736"), "{reason}");
    let yf = k / c0;
    assert!(close(info.final_value.unwrap(), yf, 1e-15));
    assert!((1.2584..1.2586).contains(&yf));
    // y = yf [1 − (ω2² cos ω1 t − ω1² cos ω2 t)/(ω2² − ω1²)]: peak ≤ yf(2 + 2ω1²/(ω2²−ω1²)).
    let disc = (c2 * c2 - 4.0 * c0).sqrt();
    let (l1, l2) = ((c2 - disc) / 2.0, (c2 + disc) / 2.0);
    let (w1, w2) = (l1.sqrt(), l2.sqrt());
    let y = |t: f64| yf * (1.0 - (l2 * (w1 * t).cos() - l1 * (w2 * t).cos()) / (l2 - l1));
    let os = info.overshoot_pct.unwrap();
    assert!(os >= 99.9 && os <= 100.0 + 200.0 * l1 / (l2 - l1) + 1e-9, "{os}");
    let tp = info.peak_time_s.unwrap();
    assert!(close(y(tp), info.peak.unwrap(), 1e-9));
    let tr = first_root(&|t| y(t) - 0.9 * yf, 2.0) - first_root(&|t| y(t) - 0.1 * yf, 2.0);
    assert!(close(info.rise_time_s.unwrap(), tr, 1e-9), "{info:?} vs {tr}");
    assert!(info.horizon_s >= 10.0 * 2.0 * std::f64::consts::PI / w1 * 0.999);
}

#[test]
fn unstable_first_order() {
    let info = step_info(&tf(&[1.0], &[1.0, -1.0])).unwrap();
    assert!(!info.settles);
    assert_eq!((info.settling_time_s, info.overshoot_pct, info.peak), (None, None, None));
    let reason = info.not_settling_reason.unwrap();
    assert!(reason.contains("unstable poles at s = 1"), "{reason}");
    assert!(close(info.horizon_s, 5.0, 1e-12));
}

#[test]
fn integrator_grows() {
    let info = step_info(&tf(&[1.0], &[1.0, 0.0])).unwrap();
    assert_eq!(info.final_value, None);
    assert_eq!(info.not_settling_reason.as_deref(), Some("response grows without bound (pole at s = 0)"));
    assert!(!info.settles && info.settling_time_s.is_none());
}

#[test]
fn negative_dc_gain() {
    let info = step_info(&tf(&[-2.0], &[1.0, 1.0])).unwrap();
    assert_eq!(info.final_value, Some(-2.0));
    assert!(close(info.rise_time_s.unwrap(), 9f64.ln(), 1e-9));
    assert!(close(info.settling_time_s.unwrap(), 50f64.ln(), 1e-9));
    assert_eq!((info.overshoot_pct, info.undershoot_pct), (Some(0.0), Some(0.0)));
    assert_eq!(info.peak, Some(2.0));
}

#[test]
fn biproper_jumps_at_zero() {
    // (s+2)/(s+1): y = 2 − e^{−t}, y(0⁺) = 1 ≥ 10 % of 2 → t₁₀ = 0; t₉₀ = ln 5;
    // |e| = e^{−t} ≤ 0.04 → ln 25.
    let info = step_info(&tf(&[1.0, 2.0], &[1.0, 1.0])).unwrap();
    assert!(close(info.rise_time_s.unwrap(), 5f64.ln(), 1e-9), "{info:?}");
    assert!(close(info.settling_time_s.unwrap(), 25f64.ln(), 1e-9), "{info:?}");
    assert_eq!(info.overshoot_pct, Some(0.0));
}

#[test]
fn stiff_loop_uses_exact_subintervals() {
    // ωn²/(s²+2ζωn s+ωn²) with a fast, insignificant real pole at −2000.
    let (z, wn) = (0.5f64, 2.0f64);
    let g =
        tf(&[wn * wn * 2000.0], &[1.0, 2000.0 + 2.0 * z * wn, 4000.0 * z * wn + wn * wn, 2000.0 * wn * wn]);
    let info = step_info(&g).unwrap();
    let reference = step_info(&tf(&[wn * wn], &[1.0, 2.0 * z * wn, wn * wn])).unwrap();
    // The fast pole shifts the times by about 1/2000 s.
    assert!((info.peak_time_s.unwrap() - reference.peak_time_s.unwrap()).abs() < 2e-3);
    assert!((info.overshoot_pct.unwrap() - reference.overshoot_pct.unwrap()).abs() < 0.05);
    // Exactness between samples: y at the located peak time has zero slope.
    let r = step_response(&g, Some(info.peak_time_s.unwrap()), Some(2)).unwrap();
    assert!(close(r.output[1], info.peak.unwrap(), 1e-12));
}

#[test]
fn step_and_impulse_samples_are_exact() {
    let g = tf(&[4.0], &[1.0, 2.0, 4.0]);
    let r = step_response(&g, Some(5.0), Some(51)).unwrap();
    let wd = 3f64.sqrt();
    for (t, y) in r.time_s.iter().zip(&r.output) {
        let want = 1.0 - (-t).exp() * ((wd * t).cos() + (wd * t).sin() / wd);
        assert!((y - want).abs() < 1e-13, "{t}: {y} vs {want}");
    }
    // Impulse of (s+2)/(s+1) = δ + e^{−t}: the δ is omitted.
    let r = impulse_response(&tf(&[1.0, 2.0], &[1.0, 1.0]), Some(3.0), Some(31)).unwrap();
    for (t, y) in r.time_s.iter().zip(&r.output) {
        assert!((y - (-t).exp()).abs() < 1e-14);
    }
    let auto = impulse_response(&tf(&[1.0], &[1.0, 1.0]), None, None).unwrap();
    assert!(*auto.output.last().unwrap() < 1e-3);
    assert!(step_response(&g, Some(1.0), Some(1)).is_err());
    assert!(step_response(&tf(&[1.0, 0.0, 0.0], &[1.0, 1.0]), None, None).is_err());
}

#[test]
fn static_gain_and_json_field_names() {
    let info = step_info(&TransferFunction::gain(3.0).unwrap()).unwrap();
    assert_eq!(info.rise_time_s, Some(0.0));
    assert_eq!(info.settling_time_s, Some(0.0));
    assert_eq!(info.peak, Some(3.0));
    let json = serde_json::to_value(&info).unwrap();
    for key in [
        "rise_time_s",
        "settling_time_s",
        "settles",
        "not_settling_reason",
        "overshoot_pct",
        "undershoot_pct",
        "peak",
        "peak_time_s",
        "final_value",
        "horizon_s",
    ] {
        assert!(json.get(key).is_some(), "{key}");
    }
}

#[test]
fn options_are_validated() {
    let g = tf(&[1.0], &[1.0, 1.0]);
    let bad = StepInfoOptions { settling_band: 0.0, ..Default::default() };
    assert!(step_info_with(&g, &bad).is_err());
    let bad = StepInfoOptions { rise_low: 0.9, rise_high: 0.1, ..Default::default() };
    assert!(step_info_with(&g, &bad).is_err());
    let five = StepInfoOptions { settling_band: 0.05, ..Default::default() };
    let info = step_info_with(&g, &five).unwrap();
    assert!(close(info.settling_time_s.unwrap(), 20f64.ln(), 1e-9));
}

/// Whether `step_info` takes the modal path for `g` (its decision, replayed).
fn uses_modal(g: &TransferFunction) -> bool {
    let poles = g.poles().unwrap();
    let yf = g.dc_gain();
    let amps = step_amplitudes(g, &poles);
    let scale = response_scale(yf, &amps);
    let horizon = auto_horizon(&poles, &classify_poles(&poles), &amps, 0.02 * scale);
    modal::Modal::new(g, &poles, yf, scale, CLUSTER_TOL, horizon).is_some()
}

/// The metrics of the two paths agree: times and peak to `rel` relative,
/// percentages to `rel`·100 % of y_final; the same Nones and reasons.
fn assert_paths_agree(name: &str, g: &TransferFunction, rel: f64) {
    let opts = StepInfoOptions::default();
    let a = step_info_by(g, &opts, Path::Auto, None).unwrap();
    let b = step_info_by(g, &opts, Path::StateSpace, None).unwrap();
    let near = |x: Option<f64>, y: Option<f64>, floor: f64| match (x, y) {
        (Some(x), Some(y)) => (x - y).abs() <= rel * x.abs().max(y.abs()).max(floor),
        (None, None) => true,
        _ => false,
    };
    let t_floor = 1e-3 * b.horizon_s;
    assert!(near(a.rise_time_s, b.rise_time_s, t_floor), "{name} rise: {a:?} vs {b:?}");
    assert!(near(a.settling_time_s, b.settling_time_s, t_floor), "{name} settling: {a:?} vs {b:?}");
    assert!(near(a.peak_time_s, b.peak_time_s, t_floor), "{name} peak time: {a:?} vs {b:?}");
    assert!(near(a.peak, b.peak, 0.0), "{name} peak: {a:?} vs {b:?}");
    assert!(near(a.overshoot_pct, b.overshoot_pct, 100.0), "{name} overshoot: {a:?} vs {b:?}");
    assert!(near(a.undershoot_pct, b.undershoot_pct, 100.0), "{name} undershoot: {a:?} vs {b:?}");
    assert_eq!(
        (a.settles, &a.not_settling_reason, a.final_value),
        (b.settles, &b.not_settling_reason, b.final_value)
    );
    // The horizons may differ (rounding at the band edge can make the
    // state-space path double it) but must cover the events.
    for i in [&a, &b] {
        let last = i.settling_time_s.unwrap_or(0.0).max(i.peak_time_s.unwrap_or(0.0));
        assert!(i.horizon_s >= last, "{name} horizon: {a:?} vs {b:?}");
    }
}

#[test]
fn modal_path_agrees_with_state_space_path() {
    // Well-conditioned loops (simple, separated poles): the modal path is
    // taken, and it agrees with the independent state-space path (ZOH
    // recursion, Taylor ladder) to 1e-9.
    let mut loops = benchmark_loops();
    let (z, wn) = (0.5f64, 2.0f64);
    loops.push(("second order".into(), tf(&[wn * wn], &[1.0, 2.0 * z * wn, wn * wn])));
    loops.push(("non-minimum phase".into(), tf(&[-1.0, 2.0], &[1.0, 3.0, 2.0])));
    loops.push(("biproper".into(), tf(&[1.0, 0.5, 4.0], &[1.0, 1.0, 4.0])));
    loops.push(("negative gain".into(), tf(&[-3.0, -6.0], &[1.0, 0.4, 4.0, 1.0])));
    let arm = crate::arm::flexible_joint::FlexibleJoint::default().transfer_function().unwrap();
    loops.push(("undamped arm (marginal)".into(), arm));
    loops.push(("fast insignificant pole".into(), tf(&[8000.0], &[1.0, 2002.0, 4004.0, 8000.0])));
    for (name, g) in &loops {
        assert!(uses_modal(g), "{name}: expected the modal path");
        assert_paths_agree(name, g, 1e-9);
    }
}

#[test]
fn undershoot_inside_the_first_interval() {
    // G = 1200(1 − s/50)/((s + 0.1)(s + 100)(s + 120)): relative degree 2
    // (ẏ(0⁺) = 0, ÿ(0⁺) = −1200/50 < 0), a dip of a few 1e-4 lasting ~0.05 s,
    // and a 39 s horizon whose first interval (≈ 0.1 s) contains the whole
    // dip. By hand, y = 1 + Σ rᵢ e^{pᵢ t} with rᵢ = N(pᵢ)/(pᵢ Π_{j≠i}(pᵢ − pⱼ)).
    let ps = [-0.1f64, -100.0, -120.0];
    let num = |s: f64| 1200.0 * (1.0 - s / 50.0);
    let r: Vec<f64> = (0..3)
        .map(|i| {
            let prod: f64 = (0..3).filter(|&j| j != i).map(|j| ps[i] - ps[j]).product();
            num(ps[i]) / (ps[i] * prod)
        })
        .collect();
    let dy = |t: f64| (0..3).map(|i| r[i] * ps[i] * (ps[i] * t).exp()).sum::<f64>();
    let y = |t: f64| 1.0 + (0..3).map(|i| r[i] * (ps[i] * t).exp()).sum::<f64>();
    // The minimum: ẏ < 0 just after 0, > 0 at 0.2 s.
    let t_min = bisect(&|t| dy(t), 1e-6, 0.2);
    let us = -100.0 * y(t_min);
    assert!(us > 1e-3 && t_min < 0.05, "{us} at {t_min}");
    let den = crate::model::poly::Poly::from_roots(&ps.map(|p| Complex64::new(p, 0.0)));
    let g = TransferFunction::from_polys(crate::model::poly::Poly::from_coeffs(vec![-24.0, 1200.0]), den)
        .unwrap();
    assert!(uses_modal(&g));
    for path in [Path::Auto, Path::StateSpace] {
        let info = step_info_by(&g, &StepInfoOptions::default(), path, None).unwrap();
        assert!(info.horizon_s / MIN_INTERVALS as f64 > 2.0 * t_min, "{info:?}");
        assert!(close(info.undershoot_pct.unwrap(), us, 1e-9), "{path:?}: {info:?} vs {us} at {t_min}");
    }
}

#[test]
fn modal_path_agrees_on_random_loops() {
    // Random stable systems (xorshift, fixed seed): orders 1–10, real poles
    // and pairs with ζ in 0.02–1 over 0.1–100 rad/s, random zeros (either
    // half-plane), strictly proper or biproper. Wherever the modal path is
    // taken it agrees with the state-space path (including the
    // first-interval undershoot of `undershoot_inside_the_first_interval`).
    let mut uniform = crate::test_util::uniform(0x9E37_79B9_7F4A_7C15);
    let (mut modal_count, mut total) = (0, 0);
    for case in 0..300 {
        let mut poles = Vec::new();
        let order = 1 + (uniform() * 10.0) as usize;
        while poles.len() < order {
            let w = 0.1 * 1000f64.powf(uniform());
            if poles.len() + 2 <= order && uniform() < 0.6 {
                let z = 0.02 + 0.98 * uniform();
                let wd = w * (1.0 - z * z).sqrt();
                poles.extend([Complex64::new(-z * w, wd), Complex64::new(-z * w, -wd)]);
            } else {
                poles.push(Complex64::new(-w, 0.0));
            }
        }
        let n_zeros = (uniform() * (order + 1) as f64) as usize;
        let zeros: Vec<Complex64> = (0..n_zeros.min(order))
            .map(|_| {
                Complex64::new(if uniform() < 0.2 { 1.0 } else { -1.0 } * 0.1 * 1000f64.powf(uniform()), 0.0)
            })
            .collect();
        let den = crate::model::poly::Poly::from_roots(&poles);
        let num = crate::model::poly::Poly::from_roots(&zeros);
        let k = den.constant_term() / num.constant_term();
        let g = TransferFunction::from_polys(num.scale(k), den).unwrap();
        total += 1;
        if uses_modal(&g) {
            modal_count += 1;
            assert_paths_agree(&format!("case {case}: {g}"), &g, 1e-9);
        }
    }
    // The rest fall back because the first-order bound (which adds the
    // residue errors without their cancellation) exceeds 1e-10: poles a few
    // per cent apart, residues of 10–1e6 (243 of these 300 are modal).
    assert!(modal_count * 4 >= total * 3, "modal path taken for only {modal_count} of {total}");
}

#[test]
fn both_paths_share_the_realization_domain() {
    // A pole at −1e200: the realization's entries leave the double range,
    // which is an error (a clean one, tests/hardening_inputs.rs) whichever
    // path would evaluate the response.
    let g = tf(&[1.0], &[1e-200, 1.0]);
    let opts = StepInfoOptions::default();
    assert!(matches!(step_info_by(&g, &opts, Path::Auto, None), Err(PlantError::Numerical { .. })));
    assert!(matches!(step_info_by(&g, &opts, Path::StateSpace, None), Err(PlantError::Numerical { .. })));
}

#[test]
fn modal_path_falls_back_on_clustered_poles() {
    // Repeated and nearly repeated poles: residues are ill-conditioned, the
    // state-space path is used (the results are those of Path::StateSpace).
    let near = |gap: f64| {
        let den = crate::model::poly::Poly::from_roots(&[
            Complex64::new(-1.0, 0.0),
            Complex64::new(-1.0 - gap, 0.0),
            Complex64::new(-2.0, 0.0),
        ]);
        let k = den.constant_term();
        TransferFunction::from_polys(crate::model::poly::Poly::constant(k), den).unwrap()
    };
    let opts = StepInfoOptions::default();
    for gap in [0.0, 1e-8, 1e-4, 5e-4] {
        let g = near(gap);
        assert!(!uses_modal(&g), "gap {gap}: expected the state-space path");
        let a = step_info_by(&g, &opts, Path::Auto, None).unwrap();
        assert_eq!(a, step_info_by(&g, &opts, Path::StateSpace, None).unwrap(), "gap {gap}");
    }
    // The repeated case against its hand derivation: 2/((s+1)²(s+2)) has
    // y = 1 − 2t e^{−t} − e^{−2t}.
    let info = step_info(&near(0.0)).unwrap();
    let y = |t: f64| 1.0 - 2.0 * t * (-t).exp() - (-2.0 * t).exp();
    let ts = last_exit(&|t| y(t) - 1.0, 0.02, 30.0);
    assert!(close(info.settling_time_s.unwrap(), ts, 1e-9), "{info:?} vs {ts}");
    let tr = first_root(&|t| y(t) - 0.9, 20.0) - first_root(&|t| y(t) - 0.1, 20.0);
    assert!(close(info.rise_time_s.unwrap(), tr, 1e-9), "{info:?} vs {tr}");
    assert_eq!(info.overshoot_pct, Some(0.0));
    // A conjugate pair close to the real axis is a cluster too.
    let g = tf(&[1.0 + 1e-8], &[1.0, 2.0, 1.0 + 1e-8]);
    assert!(!uses_modal(&g));
}

#[test]
fn modal_path_with_close_poles() {
    // Poles −1 and −1.1: G = 1.1/((s+1)(s+1.1)) has, by hand,
    // y = 1 − 11 e^{−t} + 10 e^{−1.1 t} (residues that cancel at t = 0).
    let g = tf(&[1.1], &[1.0, 2.1, 1.1]);
    assert!(uses_modal(&g));
    assert_paths_agree("gap 0.1", &g, 1e-9);
    let y = |t: f64| 1.0 - 11.0 * (-t).exp() + 10.0 * (-1.1 * t).exp();
    let info = step_info(&g).unwrap();
    let ts = last_exit(&|t| y(t) - 1.0, 0.02, 30.0);
    assert!(close(info.settling_time_s.unwrap(), ts, 1e-9), "{info:?} vs {ts}");
    let tr = first_root(&|t| y(t) - 0.9, 20.0) - first_root(&|t| y(t) - 0.1, 20.0);
    assert!(close(info.rise_time_s.unwrap(), tr, 1e-9), "{info:?} vs {tr}");
    // Poles −1 and −1.01 are outside CLUSTER_TOL, but the pole error these
    // coefficients allow (≈ ε/gap) makes the residue error bound exceed
    // 1e-10 of the scale: the state-space path is used. By hand,
    // y = 1 − 101 e^{−t} + 100 e^{−1.01 t}.
    let g = tf(&[1.01], &[1.0, 2.01, 1.01]);
    assert!(!uses_modal(&g));
    let y = |t: f64| 1.0 - 101.0 * (-t).exp() + 100.0 * (-1.01 * t).exp();
    let info = step_info(&g).unwrap();
    let ts = last_exit(&|t| y(t) - 1.0, 0.02, 30.0);
    assert!(close(info.settling_time_s.unwrap(), ts, 1e-9), "{info:?} vs {ts}");
}

#[test]
fn graded_grid_follows_the_significant_modes() {
    // Two oscillatory pairs: 40 rad/s decaying at 4/s with amplitude 0.1,
    // 2 rad/s at 0.5/s with 0.2; significance threshold 1e-3.
    let poles = [
        Complex64::new(-4.0, 40.0),
        Complex64::new(-4.0, -40.0),
        Complex64::new(-0.5, 2.0),
        Complex64::new(-0.5, -2.0),
        Complex64::new(-10.0, 0.0),
    ];
    let amps = [0.1, 0.1, 0.2, 0.2, 5.0];
    let (sig, floor) = (1e-3, 0.05);
    let (pieces, total) = graded_grid(0.0, 20.0, &poles, &amps, sig, floor);
    // The fast pair is significant until ln(100)/4 s, the slow one until ln(200)/0.5 s.
    let t_fast = 100f64.ln() / 4.0;
    let t_slow = 200f64.ln() / 0.5;
    assert_eq!(pieces.len(), 3, "{pieces:?}");
    assert!(close(pieces[0].end, t_fast, 1e-15) && close(pieces[1].end, t_slow, 1e-15));
    assert_eq!((pieces[0].start, pieces[2].end), (0.0, 20.0));
    let spacing = |p: &Piece| (p.end - p.start) / p.n as f64;
    let tau = 2.0 * std::f64::consts::PI;
    assert!(spacing(&pieces[0]) <= tau / (16.0 * poles[0].norm()));
    assert!(spacing(&pieces[0]) > 0.99 * tau / (16.0 * poles[0].norm()));
    assert!(spacing(&pieces[1]) <= tau / (16.0 * poles[2].norm()) && spacing(&pieces[1]) <= floor);
    assert!(spacing(&pieces[2]) <= floor && spacing(&pieces[2]) > 0.99 * floor);
    assert_eq!(total, pieces.iter().map(|p| p.n as f64).sum::<f64>());
    // A uniform grid at the fast spacing would need about 20 s / 9.8 ms.
    assert!(total < 0.25 * 20.0 / (tau / (16.0 * poles[0].norm())), "{total}");
}

/// The closed loops T = L/(1 + L) of the benchmarks (benches/README.md):
/// `orderN` (a filtered PID times (N − 2)/2 modes ω ∈ {2, 5, 11, 23, 47}
/// rad/s, ζ = 0.05) and the paper's arm at k = 31 with its PID2.
fn benchmark_loops() -> Vec<(String, TransferFunction)> {
    use crate::model::poly::Poly;
    let mut out = Vec::new();
    for order in [4usize, 6, 8, 10, 12] {
        let mut num = Poly::from_coeffs(vec![0.01, 0.2, 0.1]);
        let mut den = Poly::from_coeffs(vec![0.01, 1.0, 0.0]);
        for &w in &[2.0, 5.0, 11.0, 23.0, 47.0][..(order - 2) / 2] {
            num = num.mul(&Poly::from_coeffs(vec![w * w]));
            den = den.mul(&Poly::from_coeffs(vec![1.0, 0.1 * w, w * w]));
        }
        let l = TransferFunction::from_polys(num, den).unwrap();
        out.push((format!("order{order}"), l.unity_feedback().unwrap()));
    }
    let [kp, ki, kd, wf, zf] = [
        0.013871943516996152,
        2.955570378225251,
        0.12835291331983378,
        41.451097430455235,
        1.0543816202157892,
    ];
    let w2 = wf * wf;
    let c = tf(&[kd * w2, kp * w2, ki * w2], &[1.0, 2.0 * zf * wf, w2, 0.0]);
    let arm = crate::arm::flexible_joint::FlexibleJoint::default().transfer_function().unwrap();
    out.push(("paper_pid2_k31".into(), c.series(&arm).unity_feedback().unwrap()));
    out
}

/// Timing note (run with `cargo test --release -p plant --lib timing -- --ignored --nocapture`).
#[test]
#[ignore]
fn timing_of_step_info() {
    let sets: [(&str, Vec<Complex64>); 3] = [
        (
            "4th",
            vec![
                Complex64::new(-1.0, 2.0),
                Complex64::new(-1.0, -2.0),
                Complex64::new(-3.0, 40.0),
                Complex64::new(-3.0, -40.0),
            ],
        ),
        (
            "6th",
            vec![
                Complex64::new(-0.8, 1.5),
                Complex64::new(-0.8, -1.5),
                Complex64::new(-2.0, 90.0),
                Complex64::new(-2.0, -90.0),
                Complex64::new(-150.0, 0.0),
                Complex64::new(-0.5, 0.0),
            ],
        ),
        (
            "8th",
            vec![
                Complex64::new(-0.8, 1.5),
                Complex64::new(-0.8, -1.5),
                Complex64::new(-2.0, 90.0),
                Complex64::new(-2.0, -90.0),
                Complex64::new(-150.0, 100.0),
                Complex64::new(-150.0, -100.0),
                Complex64::new(-0.5, 0.0),
                Complex64::new(-30.0, 0.0),
            ],
        ),
    ];
    let mut all: Vec<(String, TransferFunction)> = sets
        .iter()
        .map(|(name, poles)| (format!("{name} order"), companion_from_poles(poles, 1.0)))
        .collect();
    all.extend(benchmark_loops());
    for (name, g) in &all {
        // Minimum over batches: the machine is shared, and the minimum is
        // the least perturbed estimate of the cost.
        let time = |f: &dyn Fn()| {
            let (batches, per_batch) = (30, 50);
            let mut us = f64::INFINITY;
            for _ in 0..batches {
                let start = std::time::Instant::now();
                for _ in 0..per_batch {
                    f();
                }
                us = us.min(start.elapsed().as_secs_f64() * 1e6 / per_batch as f64);
            }
            us
        };
        let info = step_info(g).unwrap();
        let total = time(&|| drop(std::hint::black_box(step_info(std::hint::black_box(g)))));
        let poles = time(&|| drop(std::hint::black_box(g.poles())));
        let opts = StepInfoOptions::default();
        let ss = time(&|| drop(std::hint::black_box(step_info_by(g, &opts, Path::StateSpace, None))));
        eprintln!(
            "{name:>16}: step_info {total:7.1} µs/call ({}), of which poles {poles:5.1} µs; \
             state-space path {ss:7.1} µs (ts = {:.6} s, horizon {:.3} s)",
            if uses_modal(g) { "modal" } else { "state space" },
            info.settling_time_s.unwrap(),
            info.horizon_s
        );
    }
}
