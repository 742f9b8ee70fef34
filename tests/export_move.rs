//! `flexloop export --move MOVE.json`: a planned move (`flexloop move
//! --out`) exported beside the controller, checked against `flexloop move`:
//!
//! - C: the header compiles with `cc -Wall -Wextra -Werror` (double and
//!   float); `NAME_move_ref` gives the move file's `reference` samples
//!   (qa_ref, qm_ref, u_ff) to 1e-12 in double; `NAME_move_step` run at
//!   Ts = 1 ms against the nonlinear arm (eqs. 4–5 integrated by RK4 in the
//!   test's own C, ±2 N·m) settles, overshoots and peaks as `flexloop
//!   move`'s continuous simulation says, at every arm of the move — for the
//!   motor-encoder design (two channels, the integral shared) and for a
//!   link-only one;
//! - python and MATLAB (Octave): the scripts print the same samples;
//! - json and text carry the move; a move planned for other channels or
//!   edited coefficients are refused naming the field.

use crate::support::export::{available, test_dir};
use crate::support::{flexloop, skip};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn reference(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference").join(name)
}

/// `flexloop move RESULT --to TO --out DIR/move.json`, read back.
fn plan(dir: &Path, result: &Path, to: &str) -> (PathBuf, Value) {
    let out = dir.join(format!("move-{to}.json"));
    let o =
        flexloop(&["move", result.to_str().unwrap(), "--to", to, "--out", out.to_str().unwrap(), "--force"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    (out, v)
}

fn export(result: &Path, mv: &Path, format: &str, out: &Path) {
    let o = flexloop(&[
        "export",
        result.to_str().unwrap(),
        "--format",
        format,
        "--ts",
        "0.001",
        "--move",
        mv.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(o.status.code(), Some(0), "{format}: {}", String::from_utf8_lossy(&o.stderr));
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// `move_ref:` lines (`t_s=… qa_ref_rad=… qm_ref_rad=… u_ff_nm=…`) of a
/// program's output against the move file's samples.
fn compare_samples(out: &str, mv: &Value, tol: f64) {
    let lines: Vec<&str> = out.lines().filter(|l| l.starts_with("move_ref:")).collect();
    let want = mv["reference"].as_array().unwrap();
    assert_eq!(lines.len(), want.len(), "{out}");
    for (line, w) in lines.iter().zip(want) {
        let kv: std::collections::BTreeMap<&str, f64> = line["move_ref:".len()..]
            .split_whitespace()
            .filter_map(|t| t.split_once('='))
            .map(|(k, v)| (k, v.parse().unwrap()))
            .collect();
        for (key, field) in [
            ("t_s", "t_s"),
            ("qa_ref_rad", "link_rad"),
            ("qm_ref_rad", "motor_rad"),
            ("u_ff_nm", "torque_nm"),
        ] {
            let (got, exp) = (kv[key], f(&w[field]));
            assert!(
                (got - exp).abs() <= tol * exp.abs().max(1.0),
                "{key} at t = {}: {got} vs {exp}",
                w["t_s"]
            );
        }
    }
}

/// A driver of the header: `ref` prints move_ref at the move's samples;
/// `sil K M` runs the move on the nonlinear arm (RK4, 50 steps per sample,
/// u held over the sample and limited to ±2 N·m) for `n` samples and prints
/// the 2 % settling time (the end of the last sample outside the band),
/// the overshoot (%) and the peak |τ|.
fn driver(header: &Path, mv: &Value, plant: &Value, motor: bool, n: usize) -> String {
    let times: Vec<String> =
        mv["reference"].as_array().unwrap().iter().map(|r| format!("{:?}", f(&r["t_s"]))).collect();
    let (q0, q1) = (f(&mv["trajectory"]["from_rad"]), f(&mv["trajectory"]["to_rad"]));
    let step = if motor {
        "flexloop_ctrl_move_step(&st, n * FLEXLOOP_CTRL_TS_S, x[0], x[2])"
    } else {
        "flexloop_ctrl_move_step(&st, n * FLEXLOOP_CTRL_TS_S, x[0])"
    };
    format!(
        r#"#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include "{header}"
static double K, MGL;
static const double JA = {ja:?}, JM = {jm:?};
/* eqs. 4-5: Ja qa'' + M g l sin qa + k (qa - qm) = 0, Jm qm'' = tau - k (qm - qa) */
static void f(const double *x, double tau, double *dx) {{
  dx[0] = x[1];
  dx[1] = (-MGL * sin(x[0]) - K * (x[0] - x[2])) / JA;
  dx[2] = x[3];
  dx[3] = (tau - K * (x[2] - x[0])) / JM;
}}
int main(int argc, char **argv) {{
  static const double times[] = {{{times}}};
  double x[4] = {{{q0:?}, 0, {q0:?}, 0}}, k1[4], k2[4], k3[4], k4[4], xt[4];
  double peak = -1e300, last_out = 0, tmax = 0, h = FLEXLOOP_CTRL_TS_S / 50;
  int n, j, i;
  flexloop_ctrl_state st;
  if (argc > 1 && strcmp(argv[1], "ref") == 0) {{
    for (i = 0; i < (int)(sizeof times / sizeof times[0]); ++i) {{
      flexloop_ctrl_real a, m, u;
      flexloop_ctrl_move_ref((flexloop_ctrl_real)times[i], &a, &m, &u);
      printf("move_ref: t_s=%.17g qa_ref_rad=%.17g qm_ref_rad=%.17g u_ff_nm=%.17g\n", times[i], (double)a, (double)m, (double)u);
    }}
    return 0;
  }}
  if (argc < 4) return 2;
  K = atof(argv[2]);
  MGL = atof(argv[3]) * {g:?} * {l:?};
  flexloop_ctrl_init(&st);
  for (n = 0; n < {n}; ++n) {{
    double u = (double){step};
    if (u > 2) u = 2;
    if (u < -2) u = -2;
    if (fabs(u) > tmax) tmax = fabs(u);
    for (j = 0; j < 50; ++j) {{
      f(x, u, k1);
      for (i = 0; i < 4; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
      f(xt, u, k2);
      for (i = 0; i < 4; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
      f(xt, u, k3);
      for (i = 0; i < 4; ++i) xt[i] = x[i] + h * k3[i];
      f(xt, u, k4);
      for (i = 0; i < 4; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }}
    if ({s} * (x[0] - {q1:?}) > peak) peak = {s} * (x[0] - {q1:?});
    if (fabs(x[0] - {q1:?}) > 0.02 * fabs({q1:?} - {q0:?})) last_out = (n + 1) * FLEXLOOP_CTRL_TS_S;
  }}
  printf("%.9g %.9g %.9g\n", last_out, 100 * fmax(peak, 0) / fabs({q1:?} - {q0:?}), tmax);
  return 0;
}}
"#,
        header = header.display(),
        ja = f(&plant["ja_kg_m2"]),
        jm = f(&plant["jm_kg_m2"]),
        g = f(&plant["g_m_s2"]),
        l = f(&plant["l_m"]),
        times = times.join(", "),
        s = if q1 >= q0 { "1.0" } else { "-1.0" },
    )
}

fn compile(dir: &Path, src: &str, real: &str) -> PathBuf {
    let main = dir.join(format!("main_{real}.c"));
    std::fs::write(&main, src).unwrap();
    let exe = dir.join(format!("move_{real}"));
    let cc = Command::new("cc")
        .args(["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror"])
        .arg(format!("-DFLEXLOOP_CTRL_REAL={real}"))
        .arg(&main)
        .arg("-o")
        .arg(&exe)
        .arg("-lm")
        .output()
        .unwrap();
    assert!(cc.status.success(), "cc ({real}): {}", String::from_utf8_lossy(&cc.stderr));
    exe
}

fn run(exe: &Path, args: &[&str]) -> String {
    let o = Command::new(exe).args(args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

/// The C move of `result` to `to` rad: samples in double and float, and the
/// loop on the nonlinear arm at every arm of the move against `flexloop move`.
fn c_move(tag: &str, result: &str, to: &str, motor: bool, samples: usize) {
    let dir = test_dir(tag);
    let result = reference(result);
    let (mv_path, mv) = plan(&dir, &result, to);
    let header = dir.join("ctrl.h");
    export(&result, &mv_path, "c", &header);
    let plant: Value =
        serde_json::from_str::<Value>(&std::fs::read_to_string(&result).unwrap()).unwrap()["plant"].clone();
    let src = driver(&header, &mv, &plant, motor, samples);
    compare_samples(&run(&compile(&dir, &src, "double"), &["ref"]), &mv, 1e-12);
    // Float: the alternating coefficients of p'''' (up to 5.3e5) cancel to ~1e-5 N·m.
    compare_samples(&run(&compile(&dir, &src, "float"), &["ref"]), &mv, 5e-5);
    let exe = compile(&dir, &src, "double");
    for r in mv["runs"].as_array().unwrap() {
        let (k, m) = (f(&r["k_nm_per_rad"]), f(&r["mass_kg"]));
        let out = run(&exe, &["sil", &k.to_string(), &m.to_string()]);
        let v: Vec<f64> = out.split_whitespace().map(|x| x.parse().unwrap()).collect();
        let (ts, os, peak) = (f(&r["settling_time_s"]), f(&r["overshoot_pct"]), f(&r["peak_torque_nm"]));
        println!(
            "{tag} {}: C at 1 ms {} s, {} %, {} N·m; flexloop move {ts} s, {os} %, {peak} N·m",
            r["label"], v[0], v[1], v[2]
        );
        // 1 ms sampling (with the sample's resolution) against the continuous law.
        assert!((v[0] - ts).abs() <= 0.01 * ts + 2e-3, "{}: settling {} vs {ts}", r["label"], v[0]);
        assert!((v[1] - os).abs() <= 0.25, "{}: overshoot {} vs {os}", r["label"], v[1]);
        assert!((v[2] - peak).abs() <= 0.02, "{}: peak |τ| {} vs {peak}", r["label"], v[2]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn c_move_of_the_motor_encoder_design_matches_flexloop_move() {
    if !available("cc", &["--version"]) {
        skip::skip(
            "c_move_of_the_motor_encoder_design_matches_flexloop_move",
            "the C move",
            "no C compiler (cc)",
        );
        return;
    }
    c_move("export-move-dual", "dual_workspace_result.json", "1", true, 3000);
}

#[test]
fn c_move_of_a_link_only_design_matches_flexloop_move() {
    if !available("cc", &["--version"]) {
        skip::skip("c_move_of_a_link_only_design_matches_flexloop_move", "the C move", "no C compiler (cc)");
        return;
    }
    c_move("export-move-link", "robust_angle_result.json", "1", false, 9000);
}

/// Export `format` with the 1 rad move of the motor-encoder design, run
/// the script with `cmd` and compare its `move_ref:` lines.
fn script_move(tag: &str, format: &str, file: &str, cmd: &[&str]) {
    let dir = test_dir(tag);
    let result = reference("dual_workspace_result.json");
    let (mv_path, mv) = plan(&dir, &result, "1");
    let script = dir.join(file);
    export(&result, &mv_path, format, &script);
    let o = Command::new(cmd[0]).args(&cmd[1..]).arg(&script).current_dir(&dir).output().unwrap();
    assert!(o.status.success(), "{format}: {}", String::from_utf8_lossy(&o.stderr));
    compare_samples(&String::from_utf8_lossy(&o.stdout), &mv, 1e-12);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn python_move_matches_flexloop_move() {
    if !available("python3", &["-c", "import control, scipy"]) {
        skip::skip(
            "python_move_matches_flexloop_move",
            "the python export's move",
            "python3 with python-control not installed (pip install control)",
        );
        return;
    }
    script_move("export-move-python", "python", "move_check.py", &["python3"]);
}

#[test]
fn matlab_move_matches_flexloop_move_in_octave() {
    if !available("octave", &["--no-gui", "--quiet", "--eval", "pkg load control"]) {
        skip::skip(
            "matlab_move_matches_flexloop_move_in_octave",
            "the Octave run of the MATLAB export's move",
            "octave with the control package not installed (apt-get install -y octave octave-control)",
        );
        return;
    }
    script_move("export-move-octave", "matlab", "move_check.m", &["octave", "--no-gui", "--quiet"]);
}

/// json carries the move's trajectory, model and samples as `flexloop move`
/// wrote them; text says it; a move for other channels, edited
/// coefficients, a transfer-function result and a missing file are refused
/// in one line, exit 2, naming the field.
#[test]
fn json_and_text_carry_the_move_and_bad_moves_are_refused() {
    let dir = test_dir("export-move-json");
    let dual = reference("dual_workspace_result.json");
    let (mv_path, mv) = plan(&dir, &dual, "1.5");
    let out = dir.join("x.json");
    export(&dual, &mv_path, "json", &out);
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(v["move"]["trajectory"], mv["trajectory"]);
    assert_eq!(v["move"]["feedforward"]["model"], mv["feedforward"]);
    assert_eq!(v["move"]["channels"], mv["channels"]);
    for (a, b) in v["move"]["reference"].as_array().unwrap().iter().zip(mv["reference"].as_array().unwrap()) {
        for key in ["t_s", "link_rad", "motor_rad", "torque_nm"] {
            assert!((f(&a[key]) - f(&b[key])).abs() <= 1e-12, "{key}: {a} vs {b}");
        }
    }
    let text = dir.join("x.txt");
    export(&dual, &mv_path, "text", &text);
    let t = std::fs::read_to_string(&text).unwrap();
    assert!(t.contains("Planned move: 0 → 1.5 rad") && t.contains("C_motor·(qm_ref − qm)"), "{t}");

    // A link-only move for the two-channel result.
    let (link_move, _) = plan(&dir, &reference("robust_angle_result.json"), "0.5");
    let mut edited = mv.clone();
    edited["trajectory"]["coefficients"][5] = serde_json::json!(125.0);
    let bad = dir.join("edited.json");
    std::fs::write(&bad, edited.to_string()).unwrap();
    let tf_result = dir.join("tf.json");
    std::fs::write(&tf_result, crate::support::export::result_json()).unwrap();
    for (result, mv, needle) in [
        (dual.clone(), link_move.clone(), "channels"),
        (dual.clone(), bad.clone(), "trajectory.coefficients"),
        (tf_result.clone(), mv_path.clone(), "plant"),
        (dual.clone(), dir.join("missing.json"), "missing.json"),
    ] {
        let o = flexloop(&[
            "export",
            result.to_str().unwrap(),
            "--format",
            "c",
            "--ts",
            "0.001",
            "--move",
            mv.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{needle}: {err}");
        assert!(err.contains(needle) && err.lines().count() == 1, "{needle}: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
