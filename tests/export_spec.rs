//! `flexloop export --ts` checks the sampled loop against the design's
//! requirements: with GM ≥ 25.2 dB required, the k = 31 loop meets it
//! continuous (25.37 dB, an independent figure: the Octave and python-control
//! runs of tests/export_octave.rs and export_python.rs reproduce it) but not
//! sampled at 1 ms (25.08 dB, without computation delay); the text table
//! and both scripts say so next to the number.
//!
//! The sampled loop is the one the design's acceptance checks: the
//! specification's `delay_samples` of computation delay z⁻ᵈ included, so
//! that at the specification's sample time the export prints the design's
//! own sampled margins (the default design, tests/reference/paper_robust_result.json).

use crate::support::export::*;
use plant::fmt_g;
use serde_json::Value;

#[test]
fn sampled_loss_of_the_specification_is_flagged() {
    let dir = test_dir("spec");
    let json = result_json_for(&undamped_models()).replace(
        r#""requirements": {}"#,
        r#""requirements": {"gain_margin_db": 25.2, "phase_margin_deg": 30.0, "delay_samples": 0}"#,
    );
    let result = dir.join("result.json");
    std::fs::write(&result, json).unwrap();
    let out = dir.join("table.txt");
    export_with_ts(&result, "text", 0.001, &out);
    let table = std::fs::read_to_string(&out).unwrap();
    println!("{table}");
    let row =
        table.lines().find(|l| l.trim_start().starts_with("k=31") && l.contains("closed loop")).unwrap();
    assert!(row.contains("FAILS the specification: GM 25.08"), "{row}");
    assert!(row.contains("< 25.2 dB"), "{row}");
    let row55 =
        table.lines().find(|l| l.trim_start().starts_with("k=55") && l.contains("closed loop")).unwrap();
    assert!(row55.contains("meets GM ≥ 25.2 dB, PM ≥ 30°"), "{row55}");
    assert!(
        table.contains("1 of 2 sampled loops FAIL the design's specification at Ts = 0.001 s"),
        "{table}"
    );
    for fmt in ["python", "matlab"] {
        let script = dir.join(format!("check.{fmt}"));
        export_with_ts(&result, fmt, 0.001, &script);
        let s = std::fs::read_to_string(&script).unwrap();
        assert!(s.contains("FAILS the specification: GM 25.08"), "{fmt}: {s}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The rows of the sampled-loop table: (label, GM samp, PM samp, verdict).
/// The table may be printed whole or, fitted to the terminal, as two column
/// groups repeating the model label (numbers first, verdicts after): each
/// model's numbers come from its row of seven numbers, its verdict from its
/// row holding "closed loop".
fn sampled_rows(table: &str) -> Vec<(String, String, String, String)> {
    let start = table.find("sampled loop vs the specification").expect("sampled table");
    let head = table[..start].rfind("Sampled loop, Ts").expect("sampled section");
    let mut numbers: Vec<(String, Vec<String>)> = Vec::new();
    let mut verdicts: Vec<(String, String)> = Vec::new();
    for l in table[head..].lines() {
        let tokens: Vec<&str> = l.split_whitespace().collect();
        let n_label = tokens.iter().take_while(|t| t.contains('=') && !t.starts_with('≥')).count();
        if n_label == 0 {
            continue;
        }
        let label = tokens[..n_label].join(" ");
        if let Some((_, verdict)) = l.split_once("closed loop") {
            verdicts.push((label.clone(), verdict.to_string()));
        }
        // label, GM cont, GM samp, GM f32, PM cont, at, PM samp, at
        let rest = &tokens[n_label..];
        if rest.len() >= 7 && rest[..7].iter().all(|t| t.parse::<f64>().is_ok()) {
            numbers.push((label, rest[..7].iter().map(|t| t.to_string()).collect()));
        }
    }
    numbers
        .into_iter()
        .map(|(label, c)| {
            let verdict =
                verdicts.iter().find(|(v, _)| *v == label).map(|(_, v)| v.clone()).unwrap_or_default();
            (label, c[1].clone(), c[5].clone(), verdict)
        })
        .collect()
}

#[test]
fn export_prints_the_designs_sampled_margins_at_its_sample_time() {
    let result = paper_robust_result();
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&result).unwrap()).unwrap();
    let ts = r["requirements"]["sample_time_s"].as_f64().unwrap();
    assert_eq!(r["requirements"]["delay_samples"], 1);
    let (code, table, err) = export_run(&result, "text", &ts.to_string());
    println!("{table}");
    assert_eq!(code, Some(0), "{err}");
    assert!(table.contains("1 sample(s) of computation delay"), "{table}");
    let rows = sampled_rows(&table);
    let models = r["models"].as_array().unwrap();
    assert_eq!(rows.len(), models.len(), "{table}");
    for (m, (label, gm, pm, verdict)) in models.iter().zip(&rows) {
        assert_eq!(m["label"].as_str().unwrap(), label);
        // The design's certification table prints these (worst |GM|, |PM|).
        let want_gm = fmt_g(m["sampled"]["gain_margin_db"].as_f64().unwrap());
        let want_pm = fmt_g(m["sampled"]["phase_margin_deg"].as_f64().unwrap());
        assert_eq!(gm.trim_start_matches('-'), want_gm, "{label}: GM samp");
        assert_eq!(pm.trim_start_matches('-'), want_pm, "{label}: PM samp");
        assert!(verdict.contains("meets GM ≥ 20 dB, PM ≥ 40°"), "{label}: {verdict}");
    }
    // The worst, as `flexloop design` prints it: 20.0105 dB at k = 10, M = 1.2.
    assert!(rows.iter().any(|(l, gm, _, _)| l == "k=10 M=1.2" && gm == "20.0105"), "{table}");
    // At 1.5 ms the delay costs the heavy soft arm its 20 dB (19.74 dB).
    let (code, table, err) = export_run(&result, "text", "0.0015");
    assert_eq!(code, Some(3), "{err}");
    let row = table
        .lines()
        .find(|l| l.trim_start().starts_with("k=10 M=1.2") && l.contains("closed loop"))
        .unwrap();
    assert!(row.contains("FAILS the specification: GM 19.73"), "{row}");
    // The C header copies the same table.
    let dir = test_dir("spec-delay");
    let header = dir.join("ctrl.h");
    export_with_ts(&result, "c", ts, &header);
    let h = std::fs::read_to_string(&header).unwrap();
    assert!(h.contains("20.0105") && h.contains("1 sample(s) of computation delay"), "{h}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn export_takes_the_delay_from_the_specification() {
    let dir = test_dir("spec-delay-d");
    let text = std::fs::read_to_string(paper_robust_result()).unwrap();
    let gm_at = |d: u32| {
        let p = dir.join(format!("d{d}.json"));
        std::fs::write(&p, text.replace(r#""delay_samples": 1"#, &format!(r#""delay_samples": {d}"#)))
            .unwrap();
        let (_, table, err) = export_run(&p, "text", "0.001");
        let rows = sampled_rows(&table);
        assert!(!rows.is_empty(), "{err}");
        rows.iter().find(|r| r.0 == "k=10 M=1.2").unwrap().1.clone()
    };
    // Without delay the loop the issue saw (20.3885 dB); each sample costs more.
    assert_eq!(gm_at(0), "20.3885");
    assert_eq!(gm_at(1), "20.0105");
    let g2: f64 = gm_at(2).parse().unwrap();
    assert!(g2 < 20.0105, "{g2}");
    let _ = std::fs::remove_dir_all(&dir);
}
