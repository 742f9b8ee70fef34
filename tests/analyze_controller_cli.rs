//! `flexloop analyze --controller-num/--controller-den`: the loop C·G of a
//! controller and a plant given separately (the plant from --num/--den,
//! --plant or the arm's parameters), against a hand derivation.

use crate::support::{flexloop, rel};
use std::process::Output;

fn json(o: &Output) -> serde_json::Value {
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&o.stdout)))
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// C = 1/(s+1), G = 1/s: L = 1/(s(s+1)). |L(jω)| = 1 at ω² = (√5 − 1)/2,
/// ω = 0.786151 rad/s, where ∠L = −90° − atan ω, so PM = 90° − atan ω =
/// 51.8273°; no phase crossover (∠L > −180°); closed loop s² + s + 1, poles
/// −1/2 ± j√3/2.
#[test]
fn controller_and_plant_given_separately_make_the_loop_c_times_g() {
    let o = flexloop(&[
        "analyze",
        "--controller-num",
        "1",
        "--controller-den",
        "1 1",
        "--num",
        "1",
        "--den",
        "1 0",
        "--json",
    ]);
    let v = json(&o);
    assert_eq!(v["open_loop"]["num"], serde_json::json!([1.0]));
    assert_eq!(v["open_loop"]["den"], serde_json::json!([1.0, 1.0, 0.0]));
    assert_eq!(v["controller"]["den"], serde_json::json!([1.0, 1.0]));
    let w = ((5f64.sqrt() - 1.0) / 2.0).sqrt();
    let pm = 90.0 - w.atan().to_degrees();
    assert!((w - 0.786151).abs() < 1e-6 && (pm - 51.8273).abs() < 1e-4);
    let m = &v["margins"];
    assert!(rel(f(&m["phase_margin_freq_rad_s"]), w) < 1e-9, "{m}");
    assert!(rel(f(&m["phase_margin_deg"]), pm) < 1e-9, "{m}");
    assert!(m["gain_margin_db"].is_null(), "{m}");
    let cl = &v["closed_loop"];
    assert_eq!(cl["verdict"], "stable");
    let mut poles: Vec<(f64, f64)> =
        cl["poles"].as_array().unwrap().iter().map(|p| (f(&p[0]), f(&p[1]))).collect();
    poles.sort_by(|a, b| a.1.total_cmp(&b.1));
    assert_eq!(poles.len(), 2);
    for ((re, im), want_im) in poles.iter().zip([-(3f64.sqrt()) / 2.0, 3f64.sqrt() / 2.0]) {
        assert!((re + 0.5).abs() < 1e-12 && (im - want_im).abs() < 1e-12, "{poles:?}");
    }
    let o = flexloop(&[
        "analyze",
        "--controller-num",
        "1",
        "--controller-den",
        "1 1",
        "--num",
        "1",
        "--den",
        "1 0",
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("loop L = C·G"), "{text}");
    assert!(text.contains("PM = 51.8273 ° (at 0.786151 rad/s)"), "{text}");
}

/// With the arm as the plant (`--k 31`), the loop is the same as the
/// multiplied-out one given whole by --num/--den.
#[test]
fn controller_with_the_arm_is_the_multiplied_out_loop() {
    let (cn, cd) = (
        "62.44045508419392 17.538796083826885 484.07913270961075",
        "1 52.00900335966363 510.91883978324876 0",
    );
    let sep =
        json(&flexloop(&["analyze", "--controller-num", cn, "--controller-den", cd, "--k", "31", "--json"]));
    let l = &sep["open_loop"];
    let join = |x: &serde_json::Value| {
        x.as_array().unwrap().iter().map(|c| format!("{:e}", f(c))).collect::<Vec<_>>().join(" ")
    };
    let whole = json(&flexloop(&["analyze", "--num", &join(&l["num"]), "--den", &join(&l["den"]), "--json"]));
    for key in ["phase_margin_deg", "gain_margin_db", "ms"] {
        assert!(rel(f(&sep["margins"][key]), f(&whole["margins"][key])) < 1e-12, "{key}");
    }
    assert_eq!(sep["closed_loop"]["verdict"], whole["closed_loop"]["verdict"]);
    assert!(sep["plant"]["parameters"]["k_nm_per_rad"] == 31.0);
}

#[test]
fn a_bad_controller_exits_2_naming_the_flag() {
    for (args, expect) in [
        (
            vec!["--controller-num", "1 2 3", "--controller-den", "1 1"],
            "--controller-num/--controller-den: improper",
        ),
        (
            vec!["--controller-num", "1 y", "--controller-den", "1 1"],
            "--controller-num: \"y\" is not a number",
        ),
        (vec!["--controller-num", "1"], "--controller-den"),
    ] {
        let mut all = vec!["analyze"];
        all.extend(args);
        let o = flexloop(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{all:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.contains(expect), "{all:?}: {err}");
    }
}
