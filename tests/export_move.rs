//! `flexloop export --move MOVE.json`: a planned move (`flexloop move
//! --out`) exported beside the controller, checked against `flexloop move`:
//!
//! - C: the header compiles with `cc -Wall -Wextra -Werror` (double and
//!   float); `NAME_move_ref` gives the move file's `reference` samples
//!   (qa_ref, qm_ref, u_ff) to 1e-12 in double; the complete law
//!   (`NAME_move_update`, `NAME_update`: limited, anti-windup) run at
//!   Ts = 1 ms against the nonlinear arm (eqs. 4–5 integrated by RK4 in the
//!   test's own C, ±2 N·m) settles within 1 % and peaks within 1e-3 N·m of
//!   `flexloop move --ts 0.001`, the move and the step of its size, at every
//!   arm — for the motor-encoder design (two channels, the integral shared)
//!   and for a link-only one; on a saturating move the back-calculation
//!   more than halves the overshoot (software in the loop);
//! - Rust (`--format rust`): the module builds as `no_std` with warnings
//!   denied, and matches `flexloop move --ts 0.001` as the C law does, in
//!   floating and in fixed point;
//! - CMSIS-DSP (`--format cmsis`, f32): the header compiles against the
//!   library's API and matches `flexloop move --ts 0.001 --numeric f32`;
//! - fixed point (`--numeric q31|q15`, integers only): the C law matches
//!   `flexloop move --ts 0.001 --numeric q31|q15`;
//! - python and MATLAB (Octave): the scripts print the same samples;
//! - json and text carry the move; a move planned for other channels or
//!   edited coefficients are refused naming the field.

use crate::support::export::{have_cc, have_octave_control, have_python_control, test_dir};
use crate::support::flexloop;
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

/// `flexloop export RESULT --format FORMAT --ts 0.001 [extra] --move MV --out OUT --force`.
fn export_run(result: &Path, mv: &Path, format: &str, extra: &[&str], out: &Path) -> std::process::Output {
    let mut args = vec!["export", result.to_str().unwrap(), "--format", format, "--ts", "0.001"];
    args.extend_from_slice(extra);
    args.extend(["--move", mv.to_str().unwrap(), "--out", out.to_str().unwrap(), "--force"]);
    flexloop(&args)
}

/// [`export_run`] that must succeed.
fn export(result: &Path, mv: &Path, format: &str, out: &Path) {
    let o = export_run(result, mv, format, &[], out);
    assert_eq!(o.status.code(), Some(0), "{format}: {}", String::from_utf8_lossy(&o.stderr));
}

/// [`export_run`] in fixed point (`--numeric numeric`): written, whether or
/// not it holds the specification after rounding (exit 0 or 3; q15 may not).
fn export_fixed(result: &Path, mv: &Path, format: &str, numeric: &str, out: &Path) {
    let o = export_run(result, mv, format, &["--numeric", numeric], out);
    assert!(
        matches!(o.status.code(), Some(0 | 3)) && out.exists(),
        "{format} {numeric}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The arm of a result file.
fn arm_of(result: &Path) -> plant::FlexibleJoint {
    let r = design::result_file::ResultFile::from_json(&std::fs::read_to_string(result).unwrap()).unwrap();
    let design::model_set::PlantSpec::FlexibleJoint(base) = r.plant else { panic!("an arm") };
    base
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

/// The drivers' C prelude: the includes, the header, and the arm's
/// derivatives (eqs. 4–5) with the result's inertias.
fn c_arm_prelude(header: &Path, plant: &Value) -> String {
    format!(
        "#include <stdio.h>\n#include <stdlib.h>\n#include <string.h>\n#include <math.h>\n#include \"{}\"\nstatic double K, MGL;\nstatic const double JA = {:?}, JM = {:?};\n/* eqs. 4-5: Ja qa'' + M g l sin qa + k (qa - qm) = 0, Jm qm'' = tau - k (qm - qa) */\nstatic void f(const double *x, double tau, double *dx) {{\n  dx[0] = x[1];\n  dx[1] = (-MGL * sin(x[0]) - K * (x[0] - x[2])) / JA;\n  dx[2] = x[3];\n  dx[3] = (tau - K * (x[2] - x[0])) / JM;\n}}\n",
        header.display(),
        f(&plant["ja_kg_m2"]),
        f(&plant["jm_kg_m2"])
    )
}

/// One sample period of the drivers' arm: 50 RK4 steps of h with the torque held.
const C_RK4_SAMPLE: &str = "    for (j = 0; j < 50; ++j) {
      f(x, tau, k1);
      for (i = 0; i < 4; ++i) xt[i] = x[i] + 0.5 * h * k1[i];
      f(xt, tau, k2);
      for (i = 0; i < 4; ++i) xt[i] = x[i] + 0.5 * h * k2[i];
      f(xt, tau, k3);
      for (i = 0; i < 4; ++i) xt[i] = x[i] + h * k3[i];
      f(xt, tau, k4);
      for (i = 0; i < 4; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
";

/// A driver of the header: `ref` prints move_ref at the move's samples;
/// `move K M` runs the complete law's move, `step K M R` its step law
/// (`NAME_update`), on the nonlinear arm (RK4, 50 steps per sample, the
/// torque held over the sample and limited to ±2 N·m) for `n` samples from
/// rest at q0, printing `t qa tau` at every sample.
fn driver(header: &Path, mv: &Value, plant: &Value, motor: bool, n: usize) -> String {
    let times: Vec<String> =
        mv["reference"].as_array().unwrap().iter().map(|r| format!("{:?}", f(&r["t_s"]))).collect();
    let q0 = f(&mv["trajectory"]["from_rad"]);
    let (mv_step, step) = if motor {
        (
            "flexloop_ctrl_move_update(&st, n * FLEXLOOP_CTRL_TS_S, x[0], x[2])",
            "flexloop_ctrl_update(&st, r, x[0], x[2])",
        )
    } else {
        ("flexloop_ctrl_move_update(&st, n * FLEXLOOP_CTRL_TS_S, x[0])", "flexloop_ctrl_update(&st, r, x[0])")
    };
    format!(
        r#"{prelude}int main(int argc, char **argv) {{
  static const double times[] = {{{times}}};
  double x[4], k1[4], k2[4], k3[4], k4[4], xt[4], h = FLEXLOOP_CTRL_TS_S / 50, r = 0, hold;
  int n, j, i, is_move;
  flexloop_ctrl_law_state st;
  if (argc > 1 && strcmp(argv[1], "ref") == 0) {{
    for (i = 0; i < (int)(sizeof times / sizeof times[0]); ++i) {{
      flexloop_ctrl_real a, m, u;
      flexloop_ctrl_move_ref((flexloop_ctrl_real)times[i], &a, &m, &u);
      printf("move_ref: t_s=%.17g qa_ref_rad=%.17g qm_ref_rad=%.17g u_ff_nm=%.17g\n", times[i], (double)a, (double)m, (double)u);
    }}
    return 0;
  }}
  if (argc < 4) return 2;
  is_move = strcmp(argv[1], "move") == 0;
  K = atof(argv[2]);
  MGL = atof(argv[3]) * {g:?} * {l:?};
  if (argc > 4) r = atof(argv[4]);
  /* At rest at q0 (the step: at 0), the spring holding the link against gravity. */
  hold = is_move ? MGL * sin({q0:?}) : 0;
  x[0] = is_move ? {q0:?} : 0;
  x[1] = 0;
  x[2] = x[0] + hold / K;
  x[3] = 0;
  if (is_move) flexloop_ctrl_move_start(&st, (flexloop_ctrl_real)hold);
  else flexloop_ctrl_law_start(&st, 0);
  for (n = 0; n <= {n}; ++n) {{
    double u = is_move ? (double){mv_step} : (double){step};
    double tau = u > 2 ? 2 : (u < -2 ? -2 : u);
    printf("%.17g %.17g %.17g\n", n * FLEXLOOP_CTRL_TS_S, x[0], tau);
{rk4}  }}
  return 0;
}}
"#,
        prelude = c_arm_prelude(header, plant),
        rk4 = C_RK4_SAMPLE,
        g = f(&plant["g_m_s2"]),
        l = f(&plant["l_m"]),
        times = times.join(", "),
    )
}

fn compile(dir: &Path, src: &str, real: &str, defines: &[&str]) -> PathBuf {
    let main = dir.join(format!("main_{real}.c"));
    std::fs::write(&main, src).unwrap();
    let exe = dir.join(format!("move_{real}{}", defines.len()));
    let cc = Command::new("cc")
        .args(["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off"])
        .arg(format!("-DFLEXLOOP_CTRL_REAL={real}"))
        .args(defines.iter().map(|d| format!("-D{d}")))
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

/// Settling (2 %), overshoot (%) and peak |τ| of a driver's `t qa tau` run.
fn sil_metrics(out: &str, from: f64, to: f64) -> (f64, f64, f64) {
    let rows: Vec<Vec<f64>> =
        out.lines().map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect()).collect();
    let t: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let y: Vec<f64> = rows.iter().map(|r| r[1] - from).collect();
    let (ts, os) = design::nonlinear::step_metrics(&t, &y, to - from, 0.02);
    (ts.expect("settles"), os, rows.iter().fold(0.0, |a: f64, r| a.max(r[2].abs())))
}

/// How close a compiled law's run must come to flexloop's sampled run.
struct Agreement {
    /// Settling time, relative.
    settling_rel: f64,
    /// Peak |τ|, N·m.
    peak_nm: f64,
    /// Overshoot, percentage points (None: not compared).
    overshoot_pct: Option<f64>,
}

/// The issue's software-in-the-loop bound (settling within 1 %, peak |τ|
/// within 1e-3 N·m), overshoot within 0.05 percentage points.
const SIL_SPEC: Agreement = Agreement { settling_rel: 0.01, peak_nm: 1e-3, overshoot_pct: Some(0.05) };

/// The same integers on both sides (fixed point in the loop of the same
/// arm simulation): equal but for the last digits of the printed doubles.
const SAME_INTEGERS: Agreement = Agreement { settling_rel: 1e-6, peak_nm: 1e-9, overshoot_pct: None };

/// A driver's `t qa tau` run from `from` to `to` rad against flexloop's
/// run `want` (its `settling_time_s`, `overshoot_pct`, `peak_torque_nm`).
fn assert_agrees(label: &str, out: &str, from: f64, to: f64, want: &Value, a: &Agreement) {
    let (ts, os, peak) = sil_metrics(out, from, to);
    let (wts, wos, wpeak) =
        (f(&want["settling_time_s"]), f(&want["overshoot_pct"]), f(&want["peak_torque_nm"]));
    println!("{label}: compiled {ts} s, {os} %, {peak} N·m; flexloop {wts} s, {wos} %, {wpeak} N·m");
    assert!((ts - wts).abs() <= a.settling_rel * wts, "{label}: settling {ts} vs {wts}");
    assert!((peak - wpeak).abs() <= a.peak_nm, "{label}: peak |τ| {peak} vs {wpeak}");
    if let Some(b) = a.overshoot_pct {
        assert!((os - wos).abs() <= b, "{label}: overshoot {os} vs {wos}");
    }
}

/// `flexloop move RESULT --to TO --ts 0.001 [extra]` (the sampled law flexloop simulates).
fn sampled_move(result: &Path, to: &str, extra: &[&str]) -> Value {
    let mut a = vec!["move", result.to_str().unwrap(), "--to", to, "--ts", "0.001", "--json"];
    a.extend_from_slice(extra);
    let o = flexloop(&a);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// The C law of `result` for a move to `to` rad: samples in double and
/// float; the move and the step of its size on the nonlinear arm at every
/// arm against `flexloop move --ts 0.001` (settling within 1 %, peak |τ|
/// within 1e-3 N·m); a saturating move (`saturating_duration`) with and
/// without anti-windup.
fn c_move(tag: &str, result: &str, to: &str, motor: bool, samples: usize, saturating_duration: Option<&str>) {
    let dir = test_dir(tag);
    let result = reference(result);
    let (mv_path, mv) = plan(&dir, &result, to);
    let header = dir.join("ctrl.h");
    export(&result, &mv_path, "c", &header);
    let plant: Value =
        serde_json::from_str::<Value>(&std::fs::read_to_string(&result).unwrap()).unwrap()["plant"].clone();
    let src = driver(&header, &mv, &plant, motor, samples);
    compare_samples(&run(&compile(&dir, &src, "double", &[]), &["ref"]), &mv, 1e-12);
    // Float: the alternating coefficients of the 4th derivative (up to 5.3e5) cancel to ~1e-5 N·m.
    compare_samples(&run(&compile(&dir, &src, "float", &[]), &["ref"]), &mv, 5e-5);
    let exe = compile(&dir, &src, "double", &[]);
    let (q0, q1) = (f(&mv["trajectory"]["from_rad"]), f(&mv["trajectory"]["to_rad"]));
    let flexloop_runs = sampled_move(&result, to, &[]);
    for r in flexloop_runs["runs"].as_array().unwrap() {
        let (k, m) = (r["k_nm_per_rad"].to_string(), r["mass_kg"].to_string());
        for (what, out, want) in [
            ("move", run(&exe, &["move", &k, &m]), r),
            ("step", run(&exe, &["step", &k, &m, to]), &r["step"]),
        ] {
            let label = format!("{tag} {} {what}", r["label"]);
            assert_agrees(&label, &out, if what == "move" { q0 } else { 0.0 }, q1, want, &SIL_SPEC);
        }
    }
    // A move that saturates: with the back-calculation the C law overshoots
    // as flexloop's sampled law does, and less than half as much as with
    // the integral left to wind up (AW_GAIN 0).
    let Some(saturating_duration) = saturating_duration else {
        let _ = std::fs::remove_dir_all(&dir);
        return;
    };
    let sat_path = dir.join("saturating.json");
    let o = flexloop(&[
        "move",
        result.to_str().unwrap(),
        "--to",
        to,
        "--duration",
        saturating_duration,
        "--out",
        sat_path.to_str().unwrap(),
        "--force",
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    let sat: Value = serde_json::from_str(&std::fs::read_to_string(&sat_path).unwrap()).unwrap();
    export(&result, &sat_path, "c", &header);
    let src = driver(&header, &sat, &plant, motor, samples);
    let with = compile(&dir, &src, "double", &[]);
    let without = compile(&dir, &src, "double", &["FLEXLOOP_CTRL_AW_GAIN=0"]);
    let want = sampled_move(&result, to, &["--duration", saturating_duration]);
    let want_off = sampled_move(&result, to, &["--duration", saturating_duration, "--anti-windup", "off"]);
    let corner = &want["runs"][0];
    let (k, m) = (corner["k_nm_per_rad"].to_string(), corner["mass_kg"].to_string());
    let (_, os_aw, _) = sil_metrics(&run(&with, &["move", &k, &m]), q0, q1);
    let (_, os_off, _) = sil_metrics(&run(&without, &["move", &k, &m]), q0, q1);
    println!(
        "{tag} saturating move at {}: overshoot {os_aw} % with anti-windup, {os_off} % without",
        corner["label"]
    );
    assert!(f(&corner["saturated_s"]) > 0.0, "the move saturates");
    assert!((os_aw - f(&corner["overshoot_pct"])).abs() <= 0.05, "{os_aw} vs {}", corner["overshoot_pct"]);
    assert!((os_off - f(&want_off["runs"][0]["overshoot_pct"])).abs() <= 0.05, "{os_off}");
    assert!(os_aw < 0.5 * os_off, "anti-windup {os_aw} %, without {os_off} %");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn c_move_of_the_motor_encoder_design_matches_flexloop_move() {
    if !have_cc("c_move_of_the_motor_encoder_design_matches_flexloop_move", "the C move") {
        return;
    }
    c_move("export-move-dual", "dual_workspace_result.json", "1", true, 3000, Some("0.2"));
}

#[test]
fn c_move_of_a_link_only_design_matches_flexloop_move() {
    if !have_cc("c_move_of_a_link_only_design_matches_flexloop_move", "the C move") {
        return;
    }
    // Its integral action (K ≈ 0.95 N·m/(rad·s)) is too slow to wind up on
    // a saturating move, and R(0)/K < 0 gives no tracking time: no
    // anti-windup figure here.
    c_move("export-move-link", "robust_angle_result.json", "1", false, 9000, None);
}

/// The Rust module's driver: as [`driver`] for C, the module included by
/// path into a std binary.
fn rust_driver(module: &Path, mv: &Value, plant: &Value, motor: bool, n: usize) -> String {
    let times: Vec<String> =
        mv["reference"].as_array().unwrap().iter().map(|r| format!("{:?}", f(&r["t_s"]))).collect();
    let q0 = f(&mv["trajectory"]["from_rad"]);
    let (mv_step, step) = if motor {
        ("law.move_update(n as f64 * ctrl::TS_S, x[0], x[2])", "law.update(r, x[0], x[2])")
    } else {
        ("law.move_update(n as f64 * ctrl::TS_S, x[0])", "law.update(r, x[0])")
    };
    format!(
        r#"#[path = "{module}"]
mod ctrl;
const JA: f64 = {ja:?};
const JM: f64 = {jm:?};
fn f(x: &[f64; 4], tau: f64, k: f64, mgl: f64) -> [f64; 4] {{
    [x[1], (-mgl * x[0].sin() - k * (x[0] - x[2])) / JA, x[3], (tau - k * (x[2] - x[0])) / JM]
}}
fn main() {{
    let a: Vec<String> = std::env::args().collect();
    if a[1] == "ref" {{
        for t in [{times}] {{
            let (qa, qm, u) = ctrl::move_ref(t);
            println!("move_ref: t_s={{:?}} qa_ref_rad={{:?}} qm_ref_rad={{:?}} u_ff_nm={{:?}}", t, qa, qm, u);
        }}
        return;
    }}
    let is_move = a[1] == "move";
    let k: f64 = a[2].parse().unwrap();
    let mgl: f64 = a[3].parse::<f64>().unwrap() * {g:?} * {l:?};
    let r: f64 = if a.len() > 4 {{ a[4].parse().unwrap() }} else {{ 0.0 }};
    let hold = if is_move {{ mgl * ({q0:?} as f64).sin() }} else {{ 0.0 }};
    let q = if is_move {{ {q0:?} }} else {{ 0.0 }};
    let mut x = [q, 0.0, q + hold / k, 0.0];
    let mut law = ctrl::Law::new();
    if is_move {{ law.move_start(hold) }} else {{ law.start(0.0) }}
    let h = ctrl::TS_S / 50.0;
    for n in 0..={n} {{
        let u = if is_move {{ {mv_step} }} else {{ {step} }};
        let tau = u.clamp(-2.0, 2.0);
        println!("{{:?}} {{:?}} {{:?}}", n as f64 * ctrl::TS_S, x[0], tau);
        for _ in 0..50 {{
            let k1 = f(&x, tau, k, mgl);
            let x2: [f64; 4] = std::array::from_fn(|i| x[i] + 0.5 * h * k1[i]);
            let k2 = f(&x2, tau, k, mgl);
            let x3: [f64; 4] = std::array::from_fn(|i| x[i] + 0.5 * h * k2[i]);
            let k3 = f(&x3, tau, k, mgl);
            let x4: [f64; 4] = std::array::from_fn(|i| x[i] + h * k3[i]);
            let k4 = f(&x4, tau, k, mgl);
            for i in 0..4 {{
                x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }}
        }}
    }}
}}
"#,
        module = module.display(),
        ja = f(&plant["ja_kg_m2"]),
        jm = f(&plant["jm_kg_m2"]),
        g = f(&plant["g_m_s2"]),
        l = f(&plant["l_m"]),
        times = times.join(", "),
    )
}

/// Compile `src` with rustc (and the module alone as a `no_std` library
/// with warnings denied).
fn rustc(dir: &Path, module: &Path, src: &str) -> PathBuf {
    let lib = dir.join("nostd.rs");
    std::fs::write(&lib, format!("#![no_std]\n#[path = \"{}\"]\npub mod ctrl;\n", module.display())).unwrap();
    let o = Command::new("rustc")
        .args(["--edition", "2021", "--crate-type", "rlib", "-D", "warnings", "--out-dir"])
        .arg(dir)
        .arg(&lib)
        .output()
        .unwrap();
    assert!(o.status.success(), "no_std build: {}", String::from_utf8_lossy(&o.stderr));
    let main = dir.join("main.rs");
    std::fs::write(&main, src).unwrap();
    let exe = dir.join("move_rust");
    let o =
        Command::new("rustc").args(["--edition", "2021", "-O", "-o"]).arg(&exe).arg(&main).output().unwrap();
    assert!(o.status.success(), "rustc: {}", String::from_utf8_lossy(&o.stderr));
    exe
}

/// The Rust module of `result` for a move to `to` rad: it builds as
/// `no_std`; move_ref gives the move file's samples to 1e-12; the move and
/// the step on the nonlinear arm at every arm match `flexloop move --ts
/// 0.001` (settling within 1 %, peak |τ| within 1e-3 N·m).
fn rust_move(tag: &str, result: &str, to: &str, motor: bool, samples: usize) {
    let dir = test_dir(tag);
    let result = reference(result);
    let (mv_path, mv) = plan(&dir, &result, to);
    let module = dir.join("ctrl.rs");
    export(&result, &mv_path, "rust", &module);
    let plant: Value =
        serde_json::from_str::<Value>(&std::fs::read_to_string(&result).unwrap()).unwrap()["plant"].clone();
    let exe = rustc(&dir, &module, &rust_driver(&module, &mv, &plant, motor, samples));
    compare_samples(&run(&exe, &["ref"]), &mv, 1e-12);
    let (q0, q1) = (f(&mv["trajectory"]["from_rad"]), f(&mv["trajectory"]["to_rad"]));
    for r in sampled_move(&result, to, &[])["runs"].as_array().unwrap() {
        let (k, m) = (r["k_nm_per_rad"].to_string(), r["mass_kg"].to_string());
        for (what, out, want) in [
            ("move", run(&exe, &["move", &k, &m]), r),
            ("step", run(&exe, &["step", &k, &m, to]), &r["step"]),
        ] {
            let label = format!("{} {what}", r["label"]);
            assert_agrees(&label, &out, if what == "move" { q0 } else { 0.0 }, q1, want, &SIL_SPEC);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn rust_move_of_the_motor_encoder_design_matches_flexloop_move() {
    rust_move("export-move-rust-dual", "dual_workspace_result.json", "1.5", true, 3000);
}

#[test]
fn rust_move_of_a_link_only_design_matches_flexloop_move() {
    rust_move("export-move-rust-link", "robust_angle_result.json", "0.5", false, 9000);
}

/// A stand-in for CMSIS-DSP's `arm_math.h`, written from the library's
/// documentation (types, the DF1 f32 instance, its init and its process
/// function: per stage y = b0·x + b1·x1 + b2·x2 + a1·y1 + a2·y2, state
/// {x1, x2, y1, y2}), so the generated header compiles against the
/// library's API and runs here.
const ARM_MATH_STUB: &str = r#"#ifndef ARM_MATH_STUB_H
#define ARM_MATH_STUB_H
#include <stdint.h>
typedef float float32_t;
typedef struct { uint32_t numStages; float32_t *pState; const float32_t *pCoeffs; } arm_biquad_casd_df1_inst_f32;
static inline void arm_biquad_cascade_df1_init_f32(arm_biquad_casd_df1_inst_f32 *S, uint8_t numStages, const float32_t *pCoeffs, float32_t *pState) {
  uint32_t i;
  S->numStages = numStages; S->pCoeffs = pCoeffs; S->pState = pState;
  for (i = 0; i < 4u * numStages; ++i) pState[i] = 0.0f;
}
static inline void arm_biquad_cascade_df1_f32(const arm_biquad_casd_df1_inst_f32 *S, const float32_t *pSrc, float32_t *pDst, uint32_t blockSize) {
  uint32_t n, k;
  for (n = 0; n < blockSize; ++n) {
    float32_t x = pSrc[n];
    for (k = 0; k < S->numStages; ++k) {
      const float32_t *c = S->pCoeffs + 5 * k;
      float32_t *st = S->pState + 4 * k;
      float32_t y = c[0] * x + c[1] * st[0] + c[2] * st[1] + c[3] * st[2] + c[4] * st[3];
      st[1] = st[0]; st[0] = x; st[3] = st[2]; st[2] = y;
      x = y;
    }
    pDst[n] = x;
  }
}
typedef int16_t q15_t;
typedef int32_t q31_t;
typedef int64_t q63_t;
typedef struct { int8_t numStages; q15_t *pState; const q15_t *pCoeffs; int8_t postShift; } arm_biquad_casd_df1_inst_q15;
typedef struct { uint32_t numStages; q31_t *pState; const q31_t *pCoeffs; uint8_t postShift; } arm_biquad_casd_df1_inst_q31;
static inline void arm_biquad_cascade_df1_init_q15(arm_biquad_casd_df1_inst_q15 *S, uint8_t numStages, const q15_t *pCoeffs, q15_t *pState, int8_t postShift) {
  int i;
  S->numStages = (int8_t)numStages; S->pCoeffs = pCoeffs; S->pState = pState; S->postShift = postShift;
  for (i = 0; i < 4 * numStages; ++i) pState[i] = 0;
}
static inline void arm_biquad_cascade_df1_init_q31(arm_biquad_casd_df1_inst_q31 *S, uint8_t numStages, const q31_t *pCoeffs, q31_t *pState, int8_t postShift) {
  int i;
  S->numStages = numStages; S->pCoeffs = pCoeffs; S->pState = pState; S->postShift = (uint8_t)postShift;
  for (i = 0; i < 4 * numStages; ++i) pState[i] = 0;
}
/* q15: the five 16x16 products summed in 64 bits, >> (15 - postShift), saturated to 16 bits. */
static inline void arm_biquad_cascade_df1_q15(const arm_biquad_casd_df1_inst_q15 *S, const q15_t *pSrc, q15_t *pDst, uint32_t blockSize) {
  uint32_t n; int k;
  for (n = 0; n < blockSize; ++n) {
    q15_t x = pSrc[n];
    for (k = 0; k < S->numStages; ++k) {
      const q15_t *c = S->pCoeffs + 6 * k;
      q15_t *st = S->pState + 4 * k;
      q63_t acc = (q63_t)c[0] * x + (q63_t)c[2] * st[0] + (q63_t)c[3] * st[1] + (q63_t)c[4] * st[2] + (q63_t)c[5] * st[3];
      int32_t v = (int32_t)(acc >> (15 - S->postShift));
      q15_t y = (q15_t)(v > 32767 ? 32767 : (v < -32768 ? -32768 : v));
      st[1] = st[0]; st[0] = x; st[3] = st[2]; st[2] = y;
      x = y;
    }
    pDst[n] = x;
  }
}
/* q31: the five 32x32 products summed in 64 bits (wrapping), >> (31 - postShift), kept to 32 bits (wrapping). */
static inline void arm_biquad_cascade_df1_q31(const arm_biquad_casd_df1_inst_q31 *S, const q31_t *pSrc, q31_t *pDst, uint32_t blockSize) {
  uint32_t n, k;
  for (n = 0; n < blockSize; ++n) {
    q31_t x = pSrc[n];
    for (k = 0; k < S->numStages; ++k) {
      const q31_t *c = S->pCoeffs + 5 * k;
      q31_t *st = S->pState + 4 * k;
      uint64_t acc = (uint64_t)((q63_t)c[0] * x) + (uint64_t)((q63_t)c[1] * st[0]) + (uint64_t)((q63_t)c[2] * st[1])
        + (uint64_t)((q63_t)c[3] * st[2]) + (uint64_t)((q63_t)c[4] * st[3]);
      q31_t y = (q31_t)(uint32_t)(uint64_t)(((q63_t)acc) >> (31 - S->postShift));
      st[1] = st[0]; st[0] = x; st[3] = st[2]; st[2] = y;
      x = y;
    }
    pDst[n] = x;
  }
}
#endif
"#;

/// `--format cmsis` (f32): the header compiles against the CMSIS-DSP API
/// (a stand-in written from its documentation) with warnings as errors,
/// and its law on the nonlinear arm at 1 ms matches `flexloop move --ts
/// 0.001 --numeric f32` (settling within 1 %, peak |τ| within 1e-3 N·m), the
/// move and the step, at every arm.
#[test]
fn cmsis_move_of_the_motor_encoder_design_matches_flexloop_move() {
    if !have_cc("cmsis_move_of_the_motor_encoder_design_matches_flexloop_move", "the CMSIS move") {
        return;
    }
    let dir = test_dir("export-move-cmsis");
    let result = reference("dual_workspace_result.json");
    let (mv_path, mv) = plan(&dir, &result, "1");
    let header = dir.join("ctrl.h");
    export(&result, &mv_path, "cmsis", &header);
    std::fs::write(dir.join("arm_math.h"), ARM_MATH_STUB).unwrap();
    let plant: Value =
        serde_json::from_str::<Value>(&std::fs::read_to_string(&result).unwrap()).unwrap()["plant"].clone();
    let exe = compile(&dir, &driver(&header, &mv, &plant, true, 3000), "float", &[]);
    compare_samples(&run(&exe, &["ref"]), &mv, 5e-5);
    let (q0, q1) = (f(&mv["trajectory"]["from_rad"]), f(&mv["trajectory"]["to_rad"]));
    for r in sampled_move(&result, "1", &["--numeric", "f32"])["runs"].as_array().unwrap() {
        let (k, m) = (r["k_nm_per_rad"].to_string(), r["mass_kg"].to_string());
        for (what, out, want) in [
            ("move", run(&exe, &["move", &k, &m]), r),
            ("step", run(&exe, &["step", &k, &m, "1"]), &r["step"]),
        ] {
            let label = format!("{} {what}", r["label"]);
            assert_agrees(&label, &out, if what == "move" { q0 } else { 0.0 }, q1, want, &SIL_SPEC);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A driver of a fixed-point header (`--numeric q15|q31`): as [`driver`],
/// the angles passed as words of ±2 rad (rounded to nearest, saturated)
/// and the output read as q31 of the header's output scale.
fn fixed_driver(header: &Path, mv: &Value, plant: &Value, motor: bool, n: usize, bits: u32) -> String {
    let q0 = f(&mv["trajectory"]["from_rad"]);
    let (lo, hi) = (-(1i64 << (bits - 1)), (1i64 << (bits - 1)) - 1);
    let (mv_step, step) = if motor {
        (
            "flexloop_ctrl_move_update(&st, (uint32_t)n, w(x[0]), w(x[2]))",
            "flexloop_ctrl_update(&st, w(r), w(x[0]), w(x[2]))",
        )
    } else {
        ("flexloop_ctrl_move_update(&st, (uint32_t)n, w(x[0]))", "flexloop_ctrl_update(&st, w(r), w(x[0]))")
    };
    format!(
        r#"{prelude}/* An angle as a word of the header's full scale: rounded to nearest, saturated. */
static flexloop_ctrl_word w(double rad) {{
  double q = round(rad / FLEXLOOP_CTRL_ANGLE_FS_RAD * {scale:?});
  if (q > {hi}.0) q = {hi}.0;
  if (q < {lo}.0) q = {lo}.0;
  return (flexloop_ctrl_word)q;
}}
int main(int argc, char **argv) {{
  double x[4], k1[4], k2[4], k3[4], k4[4], xt[4], h = FLEXLOOP_CTRL_TS_S / 50, r = 0, hold;
  int n, j, i, is_move;
  flexloop_ctrl_law_state st;
  if (argc < 4) return 2;
  is_move = strcmp(argv[1], "move") == 0 || strcmp(argv[1], "loop-move") == 0;
  K = atof(argv[2]);
  MGL = atof(argv[3]) * {g:?} * {l:?};
  if (argc > 4) r = atof(argv[4]);
  hold = is_move ? MGL * sin({q0:?}) : 0;
  x[0] = is_move ? {q0:?} : 0;
  x[1] = 0;
  x[2] = x[0] + hold / K;
  x[3] = 0;
  if (is_move) flexloop_ctrl_move_start(&st, (int32_t)llround(hold / FLEXLOOP_CTRL_U_SCALE_NM * 2147483648.0));
  else flexloop_ctrl_law_start(&st, 0);
  if (strncmp(argv[1], "loop", 4) == 0) {{
    /* In the loop of another simulation: read "n qa qm" per sample, answer u (N·m). */
    while (scanf("%d %lf %lf", &n, &x[0], &x[2]) == 3) {{
      double u = (is_move ? {mv_step} : {step}) * (FLEXLOOP_CTRL_U_SCALE_NM / 2147483648.0);
      printf("%.17g\n", u);
      fflush(stdout);
    }}
    return 0;
  }}
  for (n = 0; n <= {n}; ++n) {{
    double u = (is_move ? {mv_step} : {step}) * (FLEXLOOP_CTRL_U_SCALE_NM / 2147483648.0);
    double tau = u > 2 ? 2 : (u < -2 ? -2 : u);
    printf("%.17g %.17g %.17g\n", n * FLEXLOOP_CTRL_TS_S, x[0], tau);
{rk4}  }}
  return 0;
}}
"#,
        prelude = c_arm_prelude(header, plant),
        rk4 = C_RK4_SAMPLE,
        g = f(&plant["g_m_s2"]),
        l = f(&plant["l_m"]),
        scale = (1u64 << (bits - 1)) as f64,
    )
}

/// Run `arm` under the compiled law `exe` in its loop mode (one line
/// `n qa qm` in, `u` out per sample) for `samples` samples of `ts`, by
/// flexloop's own sampled-data simulation; `t qa tau` per sample.
fn in_the_loop(exe: &Path, args: &[&str], arm: &plant::FlexibleJoint, ts: f64, samples: usize) -> String {
    use std::io::{BufRead, BufReader, Write};
    let mut child = Command::new(exe)
        .args(args)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = child.stdin.take().unwrap();
    let mut output = BufReader::new(child.stdout.take().unwrap());
    let opts = plant::OdeOptions { rtol: 1e-9, atol: 1e-11, max_steps: 2_000_000, ..Default::default() };
    // At rest at 0: the moves and steps here start there.
    let x0 = [0.0; 4];
    let run = arm
        .simulate_sampled(
            x0,
            ts,
            samples,
            |n, qa, qm| {
                writeln!(input, "{n} {qa:?} {qm:?}").unwrap();
                let mut line = String::new();
                output.read_line(&mut line).unwrap();
                line.trim().parse().unwrap()
            },
            &opts,
        )
        .unwrap();
    drop(input);
    let _ = child.wait();
    run.time_s
        .iter()
        .zip(&run.link_angle_rad)
        .zip(&run.torque_nm)
        .map(|((t, q), u)| format!("{t:?} {q:?} {u:?}\n"))
        .collect()
}

/// The fixed-point C law of the motor-encoder design in q31 and q15
/// (`--format c --numeric q31|q15`, integers only, and `--format cmsis
/// --numeric q15|q31` on the stand-in of the library's q15/q31 kernels
/// written from its documentation): on the nonlinear arm
/// at 1 ms, in the loop of flexloop's own simulation of the arm, it gives
/// `flexloop move --ts 0.001 --numeric q31|q15` (the same integers
/// emulated) to the printed digits — settling and peak |τ| — the move and
/// the step, at every arm.
#[test]
fn fixed_point_c_law_matches_flexloop_move() {
    if !have_cc("fixed_point_c_law_matches_flexloop_move", "the fixed-point C law") {
        return;
    }
    let dir = test_dir("export-move-fixed");
    let result = reference("dual_workspace_result.json");
    let (mv_path, mv) = plan(&dir, &result, "1");
    let plant: Value =
        serde_json::from_str::<Value>(&std::fs::read_to_string(&result).unwrap()).unwrap()["plant"].clone();
    let (q0, q1) = (f(&mv["trajectory"]["from_rad"]), f(&mv["trajectory"]["to_rad"]));
    std::fs::write(dir.join("arm_math.h"), ARM_MATH_STUB).unwrap();
    let base = arm_of(&result);
    for (format, numeric, bits) in
        [("c", "q31", 32), ("c", "q15", 16), ("cmsis", "q15", 16), ("cmsis", "q31", 32)]
    {
        let header = dir.join(format!("ctrl_{format}_{numeric}.h"));
        export_fixed(&result, &mv_path, format, numeric, &header);
        let exe = compile(
            &dir,
            &fixed_driver(&header, &mv, &plant, true, 3000, bits),
            &format!("{format}_{numeric}"),
            &[],
        );
        for r in sampled_move(&result, "1", &["--numeric", numeric])["runs"].as_array().unwrap() {
            let (k, m) = (r["k_nm_per_rad"].to_string(), r["mass_kg"].to_string());
            // The compiled law in the loop of flexloop's own simulation of
            // the arm: a word that rounds differently under another
            // integrator would let a q15 run drift apart from there on.
            let arm = plant::FlexibleJoint {
                k_nm_per_rad: f(&r["k_nm_per_rad"]),
                mass_kg: f(&r["mass_kg"]),
                ..base.clone()
            };
            // The span of flexloop move's runs: the move and 15 s.
            let samples = ((f(&mv["trajectory"]["duration_s"]) + 15.0) / 0.001).ceil() as usize;
            for (what, mode, want) in [("move", "loop-move", r), ("step", "loop-step", &r["step"])] {
                let out = in_the_loop(&exe, &[mode, &k, &m, "1"], &arm, 0.001, samples);
                let label = format!("{format} {numeric} {} {what}", r["label"]);
                assert_agrees(&label, &out, if what == "move" { q0 } else { 0.0 }, q1, want, &SAME_INTEGERS);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Rust fixed-point module's driver in loop mode: `loop-move|loop-step
/// K M R`, then one line `n qa qm` in, `u` (N·m) out per sample; angles as
/// words of ±2 rad (rounded to nearest, saturated).
fn rust_fixed_driver(module: &Path, bits: u32) -> String {
    format!(
        r#"#[path = "{module}"]
mod ctrl;
use std::io::BufRead;
fn w(rad: f64) -> ctrl::Word {{
    let q = (rad / ctrl::ANGLE_FS_RAD * {scale:?}).round();
    q.clamp(ctrl::Word::MIN as f64, ctrl::Word::MAX as f64) as ctrl::Word
}}
fn main() {{
    let a: Vec<String> = std::env::args().collect();
    let is_move = a[1] == "loop-move";
    let r: f64 = a[4].parse().unwrap();
    let mut law = ctrl::Law::new();
    if is_move {{ law.move_start(0) }} else {{ law.start(0) }}
    for line in std::io::stdin().lock().lines() {{
        let line = line.unwrap();
        let v: Vec<&str> = line.split_whitespace().collect();
        let (n, qa, qm): (usize, f64, f64) = (v[0].parse().unwrap(), v[1].parse().unwrap(), v[2].parse().unwrap());
        let u = if is_move {{ law.move_update(n, w(qa), w(qm)) }} else {{ law.update(w(r), w(qa), w(qm)) }};
        println!("{{:?}}", u as f64 * (ctrl::U_SCALE_NM / 2147483648.0));
    }}
}}
"#,
        module = module.display(),
        scale = (1u64 << (bits - 1)) as f64,
    )
}

/// `--format rust --numeric q31|q15`: the module builds as `no_std` with
/// warnings denied and, in the loop of flexloop's own simulation of the
/// arm, gives `flexloop move --ts 0.001 --numeric q31|q15` to the printed
/// digits (the same integers), the move and the step, at two corners.
#[test]
fn fixed_point_rust_law_matches_flexloop_move() {
    let dir = test_dir("export-move-rust-fixed");
    let result = reference("dual_workspace_result.json");
    let (mv_path, mv) = plan(&dir, &result, "1");
    let (q0, q1) = (f(&mv["trajectory"]["from_rad"]), f(&mv["trajectory"]["to_rad"]));
    let base = arm_of(&result);
    for (numeric, bits) in [("q31", 32), ("q15", 16)] {
        let module = dir.join(format!("ctrl_{numeric}.rs"));
        export_fixed(&result, &mv_path, "rust", numeric, &module);
        let exe = rustc(&dir, &module, &rust_fixed_driver(&module, bits));
        let runs = sampled_move(&result, "1", &["--numeric", numeric]);
        for r in runs["runs"].as_array().unwrap().iter().take(2) {
            let (k, m) = (r["k_nm_per_rad"].to_string(), r["mass_kg"].to_string());
            let arm = plant::FlexibleJoint {
                k_nm_per_rad: f(&r["k_nm_per_rad"]),
                mass_kg: f(&r["mass_kg"]),
                ..base.clone()
            };
            let samples = ((f(&mv["trajectory"]["duration_s"]) + 15.0) / 0.001).ceil() as usize;
            for (what, mode, want) in [("move", "loop-move", r), ("step", "loop-step", &r["step"])] {
                let out = in_the_loop(&exe, &[mode, &k, &m, "1"], &arm, 0.001, samples);
                let label = format!("{numeric} {} {what}", r["label"]);
                assert_agrees(&label, &out, if what == "move" { q0 } else { 0.0 }, q1, want, &SAME_INTEGERS);
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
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
    if !have_python_control("python_move_matches_flexloop_move", "the python export's move") {
        return;
    }
    script_move("export-move-python", "python", "move_check.py", &["python3"]);
}

#[test]
fn matlab_move_matches_flexloop_move_in_octave() {
    if !have_octave_control(
        "matlab_move_matches_flexloop_move_in_octave",
        "the Octave run of the MATLAB export's move",
    ) {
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
