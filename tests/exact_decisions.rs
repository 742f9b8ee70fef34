//! Exact decisions, end to end (the cases of the "proofs that are proofs"
//! review): the false proof of a thin unstable band, verdicts by a hair,
//! repeated poles, scale invariance and the messages for degenerate inputs.
//! Reference values: exact Routh arrays and 400-bit mpmath roots
//! (tests/reference/exact_stability.py), or derived by hand where stated.

use crate::support::{flexloop, scratch};

fn out_text(o: &std::process::Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// The default controller times a lightly damped biquad at 64.6 rad/s: the
/// loop has two right-half-plane roots for k ∈ [16.4085, 16.4165] (exact
/// rational Routh arrays): never "proved", and the band is found.
#[test]
fn thin_unstable_band_is_violated_not_proved() {
    let o = flexloop(&[
        "certify",
        "--num",
        "62.4405 17.55294387252439 290510.3180475969 81465.05839127954 2248470.301306842",
        "--den",
        "1.0 52.010715508695405 5155.849872338963 241574.44588409684 2373137.851204845 0.0",
        "--k",
        "16.4:16.42",
        "--gm",
        "0",
        "--pm",
        "0",
    ]);
    let t = out_text(&o);
    assert_eq!(o.status.code(), Some(3), "{t}");
    assert!(t.lines().any(|l| l.starts_with("stability") && l.contains("violated")), "{t}");
    assert!(!t.contains("certified over the box (proof)"), "{t}");
    // The proved-unstable region lies inside the exact band, widened by the
    // boundary resolution (1/128 of the range).
    let line = t.lines().find(|l| l.contains("failing region: within k_nm_per_rad")).expect("region line");
    let lo: f64 =
        line.split("k_nm_per_rad ∈ [").nth(1).unwrap().split(',').next().unwrap().trim().parse().unwrap();
    assert!((16.4085 - 0.02 / 64.0..=16.4085).contains(&lo), "{line}");
}

/// s³ + s² + s + c is stable iff c < 1 (Routh: 1·1 − c > 0): decided, with
/// the "by a hair" note, never "marginal".
#[test]
fn hairline_loops_are_decided_exactly() {
    for (c, verdict) in [("1.00000001", "unstable"), ("0.99999999", "stable")] {
        let o = flexloop(&["analyze", "--num", &format!("1 {c}"), "--den", "1 1 0 0"]);
        let t = out_text(&o);
        assert_eq!(o.status.code(), Some(0), "{t}");
        let line = t.lines().find(|l| l.trim_start().starts_with("stability:")).expect("stability line");
        assert!(line.contains(&format!("stability: {verdict} (by a hair")), "{line}");
    }
    // The exactly marginal loop s³ + s² + s + 1 = (s + 1)(s² + 1).
    let o = flexloop(&["analyze", "--num", "1 1", "--den", "1 1 0 0"]);
    let t = out_text(&o);
    assert!(t.contains("stability: marginal"), "{t}");
    assert!(t.contains("on the jω axis exactly: ±j1 rad/s"), "{t}");
}

/// 1/(s² + 1)³: poles ±j exactly, multiplicity 3; L(jω) = 1/(1 − ω²)³ is real
/// and negative above 1 rad/s only (hand derivation), so no band below it.
#[test]
fn repeated_axis_poles() {
    let o = flexloop(&["analyze", "--num", "1", "--den", "1 0 3 0 3 0 1", "--json"]);
    let t = out_text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let poles = v["open_loop"]["poles"].as_array().unwrap();
    assert_eq!(poles.len(), 6);
    for p in poles {
        assert_eq!(p[0].as_f64().unwrap(), 0.0, "{p}");
        assert_eq!(p[1].as_f64().unwrap().abs(), 1.0, "{p}");
    }
    for b in v["margins"]["real_negative_bands"].as_array().unwrap() {
        let lo = b[0].as_f64().unwrap();
        assert!(lo >= 1.0 - 1e-12, "band below 1 rad/s: {b}");
    }
    let o = flexloop(&["analyze", "--num", "1", "--den", "1 0 3 0 3 0 1"]);
    assert!(out_text(&o).contains("±j1 (multiplicity 3)"), "{}", out_text(&o));
    // 3/(s + 1)²⁰: one pole −1 of multiplicity 20, not a cluster.
    let den = "1 20 190 1140 4845 15504 38760 77520 125970 167960 184756 167960 125970 77520 38760 15504 4845 1140 190 20 1";
    let o = flexloop(&["analyze", "--num", "3", "--den", den]);
    let t = out_text(&o);
    assert!(t.lines().any(|l| l.starts_with("poles: -1 (multiplicity 20)")), "{t}");
}

/// Multiplying numerator and denominator by a common factor changes no number.
#[test]
fn common_factors_change_nothing() {
    let base = flexloop(&["analyze", "--num", "1 2", "--den", "1 3 1 0", "--json"]);
    let b: serde_json::Value = serde_json::from_slice(&base.stdout).unwrap();
    // Hand derivation: |L(jω)| = 1 at ω = 0.848424 rad/s, PM 29.2689°.
    let pm = b["margins"]["phase_margin_deg"].as_f64().unwrap();
    assert!((pm - 29.2689).abs() < 1e-4, "{pm}");
    for k in ["1e160", "1e150", "1e-160", "1e-250", "3e300"] {
        let f: f64 = k.parse().unwrap();
        let num = format!("{} {}", f, 2.0 * f);
        let den = format!("{} {} {} 0", f, 3.0 * f, f);
        let o = flexloop(&["analyze", "--num", &num, "--den", &den, "--json"]);
        assert_eq!(o.status.code(), Some(0), "{k}: {}", out_text(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let m = &v["margins"];
        let pmk = m["phase_margin_deg"].as_f64().unwrap_or(f64::NAN);
        assert!((pmk - pm).abs() <= 1e-9 * pm, "{k}: PM {pmk} vs {pm}");
        let w = m["phase_margin_freq_rad_s"].as_f64().unwrap();
        assert!((w - 0.848424).abs() < 1e-6, "{k}: {w}");
        let poles = v["open_loop"]["poles"].as_array().unwrap();
        for p in poles {
            assert!(p[0].as_f64().is_some() && p[1].as_f64().is_some(), "{k}: pole {p}");
        }
        assert_eq!(v["closed_loop"]["stability"], "stable", "{k}");
    }
}

#[test]
fn degenerate_inputs_have_clear_messages() {
    // The all-pass (1 − s)/(1 + s): D + N = 2.
    let o = flexloop(&["analyze", "--num", "-1 1", "--den", "1 1"]);
    let t = out_text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("|L(jω)| = 1 at every frequency") && !t.contains("double precision"), "{t}");
    // A box spanning 600 decades names the field.
    let o = flexloop(&["certify", "--num", "1 1", "--den", "1 10 0", "--k", "1e-300:1e300"]);
    let t = out_text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("k_nm_per_rad.to"), "{t}");
    // Box ends near 1e-160 print in scientific notation, not as 0.0000.
    let o = flexloop(&["certify", "--num", "1 1", "--den", "1 10 0", "--k", "2e-160:4e-160"]);
    let t = out_text(&o);
    assert!(t.contains("2.00000e-160") && t.contains("2.0000e-160") && !t.contains("0.0000 N·m/rad"), "{t}");
    // A dangling symbolic link as --out.
    let dir = scratch("exact-dangling-out");
    let link = dir.join("out.json");
    std::os::unix::fs::symlink(dir.join("missing-target.json"), &link).unwrap();
    let o = flexloop(&["design", "designs/paper-k31.toml", "--out", link.to_str().unwrap()]);
    let t = out_text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("symbolic link") && t.contains("does not exist"), "{t}");
    // sample_time_s = 1e-300 names the field.
    let f = dir.join("ts.toml");
    let text = std::fs::read_to_string("designs/paper-robust.toml").unwrap();
    let text = text.replace("sample_time_s = 0.001", "sample_time_s = 1e-300");
    assert!(text.contains("1e-300"), "the default design file names sample_time_s = 0.001");
    std::fs::write(&f, text).unwrap();
    let o = flexloop(&["design", f.to_str().unwrap(), "--out", dir.join("r.json").to_str().unwrap()]);
    let t = out_text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("sample_time_s"), "{t}");
}

/// A design on the generic plant with every coefficient times 1e160 is the
/// design on the unscaled plant (the loop is normalized by a power of two
/// before anything is computed), not a false "certified".
#[test]
fn a_scaled_plant_gives_the_same_design() {
    let dir = scratch("exact-scaled-design");
    let text = std::fs::read_to_string("designs/generic-tf.toml").unwrap();
    let scaled = text
        .replace("num = [400.0]", "num = [400.0e160]")
        .replace("den = [1.0, 0.8, 400.0, 0.0]", "den = [1.0e160, 0.8e160, 400.0e160, 0.0]")
        .replace(
            "{ num = [900.0], den = [1.0, 1.2, 900.0, 0.0] }",
            "{ num = [900.0e160], den = [1.0e160, 1.2e160, 900.0e160, 0.0] }",
        );
    assert_eq!(scaled.matches("e160").count(), 8, "the generic design file's plant lines changed");
    let f = dir.join("scaled.toml");
    std::fs::write(&f, scaled).unwrap();
    let mut controllers = Vec::new();
    for (i, file) in ["designs/generic-tf.toml", f.to_str().unwrap()].iter().enumerate() {
        let out = dir.join(format!("r{i}.json"));
        let o = flexloop(&["design", file, "--out", out.to_str().unwrap()]);
        assert!(out.exists(), "{}", out_text(&o));
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        controllers.push((v["controller"].clone(), v["certified"].clone()));
    }
    assert_eq!(controllers[0], controllers[1]);
}
