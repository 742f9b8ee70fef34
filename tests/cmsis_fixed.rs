//! `export::fixed` against the real CMSIS-DSP: tests/reference/cmsis_fixtures.json,
//! written by tests/reference/cmsis_biquad.py (cmsisdsp 1.10.1, the generic C
//! kernels `arm_biquad_cascade_df1_q15/_q31/_f32`), which quantizes four
//! hand-written cascades with the scaling rule of `export::fixed` written
//! independently in Python.
//!
//! For every cascade, from the same f64 sections:
//! - the scaling (section full scales) and, for q15 and q31, the postShift,
//!   the CMSIS coefficient arrays and the quantized input integers are the
//!   script's, exactly;
//! - the emulator's integer outputs equal CMSIS's bit for bit, including the
//!   PI that integrates past its full scale (q15 saturates, q31 wraps) and the
//!   input burst beyond full scale;
//! - the f32 cascade equals CMSIS's within 1e-6 relative (CMSIS is built
//!   with -ffast-math).

use export::fixed::{self, FixedCascade, Scaling, Word};
use export::sos::{Section, Sos};
use serde_json::Value;

fn fixtures() -> Value {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/cmsis_fixtures.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// f64 values stored as their IEEE-754 bit patterns (exact).
fn exact(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| f64::from_bits(x.as_u64().unwrap())).collect()
}

fn ints(v: &Value) -> Vec<i64> {
    v.as_array().unwrap().iter().map(|x| x.as_i64().unwrap()).collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn three(v: Vec<f64>) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

fn sos(case: &Value) -> Sos {
    let sections = case["sections"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| Section { b: three(exact(&s["b_bits"])), a: three(exact(&s["a_bits"])) })
        .collect();
    Sos { sections, ts_s: case["ts_s"].as_f64().unwrap() }
}

fn scaling(case: &Value) -> Scaling {
    let s = &case["scaling"];
    Scaling {
        input_full_scale: s["input_full_scale"].as_f64().unwrap(),
        margin: s["margin"].as_f64().unwrap(),
        unbounded_peak: s["unbounded_peak"].as_f64(),
    }
}

fn cases() -> Vec<Value> {
    let fx = fixtures();
    let cases = fx["cases"].as_array().unwrap().clone();
    assert_eq!(cases.len(), 4);
    cases
}

#[test]
fn coefficients_post_shift_and_scales_equal_the_independent_script() {
    for case in cases() {
        let name = case["name"].as_str().unwrap();
        let (s, sc) = (sos(&case), scaling(&case));
        let u = exact(&case["input_u_bits"]);
        for (word, key) in [(Word::Q15, "q15"), (Word::Q31, "q31")] {
            let c = FixedCascade::new(&s, word, &sc).unwrap_or_else(|e| panic!("{name} {key}: {e}"));
            let fx = &case[key];
            assert_eq!(c.post_shift as i64, fx["post_shift"].as_i64().unwrap(), "{name} {key}: postShift");
            let got: Vec<i64> = match key {
                "q15" => c.cmsis_q15().unwrap().into_iter().map(i64::from).collect(),
                _ => c.cmsis_q31().unwrap().into_iter().map(i64::from).collect(),
            };
            assert_eq!(got, ints(&fx["coeffs"]), "{name} {key}: coefficient array");
            assert_eq!(c.section_scales, floats(&case["section_scales"]), "{name} {key}: section scales");
            assert_eq!(c.output_scale, *c.section_scales.last().unwrap());
            for (a, b) in c.section_peaks.iter().zip(floats(&case["section_peaks"])) {
                assert!((a - b).abs() <= 1e-8 * b, "{name} {key}: peak {a} vs {b}");
            }
            let x: Vec<i64> = u.iter().map(|&v| c.quantize_input(v).unwrap()).collect();
            assert_eq!(x, ints(&fx["input"]), "{name} {key}: quantized input");
        }
    }
}

#[test]
fn emulator_equals_cmsis_q15_and_q31_bit_for_bit() {
    let mut saturated = false;
    let mut wrapped = false;
    for case in cases() {
        let name = case["name"].as_str().unwrap();
        let (s, sc) = (sos(&case), scaling(&case));
        for (word, key) in [(Word::Q15, "q15"), (Word::Q31, "q31")] {
            let c = FixedCascade::new(&s, word, &sc).unwrap();
            let fx = &case[key];
            let want = ints(&fx["output"]);
            let got = c.run(&ints(&fx["input"])).unwrap();
            if let Some(i) = (0..want.len()).find(|&i| got[i] != want[i]) {
                panic!("{name} {key}: sample {i}: emulator {} vs CMSIS {}", got[i], want[i]);
            }
            assert_eq!(got.len(), want.len());
            // The physical convenience runs the same integers.
            let y = c.run_f64(&exact(&case["input_u_bits"])).unwrap();
            assert!(y.iter().zip(&want).all(|(&p, &q)| p == c.output_value(q)), "{name} {key}: run_f64");
            saturated |= key == "q15" && want.contains(&i64::from(i16::MAX));
            wrapped |= key == "q31" && want.windows(2).any(|w| w[0] > 1 << 30 && w[1] < 0);
        }
    }
    assert!(saturated && wrapped, "the fixtures exercise q15 saturation and q31 wrap");
}

#[test]
fn f32_cascade_matches_cmsis() {
    for case in cases() {
        let name = case["name"].as_str().unwrap();
        let fx = &case["f32"];
        let coeffs = fixed::cmsis_f32_coeffs(&sos(&case)).unwrap();
        let want_c: Vec<f32> = floats(&fx["coeffs"]).into_iter().map(|v| v as f32).collect();
        assert_eq!(coeffs, want_c, "{name}: f32 coefficients");
        let x: Vec<f32> = floats(&fx["input"]).into_iter().map(|v| v as f32).collect();
        let u: Vec<f32> = exact(&case["input_u_bits"]).into_iter().map(|v| v as f32).collect();
        assert_eq!(x, u, "{name}: f32 input");
        let want = floats(&fx["output"]);
        let got = fixed::run_f32(&coeffs, &x).unwrap();
        let peak = want.iter().fold(0f64, |m, v| m.max(v.abs()));
        for (i, (&g, &w)) in got.iter().zip(&want).enumerate() {
            let d = (g as f64 - w).abs();
            assert!(d <= 1e-6 * w.abs().max(1e-3 * peak), "{name}: sample {i}: {g} vs CMSIS {w}");
        }
    }
}
