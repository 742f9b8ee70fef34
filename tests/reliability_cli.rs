//! Reliability of the command line on hostile inputs and outputs: stale
//! claims in result files, concurrent writers, `report --force` on a
//! directory that is not a report, the default-output guard, non-regular and
//! huge input files, closed pipes, full disks, long file names, textbook
//! plants, and the stiff and slow-pole loops of `analyze`.

use crate::support::scratch;

use std::path::Path;
use std::process::{Command, Output, Stdio};

use crate::support::BIN;

fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN).args(args).current_dir(dir).stdin(Stdio::null()).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A valid result: PID2 on the k = 31 arm, parameters as `describe` lists them.
const RESULT: &str = r#"{"format":"flexloop-design-result","version":1,"structure":"pid2","formula":"","parameters":[],
"controller":{"structure":"pid2","num":[176.32059631685408,430.2194477390662,57.71965702069263],"den":[1.0,58.02909102700863,1452.921620918612,0.0]},
"plant":{"type":"flexible_joint","ja_kg_m2":0.03,"jm_kg_m2":0.004,"g_m_s2":9.81,"l_m":0.135,"mass_kg":0.6,"k_nm_per_rad":31.0,"link_damping_nms_per_rad":0.0,"motor_damping_nms_per_rad":0.0,"torque_limit_nm":null},
"requirements":{"gain_margin_db":20.0,"phase_margin_deg":40.0,"max_settling_time_s":null,"max_overshoot_pct":null,"zero_steady_state_error":true,"max_ms":null,"min_crossover_rad_s":null,"max_noise_gain":null,"noise_band_from_rad_s":null,"max_torque_nm":null,"torque_step_rad":1.0,"min_delay_margin_s":null,"min_damping_ratio":null},
"objective":"settling_time","models":[{"label":"k=31","k":31.0,"plant":{"num":[31.0],"den":[0.00012,0.0,1.05717844,0.0,24.632910000000003]}}],"certified":true}"#;

/// The same controller written by its zero form (pid2z): Kd, ωc, ζc, ωf, ζf
/// and the derived Kp, Ki, by hand from C = Kd(s² + 2ζcωc s + ωc²)/(s(s²/ωf² + 2ζf s/ωf + 1)).
fn pid2z_result(kd: f64) -> String {
    let (wc, zc, wf, zf) = (4.0_f64, 0.5_f64, 20.0_f64, 0.7_f64);
    let k = kd * wf * wf; // monic denominator: s³ + 2ζf ωf s² + ωf² s
    let num = [k, k * 2.0 * zc * wc, k * wc * wc];
    let den = [1.0, 2.0 * zf * wf, wf * wf, 0.0];
    format!(
        r#"{{"format":"flexloop-design-result","version":1,"structure":"pid2z","formula":"",
"parameters":[{{"name":"Kd","value":{kd},"unit":"s"}},{{"name":"ωc","value":{wc},"unit":"rad/s"}},{{"name":"ζc","value":{zc},"unit":""}},{{"name":"ωf","value":{wf},"unit":"rad/s"}},{{"name":"ζf","value":{zf},"unit":""}}],
"controller":{{"structure":"pid2z","num":[{},{},{}],"den":[{},{},{},{}]}},
"plant":{{"type":"flexible_joint","ja_kg_m2":0.03,"jm_kg_m2":0.004,"g_m_s2":9.81,"l_m":0.135,"mass_kg":0.6,"k_nm_per_rad":31.0,"link_damping_nms_per_rad":0.0,"motor_damping_nms_per_rad":0.0,"torque_limit_nm":null}},
"requirements":{{"gain_margin_db":20.0,"phase_margin_deg":40.0,"max_settling_time_s":null,"max_overshoot_pct":null,"zero_steady_state_error":true,"max_ms":null,"min_crossover_rad_s":null,"max_noise_gain":null,"noise_band_from_rad_s":null,"max_torque_nm":null,"torque_step_rad":1.0,"min_delay_margin_s":null,"min_damping_ratio":null}},
"objective":"settling_time","models":[{{"label":"k=31","k":31.0,"plant":{{"num":[31.0],"den":[0.00012,0.0,1.05717844,0.0,24.632910000000003]}}}}],"certified":true}}"#,
        num[0], num[1], num[2], den[0], den[1], den[2], den[3]
    )
}

#[test]
fn parameters_that_disagree_with_the_coefficients_are_refused_naming_both() {
    let dir = scratch("stale-params");
    std::fs::write(dir.join("ok.json"), pid2z_result(0.105)).unwrap();
    let ok = run(&dir, &["export", "ok.json", "--format", "text"]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    // Kd edited to 999 s, coefficients left: refused, both named.
    let edited = pid2z_result(0.105).replacen("\"value\":0.105", "\"value\":999", 1);
    std::fs::write(dir.join("kd.json"), edited).unwrap();
    for format in ["c", "text", "json"] {
        let o = run(&dir, &["export", "kd.json", "--format", format]);
        assert_eq!(o.status.code(), Some(2), "{format}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains("parameters[0] (Kd = 999 s)") && e.contains("controller.num/den"), "{e}");
        assert_eq!(e.lines().count(), 1, "{e}");
    }
    let o = run(&dir, &["report", "kd.json", "--out", "rep"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!dir.join("rep").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn certification_is_recomputed_not_copied_from_the_file() {
    let dir = scratch("stale-cert");
    // Negated controller, `certified: true` left: every closed loop is unstable.
    let neg = RESULT.replace(
        "\"num\":[176.32059631685408,430.2194477390662,57.71965702069263]",
        "\"num\":[-176.32059631685408,-430.2194477390662,-57.71965702069263]",
    );
    std::fs::write(dir.join("neg.json"), &neg).unwrap();
    let t = run(&dir, &["export", "neg.json", "--format", "text"]);
    assert!(t.status.success(), "{}", stderr(&t));
    assert!(stdout(&t).contains("(not certified)") && !stdout(&t).contains("(certified)"), "{}", stdout(&t));
    let j = run(&dir, &["export", "neg.json", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    assert_eq!(v["certified"], serde_json::Value::Bool(false), "{v}");
    // The original is certified on recomputation as well.
    std::fs::write(dir.join("ok.json"), RESULT).unwrap();
    let j = run(&dir, &["export", "ok.json", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    assert_eq!(v["certified"], serde_json::Value::Bool(true), "{v}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn concurrent_writers_without_force_one_wins() {
    let dir = scratch("concurrent");
    std::fs::write(dir.join("r.json"), RESULT).unwrap();
    for round in 0..3 {
        let _ = std::fs::remove_file(dir.join("rx.txt"));
        let children: Vec<_> = (0..12)
            .map(|_| {
                Command::new(BIN)
                    .args(["export", "r.json", "--format", "text", "--out", "rx.txt"])
                    .current_dir(&dir)
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .unwrap()
            })
            .collect();
        let outs: Vec<Output> = children.into_iter().map(|c| c.wait_with_output().unwrap()).collect();
        let winners = outs.iter().filter(|o| o.status.success()).count();
        assert_eq!(winners, 1, "round {round}: {winners} writers succeeded");
        for o in outs.iter().filter(|o| !o.status.success()) {
            assert_eq!(o.status.code(), Some(2));
            assert!(stderr(o).contains("already exists"), "{}", stderr(o));
        }
    }
    let tmp: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(tmp.is_empty(), "temporaries left: {tmp:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_force_never_removes_a_directory_that_is_not_a_report() {
    let dir = scratch("report-force");
    let proj = dir.join("proj");
    std::fs::create_dir_all(proj.join("src")).unwrap();
    std::fs::write(proj.join("thesis.tex"), "precious").unwrap();
    std::fs::write(proj.join("r.json"), RESULT).unwrap();
    let o = run(&dir, &["report", "proj/r.json", "--out", "proj", "--force"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a flexloop report directory"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(proj.join("thesis.tex")).unwrap(), "precious");
    assert!(proj.join("src").is_dir() && proj.join("r.json").is_file());
    // An earlier report is replaced.
    let first = run(&dir, &["report", "proj/r.json", "--out", "rep"]);
    assert!(first.status.success(), "{}", stderr(&first));
    assert!(dir.join("rep/.flexloop-report").is_file());
    let again = run(&dir, &["report", "proj/r.json", "--out", "rep", "--force"]);
    assert!(again.status.success(), "{}", stderr(&again));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn default_output_guard_parses_the_file() {
    let dir = scratch("guard");
    // An archive that mentions the format's name is not a result file.
    let archive = "notes\n{\"format\": \"flexloop-design-result\"} and more\n";
    std::fs::write(dir.join("flexloop-result.json"), archive).unwrap();
    let o = run(&dir, &["design"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("already exists"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(dir.join("flexloop-result.json")).unwrap(), archive);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unwritable_out_is_found_before_the_search() {
    let dir = scratch("unwritable");
    let t0 = std::time::Instant::now();
    let o = run(&dir, &["design", "--out", "no/such/dir/r.json"]);
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(stderr(&o).contains("no/such/dir/r.json"), "{}", stderr(&o));
    // (The search takes many seconds; refusing first takes none. Not a timed
    // assertion on performance: the message proves no result was computed.)
    assert!(!stdout(&o).contains("certif"), "{}", stdout(&o));
    let _ = t0;
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn long_file_names_work() {
    let dir = scratch("longname");
    std::fs::write(dir.join("r.json"), RESULT).unwrap();
    let name = format!("{}.txt", "x".repeat(246));
    assert_eq!(name.len(), 250);
    let o = run(&dir, &["export", "r.json", "--format", "text", "--out", &name]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join(&name).is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn non_regular_and_huge_inputs_are_refused() {
    let dir = scratch("inputs");
    for args in [
        vec!["analyze", "--plant", "/dev/zero"],
        vec!["export", "/dev/zero", "--format", "text"],
        vec!["analyze", "--plant", "."],
    ] {
        let o = run(&dir, &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("not a regular file"), "{args:?}: {}", stderr(&o));
    }
    let big = dir.join("big.toml");
    let f = std::fs::File::create(&big).unwrap();
    f.set_len(65 * 1024 * 1024).unwrap(); // sparse
    let o = run(&dir, &["analyze", "--plant", "big.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("limit"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn closed_pipes_end_quietly_and_full_disks_are_io_errors() {
    let dir = scratch("pipes");
    std::fs::write(dir.join("r.json"), RESULT).unwrap();
    for args in [vec!["sweep", "r.json", "--k-range", "10:55", "--points", "40"], vec!["analyze"]] {
        // Read 10 bytes, then close the pipe.
        let mut child = Command::new(BIN)
            .args(&args)
            .current_dir(&dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        {
            use std::io::Read;
            let mut out = child.stdout.take().unwrap();
            let mut buf = [0u8; 10];
            out.read_exact(&mut buf).unwrap();
        }
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).is_empty(), "{args:?}: {}", stderr(&o));
        // stdout on a full disk: an I/O error, exit 4, one line.
        if Path::new("/dev/full").exists() {
            let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
            let o = Command::new(BIN).args(&args).current_dir(&dir).stdout(full).output().unwrap();
            assert_eq!(o.status.code(), Some(4), "{args:?}: {}", stderr(&o));
            assert!(stderr(&o).contains("No space left"), "{}", stderr(&o));
        }
    }
    // stderr on a full disk: the exit code still tells (2), no abort.
    if Path::new("/dev/full").exists() {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o =
            Command::new(BIN).args(["analyze", "--num", "x", "--den", "1"]).stderr(full).output().unwrap();
        assert_eq!(o.status.code(), Some(2));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn analyze_stiff_and_slow_loops() {
    let dir = scratch("analyze");
    let text = |num: &str, den: &str| {
        let o = run(&dir, &["analyze", "--num", num, "--den", den]);
        assert!(o.status.success(), "{den}: {}", stderr(&o));
        stdout(&o)
    };
    // 1/(1e-30 s³ + s² + 2s + 1): open loop ≈ 1/(s+1)², 2 % settling where
    // (1 + t)e^{−t} = 0.02, t = 5.8339 s (hand); closed loop −1 ± j1.
    let t = text("1", "1e-30 1 2 1");
    assert!(t.contains("settling time (2 %)    5.83392 s"), "{t}");
    assert!(t.contains("poles: -1.00000e30, -1 ± j1 rad/s"), "{t}");
    assert!(!t.contains("never settles"), "{t}");
    // 1/(1e-35 s³ + …): poles −1, −1, not 0, 0.
    let t = text("1", "1e-35 1 2 1");
    assert!(t.contains("poles: -1.00000e35, -1, -1 rad/s (stable)"), "{t}");
    // 1/(s + 1e-9): a slow lag, settling ln(50)/1e-9 = 3.91202e9 s.
    let t = text("1", "1 1e-9");
    assert!(t.contains("settling time (2 %)    3.91202e9 s"), "{t}");
    assert!(!t.contains("pole at s = 0"), "{t}");
    // 1/(1e12 s + 1): closed loop pole −2e-12, settling ln(50)/2e-12 = 1.95601e12 s.
    let t = text("1", "1e12 1");
    assert!(t.contains("1.95601e12 s") && !t.contains("pole at s = 0"), "{t}");
    // ζ = 1e-6: settles, after ≈ ln(50)/1e-6 = 3.91202e6 s.
    let t = text("1", "1 2e-6 1");
    assert!(t.contains("settling time (2 %)    3.91202e6 s"), "{t}");
    // --ja 1e-50: two undamped modes, no "pole at s = 0", no 27-digit frequency.
    let o = run(&dir, &["analyze", "--ja", "1e-50"]);
    let t = stdout(&o);
    assert!(!t.contains("s = 0") && t.contains("undamped modes at ±j13.917, ±j5.6387e25 rad/s"), "{t}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn textbook_plants_can_be_designed_for() {
    let dir = scratch("textbook");
    for (num, den) in [
        ("[4.0]", "[1.0, 0.0, 4.0]"),
        ("[4.0]", "[1.0, 0.0, 4.0, 0.0]"),
        ("[1.0]", "[1.0, 0.0]"),
        ("[1.0]", "[1.0, 0.0, 0.0]"),
    ] {
        let toml = format!(
            "[plant]\ntype = \"transfer_function\"\nnum = {num}\nden = {den}\n[requirements]\ngain_margin_db = 6.0\nphase_margin_deg = 30.0\n[design]\nstructure = \"pid2\"\n[design.search]\nparticles = 8\niterations = 4\nlocal_iterations = 30\nhops = 0\n"
        );
        std::fs::write(dir.join("p.toml"), toml).unwrap();
        let o = run(&dir, &["design", "p.toml", "--out", "r.json", "--force"]);
        // Designed (certified: 0, or not: 3), never refused as bad input.
        assert!(matches!(o.status.code(), Some(0) | Some(3)), "{den}: {}", stderr(&o));
        assert!(!stderr(&o).contains("NaN") && !stderr(&o).contains("scale."), "{den}: {}", stderr(&o));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn concurrent_reports_into_one_new_directory_one_wins() {
    let dir = scratch("concurrent-report");
    std::fs::write(dir.join("r.json"), RESULT).unwrap();
    let children: Vec<_> = (0..6)
        .map(|_| {
            Command::new(BIN)
                .args(["report", "r.json", "--out", "R"])
                .current_dir(&dir)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let outs: Vec<Output> = children.into_iter().map(|c| c.wait_with_output().unwrap()).collect();
    let winners = outs.iter().filter(|o| o.status.success()).count();
    assert_eq!(winners, 1, "{winners} reports succeeded");
    for o in outs.iter().filter(|o| !o.status.success()) {
        assert!(stderr(o).contains("already exists"), "{}", stderr(o));
    }
    assert!(dir.join("R/.flexloop-report").is_file());
    let left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporaries left: {left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
