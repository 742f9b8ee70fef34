//! `flexloop certify` end to end: exit 0 for a robust PID2 over the default
//! box, exit 3 (with the failing region named) for a fragile one, the box read
//! from a result file's `uncertainty_box` and overridden by flags, and bad
//! inputs (exit 2, one line on stderr naming the flag and the value).

use crate::support::flexloop;

use std::path::PathBuf;
use std::process::Output;

/// A PID with second-order filter that meets GM ≥ 20 dB, PM ≥ 40° over
/// k ∈ [10, 55] N·m/rad, M ∈ [0.3, 1.2] kg (the design crate's tests check it
/// against a dense grid).
const ROBUST_NUM: &str = "0.036560768468155036 0.01610631305769003 0.1045323276723853";
const ROBUST_DEN: &str = "0.002695215508450289 0.09596360063109677 1 0";
/// Lightly damped zeros at 4 rad/s: unstable for light payloads.
const FRAGILE_NUM: &str = "64.806 0.5184 1036.9";
const FRAGILE_DEN: &str = "1 53.38268903453526 439.9552247915491 0";

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&o.stdout)))
}

#[test]
fn robust_controller_is_certified_with_exit_0() {
    let o = flexloop(&["certify", "--num", ROBUST_NUM, "--den", ROBUST_DEN, "--mass", "0.3:1.2"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{text}{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("certified over the box (proof)"), "{text}");
    for req in ["stability", "gain_margin", "phase_margin"] {
        assert!(text.lines().any(|l| l.starts_with(req) && l.contains("proved")), "{req}: {text}");
    }
    let o = flexloop(&["certify", "--num", ROBUST_NUM, "--den", ROBUST_DEN, "--mass", "0.3:1.2", "--json"]);
    assert_eq!(o.status.code(), Some(0));
    let v = json(&o);
    assert_eq!(v["certified"], true);
    assert_eq!(v["summary"], "certified over the box (proof)");
    let gm = &v["requirements"][1];
    assert_eq!(gm["requirement"], "gain_margin");
    assert_eq!(gm["unit"], "dB");
    let (lb, obs) = (gm["worst_lower_bound"].as_f64().unwrap(), gm["worst_observed"].as_f64().unwrap());
    assert!(20.0 <= lb && lb <= obs, "{lb} {obs}");
    assert!(gm["worst_arm_point"]["k_nm_per_rad"].is_number());
    assert!(v["grid_peaks"]["method"].as_str().unwrap().contains("not a proof"));
}

#[test]
fn fragile_controller_is_refused_with_exit_3_and_the_region_named() {
    // --wide: a slice is checked on its one (long) line.
    let o = flexloop(&["certify", "--num", FRAGILE_NUM, "--den", FRAGILE_DEN, "--mass", "0.3:1.2", "--wide"]);
    assert_eq!(o.status.code(), Some(3));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.lines().any(|l| l.split_whitespace().take(2).eq(["stability", "violated"])), "{text}");
    assert!(text.contains("failing region"), "{text}");
    // The exact boundary (mpmath: m_b(10) = 0.543733 N·m/rad, M = 0.410566 kg).
    let line = text.lines().find(|l| l.trim_start().starts_with("k = 10.0000")).expect("slice at k = 10");
    assert!(line.contains("unstable for M = 0.30000 kg … M = 0.41057 kg"), "{line}");
    assert!(line.contains(", stable for M = 0.41057 kg … M = 1.20000 kg"), "{line}");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
}

#[test]
fn box_comes_from_the_result_file_and_flags_override_it() {
    let d = std::env::temp_dir().join(format!("flexloop-certify-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    // A fast design for k = 31, with an uncertainty box added to its result.
    let toml = d.join("fast.toml");
    std::fs::write(
        &toml,
        "[design]\nconvex_warm_start = false\n\n[design.search]\nparticles = 8\niterations = 3\n\
         local_iterations = 20\nlocal_starts = 1\n",
    )
    .unwrap();
    let r31 = d.join("r31.json");
    let o = flexloop(&["design", toml.to_str().unwrap(), "--out", r31.to_str().unwrap(), "--force"]);
    assert!(r31.exists(), "design wrote no result: {}", String::from_utf8_lossy(&o.stderr));
    let mut result: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&r31).unwrap()).unwrap();
    result["uncertainty_box"] = serde_json::json!({"k_nm_per_rad": {"from": 12, "to": 50},
        "mass_kg": {"from": 0.4, "to": 1.0}, "angle_max_rad": 0.3});
    let path: PathBuf = d.join("robust.json");
    std::fs::write(&path, serde_json::to_string(&result).unwrap()).unwrap();
    let p = path.to_str().unwrap();
    let o = flexloop(&["certify", p, "--json"]);
    assert_ne!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    let v = json(&o);
    assert_eq!(v["arm_box"]["k_nm_per_rad"], serde_json::json!([12.0, 50.0]));
    assert_eq!(v["arm_box"]["mass_kg"], serde_json::json!([0.4, 1.0]));
    assert_eq!(v["arm_box"]["angle_max_rad"], 0.3);
    let o = flexloop(&["certify", p, "--k", "20:30", "--angle", "0", "--json"]);
    let v = json(&o);
    assert_eq!(v["arm_box"]["k_nm_per_rad"], serde_json::json!([20.0, 30.0]));
    assert_eq!(v["arm_box"]["mass_kg"], serde_json::json!([0.4, 1.0]));
    assert_eq!(v["arm_box"]["angle_max_rad"], 0.0);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_input_exits_2_naming_the_flag_and_value() {
    let base = ["certify", "--num", ROBUST_NUM, "--den", ROBUST_DEN];
    for (extra, want) in [
        (vec!["--k", "55:10"], "--k: 55:10 is empty"),
        (vec!["--k", "abc"], "--k: \"abc\""),
        (vec!["--mass", "NaN:1"], "--mass"),
        (vec!["--mass", "-1:1"], "--mass: value -1 must be > 0"),
        (vec!["--angle", "2"], "--angle: value 2"),
        (vec!["--gm", "-3"], "--gm: value -3"),
        (vec!["--pm", "NaN"], "--pm: value NaN"),
    ] {
        let mut a: Vec<&str> = base.to_vec();
        a.extend(extra.iter());
        let o = flexloop(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(want), "{extra:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    let o = flexloop(&["certify", "/nonexistent/r.json"]);
    assert_eq!(o.status.code(), Some(2));
}

/// An interval plant 1/(s³ + a2·s² + a1·s + 1) under C = K: the closed loop
/// s³ + a2·s² + a1·s + (1 + K) is stable iff a2·a1 > 1 + K (Routh, by hand).
/// Over a2, a1 ∈ [2, 3]: K = 2 holds everywhere (2·2 > 3); K = 3.5 fails
/// where a2·a1 < 4.5, e.g. at the corner (2, 2).
#[test]
fn interval_coefficient_plant_matches_the_routh_condition() {
    let ok = flexloop(&[
        "certify",
        "--num",
        "2",
        "--den",
        "1",
        "--plant-num",
        "1",
        "--plant-den",
        "1 2:3 2:3 1",
        "--gm",
        "0",
        "--pm",
        "0",
        "--json",
    ]);
    assert_eq!(ok.status.code(), Some(0), "{}", String::from_utf8_lossy(&ok.stderr));
    let v: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    assert_eq!(v["requirements"][0]["verdict"], "proved");
    let bad = flexloop(&[
        "certify",
        "--num",
        "3.5",
        "--den",
        "1",
        "--plant-num",
        "1",
        "--plant-den",
        "1 2:3 2:3 1",
        "--gm",
        "0",
        "--pm",
        "0",
        "--json",
    ]);
    assert_eq!(bad.status.code(), Some(3));
    let v: serde_json::Value = serde_json::from_slice(&bad.stdout).unwrap();
    let st = &v["requirements"][0];
    assert_eq!(st["verdict"], "violated");
    let p: Vec<f64> = st["worst_point"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!(p[0] * p[1] < 4.5, "the named point {p:?} must violate a2·a1 > 4.5");
    let rev =
        flexloop(&["certify", "--num", "2", "--den", "1", "--plant-num", "1", "--plant-den", "1 3:2 1"]);
    assert_eq!(rev.status.code(), Some(2));
    let e = String::from_utf8_lossy(&rev.stderr);
    assert!(e.contains("--plant-den") && e.contains("3:2"), "{e}");
}
