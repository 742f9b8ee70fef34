//! The embedded export checked after rounding (`flexloop export --format
//! c|rust --numeric f64|f32 --ts TS`): the complete law with its
//! coefficients as the chosen arithmetic holds them, re-evaluated as the
//! sampled loop over the design's box.
//!
//! - The f64 law's worst sampled GM and PM over the box equal the design's
//!   own box check (computed from the continuous controller by Tustin, a
//!   different route: refined by compass search, not by the export's
//!   local grids) to 0.01 dB / 0.01°, for a two-channel and a link-only
//!   design; the f32 law stays within 0.05 of them.
//! - Significand rounding equals the hardware's f32 rounding at 24 bits.
//! - A law whose f32 coefficients lose the specification (the default
//!   design at Ts = 20 µs, poles 6e-6 from z = 1) is written, exits 3, and
//!   names the smallest significand that keeps it, which does keep it and
//!   one bit fewer does not.

use crate::support::flexloop;
use design::result_file::ResultFile;
use export::discrete::Method;
use export::law::{round_significand, Numeric};
use std::path::Path;

fn reference(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference").join(name)
}

fn model(result: &ResultFile, ts: f64) -> export::ExportModel {
    let s = export::Sampling { ts_s: ts, method: Method::Tustin { prewarp_rad_s: None }, polynomials: false };
    export::ExportModel::build(result, "result.json", Some(s)).unwrap()
}

fn read(name: &str) -> ResultFile {
    ResultFile::from_json(&std::fs::read_to_string(reference(name)).unwrap()).unwrap()
}

/// The design's own sampled worst (value, where) of `requirement`.
fn design_worst(name: &str, requirement: &str) -> f64 {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(reference(name)).unwrap()).unwrap();
    let w =
        v["box_check"]["worst"].as_array().unwrap().iter().find(|w| w["requirement"] == requirement).unwrap();
    w["value"].as_f64().unwrap()
}

#[test]
fn the_rounded_law_over_the_box_matches_the_design_box_check() {
    for name in ["dual_workspace_result.json", "robust_angle_result.json"] {
        let r = read(name);
        let (gm, pm) =
            (design_worst(name, "sampled_gain_margin_db"), design_worst(name, "sampled_phase_margin_deg"));
        for (numeric, tol) in [(Numeric::F64, 0.01), (Numeric::F32, 0.05)] {
            let mut m = model(&r, 0.001);
            m.numeric = numeric;
            m.check_rounding(&r).unwrap();
            let c = m.rounding.as_ref().unwrap();
            let (cg, cp) = (c.worst_gain_margin.as_ref().unwrap(), c.worst_phase_margin.as_ref().unwrap());
            println!(
                "{name} {}: GM {} at {} (design {gm}), PM {} at {} (design {pm}), {} points",
                c.numeric, cg.value, cg.at, cp.value, cp.at, c.points
            );
            assert!(c.pass, "{name}: {:?}", c.failing);
            assert!(c.points > 144, "{name}: {} points", c.points);
            assert!(
                (cg.value - gm).abs() <= tol,
                "{name} {}: GM {} vs the design's {gm}",
                c.numeric,
                cg.value
            );
            assert!(
                (cp.value - pm).abs() <= tol,
                "{name} {}: PM {} vs the design's {pm}",
                c.numeric,
                cp.value
            );
        }
    }
}

#[test]
fn significand_rounding_at_24_bits_is_the_hardware_f32_rounding() {
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    for _ in 0..10_000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        // Values spread over many binades, both signs (no f32 overflow or subnormals).
        let v = ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2f64.powi((x % 40) as i32 - 20);
        if v == 0.0 {
            continue;
        }
        assert_eq!(round_significand(v, 24), v as f32 as f64, "{v:e}");
        assert_eq!(round_significand(v, 53), v);
    }
    // By hand: 1 + 2⁻³⁰ rounds to 1 at 24 bits; 1 + 2⁻²³ is kept; 1.5·2⁻⁴ at 2 bits is kept.
    assert_eq!(round_significand(1.0 + 2f64.powi(-30), 24), 1.0);
    assert_eq!(round_significand(1.0 + 2f64.powi(-23), 24), 1.0 + 2f64.powi(-23));
    assert_eq!(round_significand(-0.09375, 2), -0.09375);
}

#[test]
fn a_law_that_loses_the_specification_in_f32_is_refused_naming_the_significand_that_keeps_it() {
    let dir = crate::support::scratch("export-embedded-f32");
    let result = reference("paper_robust_result.json");
    let out = dir.join("ctrl.h");
    let run = |numeric: &str| {
        flexloop(&[
            "export",
            result.to_str().unwrap(),
            "--format",
            "c",
            "--numeric",
            numeric,
            "--ts",
            "2e-5",
            "--out",
            out.to_str().unwrap(),
            "--force",
        ])
    };
    let o = run("f32");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(out.exists(), "the export is written");
    assert!(err.contains("after rounding") && err.contains("f32 law fails"), "{err}");
    let bits: u32 = err
        .split("a ")
        .filter_map(|t| t.split("-bit significand").next().filter(|_| t.contains("-bit significand")))
        .find_map(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("no significand named: {err}"));
    assert!((25..=53).contains(&bits), "{bits}");
    assert!(err.contains("--numeric f64"), "{err}");
    let header = std::fs::read_to_string(&out).unwrap();
    assert!(
        header.contains("#define FLEXLOOP_CTRL_REAL float") && header.contains("FAILS"),
        "the header says it"
    );
    let o = run("f64");
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    // The named length keeps the specification and one bit fewer does not.
    let r = ResultFile::from_json(&std::fs::read_to_string(&result).unwrap()).unwrap();
    let m = model(&r, 2e-5);
    let law = m.law.as_ref().unwrap();
    let grid = export::rounding::GRID_POINTS;
    assert!(export::rounding::check(&m, &law.rounded_to_significand(bits), &r, grid).unwrap().pass);
    assert!(!export::rounding::check(&m, &law.rounded_to_significand(bits - 1), &r, grid).unwrap().pass);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--format cmsis`: every part's coefficient array, run by the real
/// CMSIS-DSP (`cmsisdsp`, the library compiled for python) with
/// `arm_biquad_cascade_df1_f32`, gives that part's unit-step response as
/// flexloop's f64 sections do, to 1e-5 of its peak: the layout
/// {b0, b1, b2, a1, a2} and the sign of a1, a2 are the library's.
#[test]
fn cmsis_coefficient_arrays_run_in_the_real_cmsis_dsp() {
    if !crate::support::export::available("python3", &["-c", "import cmsisdsp, numpy"]) {
        crate::support::skip::skip(
            "cmsis_coefficient_arrays_run_in_the_real_cmsis_dsp",
            "the CMSIS-DSP run of the exported arrays",
            "python3 with cmsisdsp not installed (pip install --only-binary=:all: --no-deps cmsisdsp==1.10.1)",
        );
        return;
    }
    let dir = crate::support::scratch("export-embedded-cmsis");
    let result = reference("dual_workspace_result.json");
    let header = dir.join("ctrl.h");
    let o = flexloop(&[
        "export",
        result.to_str().unwrap(),
        "--format",
        "cmsis",
        "--ts",
        "0.001",
        "--out",
        header.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&header).unwrap();
    let r = read("dual_workspace_result.json");
    let m = model(&r, 0.001);
    let law = m.law.as_ref().unwrap();
    let n = 3000;
    for p in &law.parts {
        // The array as printed: `NAME_law_<id>_coeffs[...] = { v, v, ... };`.
        let key = format!("flexloop_ctrl_law_{}_coeffs[", p.id);
        let at = text.find(&key).unwrap_or_else(|| panic!("no array {key}"));
        let body = &text[at..];
        let (open, close) = (body.find('{').unwrap(), body.find('}').unwrap());
        let coeffs: Vec<f64> = body[open + 1..close]
            .split(',')
            .map(|v| v.trim().trim_end_matches('f').parse().unwrap())
            .collect();
        assert_eq!(coeffs.len(), 5 * p.sos.sections.len(), "{}", p.id);
        let script = format!(
            "import numpy as np, cmsisdsp as dsp\nc = np.array({coeffs:?}, np.float32)\nS = dsp.arm_biquad_casd_df1_inst_f32()\ndsp.arm_biquad_cascade_df1_init_f32(S, {}, c, np.zeros({}, np.float32))\ny = dsp.arm_biquad_cascade_df1_f32(S, np.ones({n}, np.float32))\nprint(' '.join(repr(float(v)) for v in y))\n",
            p.sos.sections.len(),
            4 * p.sos.sections.len()
        );
        let o = std::process::Command::new("python3").arg("-c").arg(&script).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let got: Vec<f64> =
            String::from_utf8_lossy(&o.stdout).split_whitespace().map(|v| v.parse().unwrap()).collect();
        let want: Vec<f64> = p.sos.simulate::<f64>(&vec![1.0; n]);
        let peak = want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let worst = got.iter().zip(&want).map(|(g, w)| (g - w).abs()).fold(0.0, f64::max);
        println!("{}: CMSIS-DSP f32 vs flexloop f64 sections, worst {worst:e} of peak {peak}", p.id);
        assert!(worst <= 1e-5 * peak, "{}: {worst} vs peak {peak}", p.id);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// q15 and q31: the default design's q15 law is refused (its signals'
/// quantization moves the arm: the floor shifts of sections with poles
/// near z = 1 bias their outputs), naming the smallest word that keeps
/// the specification; that word does, one bit fewer does not; the q31 law
/// is checked good over the box and follows the f64 law within 0.05 %.
#[test]
fn the_default_design_in_q15_is_refused_with_the_word_length_that_keeps_it() {
    let dir = crate::support::scratch("export-embedded-q15");
    let result = reference("paper_robust_result.json");
    let out = dir.join("ctrl.h");
    let run = |numeric: &str| {
        flexloop(&[
            "export",
            result.to_str().unwrap(),
            "--format",
            "c",
            "--numeric",
            numeric,
            "--ts",
            "0.001",
            "--out",
            out.to_str().unwrap(),
            "--force",
        ])
    };
    let o = run("q15");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("q15 law fails"), "{err}");
    let bits: u32 = err
        .split("has ")
        .nth(1)
        .and_then(|t| t.split(" bits").next())
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or_else(|| panic!("no word length named: {err}"));
    assert!((17..=32).contains(&bits), "{bits}");
    let o = run("q31");
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let r = ResultFile::from_json(&std::fs::read_to_string(&result).unwrap()).unwrap();
    let m = model(&r, 0.001);
    let law = m.law.as_ref().unwrap();
    let keeps = |b: u32| {
        let f = export::fixed_law::FixedLaw::new(law, export::fixed::Word::with_bits(b).unwrap()).unwrap();
        let (h, dev) = export::rounding::headroom_runs(&f, &r).unwrap();
        export::rounding::check(&m, &f.as_law(), &r, export::rounding::GRID_POINTS).unwrap().pass
            && h.iter().all(|h| h.overflows == 0)
            && dev.0 <= export::rounding::MAX_DEVIATION_FRACTION
    };
    assert!(keeps(bits) && !keeps(bits - 1), "{bits} bits");
    let mut m31 = model(&r, 0.001);
    m31.numeric = Numeric::Q31;
    m31.check_rounding(&r).unwrap();
    let c = m31.rounding.unwrap();
    assert!(c.pass, "{:?}", c.failing);
    assert!(c.deviation.unwrap().0 < 5e-4);
    let _ = std::fs::remove_dir_all(&dir);
}
