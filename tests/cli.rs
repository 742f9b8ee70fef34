//! End-to-end tests of the `flexloop` binary: `analyze`, `reproduce`, one fast
//! `design`, and a table of bad inputs, each of which must fail cleanly
//! (exit code ≠ 0 and ≠ 101, exactly one stderr line `flexloop: …` naming the
//! offending field or value, no panic text).

use crate::support::scratch;

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output, Stdio};

use crate::support::BIN;

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).current_dir(repo()).output().expect("run flexloop")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok_json(args: &[&str]) -> Value {
    let o = run(args);
    assert!(o.status.success(), "{args:?}: exit {:?}, stderr {}", o.status.code(), stderr(&o));
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("{args:?}: stdout is not JSON ({e}): {}", stdout(&o)))
}

fn get<'a>(v: &'a Value, path: &str) -> &'a Value {
    let mut cur = v;
    for k in path.split('.') {
        cur = cur.get(k).unwrap_or_else(|| panic!("JSON has no field `{path}` (missing `{k}`)"));
    }
    cur
}

fn assert_complex_list(v: &Value, what: &str) {
    let a = v.as_array().unwrap_or_else(|| panic!("{what} is not a list"));
    assert!(!a.is_empty(), "{what} is empty");
    for p in a {
        let pair = p.as_array().unwrap_or_else(|| panic!("{what}: {p} is not [re, im]"));
        assert!(pair.len() == 2 && pair.iter().all(|x| x.is_f64()), "{what}: {p} is not [re, im]");
    }
}

const STEP_FIELDS: [&str; 7] = [
    "rise_time_s",
    "settling_time_s",
    "overshoot_pct",
    "undershoot_pct",
    "peak",
    "peak_time_s",
    "final_value",
];

fn assert_step(v: &Value, what: &str) {
    let o = v.as_object().unwrap_or_else(|| panic!("{what} is not an object"));
    for f in STEP_FIELDS {
        assert!(o.contains_key(f), "{what} lacks `{f}`: {v}");
    }
}

#[test]
fn analyze_default_text_mentions_band_and_marginal() {
    let o = run(&["analyze"]);
    assert!(o.status.success(), "exit {:?}: {}", o.status.code(), stderr(&o));
    let t = stdout(&o);
    assert!(t.contains("band"), "text should report the real-negative band:\n{t}");
    assert!(t.contains("marginal"), "text should say the loop is marginal:\n{t}");
    assert!(t.contains("4.83348") && t.contains("93.7361"), "band edges / mode frequencies missing:\n{t}");
    assert!(stderr(&o).is_empty(), "stderr should be empty: {}", stderr(&o));
}

#[test]
fn analyze_json_has_documented_fields() {
    let j = ok_json(&["analyze", "--json"]);
    assert_complex_list(get(&j, "open_loop.poles"), "open_loop.poles");
    assert_eq!(get(&j, "open_loop.poles").as_array().unwrap().len(), 4);
    assert_step(get(&j, "open_loop.step"), "open_loop.step");
    assert_step(get(&j, "closed_loop.step"), "closed_loop.step");
    let gcs = get(&j, "margins.gain_crossovers").as_array().unwrap();
    assert_eq!(gcs.len(), 3, "three gain crossovers for the k = 31 plant");
    for g in gcs {
        for f in ["freq_rad_s", "phase_margin_deg", "delay_margin_s"] {
            assert!(g[f].is_f64(), "gain crossover lacks {f}: {g}");
        }
    }
    assert!(
        get(&j, "margins.phase_crossovers").as_array().unwrap().is_empty(),
        "band, not isolated crossovers"
    );
    assert!(j["margins"].as_object().unwrap().contains_key("gain_margin_db"));
    assert_eq!(get(&j, "margins.phase_margin_deg").as_f64(), Some(0.0));
    let bands = get(&j, "margins.real_negative_bands").as_array().unwrap();
    assert_eq!(bands.len(), 1);
    let b: Vec<f64> = bands[0].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
    assert!((b[0] - 4.833484).abs() < 1e-5 && (b[1] - 93.73611).abs() < 1e-4, "{b:?}");
    assert!(j["margins"].as_object().unwrap().contains_key("ms"));
    assert!(get(&j, "margins.disk_margin").is_object());
    assert_complex_list(get(&j, "closed_loop.poles"), "closed_loop.poles");
    assert_eq!(get(&j, "closed_loop.stability").as_str(), Some("marginal"));
    assert_eq!(get(&j, "margins.marginal").as_bool(), Some(true));
    // The undamped plant never settles: null settling time, not a number.
    assert!(get(&j, "open_loop.step.settling_time_s").is_null());
}

#[test]
fn analyze_plant_file_equals_default() {
    let a = ok_json(&["analyze", "--json"]);
    let b = ok_json(&["analyze", "--json", "--plant", "designs/paper.toml"]);
    // Only the human description differs ("Table 1" vs "from file").
    for k in ["open_loop", "margins", "closed_loop"] {
        assert_eq!(a[k], b[k], "`{k}` differs between the default and designs/paper.toml");
    }
    assert_eq!(a["plant"]["parameters"], b["plant"]["parameters"]);
}

#[test]
fn analyze_num_den() {
    let j = ok_json(&["analyze", "--num", "1", "--den", "1 2 1", "--json"]);
    let poles = get(&j, "open_loop.poles").as_array().unwrap();
    assert_eq!(poles.len(), 2);
    for p in poles {
        assert!((p[0].as_f64().unwrap() + 1.0).abs() < 1e-6 && p[1].as_f64().unwrap().abs() < 1e-6, "{p}");
    }
    assert_eq!(get(&j, "closed_loop.stability").as_str(), Some("stable"));
    // L = 1/(s+1)²: |L| ≤ 1 everywhere with |L(0)| = 1, T = 1/(s² + 2s + 2), final value 1/2.
    let fv = get(&j, "closed_loop.step.final_value").as_f64().unwrap();
    assert!((fv - 0.5).abs() < 1e-12, "{fv}");
    assert!(get(&j, "margins.phase_crossovers").as_array().unwrap().is_empty());
    // Text form too.
    let o = run(&["analyze", "--num", "1", "--den", "1,2,1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("stable"));
}

#[test]
fn reproduce_text_and_json() {
    let o = run(&["reproduce"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = stdout(&o);
    for s in ["22.8", "23.14", "37.42", "17.2"] {
        assert!(t.contains(s), "reproduce text lacks {s}:\n{t}");
    }
    let j = ok_json(&["reproduce", "--json"]);
    let rows = j.as_array().expect("a list of rows");
    assert_eq!(rows.len(), 6);
    let mut ks: Vec<f64> = rows.iter().map(|r| r["k_nm_per_rad"].as_f64().unwrap()).collect();
    ks.sort_by(f64::total_cmp);
    assert_eq!(ks, vec![10.0, 20.0, 25.0, 31.0, 33.0, 55.0]);
    let r31 = rows.iter().find(|r| r["k_nm_per_rad"] == 31.0).unwrap();
    assert!((r31["gm_equal_damping_limit_db"].as_f64().unwrap() - 22.8363).abs() < 1e-3);
    assert!(r31["settling_time_s"].is_null());
    assert_eq!(r31["closed_loop_stability"].as_str(), Some("marginal"));
}

const K31_FILE: &str = r#"[plant]
type = "flexible_joint"
ja_kg_m2 = 0.03
jm_kg_m2 = 0.004
g_m_s2 = 9.81
l_m = 0.135
mass_kg = 0.6
k_nm_per_rad = 31.0
"#;

/// One bad-input case.
struct Case {
    name: &'static str,
    args: &'static [&'static str],
    /// Content of a temporary TOML file passed as `--plant <file>` (appended to args).
    toml: Option<&'static str>,
    /// Each must appear in the stderr line.
    names: &'static [&'static str],
}

const CASES: &[Case] = &[
    Case { name: "empty --num", args: &["analyze", "--num", "", "--den", "1 2"], toml: None, names: &["--num"] },
    Case { name: "--den all zero", args: &["analyze", "--num", "1", "--den", "0 0"], toml: None, names: &["den"] },
    Case { name: "NaN coefficient", args: &["analyze", "--num", "1 nan", "--den", "1 2 3"], toml: None, names: &["--num", "nan"] },
    Case { name: "inf coefficient", args: &["analyze", "--num", "inf", "--den", "1 2"], toml: None, names: &["--num", "inf"] },
    Case { name: "inf in --den", args: &["analyze", "--num", "1", "--den", "1 -inf"], toml: None, names: &["--den", "inf"] },
    Case { name: "non-numeric token", args: &["analyze", "--num", "1 x", "--den", "1 2"], toml: None, names: &["--num", "x"] },
    Case { name: "non-numeric --den", args: &["analyze", "--num", "1", "--den", "1 two"], toml: None, names: &["--den", "two"] },
    Case {
        name: "improper loop",
        args: &["analyze", "--num", "1 0 0", "--den", "1 1"],
        toml: None,
        names: &["improper"],
    },
    Case { name: "--k 0", args: &["analyze", "--k", "0"], toml: None, names: &["k_nm_per_rad", "0"] },
    Case { name: "--k -5", args: &["analyze", "--k", "-5"], toml: None, names: &["k_nm_per_rad", "-5"] },
    Case { name: "--mass nan", args: &["analyze", "--mass", "nan"], toml: None, names: &["mass_kg", "NaN"] },
    Case { name: "--ja 0", args: &["analyze", "--ja", "0"], toml: None, names: &["ja_kg_m2", "0"] },
    Case {
        name: "negative link damping",
        args: &["analyze", "--link-damping", "-0.1"],
        toml: None,
        names: &["link_damping_nms_per_rad", "-0.1"],
    },
    Case {
        name: "negative motor damping",
        args: &["analyze", "--motor-damping", "-2"],
        toml: None,
        names: &["motor_damping_nms_per_rad", "-2"],
    },
    Case {
        name: "--plant missing file",
        args: &["analyze", "--plant", "no/such/file.toml"],
        toml: None,
        names: &["no/such/file.toml"],
    },
    Case {
        name: "--num with --plant",
        args: &["analyze", "--num", "1", "--den", "1 1", "--plant", "designs/paper.toml"],
        toml: None,
        names: &["--plant"],
    },
    Case {
        name: "malformed TOML",
        args: &["analyze"],
        toml: Some("[plant\ntype = \"flexible_joint\"\n"),
        names: &["line 1"],
    },
    Case {
        name: "unknown key in [plant]",
        args: &["analyze"],
        toml: Some(concat!(
            "[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\n",
            "l_m = 0.135\nmass_kg = 0.6\nk_nm_per_rad = 31.0\nbogus_key = 1\n"
        )),
        names: &["bogus_key", "line"],
    },
    Case {
        name: "unknown key in [plant]: line number",
        args: &["analyze"],
        toml: Some(concat!(
            "[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\n",
            "l_m = 0.135\nmass_kg = 0.6\nk_nm_per_rad = 31.0\nbogus_key = 1\n"
        )),
        names: &["bogus_key", "line 9"],
    },
    Case {
        name: "unknown key in [requirements]: line number",
        args: &["analyze"],
        toml: Some("# one\n# two\n[requirements]\ngain_margin_db = 20.0\nbogus = 3\n"),
        names: &["bogus", "line 5"],
    },
    Case {
        name: "wrong type",
        args: &["analyze"],
        toml: Some(concat!(
            "[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\n",
            "l_m = 0.135\nmass_kg = 0.6\nk_nm_per_rad = \"abc\"\n"
        )),
        names: &["abc"],
    },
    Case {
        name: "wrong type: key and line named",
        args: &["analyze"],
        toml: Some(concat!(
            "[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\n",
            "l_m = 0.135\nmass_kg = 0.6\nk_nm_per_rad = \"abc\"\n"
        )),
        names: &["k_nm_per_rad", "line 8"],
    },
    Case {
        name: "missing required plant field",
        args: &["analyze"],
        toml: Some("[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\nl_m = 0.135\nmass_kg = 0.6\n"),
        names: &["k_nm_per_rad"],
    },
    Case {
        name: "negative damping in file",
        args: &["analyze"],
        toml: Some(concat!(
            "[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\n",
            "l_m = 0.135\nmass_kg = 0.6\nk_nm_per_rad = 31.0\nmotor_damping_nms_per_rad = -0.5\n"
        )),
        names: &["motor_damping_nms_per_rad", "-0.5"],
    },
    Case {
        name: "unknown plant type",
        args: &["analyze"],
        toml: Some("[plant]\ntype = \"rigid_arm\"\n"),
        names: &["rigid_arm"],
    },
    Case {
        name: "--num without --den",
        args: &["analyze", "--num", "1"],
        toml: None,
        names: &["--den"],
    },
    Case {
        name: "--den without --num",
        args: &["analyze", "--den", "1 1"],
        toml: None,
        names: &["--num"],
    },
    Case {
        name: "--k not a number",
        args: &["analyze", "--k", "stiff"],
        toml: None,
        names: &["--k", "stiff"],
    },
    Case {
        name: "design file with unknown key",
        args: &["design", "--out", "/nonexistent-dir/never-written.json"],
        toml: Some("[design]\nstructur = \"pid2\"\n"),
        names: &["structur"],
    },
];

/// Run one case; returns a description of what is wrong with the output, if anything.
fn check_case(c: &Case, dir: &Path, i: usize) -> Option<String> {
    let mut args: Vec<String> = c.args.iter().map(|s| s.to_string()).collect();
    if let Some(t) = c.toml {
        let p = dir.join(format!("case{i}.toml"));
        std::fs::write(&p, t).unwrap();
        if c.args[0] == "design" {
            args.insert(1, p.display().to_string());
        } else {
            args.push("--plant".into());
            args.push(p.display().to_string());
        }
    }
    let o = Command::new(BIN).args(&args).current_dir(repo()).output().unwrap();
    let err = stderr(&o);
    let mut problems = Vec::new();
    match o.status.code() {
        None => problems.push("killed by a signal".to_string()),
        Some(0) => problems.push("exit code 0".into()),
        Some(101) => problems.push("exit code 101 (panic)".into()),
        Some(_) => {}
    }
    let lines: Vec<&str> = err.lines().collect();
    if lines.len() != 1 {
        problems.push(format!("{} stderr lines", lines.len()));
    }
    if !err.starts_with("flexloop: ") {
        problems.push("stderr does not start with `flexloop: `".into());
    }
    let lower = err.to_lowercase();
    if lower.contains("panicked") || lower.contains("backtrace") || lower.contains("internal error") {
        problems.push("panic text".into());
    }
    for n in c.names {
        if !err.contains(n) {
            problems.push(format!("does not name `{n}`"));
        }
    }
    if problems.is_empty() {
        None
    } else {
        Some(format!(
            "{} ({args:?}): {} — exit {:?}, stderr {err:?}",
            c.name,
            problems.join("; "),
            o.status.code()
        ))
    }
}

fn check_cases(tag: &str, select: impl Fn(&Case) -> bool) {
    let dir = scratch(tag);
    let mut bad = Vec::new();
    let mut n = 0;
    for (i, c) in CASES.iter().enumerate() {
        if !select(c) {
            continue;
        }
        n += 1;
        if let Some(p) = check_case(c, &dir, i) {
            bad.push(p);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(n > 0);
    assert!(
        bad.is_empty(),
        "{} of {n} bad-input case(s) not handled cleanly:\n  {}",
        bad.len(),
        bad.join("\n  ")
    );
}

/// Every case of the table, command-line flags and design files alike.
#[test]
fn bad_input_fails_cleanly() {
    check_cases("bad", |_| true);
}

/// `flexloop reproduce | head -1`: a closed stdout must not end in a panic message.
#[test]
fn closed_stdout_does_not_panic() {
    // A pipe whose read end is closed before the child starts: every write fails with EPIPE.
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let o = Command::new(BIN)
        .arg("reproduce")
        .current_dir(repo())
        .stdout(Stdio::from(writer))
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(!err.contains("panicked"), "status {:?}, stderr: {err:?}", o.status);
    assert_ne!(o.status.code(), Some(101), "stderr: {err:?}");
}

const FAST_DESIGN: &str = r#"
[design]
structure = "pid2"
convex_warm_start = false

[design.search]
seed = 1
particles = 8
iterations = 3
local_iterations = 20
local_starts = 1
"#;

/// The text report states the scope of the certificate in gravity stiffness,
/// and the result JSON records it: the box M ∈ [0.3, 1.2] kg × q0 ∈ [0, 0.5]
/// rad at l = 0.135 m, g = 9.81 m/s² covers M·g·l·cos q0 from
/// 0.3·9.81·0.135·cos 0.5 = 0.348668 to 1.2·9.81·0.135 = 1.58922 N·m/rad (hand).
#[test]
fn design_states_the_gravity_stiffness_it_covers() {
    let dir = scratch("design-scope");
    let file = dir.join("fast.toml");
    let models = "[models]\nmass_kg = { from = 0.3, to = 1.2 }\nangle_rad = { from = 0.0, to = 0.5 }\n";
    let fast =
        FAST_DESIGN.replace("[design.search]", "[design.box_search]\nmax_rounds = 0\n\n[design.search]");
    std::fs::write(&file, format!("{K31_FILE}{models}{fast}")).unwrap();
    let out = dir.join("result.json");
    // --wide: the scope sentence on one line (by default it wraps at 100 columns).
    let o = run(&["design", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--wide"]);
    let code = o.status.code();
    assert!(code == Some(0) || code == Some(3), "exit {code:?}: {}", stderr(&o));
    let lo = 0.3 * 9.81 * 0.135 * 0.5f64.cos();
    assert!((lo - 0.348668).abs() < 1e-6, "{lo}");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains(
            "scope: gravity stiffness M·g·l·cos q0 from 0.348668 to 1.58922 N·m/rad (M·cos q0 from 0.263275 to 1.2 kg at l = 0.135 m)"
        ),
        "{text}"
    );
    let j: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let range =
        get(&j, "uncertainty_box.gravity_stiffness_nm_per_rad").as_array().expect("the range").clone();
    assert!(
        (range[0].as_f64().unwrap() - lo).abs() < 1e-12
            && (range[1].as_f64().unwrap() - 1.58922).abs() < 1e-12
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn design_fast_json_fields() {
    let dir = scratch("design");
    let file = dir.join("fast.toml");
    std::fs::write(&file, format!("{K31_FILE}{FAST_DESIGN}")).unwrap();
    let out = dir.join("result.json");
    let o = run(&["design", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--json"]);
    // 0 = certified, 3 = specification not met (a 3-iteration search may well fail); both write the result.
    let code = o.status.code();
    assert!(code == Some(0) || code == Some(3), "exit {code:?}: {}", stderr(&o));
    if code == Some(3) {
        let e = stderr(&o);
        assert!(e.starts_with("flexloop: ") && e.lines().count() == 1, "{e:?}");
    }
    let j: Value = serde_json::from_slice(&o.stdout).expect("design --json prints JSON");
    let from_file: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(j, from_file, "stdout JSON and --out file differ");
    assert!(get(&j, "controller.num").as_array().is_some_and(|a| !a.is_empty()));
    assert!(get(&j, "controller.den").as_array().is_some_and(|a| !a.is_empty()));
    assert_eq!(get(&j, "controller.structure").as_str(), Some("pid2"));
    let models = j["models"].as_array().expect("models");
    assert_eq!(models.len(), 1, "the k31 file has one model");
    for m in models {
        assert_eq!(m["k"].as_f64(), Some(31.0));
        for f in ["gain_margin_db", "phase_margin_deg", "settling_time_s", "overshoot_pct"] {
            assert!(m.as_object().unwrap().contains_key(f), "model lacks {f}: {m}");
        }
        assert!(
            ["stable", "marginal", "unstable"].contains(&m["stability"].as_str().unwrap_or("")),
            "stability: {}",
            m["stability"]
        );
    }
    let certified = j["certified"].as_bool().expect("certified is a bool");
    assert_eq!(certified, code == Some(0), "exit code must agree with `certified`");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn design_refuses_to_overwrite_without_force() {
    let dir = scratch("overwrite");
    let file = dir.join("fast.toml");
    std::fs::write(&file, format!("{K31_FILE}{FAST_DESIGN}")).unwrap();
    let out = dir.join("existing.json");
    std::fs::write(&out, "precious\n").unwrap();
    let o = run(&["design", file.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "stderr {}", stderr(&o));
    let e = stderr(&o);
    assert!(e.starts_with("flexloop: ") && e.lines().count() == 1, "{e:?}");
    assert!(e.contains("existing.json") && e.contains("--force"), "{e:?}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "precious\n", "existing file was modified");
    // With --force it is replaced by a result.
    let o = run(&["design", file.to_str().unwrap(), "--out", out.to_str().unwrap(), "--force"]);
    assert!(matches!(o.status.code(), Some(0) | Some(3)), "exit {:?}: {}", o.status.code(), stderr(&o));
    let j: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).expect("result JSON");
    assert_eq!(j["format"].as_str(), Some("flexloop-design-result"));
    let _ = std::fs::remove_dir_all(&dir);
}
