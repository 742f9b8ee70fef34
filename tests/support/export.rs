//! Shared helpers of the tests/export_*.rs end-to-end tests: a small design
//! result written by hand, running `flexloop export`, and parsing the
//! `LABEL kind: Key=value …` lines the generated scripts print.

pub use super::{flexloop, rel};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The pid2 controller of the k = 31 design, descending powers of s.
pub const C_NUM: [f64; 3] = [220.53513857270832, 23.83468288071025, 5078.241748195495];
pub const C_DEN: [f64; 4] = [1.0, 87.41055053689185, 1718.1934781890925, 0.0];

/// Lightly damped arm models (viscous damping added to eq. 6): k = 31 and k = 55.
pub fn models() -> Vec<(&'static str, Vec<f64>, Vec<f64>)> {
    vec![
        ("k=31", vec![31.0], vec![0.00012, 0.0005, 1.05717844, 0.2, 24.63291]),
        ("k=55", vec![55.0], vec![0.00012, 0.0005, 1.873178, 0.2, 43.70355]),
    ]
}

/// The paper's undamped arm, eq. (6) with Table 1 (Ja = 0.03, Jm = 0.004,
/// M = 0.6, l = 0.135, g = 9.81), at k = 31 and k = 55: the loops on which
/// python-control's `stability_margins` and Octave's `margin` go wrong.
pub fn undamped_models() -> Vec<(&'static str, Vec<f64>, Vec<f64>)> {
    let (ja, jm, mgl) = (0.03, 0.004, 0.6 * 9.81 * 0.135);
    [("k=31", 31.0), ("k=55", 55.0)]
        .into_iter()
        .map(|(l, k)| (l, vec![k], vec![ja * jm, 0.0, ja * k + mgl * jm + k * jm, 0.0, mgl * k]))
        .collect()
}

/// A fresh directory for one test.
pub fn test_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("export-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A result file written by hand (the format `flexloop design` writes).
pub fn result_json() -> String {
    result_json_for(&models())
}

/// The result file of [`result_json`] with other models.
pub fn result_json_for(models: &[(&str, Vec<f64>, Vec<f64>)]) -> String {
    let models: Vec<String> = models
        .iter()
        .map(|(l, n, d)| format!(r#"{{"label": "{l}", "plant": {{"num": {n:?}, "den": {d:?}}}}}"#))
        .collect();
    format!(
        r#"{{
  "format": "flexloop-design-result", "version": 1, "structure": "pid2",
  "formula": "(Kp + Ki/s + Kd·s) / (s²/ωf² + 2ζf·s/ωf + 1)",
  "parameters": [{{"name": "Kp", "value": 0.013871943516996152, "unit": ""}},
                 {{"name": "Ki", "value": 2.955570378225251, "unit": "1/s"}}],
  "controller": {{"structure": "pid2", "num": {C_NUM:?}, "den": {C_DEN:?}}},
  "plant": {{"type": "transfer_function", "num": [31.0], "den": [0.00012, 0.0005, 1.05717844, 0.2, 24.63291]}},
  "requirements": {{}}, "objective": "settling_time",
  "models": [{}],
  "certified": false
}}"#,
        models.join(", ")
    )
}

/// Write the result into `dir`, returning its path.
pub fn write_result(dir: &Path) -> PathBuf {
    write_result_for(dir, &models())
}

/// Write the result with `models` into `dir`, returning its path.
pub fn write_result_for(dir: &Path, models: &[(&str, Vec<f64>, Vec<f64>)]) -> PathBuf {
    let p = dir.join("result.json");
    std::fs::write(&p, result_json_for(models)).unwrap();
    p
}

/// The export model flexloop itself computes for the same result.
pub fn model(ts: Option<f64>) -> export::ExportModel {
    model_for(&models(), ts)
}

/// The export model flexloop computes for the result with `models`.
pub fn model_for(models: &[(&str, Vec<f64>, Vec<f64>)], ts: Option<f64>) -> export::ExportModel {
    let r = design::result_file::ResultFile::from_json(&result_json_for(models)).unwrap();
    let s = ts.map(|ts_s| export::Sampling {
        ts_s,
        method: export::discrete::Method::Tustin { prewarp_rad_s: None },
        polynomials: false,
    });
    export::ExportModel::build(&r, "result.json", s).unwrap()
}

/// `flexloop export RESULT --format F --ts TS --out OUT`, asserting it wrote
/// OUT: exit 0, or 3 when a sampled loop fails the design's specification.
pub fn export_with_ts(result: &Path, format: &str, ts: f64, out: &Path) {
    let o = flexloop(&[
        "export",
        result.to_str().unwrap(),
        "--format",
        format,
        "--ts",
        &ts.to_string(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 3)) && out.exists(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// True when `cmd args` runs and exits 0.
pub fn available(cmd: &str, args: &[&str]) -> bool {
    Command::new(cmd).args(args).output().map(|o| o.status.success()).unwrap_or(false)
}

/// Whether python3 with python-control and scipy runs here; when not, `test`
/// records that it skipped `what` ([`super::skip::skip`]).
pub fn have_python_control(test: &str, what: &str) -> bool {
    available("python3", &["-c", "import control, scipy"]) || {
        super::skip::skip(test, what, "python3 with python-control not installed (pip install control)");
        false
    }
}

/// Whether a C compiler (`cc`) runs here; when not, `test` records that it
/// skipped `what`.
pub fn have_cc(test: &str, what: &str) -> bool {
    available("cc", &["--version"]) || {
        super::skip::skip(test, what, "no C compiler (cc)");
        false
    }
}

/// Whether GNU Octave with the control package runs here; when not, `test`
/// records that it skipped `what`.
pub fn have_octave_control(test: &str, what: &str) -> bool {
    available("octave", &["--no-gui", "--quiet", "--eval", "pkg load control"]) || {
        super::skip::skip(
            test,
            what,
            "octave with the control package not installed (apt-get install -y octave octave-control)",
        );
        false
    }
}

fn parse_num(s: &str) -> f64 {
    match s.to_ascii_lowercase().as_str() {
        "inf" => f64::INFINITY,
        "-inf" => f64::NEG_INFINITY,
        "nan" => f64::NAN,
        t => t.parse().unwrap_or_else(|_| panic!("not a number: {s}")),
    }
}

/// `label → key → value` for every line `LABEL kind: Key=value …` of `out`.
pub fn parse_lines(out: &str, kind: &str) -> BTreeMap<String, BTreeMap<String, f64>> {
    let mut m = BTreeMap::new();
    let tag = format!(" {kind}: ");
    for line in out.lines() {
        if let Some(i) = line.find(&tag) {
            let label = line[..i].to_string();
            let kv = line[i + tag.len()..]
                .split_whitespace()
                .filter_map(|t| t.split_once('='))
                .map(|(k, v)| (k.to_string(), parse_num(v)))
                .collect();
            m.insert(label, kv);
        }
    }
    m
}

/// Compare printed `margin` lines with flexloop's headline margins; returns the
/// largest relative difference over GM (dB), PM and both frequencies.
pub fn compare_margins(
    printed: &BTreeMap<String, BTreeMap<String, f64>>,
    ours: &[(String, plant::Margins)],
) -> f64 {
    let mut worst: f64 = 0.0;
    for (label, m) in ours {
        let p = printed.get(label).unwrap_or_else(|| panic!("no margin line for {label}: {printed:?}"));
        let pairs = [
            (p["Gm_dB"], m.gain_margin_db.unwrap()),
            (p["Pm_deg"], m.phase_margin_deg.unwrap()),
            (p["Wcg_rad_s"], m.gain_margin_freq_rad_s.unwrap()),
            (p["Wcp_rad_s"], m.phase_margin_freq_rad_s.unwrap()),
        ];
        for (a, b) in pairs {
            let r = rel(a, b);
            println!("  {label}: printed {a:.12} vs flexloop {b:.12} (rel {r:.2e})");
            worst = worst.max(r);
        }
    }
    worst
}

/// Check every `stepinfo` line against flexloop's step metrics: times to
/// `time_rel` relative, overshoot to 0.01 percentage points, peak to 1e-5
/// relative. Returns the worst relative time difference.
pub fn compare_steps(out: &str, m: &export::ExportModel, time_rel: f64) -> f64 {
    let steps = parse_lines(out, "stepinfo");
    let mut worst: f64 = 0.0;
    for x in &m.models {
        let s = x.step.as_ref().unwrap();
        let p = steps.get(&x.label).unwrap_or_else(|| panic!("no stepinfo line for {}: {out}", x.label));
        let times = [
            ("RiseTime", p["RiseTime"], s.rise_time_s.unwrap()),
            ("SettlingTime", p["SettlingTime"], s.settling_time_s.unwrap()),
            ("PeakTime", p["PeakTime"], s.peak_time_s.unwrap()),
        ];
        for (k, a, b) in times {
            let r = rel(a, b);
            println!("  {} {k}: printed {a:.9} vs flexloop {b:.9} (rel {r:.1e})", x.label);
            assert!(r < time_rel, "{} {k}: {a} vs {b}", x.label);
            worst = worst.max(r);
        }
        let os = (p["Overshoot"] - s.overshoot_pct.unwrap()).abs();
        assert!(os < 1e-2, "{} overshoot {} vs {:?}", x.label, p["Overshoot"], s.overshoot_pct);
        let pk = rel(p["Peak"], s.peak.unwrap());
        assert!(pk < 1e-5, "{} peak {} vs {:?}", x.label, p["Peak"], s.peak);
    }
    worst
}

/// The default design's result (`flexloop design` on designs/paper-robust.toml,
/// seed 1), trimmed to what export and report read plus each model's
/// `sampled` summary: the sampled margins the design's own certification
/// table prints (1 ms, one sample of computation delay).
pub fn paper_robust_result() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/paper_robust_result.json")
}

/// `flexloop export RESULT --format F --ts TS` with stdout, stderr and the exit code.
pub fn export_run(result: &Path, format: &str, ts: &str) -> (Option<i32>, String, String) {
    let o = flexloop(&["export", result.to_str().unwrap(), "--format", format, "--ts", ts]);
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}
