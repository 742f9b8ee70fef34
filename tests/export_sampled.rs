//! Sampled-loop margins against independent references, table-driven across
//! the sample time (1e-2 … 1e-12 s): tests/reference/sampled_fixtures.json,
//! written by tests/reference/sampled_margins.py (80-digit mpmath from the
//! definitions: ZOH by the matrix exponential, Tustin by the bilinear
//! state-space formulas, closed-loop eigenvalues; python-control and the
//! first-order formula `PM − κ·ω_c·Ts` as cross-checks).
//!
//! - The library's sampled margins (plant::sampled) agree
//!   with the reference at every sample time, even where the export refuses
//!   to print coefficients.
//! - `flexloop export --format json` prints those margins wherever it
//!   prints anything; where the f64 second-order sections cannot reproduce
//!   the controller it refuses in one line naming --ts, its value and the
//!   smallest accurate sample time, and that sample time is accepted (the
//!   fixtures have no computation delay: the results say `delay_samples = 0`).
//!   The suggestion is one deterministic rule: the same on every call,
//!   accepted, and anything below it refused.
//! - The coefficients themselves: the f64 sections reproduce the exact
//!   discretization to the reported accuracy, which grows like 1/Ts².

use crate::support::export::*;
use export::discrete::{self, Method};
use export::wplane::sos_w;
use plant::sampled::{self, wplane};
use plant::TransferFunction;
use serde_json::Value;

fn fixtures() -> Value {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/sampled_fixtures.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn method(case: &Value) -> Method {
    match case["method"].as_str().unwrap() {
        "zoh" => Method::Zoh,
        _ => Method::Tustin { prewarp_rad_s: case["prewarp_rad_s"].as_f64() },
    }
}

fn label(case: &Value) -> String {
    format!(
        "{} {}{} Ts={:e}",
        case["loop"].as_str().unwrap(),
        case["method"].as_str().unwrap(),
        case["prewarp_rad_s"].as_f64().map(|w| format!(" prewarp {w}")).unwrap_or_default(),
        case["ts_s"].as_f64().unwrap()
    )
}

/// Tolerances: PM and GM to 1e-6 (° and dB) for the crossovers that matter
/// (|GM| < 60 dB); the far phase crossovers near π/Ts, where |L| < 1e-3,
/// to 1e-6 relative in dB; frequencies to 1e-9 relative; Ms, Mt, disk α to 1e-9.
fn compare(what: &str, m: &Value, r: &Value) -> Vec<String> {
    let mut bad = Vec::new();
    let chk = |bad: &mut Vec<String>, name: &str, a: f64, b: f64, tol: f64| {
        let within = (a - b).abs() <= tol; // false for NaN
        if !within {
            bad.push(format!(
                "{what}: {name} {a} vs reference {b} (diff {:.2e}, tol {tol:.0e})",
                (a - b).abs()
            ));
        }
    };
    let gc = r["gain_crossovers"].as_array().unwrap();
    let mgc = m["gain_crossovers"].as_array().unwrap();
    if gc.len() != mgc.len() {
        bad.push(format!(
            "{what}: {} gain crossovers vs reference {}: {mgc:?} vs {gc:?}",
            mgc.len(),
            gc.len()
        ));
    } else {
        for (a, b) in mgc.iter().zip(gc) {
            let (wa, wb) = (a["freq_rad_s"].as_f64().unwrap(), b["freq_rad_s"].as_f64().unwrap());
            chk(&mut bad, "gain crossover rad/s", wa, wb, 1e-9 * wb);
            chk(
                &mut bad,
                "PM °",
                a["phase_margin_deg"].as_f64().unwrap(),
                b["phase_margin_deg"].as_f64().unwrap(),
                1e-6,
            );
        }
    }
    let pc = r["phase_crossovers"].as_array().unwrap();
    let mpc = m["phase_crossovers"].as_array().unwrap();
    if pc.len() != mpc.len() {
        bad.push(format!(
            "{what}: {} phase crossovers vs reference {}: {mpc:?} vs {pc:?}",
            mpc.len(),
            pc.len()
        ));
    } else {
        for (a, b) in mpc.iter().zip(pc) {
            let (wa, wb) = (a["freq_rad_s"].as_f64().unwrap(), b["freq_rad_s"].as_f64().unwrap());
            chk(&mut bad, "phase crossover rad/s", wa, wb, 1e-9 * wb);
            let (ga, gb) = (a["gain_margin_db"].as_f64().unwrap(), b["gain_margin_db"].as_f64().unwrap());
            chk(&mut bad, "GM dB", ga, gb, if gb.abs() < 60.0 { 1e-6 } else { 1e-6 * gb.abs() });
        }
    }
    let stable = m["closed_loop_stability"].as_str().unwrap() == "stable";
    if stable != r["closed_loop_stable"].as_bool().unwrap() {
        bad.push(format!(
            "{what}: closed loop {} vs reference stable = {}",
            m["closed_loop_stability"], r["closed_loop_stable"]
        ));
    }
    if stable {
        chk(&mut bad, "Ms", m["ms"].as_f64().unwrap(), r["ms"].as_f64().unwrap(), 1e-9);
        chk(&mut bad, "Mt", m["mt"].as_f64().unwrap(), r["mt"].as_f64().unwrap(), 1e-9);
        chk(
            &mut bad,
            "disk α",
            m["disk_margin"]["alpha"].as_f64().unwrap(),
            r["disk_alpha"].as_f64().unwrap(),
            1e-9,
        );
    }
    bad
}

/// The library's sampled margins, bypassing the export's coefficient check.
fn library_margins(case: &Value) -> Value {
    let c = TransferFunction::new(&floats(&case["controller"]["num"]), &floats(&case["controller"]["den"]))
        .unwrap();
    let g = TransferFunction::new(&floats(&case["plant"]["num"]), &floats(&case["plant"]["den"])).unwrap();
    let ts = case["ts_s"].as_f64().unwrap();
    let cd = discrete::discretize(&c, ts, method(case)).unwrap();
    let gd = wplane::zoh_w(&g, ts).unwrap();
    let sm = sampled::sampled_margins(&cd.w.series(&gd)).unwrap();
    serde_json::to_value(&sm.margins).unwrap()
}

fn headline(m: &Value) -> String {
    let f = |v: &Value| v.as_f64().map(|x| format!("{x:.6}")).unwrap_or("—".into());
    format!(
        "GM {:>10} PM {:>10} {}",
        f(&m["gain_margin_db"]),
        f(&m["phase_margin_deg"]),
        m["closed_loop_stability"]
            .as_str()
            .or(m["closed_loop_stable"].as_bool().map(|b| if b { "stable" } else { "unstable" }))
            .unwrap_or("?")
    )
}

#[test]
fn library_sampled_margins_match_the_reference_at_every_sample_time() {
    let fx = fixtures();
    let mut bad = Vec::new();
    let cases = fx["cases"].as_array().unwrap();
    assert!(cases.len() >= 60, "{} cases", cases.len());
    for case in cases {
        let m = library_margins(case);
        let r = &case["reference"];
        println!("{:40} flexloop {}   reference {}", label(case), headline(&m), headline(r));
        bad.extend(compare(&label(case), &m, r));
        // The small-Ts expansion, as a sanity check of the reference itself.
        let ts = case["ts_s"].as_f64().unwrap();
        if ts <= 1e-6 {
            let fo = case["first_order_pm_deg"].as_f64().unwrap();
            let pm = m["phase_margin_deg"].as_f64().unwrap();
            assert!((pm - fo).abs() < 1e-6, "{}: PM {pm} vs first-order {fo}", label(case));
        }
    }
    assert!(bad.is_empty(), "{} disagreement(s):\n  {}", bad.len(), bad.join("\n  "));
}

#[test]
fn export_prints_reference_margins_or_refuses_naming_the_smallest_ts() {
    let fx = fixtures();
    let dir = test_dir("sampled");
    let mut bad = Vec::new();
    let mut refused = 0;
    let mut printed = 0;
    let mut suggestions = std::collections::BTreeMap::new();
    for case in fx["cases"].as_array().unwrap() {
        let name = label(case);
        let file = dir.join(format!("{}.json", case["loop"].as_str().unwrap()));
        if !file.exists() {
            let r = serde_json::json!({
                "format": "flexloop-design-result", "version": 1, "structure": "pid2", "formula": "",
                "parameters": [], "controller": {"structure": "pid2", "num": case["controller"]["num"], "den": case["controller"]["den"]},
                "plant": {"type": "transfer_function", "num": case["plant"]["num"], "den": case["plant"]["den"]},
                "requirements": {"delay_samples": 0}, "objective": "settling_time",
                "models": [{"label": "k=31", "plant": case["plant"]}], "certified": false
            });
            std::fs::write(&file, r.to_string()).unwrap();
        }
        let ts = case["ts_s"].as_f64().unwrap();
        let ts_arg = format!("{ts:e}");
        let mut args = vec!["export", file.to_str().unwrap(), "--format", "json", "--ts", &ts_arg];
        let wp;
        args.extend(["--method", case["method"].as_str().unwrap()]);
        if let Some(w) = case["prewarp_rad_s"].as_f64() {
            wp = w.to_string();
            args.extend(["--prewarp", &wp]);
        }
        let o = flexloop(&args);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        // Exit 3: printed, with a sampled loop failing the specification.
        if matches!(o.status.code(), Some(0 | 3)) {
            printed += 1;
            let v: Value = serde_json::from_slice(&o.stdout).unwrap();
            bad.extend(compare(
                &format!("CLI {name}"),
                &v["models"][0]["sampled_margins"],
                &case["reference"],
            ));
            let acc = &v["discrete"]["coefficient_accuracy"];
            assert!(acc["sos_max_rel_error"].as_f64().unwrap() <= 1e-4, "{name}: {acc}");
        } else {
            refused += 1;
            let code = o.status.code();
            assert!(code.is_some() && code != Some(0) && code != Some(101), "{name}: exit {code:?}");
            assert_eq!(err.lines().count(), 1, "{name}: {err}");
            assert!(err.starts_with("flexloop: ") && !err.contains("panicked"), "{name}: {err}");
            assert!(err.contains(&format!("--ts {ts_arg} s is too small")), "{name}: {err}");
            let t: f64 = err
                .split("use --ts ≥ ")
                .nth(1)
                .and_then(|s| s.split(' ').next())
                .and_then(|s| s.parse().ok())
                .unwrap_or_else(|| panic!("{name}: no smallest --ts in {err}"));
            assert!(t > ts, "{name}: suggests {t}");
            let wp = case["prewarp_rad_s"].as_f64().map(|w| w.to_string());
            let key = (file.clone(), case["method"].as_str().unwrap().to_string(), wp);
            let e = suggestions.entry(key).or_insert(t);
            *e = f64::max(*e, t);
        }
    }
    // Each suggested sample time is accepted.
    for ((file, m, wp), t) in &suggestions {
        let ts_arg = format!("{t:e}");
        let mut args =
            vec!["export", file.to_str().unwrap(), "--format", "json", "--ts", &ts_arg, "--method", m];
        if let Some(w) = wp {
            args.extend(["--prewarp", w.as_str()]);
        }
        let o = flexloop(&args);
        assert!(matches!(o.status.code(), Some(0 | 3)), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
    println!(
        "{printed} printed, {refused} refused, suggestions {:?}",
        suggestions.values().collect::<Vec<_>>()
    );
    assert!(printed >= 20 && refused >= 20, "{printed} printed, {refused} refused");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(bad.is_empty(), "{} disagreement(s):\n  {}", bad.len(), bad.join("\n  "));
}

#[test]
fn section_coefficient_error_grows_like_one_over_ts_squared() {
    // The sections' error at ω → 0 is the rounding of the numerator section holding
    // the zeros −0.1425 and −2.2975 rad/s: ≈ ε/(|z₁z₂|·Ts²) with |z₁z₂| = 0.327 rad²/s².
    let c = TransferFunction::new(
        &[176.32059631685408, 430.2194477390662, 57.71965702069263],
        &[1.0, 58.02909102700863, 1452.921620918612, 0.0],
    )
    .unwrap();
    for ts in [1e-3, 1e-4, 1e-5, 1e-6] {
        let cd = discrete::discretize(&c, ts, Method::Zoh).unwrap();
        let sos = export::sos::from_zpk(&cd.zpk, ts).unwrap();
        let freqs: Vec<f64> = (0..100).map(|k| 1e-3 * 10f64.powf(k as f64 * 0.05)).collect();
        let (e, _) = wplane::max_rel_deviation(&sos_w(&sos), &cd.w, &freqs);
        let model = f64::EPSILON / (0.327 * ts * ts);
        println!("Ts {ts:e}: sections off by {e:.2e}, ε/(|z₁z₂|Ts²) = {model:.2e}");
        assert!(e <= 2.0 * model && e >= 1e-3 * model, "{ts}: {e} vs {model}");
    }
}

/// The smallest --ts named in a refusal.
fn suggested_ts(err: &str) -> f64 {
    err.split("use --ts ≥ ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no smallest --ts in {err}"))
}

#[test]
fn smallest_accepted_ts_is_one_deterministic_rule() {
    // The default design at small sample times: python and matlab print the
    // expanded num/den in z, which fail first (about 5e-5 s), c the sections.
    let result = paper_robust_result();
    for fmt in ["python", "matlab", "c"] {
        let asked = ["1e-9", "1e-8", "1e-7", "5e-7", "1e-6", "5e-6", "2e-5", "5e-5"];
        let mut seen = Vec::new();
        for ts in asked.iter().chain(&asked) {
            let (code, _, err) = export_run(&result, fmt, ts);
            if code == Some(2) {
                seen.push(suggested_ts(&err));
            }
        }
        assert!(!seen.is_empty(), "{fmt}: nothing refused");
        let t = seen[0];
        assert!(seen.iter().all(|&s| s == t), "{fmt}: suggestions move: {seen:?}");
        // The suggestion itself is accepted, just below it is refused naming it again.
        let (code, _, err) = export_run(&result, fmt, &format!("{t:e}"));
        assert!(matches!(code, Some(0 | 3)), "{fmt} --ts {t:e}: {err}");
        for f in [0.99, 0.999] {
            let below = format!("{:e}", t * f);
            let (code, _, err) = export_run(&result, fmt, &below);
            assert_eq!(code, Some(2), "{fmt} --ts {below} accepted below the suggested {t:e}");
            assert_eq!(suggested_ts(&err), t, "{fmt} --ts {below}: {err}");
        }
        println!("{fmt}: smallest --ts {t:e} s");
    }
}
