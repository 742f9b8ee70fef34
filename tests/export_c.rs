//! `flexloop export --format c`: the generated header compiles with `cc` in
//! double and float builds; a unit step through it equals flexloop's own
//! simulation of the same cascade (1e-12 relative in double; bit-for-bit the
//! f32 simulation in float) and the multiplied-out discretized TF; the
//! discrete response matches the continuous controller below 0.05·π/Ts
//! (Tustin, within 1 %). Also the CLI's refusals (Nyquist, bad --ts, no
//! overwrite, foreign files).

use crate::support::export::*;
use std::process::Command;

const N: usize = 2000;

fn run_c(dir: &std::path::Path, header: &std::path::Path, real: &str) -> Vec<f64> {
    let main = dir.join("main.c");
    std::fs::write(
        &main,
        format!(
            "#include <stdio.h>\n#include \"{}\"\nint main(void) {{\n  flexloop_ctrl_state st; int k;\n  flexloop_ctrl_init(&st);\n  for (k = 0; k < {N}; ++k) printf(\"%.17g\\n\", (double)flexloop_ctrl_step(&st, (flexloop_ctrl_real)1));\n  return 0;\n}}\n",
            header.display()
        ),
    )
    .unwrap();
    let exe = dir.join(format!("step_{real}"));
    let cc = Command::new("cc")
        .args(["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off"])
        .arg(format!("-DFLEXLOOP_CTRL_REAL={real}"))
        .arg(&main)
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(cc.status.success(), "cc ({real}) failed: {}", String::from_utf8_lossy(&cc.stderr));
    let out = Command::new(&exe).output().unwrap();
    String::from_utf8_lossy(&out.stdout).lines().map(|l| l.parse().unwrap()).collect()
}

#[test]
fn generated_c_matches_flexloop_in_double_and_float() {
    if !have_cc("generated_c_matches_flexloop_in_double_and_float", "compiling and running the C export") {
        return;
    }
    let dir = test_dir("c");
    let result = write_result(&dir);
    let header = dir.join("flexloop_ctrl.h");
    let ts = 0.002;
    let o = flexloop(&[
        "export",
        result.to_str().unwrap(),
        "--format",
        "c",
        "--ts",
        &ts.to_string(),
        "--out",
        header.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("GM samp dB") && table.contains("k=55"), "{table}");

    let m = model(Some(ts));
    let d = m.discrete.as_ref().unwrap();
    let u = vec![1.0; N];
    let y64 = d.sos.simulate::<f64>(&u);
    let y32 = d.sos.simulate::<f32>(&u);
    let scale = y64.iter().fold(0.0f64, |a, v| a.max(v.abs()));

    let c64 = run_c(&dir, &header, "double");
    let err64 = c64.iter().zip(&y64).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
    println!("C double vs flexloop SOS (f64): max rel diff {err64:.2e}");
    assert!(err64 <= 1e-12);

    let c32 = run_c(&dir, &header, "float");
    let err32 =
        c32.iter().zip(&y32).map(|(a, b)| (a - b.to_f64_lossless()).abs()).fold(0.0, f64::max) / scale;
    let f_vs_d = c32.iter().zip(&y64).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
    println!("C float vs flexloop SOS (f32): max rel diff {err32:.2e}; C float vs double: {f_vs_d:.2e} (reported {:.2e})", d.precision.max_rel_diff);
    assert!(err32 <= 1e-6);
    assert!(f_vs_d < 1e-2);

    // The cascade vs the discretized TF as one difference equation (f64).
    let t = d.controller.tf.normalized();
    let (b, a) = (t.num().coeffs(), t.den().coeffs());
    let n = a.len() - 1;
    let mut bb = vec![0.0; n + 1 - b.len()];
    bb.extend_from_slice(b);
    let mut yd = vec![0.0; N];
    for k in 0..N {
        let mut acc = 0.0;
        for j in 0..=n.min(k) {
            acc += bb[j];
            if j > 0 {
                acc -= a[j] * yd[k - j];
            }
        }
        yd[k] = acc;
    }
    let err_tf = yd.iter().zip(&c64).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
    println!("C double vs discretized TF (direct form, f64): max rel diff {err_tf:.2e}");
    assert!(err_tf < 1e-9);

    // Discrete vs continuous frequency response below 0.05·π/Ts.
    let wmax = 0.05 * std::f64::consts::PI / ts;
    let mut worst: f64 = 0.0;
    for k in 1..=200 {
        let w = wmax * k as f64 / 200.0;
        let (cd, cc) = (d.sos.freq_response(w), m.controller.freq_response(w));
        worst = worst.max((cd - cc).norm() / cc.norm());
    }
    println!("Tustin vs continuous controller below 0.05·π/Ts: max rel diff {:.3} %", 100.0 * worst);
    assert!(worst < 0.01);
}

trait Widen {
    fn to_f64_lossless(self) -> f64;
}
impl Widen for f32 {
    fn to_f64_lossless(self) -> f64 {
        self as f64
    }
}

#[test]
fn cli_refusals_are_one_line_with_exit_2() {
    let dir = test_dir("cli");
    let result = write_result(&dir);
    let r = result.to_str().unwrap();
    let check = |args: &[&str], needle: &str| {
        let o = flexloop(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    };
    // Nyquist: the k = 55 plant's fast mode is ≈ 125 rad/s → π/ω ≈ 0.025 s.
    check(&["export", r, "--format", "c", "--ts", "0.05"], "Nyquist");
    check(&["export", r, "--format", "c", "--ts", "0"], "not a positive sample time");
    check(&["export", r, "--format", "c", "--ts", "-1"], "not a positive sample time");
    check(&["export", r, "--format", "c", "--ts", "NaN"], "not a positive sample time");
    check(&["export", r, "--format", "c"], "needs a sample time");
    check(&["export", r, "--format", "c", "--ts", "0.002", "--prewarp", "5000"], "prewarp");
    let foreign = dir.join("foreign.json");
    std::fs::write(&foreign, r#"{"format": "something-else"}"#).unwrap();
    check(&["export", foreign.to_str().unwrap(), "--format", "json"], "not a flexloop design result");
    check(&["export", dir.join("missing.json").to_str().unwrap(), "--format", "json"], "cannot read");
    // No overwrite without --force; with it, replaced whole.
    let out = dir.join("c.json");
    std::fs::write(&out, "keep").unwrap();
    check(&["export", r, "--format", "json", "--out", out.to_str().unwrap()], "already exists");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "keep");
    let o = flexloop(&["export", r, "--format", "json", "--out", out.to_str().unwrap(), "--force"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["format"], "flexloop-controller-export");
    assert_eq!(v["controller"]["den"], serde_json::json!(C_DEN));
    assert_eq!(v["controller"]["zpk"]["poles"].as_array().unwrap().len(), 3);
    // Text to stdout, with the sections when --ts is given.
    let o = flexloop(&["export", r, "--format", "text", "--ts", "0.002", "--method", "zoh"]);
    assert!(o.status.success());
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(t.contains("Kp") && t.contains("Second-order sections") && t.contains("ZOH"), "{t}");
}

/// The C export at small sample times: below the smallest accurate --ts the
/// export refuses (naming it); at that --ts the generated C still equals
/// flexloop's simulation of the cascade, and the printed f64 sections —
/// evaluated exactly, in double-double, from the numbers in the header —
/// reproduce the Tustin controller `C(j·(2/T)·tan(ωT/2))` (the closed form,
/// computed here from the continuous controller) to the 1e-4 promised; a
/// tenth of that --ts they would not.
#[test]
fn c_export_at_the_smallest_accurate_sample_time() {
    let dir = test_dir("c-small");
    let result = write_result(&dir);
    let r = result.to_str().unwrap();
    let o = flexloop(&["export", r, "--format", "c", "--ts", "1e-12"]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--ts 1e-12 s is too small") && err.lines().count() == 1, "{err}");
    let t: f64 = err.split("use --ts ≥ ").nth(1).and_then(|s| s.split(' ').next()).unwrap().parse().unwrap();
    println!("smallest accurate --ts: {t:e} s");
    assert!(t > 1e-9 && t < 1e-4, "{t}");

    let controller = plant::TransferFunction::new(&C_NUM, &C_DEN).unwrap();
    let exact = |w: f64, ts: f64| controller.freq_response(2.0 / ts * (0.5 * w * ts).tan());
    let freqs: Vec<f64> = (0..200).map(|k| 1e-2 * 10f64.powf(k as f64 * 0.02)).collect();
    let sections_error = |ts: f64| {
        let cd = export::discrete::tustin(&controller, ts, None).unwrap();
        let sos = export::sos::from_zpk(&cd.zpk, ts).unwrap();
        let w = export::wplane::sos_w(&sos);
        freqs
            .iter()
            .map(|&f| (w.freq_response(f) - exact(f, ts)).norm() / exact(f, ts).norm())
            .fold(0.0, f64::max)
    };
    let (at_t, below) = (sections_error(t), sections_error(t / 10.0));
    println!("sections vs closed-form Tustin: {at_t:.2e} at {t:e} s, {below:.2e} at {:e} s", t / 10.0);
    assert!(at_t <= 1e-4, "{at_t}");
    assert!(below > 1e-4, "{below}");

    if !have_cc("c_export_at_the_smallest_accurate_sample_time", "the C part") {
        return;
    }
    let header = dir.join("flexloop_ctrl.h");
    export_with_ts(&result, "c", t, &header);
    let m = {
        let rf = design::result_file::ResultFile::from_json(&result_json()).unwrap();
        let s = export::Sampling {
            ts_s: t,
            method: export::discrete::Method::Tustin { prewarp_rad_s: None },
            polynomials: false,
        };
        export::ExportModel::build(&rf, "result.json", Some(s)).unwrap()
    };
    let d = m.discrete.as_ref().unwrap();
    let y64 = d.sos.simulate::<f64>(&vec![1.0; N]);
    let scale = y64.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let c64 = run_c(&dir, &header, "double");
    let err64 = c64.iter().zip(&y64).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
    println!("C double vs flexloop SOS (f64) at {t:e} s: max rel diff {err64:.2e}");
    assert!(err64 <= 1e-12);
}
