//! Stiff systems (a parasitic pole 1e6–1e30 times faster than the rest) and
//! slow poles (1e-6–1e-12 of the system's scale), against 60-digit mpmath
//! references (`tests/reference/stiff_fixtures.py` regenerates
//! `stiff_fixtures.json`): poles, open- and closed-loop stability, DC gain and
//! the step metrics. Before the roots were split at the Newton-polygon gap and
//! the axis test made relative to each pole's own magnitude, these gave
//! "never settles" beside "stable", poles −1, −1 for −1 ± j1, poles 0, 0 for a
//! stable system, and "grows without bound (pole at s = 0)" beside a finite
//! DC gain.

use crate::support::rel;

use plant::step_info;
use plant::{classify, closed_loop, Stability};
use plant::{Complex64, TransferFunction};
use serde_json::Value;

const FIXTURES: &str = include_str!("reference/stiff_fixtures.json");

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn cplx(v: &Value) -> Vec<Complex64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| Complex64::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
        .collect()
}

/// Every reference root matched by a distinct computed one within `tol` relative.
fn assert_roots(name: &str, got: &[Complex64], want: &[Complex64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{name}: {got:?} vs {want:?}");
    let mut used = vec![false; got.len()];
    for w in want {
        let (i, d) = got
            .iter()
            .enumerate()
            .filter(|(i, _)| !used[*i])
            .map(|(i, g)| (i, (g - w).norm()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(d <= tol * w.norm(), "{name}: root {w} found as {} (error {d:e}); all {got:?}", got[i]);
        used[i] = true;
    }
}

fn check(family: &str) {
    let all: Value = serde_json::from_str(FIXTURES).unwrap();
    let cases = all[family].as_array().unwrap();
    assert!(cases.len() >= 16);
    for (k, c) in cases.iter().enumerate() {
        let name = format!("{family}[{k}] (parameter {:e})", c["parameter"].as_f64().unwrap());
        let (num, den) = (f64s(&c["num"]), f64s(&c["den"]));
        let g = TransferFunction::new(&num, &den).unwrap();
        // Poles: a double root (the (s+1)² examples) is only defined to √ε.
        let poles = g.poles().unwrap();
        assert_roots(&name, &poles, &cplx(&c["poles"]), 1e-6);
        assert_eq!(classify(&poles), Stability::Stable, "{name}: open-loop poles {poles:?}");
        let cl = closed_loop(&g).unwrap();
        assert_roots(&format!("{name} closed loop"), &cl.poles, &cplx(&c["closed_loop_poles"]), 1e-6);
        let want_cl =
            if c["closed_loop_stable"].as_bool().unwrap() { Stability::Stable } else { Stability::Unstable };
        assert_eq!(cl.stability, want_cl, "{name}: closed-loop poles {:?}", cl.poles);
        // Step metrics of the open loop.
        let want = &c["step"];
        let s = step_info(&g).unwrap();
        assert!(s.settles, "{name}: {s:?}");
        let yf = want["dc_gain"].as_f64().unwrap();
        assert!(rel(g.dc_gain(), yf) < 1e-12, "{name}: DC gain {} vs {yf}", g.dc_gain());
        let ts = s.settling_time_s.unwrap_or_else(|| panic!("{name}: no settling time: {s:?}"));
        let ts_ref = want["settling_time_s"].as_f64().unwrap();
        assert!(rel(ts, ts_ref) < 1e-6, "{name}: settling {ts} vs {ts_ref}");
        let tr = s.rise_time_s.unwrap_or_else(|| panic!("{name}: no rise time: {s:?}"));
        let tr_ref = want["rise_time_s"].as_f64().unwrap();
        assert!(rel(tr, tr_ref) < 1e-6, "{name}: rise {tr} vs {tr_ref}");
        let os = s.overshoot_pct.unwrap();
        let os_ref = want["overshoot_pct"].as_f64().unwrap();
        assert!((os - os_ref).abs() < 1e-4, "{name}: overshoot {os} vs {os_ref}");
    }
}

#[test]
fn stiff_parasitic_poles_match_mpmath() {
    check("stiff");
}

#[test]
fn slow_poles_match_mpmath() {
    check("slow");
}

/// ζ = 1e-6: the settling time is finite but long (≈ ln(50)/ζω = 3.912e6 s
/// for ω = 1: `|y − 1| ≤ e^{−ζt}·√(1 + ζ²/(1−ζ²))`, the last exit within half
/// a period before the envelope meets the band), computed rather than
/// "not computed".
#[test]
fn lightly_damped_settling_time_is_computed() {
    let zeta = 1e-6;
    let g = TransferFunction::new(&[1.0], &[1.0, 2.0 * zeta, 1.0]).unwrap();
    let s = step_info(&g).unwrap();
    let envelope_t = (1.0f64 / 0.02).ln() / zeta;
    let ts = s.settling_time_s.unwrap_or_else(|| panic!("{s:?}"));
    assert!(ts <= envelope_t + 1e-6 && ts >= envelope_t - std::f64::consts::PI, "{ts} vs {envelope_t}");
    // First peak at π/ω_d, 1 + e^{−ζπ/√(1−ζ²)}.
    assert!((s.peak.unwrap() - (1.0 + (-zeta * std::f64::consts::PI).exp())).abs() < 1e-9, "{s:?}");
}
