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

/// `flexloop export RESULT --format c --numeric NUMERIC --ts TS --out OUT --force`.
fn export_c(
    result: &std::path::Path,
    numeric: &str,
    ts: &str,
    out: &std::path::Path,
) -> std::process::Output {
    flexloop(&[
        "export",
        result.to_str().unwrap(),
        "--format",
        "c",
        "--numeric",
        numeric,
        "--ts",
        ts,
        "--out",
        out.to_str().unwrap(),
        "--force",
    ])
}

#[test]
fn a_law_that_loses_the_specification_in_f32_is_refused_naming_the_significand_that_keeps_it() {
    let dir = crate::support::scratch("export-embedded-f32");
    let result = reference("paper_robust_result.json");
    let out = dir.join("ctrl.h");
    let run = |numeric: &str| export_c(&result, numeric, "2e-5", &out);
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
    let run = |numeric: &str| export_c(&result, numeric, "0.001", &out);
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

/// What the embedded export refuses, in one line naming the field, exit 2:
/// fixed point without an output range (a transfer-function plant); a
/// move whose feedforward exceeds the fixed-point output range; a move
/// file that moves nowhere or lasts beyond the bound; a move outside the
/// result's certified gravity range; `move --numeric` without `--ts`.
#[test]
fn embedded_exports_refuse_what_they_cannot_implement() {
    let dir = crate::support::scratch("export-embedded-refusals");
    let dual = reference("dual_workspace_result.json");
    let d = dual.to_str().unwrap();
    let fast = dir.join("fast.json");
    let o = flexloop(&["move", d, "--to", "1", "--duration", "0.05", "--out", fast.to_str().unwrap()]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    let plan: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&fast).unwrap()).unwrap();
    let edit = |f: &dyn Fn(&mut serde_json::Value), name: &str| {
        let mut v = plan.clone();
        f(&mut v);
        let p = dir.join(name);
        std::fs::write(&p, v.to_string()).unwrap();
        p
    };
    let nowhere = edit(&|v| v["trajectory"]["to_rad"] = v["trajectory"]["from_rad"].clone(), "nowhere.json");
    let long = edit(&|v| v["trajectory"]["duration_s"] = serde_json::json!(1e7), "long.json");
    let acc = reference("acc_result.json");
    let angle = reference("paper_robust_result.json");
    let far = dir.join("far.json");
    // A move planned for the workspace design, read by the default (q0 = 0) design.
    let o = flexloop(&[
        "move",
        reference("robust_angle_result.json").to_str().unwrap(),
        "--to",
        "0.8",
        "--out",
        far.to_str().unwrap(),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec!["export", acc.to_str().unwrap(), "--format", "c", "--ts", "0.01", "--numeric", "q31"]
                .into_iter()
                .map(String::from)
                .collect(),
            "plant.torque_limit_nm",
        ),
        (
            vec![
                "export",
                d,
                "--format",
                "c",
                "--ts",
                "0.001",
                "--numeric",
                "q31",
                "--move",
                fast.to_str().unwrap(),
            ]
            .into_iter()
            .map(String::from)
            .collect(),
            "feedforward reaches",
        ),
        (
            vec!["export", d, "--format", "c", "--ts", "0.001", "--move", nowhere.to_str().unwrap()]
                .into_iter()
                .map(String::from)
                .collect(),
            "trajectory.to_rad",
        ),
        (
            vec!["export", d, "--format", "c", "--ts", "0.001", "--move", long.to_str().unwrap()]
                .into_iter()
                .map(String::from)
                .collect(),
            "trajectory.duration_s",
        ),
        (
            vec![
                "export",
                angle.to_str().unwrap(),
                "--format",
                "c",
                "--ts",
                "0.001",
                "--move",
                far.to_str().unwrap(),
            ]
            .into_iter()
            .map(String::from)
            .collect(),
            "cannot hold this move",
        ),
        (vec!["move", d, "--to", "1", "--numeric", "q15"].into_iter().map(String::from).collect(), "--ts"),
    ];
    for (args, needle) in cases {
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        let o = flexloop(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert!(err.contains(needle) && err.lines().count() == 1, "{a:?}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
