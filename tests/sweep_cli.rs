//! `flexloop sweep` end to end: a fast design for k = 31 alone, swept over
//! k ∈ [5, 100] (the spec fails at low stiffness, so there is a pass/fail
//! boundary to find), JSON fields, the bisected boundary checked by a second
//! sweep on both sides of it, and bad inputs (exit 2, one line on stderr).

use crate::support::flexloop;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexloop-sweep-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A fast (not very good) design for k = 31 alone, written once per test binary.
fn result_k31() -> &'static Path {
    static R: OnceLock<PathBuf> = OnceLock::new();
    R.get_or_init(|| {
        let d = dir();
        let toml = d.join("fast.toml");
        std::fs::write(
            &toml,
            "[design]\nconvex_warm_start = false\n\n[design.search]\nparticles = 8\niterations = 3\n\
             local_iterations = 20\nlocal_starts = 1\n",
        )
        .unwrap();
        let out = d.join("r31.json");
        let o = flexloop(&["design", toml.to_str().unwrap(), "--out", out.to_str().unwrap(), "--force"]);
        assert!(out.exists(), "design wrote no result: {}", String::from_utf8_lossy(&o.stderr));
        out
    })
}

fn sweep_json(args: &[&str]) -> serde_json::Value {
    let r = result_k31();
    let mut a = vec!["sweep", r.to_str().unwrap(), "--json"];
    a.extend_from_slice(args);
    let o = flexloop(&a);
    assert!(o.status.success(), "sweep failed: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("sweep --json prints JSON")
}

#[test]
fn sweep_reports_worst_cases_and_bisected_boundary() {
    let v = sweep_json(&["--k-range", "5:100", "--points", "50"]);
    assert_eq!(v["format"], "flexloop-sweep");
    assert_eq!(v["points_total"], 50);
    assert_eq!(v["k_points"], 50);
    assert_eq!(v["points"].as_array().unwrap().len(), 50);
    for key in ["points_passing", "points_stable", "points_unstable", "all_pass", "rows", "worst", "timing"] {
        assert!(!v[key].is_null(), "missing {key}");
    }
    let p0 = &v["points"][0];
    for key in
        ["k_nm_per_rad", "mass_kg", "stability", "gain_margin_db", "phase_margin_deg", "pass", "failed"]
    {
        assert!(p0.get(key).is_some(), "point lacks {key}");
    }
    let worst: Vec<&str> =
        v["worst"].as_array().unwrap().iter().map(|w| w["metric"].as_str().unwrap()).collect();
    for m in ["min_damping_ratio", "gain_margin_db", "phase_margin_deg", "settling_time_s", "overshoot_pct"] {
        assert!(worst.contains(&m), "worst lacks {m}");
    }
    let t = &v["timing"];
    assert!(t["total_wall_time_s"].as_f64().unwrap() > 0.0);
    assert!(t["wall_ms_per_point"].as_f64().unwrap() > 0.0);

    // The k = 31 design holds at k = 31 and fails somewhere in 5…100.
    assert_eq!(v["all_pass"], false, "expected the spec to fail somewhere in 5…100");
    let row = &v["rows"][0];
    let intervals = row["pass_intervals"].as_array().unwrap();
    assert!(
        intervals.iter().any(|i| i["from"].as_f64().unwrap() <= 31.0 && i["to"].as_f64().unwrap() >= 31.0),
        "k = 31 should be inside a pass interval: {intervals:?}"
    );
    let bs = row["boundaries"].as_array().unwrap();
    assert!(!bs.is_empty(), "no pass/fail boundary found");
    for b in bs {
        let (kp, kf) = (b["k_pass"].as_f64().unwrap(), b["k_fail"].as_f64().unwrap());
        assert!((kp - kf).abs() <= 1e-6 * kp.abs().max(kf.abs()) * 1.0001, "bracket {kp}..{kf} too wide");
        assert!(!b["failing_requirements"].as_array().unwrap().is_empty());
        // Sweep exactly the two bracket ends: one passes, the other fails.
        let (lo, hi) = (kp.min(kf), kp.max(kf));
        let range = format!("{lo}:{hi}");
        let w = sweep_json(&["--k-range", &range, "--points", "2"]);
        let pts = w["points"].as_array().unwrap();
        assert_ne!(pts[0]["pass"], pts[1]["pass"], "bracket ends must differ: {pts:?}");
        let pass_at_kp = if kp < kf { &pts[0]["pass"] } else { &pts[1]["pass"] };
        assert_eq!(pass_at_kp, true);
    }
}

#[test]
fn sweep_with_mass_grid_and_text_output() {
    let v =
        sweep_json(&["--k-range", "20:60", "--points", "6", "--mass-range", "0.5:0.7", "--mass-points", "3"]);
    assert_eq!(v["points_total"], 18);
    assert_eq!(v["masses_kg"].as_array().unwrap().len(), 3);
    assert_eq!(v["rows"].as_array().unwrap().len(), 3);
    assert!(v["pass_for_all_masses"].is_array());

    let out = dir().join("sweep.json");
    let _ = std::fs::remove_file(&out);
    let r = result_k31();
    let o = flexloop(&["sweep", r.to_str().unwrap(), "--points", "10", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("worst case") && text.contains("where the specification holds"), "{text}");
    let saved: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(saved["points_total"], 10);
}

fn assert_bad(args: &[&str], needle: &str) {
    let o = flexloop(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: expected exit 2, stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: expected one line, got: {err}");
    assert!(err.contains(needle), "{args:?}: {err:?} should mention {needle:?}");
    assert!(o.stdout.is_empty(), "{args:?}: nothing on stdout");
}

#[test]
fn bad_inputs_exit_2_with_one_line() {
    let r = result_k31().to_str().unwrap().to_string();
    assert_bad(&["sweep", &r, "--k-range", "a:b"], "--k-range");
    assert_bad(&["sweep", &r, "--k-range", "5-100"], "--k-range");
    assert_bad(&["sweep", &r, "--k-range", "100:5"], "FROM must be less than TO");
    assert_bad(&["sweep", &r, "--k-range", "5:5"], "FROM must be less than TO");
    assert_bad(&["sweep", &r, "--k-range", "-5:10"], "> 0");
    assert_bad(&["sweep", &r, "--points", "0"], "--points");
    assert_bad(&["sweep", &r, "--points", "1000001"], "--points");
    assert_bad(&["sweep", &r, "--mass-range", "1.2:0.3"], "--mass-range");
    assert_bad(&["sweep", &r, "--mass-range", "0.3:1.2", "--mass-points", "0"], "--mass-points");
    assert_bad(&["sweep", &r, "--mass-points", "5"], "--mass-range");
    assert_bad(&["sweep", "/nonexistent/result.json"], "cannot read");

    // A result whose plant is a transfer function, not the arm.
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&r).unwrap()).unwrap();
    v["plant"] = serde_json::json!({"type": "transfer_function", "num": [1.0], "den": [1.0, 1.0]});
    let tf = dir().join("tf-plant.json");
    std::fs::write(&tf, serde_json::to_string(&v).unwrap()).unwrap();
    assert_bad(&["sweep", tf.to_str().unwrap()], "flexible_joint");

    let junk = dir().join("junk.json");
    std::fs::write(&junk, "{\"format\": \"something-else\"}").unwrap();
    assert_bad(&["sweep", junk.to_str().unwrap()], "not a flexloop design result");
}

/// Without --k-range/--mass-range the sweep covers the result's uncertainty
/// box (what the design claims), and says so; a range beyond it is flagged.
#[test]
fn sweep_defaults_to_the_result_box() {
    let d = dir();
    let toml = d.join("boxed.toml");
    std::fs::write(
        &toml,
        "[models]\nk_nm_per_rad = { from = 20.0, to = 40.0 }\nmass_kg = { from = 0.5, to = 0.7 }\n\n\
         [design]\nconvex_warm_start = false\n\n[design.search]\nparticles = 8\niterations = 3\n\
         local_iterations = 20\nlocal_starts = 1\n",
    )
    .unwrap();
    let out = d.join("boxed.json");
    let o = flexloop(&["design", toml.to_str().unwrap(), "--out", out.to_str().unwrap(), "--force"]);
    assert!(out.exists(), "design wrote no result: {}", String::from_utf8_lossy(&o.stderr));
    let r = out.to_str().unwrap();
    let o = flexloop(&["sweep", r, "--json", "--points", "5", "--mass-points", "3"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((v["k_from"].as_f64(), v["k_to"].as_f64()), (Some(20.0), Some(40.0)), "{v}");
    let m: Vec<f64> = v["masses_kg"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert_eq!(m, vec![0.5, 0.6, 0.7]);
    let o = flexloop(&["sweep", r, "--points", "5", "--mass-points", "3"]);
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(t.contains("the k range is the result's uncertainty box"), "{t}");
    let o = flexloop(&["sweep", r, "--points", "5", "--k-range", "5:100"]);
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(t.contains("goes beyond the result's uncertainty box (20…40 N·m/rad)"), "{t}");
}
