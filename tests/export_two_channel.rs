//! `flexloop export` of a controller with several channels: the pid2-dual
//! design of tests/reference/two_channel_export_result.json on the arm with
//! both angles measured, `u = C_r·r − C_link·qa − C_motor·qm`, checked
//! against independent sources:
//!
//! - C: the header compiles with `cc -Wall -Wextra -Werror` (double and
//!   float); the integral action of C_r and C_link is realized once, on
//!   r − qa, and a float build holds r = 1 rad on the arm for 2 hours of
//!   simulated time with bounded states; a unit step into each input of `flexloop_ctrl_step(&st, r, qa,
//!   qm)` gives +C_r, −C_link, −C_motor equal to python-control's
//!   `c2d(C, Ts, 'tustin')` step responses
//!   (tests/reference/two_channel_export.py writes them to
//!   two_channel_export_fixtures.json) and to flexloop's own simulation of
//!   each cascade, and approach the continuous channel's step response;
//! - python (python-control) and MATLAB (Octave): the margins they print of
//!   the loop at the plant input `L = C_link·G_link + C_motor·G_motor`,
//!   which they build by hand (continuous and sampled), equal flexloop's to
//!   1e-6; the reference steps through C_r match flexloop's step metrics;
//! - json and text: every channel, its sections, and the continuous margins
//!   equal to the design's own evaluation stored in the result;
//! - bad inputs: one line, exit 2, naming the field or flag.

use crate::support::export::{
    export_with_ts, flexloop, have_cc, have_octave_control, have_python_control, parse_lines, rel, test_dir,
};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The two-channel design result.
fn result_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/two_channel_export_result.json")
}

fn result_value() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(result_path()).unwrap()).unwrap()
}

/// python-control's Tustin and continuous step responses per channel.
fn fixtures() -> serde_json::Value {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/two_channel_export_fixtures.json");
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

/// The export model flexloop computes (Tustin at `ts`; `polynomials` as for
/// --format python and matlab).
fn model(ts: Option<f64>, polynomials: bool) -> export::ExportModel {
    let r =
        design::result_file::ResultFile::from_json(&std::fs::read_to_string(result_path()).unwrap()).unwrap();
    let s = ts.map(|ts_s| export::Sampling {
        ts_s,
        method: export::discrete::Method::Tustin { prewarp_rad_s: None },
        polynomials,
    });
    export::ExportModel::build(&r, "two_channel_export_result.json", s).unwrap()
}

/// Run the generated header: for each channel in turn, from the zero state,
/// a unit step into that input (the others 0); `n` outputs u each.
fn run_c(dir: &Path, header: &Path, real: &str, n: usize) -> Vec<Vec<f64>> {
    let main = dir.join("main.c");
    std::fs::write(
        &main,
        format!(
            "#include <stdio.h>\n#include \"{}\"\nint main(void) {{\n  flexloop_ctrl_state st; int ch, k;\n  for (ch = 0; ch < 3; ++ch) {{\n    flexloop_ctrl_init(&st);\n    for (k = 0; k < {n}; ++k) {{\n      flexloop_ctrl_real in[3] = {{0, 0, 0}};\n      in[ch] = 1;\n      printf(\"%.17g\\n\", (double)flexloop_ctrl_step(&st, in[0], in[1], in[2]));\n    }}\n  }}\n  return 0;\n}}\n",
            header.display()
        ),
    )
    .unwrap();
    let exe = dir.join(format!("dual_{real}"));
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
    let v: Vec<f64> = String::from_utf8_lossy(&out.stdout).lines().map(|l| l.parse().unwrap()).collect();
    assert_eq!(v.len(), 3 * n);
    v.chunks(n).map(|c| c.to_vec()).collect()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn peak(a: &[f64]) -> f64 {
    a.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// The closed loop of the C driver of [`two_channel_c_export_holds_a_constant_reference_for_hours`]:
/// the arm (k = 31, M = 0.6, Ja = 0.03, Jm = 0.004, l = 0.135, g = 9.81,
/// gravity on the link) by fixed-step RK4, one step per sample Ts, the
/// torque u computed at sample n applied over the next sample (one sample of
/// delay), r = 1 rad from the zero state; prints the final link angle, the
/// largest |state| of the controller over the run and over its second half,
/// and the largest |qa − 1| over the second half.
const ARM_LOOP_C: &str = r#"#include <stdio.h>
#include <math.h>
#include "flexloop_ctrl.h"
static void f(const double *x, double tau, double *dx) {
  const double k = 31.0, M = 0.6, Ja = 0.03, Jm = 0.004, l = 0.135, g = 9.81;
  dx[0] = x[1];
  dx[1] = (k * (x[2] - x[0]) - M * g * l * sin(x[0])) / Ja;
  dx[2] = x[3];
  dx[3] = (tau - k * (x[2] - x[0])) / Jm;
}
int main(int argc, char **argv) {
  long n, steps = 0;
  int i, j;
  double x[4] = {0, 0, 0, 0}, tau = 0, u_next = 0, h = FLEXLOOP_CTRL_TS_S;
  double smax = 0, smax_late = 0, emax_late = 0;
  flexloop_ctrl_state st;
  const flexloop_ctrl_real *sv = (const flexloop_ctrl_real *)&st;
  const int ns = (int)(sizeof st / sizeof *sv);
  if (argc < 2 || sscanf(argv[1], "%ld", &steps) != 1) return 2;
  flexloop_ctrl_init(&st);
  for (n = 0; n < steps; ++n) {
    double k1[4], k2[4], k3[4], k4[4], y[4];
    tau = u_next;
    u_next = (double)flexloop_ctrl_step(&st, (flexloop_ctrl_real)1.0, (flexloop_ctrl_real)x[0],
                                        (flexloop_ctrl_real)x[2]);
    for (j = 0; j < ns; ++j) {
      double v = fabs((double)sv[j]);
      if (!(v <= smax)) smax = v;
      if (n >= steps / 2 && !(v <= smax_late)) smax_late = v;
    }
    if (n >= steps / 2 && !(fabs(x[0] - 1.0) <= emax_late)) emax_late = fabs(x[0] - 1.0);
    f(x, tau, k1);
    for (i = 0; i < 4; ++i) y[i] = x[i] + 0.5 * h * k1[i];
    f(y, tau, k2);
    for (i = 0; i < 4; ++i) y[i] = x[i] + 0.5 * h * k2[i];
    f(y, tau, k3);
    for (i = 0; i < 4; ++i) y[i] = x[i] + h * k3[i];
    f(y, tau, k4);
    for (i = 0; i < 4; ++i) x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
  }
  printf("%.17g %.17g %.17g %.17g\n", x[0], smax, smax_late, emax_late);
  return 0;
}
"#;

/// The review's finding: C_r and C_link realized as two cascades each carry
/// an integrator, which with r = 1 ramp at ≈ Ki·r (states ~1e5 after
/// hours); in float the increments round away and the link settled at
/// 0.544 rad. With the integral action shared on the error, a float build
/// holds the link at 1 rad for 2 hours of simulated time (14.4 M samples at
/// Ts = 0.5 ms) with every controller state bounded.
#[test]
fn two_channel_c_export_holds_a_constant_reference_for_hours() {
    if !have_cc(
        "two_channel_c_export_holds_a_constant_reference_for_hours",
        "the long closed-loop run of the two-channel C export",
    ) {
        return;
    }
    let ts = 5e-4;
    let steps = (2.0 * 3600.0 / ts) as u64;
    let dir = test_dir("two-channel-c-hours");
    let header = dir.join("flexloop_ctrl.h");
    export_with_ts(&result_path(), "c", ts, &header);
    let h = std::fs::read_to_string(&header).unwrap();
    for doc in ["u = K/s·(r − qa) + R_r·r − R_link·qa − C_motor·qm", "flexloop_ctrl_integ_sos", "r - qa)"]
    {
        assert!(h.contains(doc), "header lacks {doc:?}:\n{h}");
    }
    let main = dir.join("arm_loop.c");
    std::fs::write(&main, ARM_LOOP_C).unwrap();
    for real in ["double", "float"] {
        let exe = dir.join(format!("arm_loop_{real}"));
        let cc = Command::new("cc")
            .args(["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror"])
            .arg(format!("-DFLEXLOOP_CTRL_REAL={real}"))
            .arg(&main)
            .arg("-o")
            .arg(&exe)
            .arg("-lm")
            .output()
            .unwrap();
        assert!(cc.status.success(), "cc ({real}) failed: {}", String::from_utf8_lossy(&cc.stderr));
        let out = Command::new(&exe).arg(steps.to_string()).output().unwrap();
        assert!(out.status.success(), "{real}: {}", String::from_utf8_lossy(&out.stderr));
        let v: Vec<f64> =
            String::from_utf8_lossy(&out.stdout).split_whitespace().map(|t| t.parse().unwrap()).collect();
        let (qa, smax, smax_late, emax_late) = (v[0], v[1], v[2], v[3]);
        println!(
            "{real}: after {steps} samples ({} s) qa = {qa:.9} rad (|qa − 1| ≤ {emax_late:.2e} over the second hour), largest |controller state| {smax:.4} (second hour {smax_late:.4})",
            steps as f64 * ts
        );
        assert!((qa - 1.0).abs() < 1e-3 && emax_late < 1e-3, "{real}: qa = {qa}, late error {emax_late}");
        assert!(smax < 100.0, "{real}: a controller state reached {smax}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn two_channel_c_export_matches_python_control_tustin_per_channel() {
    if !have_cc(
        "two_channel_c_export_matches_python_control_tustin_per_channel",
        "compiling and running the two-channel C export",
    ) {
        return;
    }
    let fx = fixtures();
    let (ts, n, stride) = (
        fx["ts_s"].as_f64().unwrap(),
        fx["samples"].as_u64().unwrap() as usize,
        fx["continuous_stride"].as_u64().unwrap() as usize,
    );
    let dir = test_dir("two-channel-c");
    let header = dir.join("flexloop_ctrl.h");
    export_with_ts(&result_path(), "c", ts, &header);
    let h = std::fs::read_to_string(&header).unwrap();
    for doc in [
        "u = C_r(s)·r − C_link(s)·qa − C_motor(s)·qm",
        "r   reference of the link angle, rad",
        "qa  measured link angle, rad",
        "qm  measured motor angle, rad",
        "Output: u, the control input (the motor torque of the arm, N·m)",
        "u = flexloop_ctrl_step(&st, r, qa, qm);",
        "L = C_link·G_link + C_motor·G_motor",
    ] {
        assert!(h.contains(doc), "header lacks {doc:?}:\n{h}");
    }
    let m = model(Some(ts), false);
    let c64 = run_c(&dir, &header, "double", n);
    let c32 = run_c(&dir, &header, "float", n);
    for (i, role) in [export::ChannelRole::Reference, export::ChannelRole::Link, export::ChannelRole::Motor]
        .into_iter()
        .enumerate()
    {
        let ch = m.channel(role).unwrap();
        let f = &fx["channels"][role.key()];
        // The fixture is of the same continuous channel.
        assert_eq!(floats(&f["num"]), ch.tf.num().coeffs(), "{}", role.key());
        assert_eq!(floats(&f["den"]), ch.tf.den().coeffs(), "{}", role.key());
        let sign = role.sign();
        let y: Vec<f64> = c64[i].iter().map(|u| sign * u).collect();
        let y32: Vec<f64> = c32[i].iter().map(|u| sign * u).collect();
        let tustin = floats(&f["tustin_step"]);
        let scale = peak(&tustin);
        let vs_python = max_abs_diff(&y, &tustin) / scale;
        let d = ch.discrete.as_ref().unwrap();
        // flexloop's own simulation of the law as the header realizes it
        // (the integral action shared, on r − qa), the same operations.
        let mut input = [0.0; 3];
        input[i] = 1.0;
        let input = (input[0], input[1], input[2]);
        let own: Vec<f64> = export::realization::simulate_law::<f64>(&m, input, n)
            .unwrap()
            .into_iter()
            .map(|u| sign * u)
            .collect();
        let own32: Vec<f64> = export::realization::simulate_law::<f32>(&m, input, n)
            .unwrap()
            .into_iter()
            .map(|u| sign * f64::from(u))
            .collect();
        let vs_own = max_abs_diff(&y, &own) / scale;
        let vs_own32 = max_abs_diff(&y32, &own32) / scale;
        let float_vs_double = max_abs_diff(&y32, &y) / scale;
        // The continuous channel after the first 20 ms (Tustin's step
        // differs by O(Ts) there: the integrator's half-sample offset).
        let cont = floats(&f["continuous_step"]);
        let late = (0.02 / ts) as usize;
        let vs_cont = cont
            .iter()
            .enumerate()
            .filter(|(j, _)| j * stride >= late)
            .map(|(j, c)| (y[j * stride] - c).abs())
            .fold(0.0, f64::max)
            / peak(&cont);
        println!(
            "{} ({}): C double vs python-control Tustin {vs_python:.2e}, vs flexloop's cascade {vs_own:.2e}; C float vs flexloop f32 {vs_own32:.2e}, vs double {float_vs_double:.2e} (reported {:.2e}); vs continuous after 20 ms {vs_cont:.2e}",
            role.symbol(),
            role.key(),
            d.precision.max_rel_diff
        );
        assert!(vs_python <= 1e-9, "{}: {vs_python:e}", role.key());
        assert!(vs_own <= 1e-12, "{}: {vs_own:e}", role.key());
        assert!(vs_own32 <= 1e-6, "{}: {vs_own32:e}", role.key());
        assert!(float_vs_double <= 1e-2, "{}: {float_vs_double:e}", role.key());
        assert!(vs_cont <= 2e-3, "{}: {vs_cont:e}", role.key());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// flexloop's step metrics of the reference path vs a script's `stepinfo`
/// lines: times to `time_rel`, overshoot to 0.02 percentage points, peak to
/// 1e-4 (python-control simulates the ninth-order reference path from its
/// polynomials, with coefficients from 1e-4 to 1e7: 1.2e-5 off on a response
/// without overshoot; Octave 2e-6); a metric flexloop leaves undefined, e.g.
/// the peak time of a response without overshoot, is not compared.
fn compare_reference_steps(out: &str, m: &export::ExportModel, time_rel: f64) {
    let steps = parse_lines(out, "stepinfo");
    for x in &m.models {
        let s = x.step.as_ref().unwrap();
        let p = steps.get(&x.label).unwrap_or_else(|| panic!("no stepinfo line for {}: {out}", x.label));
        for (k, ours) in
            [("RiseTime", s.rise_time_s), ("SettlingTime", s.settling_time_s), ("PeakTime", s.peak_time_s)]
        {
            let Some(b) = ours else { continue };
            let r = rel(p[k], b);
            println!("  {} {k}: printed {:.9} vs flexloop {b:.9} (rel {r:.1e})", x.label, p[k]);
            assert!(r < time_rel, "{} {k}: {} vs {b}", x.label, p[k]);
        }
        let os = (p["Overshoot"] - s.overshoot_pct.unwrap()).abs();
        assert!(os < 2e-2, "{} overshoot {} vs {:?}", x.label, p["Overshoot"], s.overshoot_pct);
        let pk = rel(p["Peak"], s.peak.unwrap());
        assert!(pk < 1e-4, "{} peak {} vs {:?}", x.label, p["Peak"], s.peak);
    }
}

/// Every printed `kind` line against flexloop's margins of the same loop.
fn compare_margin_lines(out: &str, kind: &str, ours: &[(String, plant::Margins)]) -> f64 {
    let printed = parse_lines(out, kind);
    let mut worst: f64 = 0.0;
    for (label, m) in ours {
        let p = printed.get(label).unwrap_or_else(|| panic!("no {kind} line for {label}: {out}"));
        for (a, b) in [
            (p["Gm_dB"], m.gain_margin_db.unwrap()),
            (p["Pm_deg"], m.phase_margin_deg.unwrap()),
            (p["Wcg_rad_s"], m.gain_margin_freq_rad_s.unwrap()),
            (p["Wcp_rad_s"], m.phase_margin_freq_rad_s.unwrap()),
        ] {
            worst = worst.max(rel(a, b));
        }
    }
    worst
}

/// Run the exported script `file` with `cmd`, and compare its margins and
/// step metrics with flexloop's.
fn run_script_and_compare(name: &str, format: &str, file: &str, cmd: &[&str]) {
    let dir = test_dir(name);
    let script = dir.join(file);
    export_with_ts(&result_path(), format, 5e-4, &script);
    let text = std::fs::read_to_string(&script).unwrap();
    assert!(text.contains("C_link") && text.contains("C_motor") && text.contains("C_r"), "{text}");
    let run = Command::new(cmd[0]).args(&cmd[1..]).arg(&script).current_dir(&dir).output().unwrap();
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "{format} failed:\n{out}\n{}", String::from_utf8_lossy(&run.stderr));
    println!("{out}");
    let m = model(Some(5e-4), true);
    let cont: Vec<_> = m.models.iter().map(|x| (x.label.clone(), x.continuous.clone())).collect();
    let worst = compare_margin_lines(&out, "margin", &cont);
    println!("loop at the plant input, continuous: worst relative difference {worst:.2e}");
    assert!(worst < 1e-6, "continuous margins differ by {worst:e}");
    let samp: Vec<_> =
        m.models.iter().map(|x| (x.label.clone(), x.sampled.clone().unwrap().margins)).collect();
    let worst = compare_margin_lines(&out, "sampled margin", &samp);
    println!("loop at the plant input, sampled (Ts = 0.5 ms, one sample of delay): worst relative difference {worst:.2e}");
    assert!(worst < 1e-6, "sampled margins differ by {worst:e}");
    compare_reference_steps(&out, &m, 2e-3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn two_channel_python_export_margins_match_flexloop() {
    if !have_python_control(
        "two_channel_python_export_margins_match_flexloop",
        "the python-control run of the two-channel python export",
    ) {
        return;
    }
    run_script_and_compare("two-channel-python", "python", "dual_check.py", &["python3"]);
}

#[test]
fn two_channel_matlab_export_margins_match_flexloop_in_octave() {
    if !have_octave_control(
        "two_channel_matlab_export_margins_match_flexloop_in_octave",
        "the Octave run of the two-channel MATLAB export",
    ) {
        return;
    }
    run_script_and_compare(
        "two-channel-octave",
        "matlab",
        "dual_check.m",
        &["octave", "--no-gui", "--quiet"],
    );
}

#[test]
fn two_channel_json_and_text_list_every_channel() {
    let r = result_value();
    let path = result_path();
    let p = path.to_str().unwrap();
    let o = flexloop(&["export", p, "--format", "json", "--ts", "0.0005"]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let c = &v["controller"];
    assert_eq!(c["num"], r["controller"]["num"]);
    assert_eq!(c["den"], r["controller"]["den"]);
    for key in ["link", "motor", "reference"] {
        assert_eq!(c[key]["num"], r["controller"][key]["num"], "{key}");
        assert_eq!(c[key]["den"], r["controller"][key]["den"], "{key}");
        let sos = v["discrete"]["channels"][key]["sos"].as_array().unwrap();
        assert!(!sos.is_empty(), "{key}");
        assert!(
            v["discrete"]["channels"][key]["coefficient_accuracy"]["sos_max_rel_error"].as_f64().unwrap()
                <= 1e-4
        );
    }
    assert_eq!(c["law"], "u = C_r(s)·r − C_link(s)·qa − C_motor(s)·qm");
    assert_eq!(v["discrete"]["sos"], v["discrete"]["channels"]["link"]["sos"]);
    // The continuous margins of the loop at the plant input equal the
    // design's own evaluation stored in the result file.
    let mut worst: f64 = 0.0;
    for (x, stored) in v["models"].as_array().unwrap().iter().zip(r["models"].as_array().unwrap()) {
        assert_eq!(x["label"], stored["label"]);
        assert_eq!(x["motor_plant"]["num"], stored["motor_num"]);
        for key in ["gain_margin_db", "gain_margin_freq_rad_s", "phase_margin_deg", "phase_margin_freq_rad_s"]
        {
            let (a, b) = (x["continuous_margins"][key].as_f64().unwrap(), stored[key].as_f64().unwrap());
            worst = worst.max(rel(a, b));
        }
        let (a, b) = (
            x["step_info"]["settling_time_s"].as_f64().unwrap(),
            stored["settling_time_s"].as_f64().unwrap(),
        );
        assert!(rel(a, b) < 1e-6, "{}: settling {a} vs {b}", x["label"]);
        assert!(x["sampled_margins"]["gain_margin_db"].is_number());
        assert!(x["sampled_margins_f32_coefficients"]["gain_margin_db"].is_number());
    }
    println!("continuous margins vs the design's evaluation: worst relative difference {worst:.2e}");
    assert!(worst < 1e-9, "{worst:e}");
    // Without --ts: the channels, no discrete part.
    let o = flexloop(&["export", p, "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["discrete"].is_null() && v["controller"]["motor"]["num"].is_array());

    let o = flexloop(&["export", p, "--format", "text", "--ts", "0.0005", "--wide"]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    let t = String::from_utf8_lossy(&o.stdout);
    for s in [
        "Control law: u = C_r(s)·r − C_link(s)·qa − C_motor(s)·qm",
        "Reference channel C_r (on r), descending powers of s:",
        "Link channel C_link (on qa), descending powers of s:",
        "Motor channel C_motor (on qm), descending powers of s:",
        "Reference channel C_r (on r):",
        "Motor channel C_motor (on qm):",
        "L = C_link·G_link + C_motor·G_motor",
        "GM f32 dB",
    ] {
        assert!(t.contains(s), "text lacks {s:?}:\n{t}");
    }
    assert_eq!(t.matches("Second-order sections").count(), 3, "{t}");
}

#[test]
fn two_channel_bad_inputs_are_one_line_with_exit_2() {
    let dir = test_dir("two-channel-bad");
    let path = result_path();
    let check = |args: &[&str], needles: &[&str]| {
        let o = flexloop(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: {err} lacks {n:?}");
        }
    };
    let p = path.to_str().unwrap();
    check(&["export", p, "--format", "c", "--ts", "0.001"], &["Nyquist", "channel C_"]);
    check(&["export", p, "--format", "c"], &["needs a sample time"]);
    check(&["export", p, "--format", "c", "--ts", "1e-12"], &["--ts 1e-12 s is too small", "channel C_"]);
    // The smallest sample time a refusal suggests holds for every channel.
    for format in ["c", "python"] {
        let o = flexloop(&["export", p, "--format", format, "--ts", "1e-6"]);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        let Some(t) = err.split("use --ts ≥ ").nth(1).and_then(|s| s.split(' ').next()) else {
            assert!(matches!(o.status.code(), Some(0 | 3)), "{format}: {err}");
            continue;
        };
        println!("--format {format}: smallest accurate --ts {t} s");
        let out = dir.join(format!("smallest.{format}"));
        let o = flexloop(&["export", p, "--format", format, "--ts", t, "--out", out.to_str().unwrap()]);
        assert!(
            matches!(o.status.code(), Some(0 | 3)),
            "{format} --ts {t}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let edited = |name: &str, edit: &dyn Fn(&mut serde_json::Value)| {
        let mut v = result_value();
        edit(&mut v);
        let f = dir.join(name);
        std::fs::write(&f, serde_json::to_string(&v).unwrap()).unwrap();
        f
    };
    let f = edited("no-motor-num.json", &|v| {
        v["models"][2].as_object_mut().unwrap().remove("motor_num");
    });
    check(&["export", f.to_str().unwrap(), "--format", "json"], &["models[2]", "1 measured signal(s)"]);
    let f = edited("improper-motor.json", &|v| {
        v["controller"]["motor"]["num"] = serde_json::json!([1.0, 2.0, 3.0, 4.0]);
    });
    check(&["export", f.to_str().unwrap(), "--format", "text"], &["controller.motor"]);
    let f = edited("zero-reference.json", &|v| {
        v["controller"]["reference"]["den"] = serde_json::json!([0.0, 0.0]);
    });
    check(&["export", f.to_str().unwrap(), "--format", "python"], &["controller.reference"]);
    let f = edited("edited-motor.json", &|v| {
        v["controller"]["motor"]["num"][0] = serde_json::json!(400000.0);
    });
    check(
        &["export", f.to_str().unwrap(), "--format", "matlab"],
        &["parameters and controller disagree", "controller.motor"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}
