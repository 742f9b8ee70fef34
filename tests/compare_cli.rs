//! `flexloop compare`: text and JSON output on a hand-written result for the
//! paper's arm (k = 31) with a stabilizing pid2 compensator. Before (the
//! plant alone under unity feedback) is marginal, after is stable; every
//! number is recomputed, so the stored evaluation is deliberately absent.

use crate::support::{flexloop, scratch};

/// The hand-written result (also the fixture of `table_width`).
pub(crate) const RESULT: &str = r#"{
  "format": "flexloop-design-result",
  "version": 1,
  "structure": "pid2",
  "formula": "(Kp + Ki/s + Kd·s) / (s²/ωf² + 2ζf·s/ωf + 1)",
  "parameters": [],
  "controller": {
    "structure": "pid2",
    "num": [220.53513857270832, 23.83468288071025, 5078.241748195495],
    "den": [1.0, 87.41055053689185, 1718.1934781890925, 0.0]
  },
  "plant": {"type": "flexible_joint", "ja_kg_m2": 0.03, "jm_kg_m2": 0.004, "g_m_s2": 9.81,
            "l_m": 0.135, "mass_kg": 0.6, "k_nm_per_rad": 31.0},
  "requirements": {"gain_margin_db": 20.0, "phase_margin_deg": 40.0},
  "objective": "settling_time",
  "models": [{"label": "k=31", "k": 31.0,
              "plant": {"num": [31.0], "den": [0.00012, 0.0, 1.05717844, 0.0, 24.63291]}}],
  "certified": true
}"#;

fn result_file(dir: &std::path::Path) -> String {
    let p = dir.join("result.json");
    std::fs::write(&p, RESULT).unwrap();
    p.to_string_lossy().into_owned()
}

#[test]
fn compare_json_before_marginal_after_stable() {
    let dir = scratch("compare-json");
    let out = flexloop(&["compare", &result_file(&dir), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["structure"], "pid2");
    assert_eq!(v["required_gain_margin_db"], 20.0);
    let m = &v["models"][0];
    assert_eq!(m["label"], "k=31");
    assert_eq!(m["flexible_modes"].as_array().unwrap().len(), 2);
    for side in ["before", "after"] {
        for field in [
            "stability",
            "marginal",
            "closed_loop_poles",
            "rise_time_s",
            "settling_time_s",
            "overshoot_pct",
            "gain_margin_db",
            "gain_margin_freq_rad_s",
            "phase_margin_deg",
            "phase_margin_freq_rad_s",
            "delay_margin_s",
            "real_negative_bands",
            "disk_alpha",
            "disk_gain_margin_db",
            "disk_phase_margin_deg",
            "ms",
            "mode_damping",
            "meets_spec",
        ] {
            assert!(m[side].get(field).is_some(), "{side}.{field} missing in {}", m[side]);
        }
    }
    let (b, a) = (&m["before"], &m["after"]);
    // The paper's plant under unity feedback: closed-loop poles ±j7.276, ±j93.58 (D + N is a
    // quadratic in s²).
    assert_eq!(b["stability"], "marginal");
    assert_eq!(b["marginal"], true);
    assert!(b["settling_time_s"].is_null());
    assert_eq!(b["meets_spec"], false);
    assert!(!b["real_negative_bands"].as_array().unwrap().is_empty());
    let bd = b["mode_damping"].as_array().unwrap();
    assert_eq!(bd.len(), 2);
    assert!((bd[0]["closed_loop_freq_rad_s"].as_f64().unwrap() - 7.276).abs() < 0.01, "{bd:?}");
    assert!((bd[1]["closed_loop_freq_rad_s"].as_f64().unwrap() - 93.58).abs() < 0.1, "{bd:?}");
    assert!(bd.iter().all(|d| d["damping_ratio"].as_f64().unwrap().abs() < 1e-6));
    // With the compensator: stable, both flexible modes damped, finite settling.
    assert_eq!(a["stability"], "stable");
    assert!(a["settling_time_s"].as_f64().unwrap() > 0.0);
    assert!(a["disk_alpha"].as_f64().unwrap() > 0.0);
    assert!(a["ms"].as_f64().unwrap() >= 1.0);
    let ad = a["mode_damping"].as_array().unwrap();
    assert_eq!(ad.len(), 2);
    assert!(ad.iter().all(|d| d["damping_ratio"].as_f64().unwrap() > 0.0), "{ad:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_text_table() {
    let dir = scratch("compare-text");
    // --wide: one line per row (by default long cells wrap to fit 100 columns).
    let out = flexloop(&["compare", &result_file(&dir), "--wide"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "model k=31",
        "before (G alone)",
        "after (C·G)",
        "closed-loop stability",
        "rise time 10–90 % (s)",
        "settling time 2 % (s)",
        "overshoot (%)",
        "gain margin, closest to 0 dB (dB)",
        "phase margin, smallest |PM| (°)",
        "gain crossovers: ω, PM, |PM| checked (°)",
        "phase crossovers: ω, GM, distance checked (dB)",
        "delay margin (s)",
        "disk margin α",
        "disk gain margin (dB)",
        "disk phase margin (°)",
        "Ms = ‖S‖∞",
        "damping ζ near mode 1",
        "damping ζ near mode 2",
        "meets the specification",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    // The verdict carries its reason on the same line.
    let verdict = text.lines().find(|l| l.contains("meets the specification")).unwrap();
    assert!(
        verdict.contains("yes (stable, every phase crossover ≥") || verdict.contains("no: "),
        "{verdict}"
    );
    let stab = text.lines().find(|l| l.contains("closed-loop stability")).unwrap();
    let cols: Vec<&str> = stab.split_whitespace().collect();
    assert_eq!(cols[cols.len() - 2..], ["marginal", "stable"], "{stab}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn compare_rejects_foreign_and_missing_files_with_one_line() {
    let dir = scratch("compare-bad");
    let foreign = dir.join("foreign.json");
    std::fs::write(&foreign, r#"{"format": "something-else", "version": 1}"#).unwrap();
    let garbage = dir.join("garbage.json");
    std::fs::write(&garbage, "not json at all").unwrap();
    let missing = dir.join("missing.json");
    for p in [&foreign, &garbage, &missing] {
        let out = flexloop(&["compare", &p.to_string_lossy()]);
        assert_eq!(out.status.code(), Some(2), "{}", p.display());
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.starts_with("flexloop: ") && err.contains(&*p.to_string_lossy()), "{err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A result over the paper's box: the fragile design that cancels the
/// pendulum mode (unstable below M ≈ 0.5866 kg, numpy roots in
/// tests/reference/robust_fixtures.json) and a robust one from the same
/// fixtures; compare recomputes the box and says which meets it.
fn box_result(num: &[f64], den: &[f64]) -> String {
    let req = serde_json::to_value(design::spec::Requirements::paper_robust()).unwrap();
    let v = serde_json::json!({
        "format": "flexloop-design-result",
        "version": 2,
        "structure": "pid2z",
        "controller": {"structure": "pid2z", "num": num, "den": den},
        "plant": {"type": "flexible_joint", "ja_kg_m2": 0.03, "jm_kg_m2": 0.004, "g_m_s2": 9.81,
                  "l_m": 0.135, "mass_kg": 0.6, "k_nm_per_rad": 31.0, "torque_limit_nm": 2.0},
        "requirements": req,
        "objective": "settling_time",
        "models": [{"label": "k=31", "k": 31.0,
                    "plant": {"num": [31.0], "den": [0.00012, 0.0, 1.05717844, 0.0, 24.63291]}}],
        "certified": true,
        "uncertainty_box": {"k_nm_per_rad": {"from": 10.0, "to": 55.0}, "mass_kg": {"from": 0.3, "to": 1.2},
                            "angle_max_rad": 0.0, "lists": {},
                            "nominal": {"ja_kg_m2": 0.03, "jm_kg_m2": 0.004, "g_m_s2": 9.81, "l_m": 0.135,
                                        "mass_kg": 0.6, "k_nm_per_rad": 31.0}}
    });
    v.to_string()
}

#[test]
fn compare_recomputes_the_box_and_never_claims_a_failing_design() {
    let fx: serde_json::Value = serde_json::from_str(include_str!("reference/robust_fixtures.json")).unwrap();
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    };
    let d = scratch("compare-box");
    for (name, c, meets) in [("fragile", &fx["fragile"], false), ("robust", &fx["controller"], true)] {
        let p = d.join(format!("{name}.json"));
        std::fs::write(&p, box_result(&nums(&c["num"]), &nums(&c["den"]))).unwrap();
        let out = flexloop(&["compare", p.to_str().unwrap()]);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(text.contains("Over the uncertainty box"), "{name}: {text}");
        if meets {
            assert!(text.contains("meets the specification over the box: yes"), "{name}: {text}");
            assert!(text.contains("certified over the box (proof)"), "{name}: {text}");
        } else {
            let line = text.lines().find(|l| l.starts_with("meets the specification over the box")).unwrap();
            assert!(line.contains("NO") && line.contains("closed_loop_stable"), "{line}");
            assert!(!text.contains("meets the specification over the box: yes"));
        }
    }
}

#[test]
fn report_shows_the_box_heat_maps_and_the_disturbance_response() {
    let fx: serde_json::Value = serde_json::from_str(include_str!("reference/robust_fixtures.json")).unwrap();
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    };
    let d = scratch("report-box");
    for (name, c, meets) in [("fragile", &fx["fragile"], false), ("robust", &fx["controller"], true)] {
        let p = d.join(format!("{name}.json"));
        std::fs::write(&p, box_result(&nums(&c["num"]), &nums(&c["den"]))).unwrap();
        let out_dir = d.join(format!("rep-{name}"));
        let out = flexloop(&["report", p.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
        for f in ["box.png", "box.svg", "disturbance.png", "disturbance.svg"] {
            assert!(out_dir.join(f).is_file(), "{name}: {f} missing");
        }
        let md = std::fs::read_to_string(out_dir.join("summary.md")).unwrap();
        let svg = std::fs::read_to_string(out_dir.join("box.svg")).unwrap();
        if meets {
            assert!(md.contains("Meets the specification over the box: yes"), "{md}");
            assert!(!svg.contains("fails a requirement"), "no failing cell for the robust design");
        } else {
            assert!(md.contains("Meets the specification over the box: NO"), "{md}");
            assert!(svg.contains("fails a requirement"), "failing cells are marked");
        }
    }
}

/// A loop made unstable by a 100× gain: its responses grow past the double
/// range over the plot horizon; the report draws them as far as they stay
/// finite instead of failing ("time response overflowed").
#[test]
fn report_of_an_unstable_loop_draws_its_divergence() {
    let fx: serde_json::Value = serde_json::from_str(include_str!("reference/robust_fixtures.json")).unwrap();
    let nums = |v: &serde_json::Value| -> Vec<f64> {
        v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
    };
    let d = scratch("report-unstable");
    let num: Vec<f64> = nums(&fx["fragile"]["num"]).iter().map(|v| 100.0 * v).collect();
    let p = d.join("g100.json");
    std::fs::write(&p, box_result(&num, &nums(&fx["fragile"]["den"]))).unwrap();
    let out_dir = d.join("rep");
    let out = flexloop(&["report", p.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let md = std::fs::read_to_string(out_dir.join("summary.md")).unwrap();
    assert!(md.contains("Meets the specification over the box: NO"), "{md}");
    assert!(out_dir.join("step.png").is_file());
}
