//! Hardening: bad input through every entry point of the `flexloop` binary
//! (CLI flags of analyze, design, export, compare, report, reproduce; design
//! TOML; RESULT.json; --num/--den; export --ts). Extends the table of
//! tests/cli.rs without repeating its cases.
//!
//! Every case must: exit non-zero and never 101 (panic) or by a signal, print
//! exactly one stderr line starting `flexloop: `, name the offending field or
//! value, show no panic/backtrace text, and finish within a wall-clock guard
//! (a hang is a bug). The extreme inputs at the end (overflowing poles and
//! gains, huge controllers, tiny sample times, misreported fields) run under a
//! shorter guard, each with its input.

use crate::support::scratch;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::BIN;

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Outcome of one run of the binary under a wall-clock guard.
struct Run {
    code: Option<i32>,
    stdout: String,
    stderr: String,
    timed_out: bool,
    elapsed: Duration,
}

/// Run the binary in `cwd`, killing it after `limit`.
fn run_in(cwd: &Path, args: &[String], limit: Duration) -> Run {
    let start = Instant::now();
    let mut child = Command::new(BIN)
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn flexloop");
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let to = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = out.read_to_end(&mut s);
        s
    });
    let te = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err.read_to_end(&mut s);
        s
    });
    let mut timed_out = false;
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if start.elapsed() > limit {
            timed_out = true;
            let _ = child.kill();
            break child.wait().unwrap();
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let elapsed = start.elapsed();
    Run {
        code: status.code(),
        stdout: String::from_utf8_lossy(&to.join().unwrap()).into_owned(),
        stderr: String::from_utf8_lossy(&te.join().unwrap()).into_owned(),
        timed_out,
        elapsed,
    }
}

/// One bad-input case: args run in a fresh directory holding `files`.
#[derive(Clone)]
struct Case {
    name: String,
    args: Vec<String>,
    files: Vec<(String, String)>,
    /// Each must appear in the stderr line.
    names: Vec<String>,
    /// Required exit code (default: any non-zero, non-101).
    code: Option<i32>,
    limit: Duration,
}

fn case(name: &str, args: &[&str]) -> Case {
    Case {
        name: name.into(),
        args: args.iter().map(|s| s.to_string()).collect(),
        files: vec![],
        names: vec![],
        code: Some(2),
        limit: Duration::from_secs(20),
    }
}

impl Case {
    fn file(mut self, name: &str, content: &str) -> Case {
        self.files.push((name.into(), content.into()));
        self
    }
    fn names(mut self, n: &[&str]) -> Case {
        self.names.extend(n.iter().map(|s| s.to_string()));
        self
    }
    fn code(mut self, c: Option<i32>) -> Case {
        self.code = c;
        self
    }
    fn limit(mut self, secs: u64) -> Case {
        self.limit = Duration::from_secs(secs);
        self
    }
}

/// Write a case's files into `dir` and run it there.
fn run_case(c: &Case, dir: &Path) -> Run {
    std::fs::create_dir_all(dir).unwrap();
    for (n, t) in &c.files {
        std::fs::write(dir.join(n), t).unwrap();
    }
    run_in(dir, &c.args, c.limit)
}

/// What is wrong with a case's outcome, if anything.
fn check(c: &Case, dir: &Path) -> Option<String> {
    let r = run_case(c, dir);
    let mut p = Vec::new();
    if r.timed_out {
        p.push(format!("did not finish within {:?} (hang)", c.limit));
    }
    match r.code {
        None if !r.timed_out => p.push("killed by a signal".into()),
        Some(0) => p.push("exit code 0".into()),
        Some(101) => p.push("exit code 101 (panic)".into()),
        Some(k) if c.code.is_some_and(|w| w != k) => p.push(format!("exit code {k}, expected {:?}", c.code)),
        _ => {}
    }
    if !r.timed_out {
        let lines = r.stderr.lines().count();
        if lines != 1 {
            p.push(format!("{lines} stderr lines"));
        }
        if !r.stderr.starts_with("flexloop: ") {
            p.push("stderr does not start with `flexloop: `".into());
        }
        let low = r.stderr.to_lowercase();
        if low.contains("panicked") || low.contains("backtrace") || low.contains("internal error") {
            p.push("panic text".into());
        }
        for n in &c.names {
            if !r.stderr.contains(n.as_str()) {
                p.push(format!("does not name `{n}`"));
            }
        }
    }
    if p.is_empty() {
        None
    } else {
        Some(format!(
            "{} {:?}: {} — exit {:?} after {:.1?}, stderr {:?}",
            c.name,
            c.args,
            p.join("; "),
            r.code,
            r.elapsed,
            r.stderr
        ))
    }
}

fn check_all(tag: &str, cases: &[Case]) {
    assert!(!cases.is_empty());
    let root = scratch(tag);
    let bad: Vec<String> =
        cases.iter().enumerate().filter_map(|(i, c)| check(c, &root.join(format!("c{i}")))).collect();
    let _ = std::fs::remove_dir_all(&root);
    assert!(
        bad.is_empty(),
        "{} of {} case(s) not handled cleanly:\n  {}",
        bad.len(),
        cases.len(),
        bad.join("\n  ")
    );
}

// ---------------------------------------------------------------- fixtures

const FJ_HEAD: &str = "[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\nl_m = 0.135\nmass_kg = 0.6\n";

/// The k = 31 arm with one more line appended after the Table-1 keys.
fn fj_with(extra: &str) -> String {
    format!("{FJ_HEAD}k_nm_per_rad = 31.0\n{extra}")
}

/// The tiny search budget of the brief: a design run takes about a second.
const TINY_SEARCH: &str = "[design]\nstructure = \"pid2\"\nconvex_warm_start = false\n\n[design.search]\nseed = 1\nparticles = 6\niterations = 2\nlocal_iterations = 10\nlocal_starts = 1\n";

/// A valid RESULT.json (the k = 31 arm, a certified PID2 written by
/// `flexloop design` with the tiny search), as a JSON value to mutate.
fn result_value() -> serde_json::Value {
    serde_json::json!({
        "format": "flexloop-design-result",
        "version": 1,
        "structure": "pid2",
        "formula": "",
        "parameters": [],
        "controller": {
            "structure": "pid2",
            "num": [176.32059631685408, 430.2194477390662, 57.71965702069263],
            "den": [1.0, 58.02909102700863, 1452.921620918612, 0.0]
        },
        "plant": {
            "type": "flexible_joint", "ja_kg_m2": 0.03, "jm_kg_m2": 0.004, "g_m_s2": 9.81,
            "l_m": 0.135, "mass_kg": 0.6, "k_nm_per_rad": 31.0,
            "link_damping_nms_per_rad": 0.0, "motor_damping_nms_per_rad": 0.0, "torque_limit_nm": null
        },
        "requirements": {
            "gain_margin_db": 20.0, "phase_margin_deg": 40.0, "max_settling_time_s": null,
            "max_overshoot_pct": null, "zero_steady_state_error": true, "max_ms": null,
            "min_crossover_rad_s": null, "max_noise_gain": null, "noise_band_from_rad_s": null,
            "max_torque_nm": null, "torque_step_rad": 1.0, "min_delay_margin_s": null,
            "min_damping_ratio": null
        },
        "objective": "settling_time",
        "models": [{"label": "k=31", "k": 31.0,
                    "plant": {"num": [31.0], "den": [0.00012, 0.0, 1.05717844, 0.0, 24.632910000000003]}}],
        "certified": true
    })
}

fn result_json() -> String {
    serde_json::to_string_pretty(&result_value()).unwrap()
}

fn result_with(f: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v = result_value();
    f(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

/// The same bad RESULT.json through compare, export and report.
fn result_cases(name: &str, content: &str, names: &[&str]) -> Vec<Case> {
    vec![
        case(&format!("compare: {name}"), &["compare", "r.json"]).file("r.json", content).names(names),
        case(&format!("export: {name}"), &["export", "r.json", "--format", "json"])
            .file("r.json", content)
            .names(names),
        case(&format!("report: {name}"), &["report", "r.json", "--out", "rep"])
            .file("r.json", content)
            .names(names),
    ]
}

// ---------------------------------------------------------------- sanity

#[test]
fn the_fixture_result_is_accepted() {
    let dir = scratch("fixture");
    std::fs::write(dir.join("r.json"), result_json()).unwrap();
    for args in [vec!["compare", "r.json"], vec!["export", "r.json", "--format", "text"]] {
        let args: Vec<String> = args.into_iter().map(String::from).collect();
        let r = run_in(&dir, &args, Duration::from_secs(30));
        assert_eq!(r.code, Some(0), "{args:?}: {}", r.stderr);
        assert!(r.stderr.is_empty(), "{}", r.stderr);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------- CLI flags

#[test]
fn cli_flags_fail_cleanly() {
    let r = repo().join("designs/paper.toml").display().to_string();
    let res = result_json();
    let cases = vec![
        case("unknown subcommand", &["anlyze"]).names(&["anlyze"]),
        case("unknown flag", &["analyze", "--bogus"]).names(&["--bogus"]),
        case("--num only spaces", &["analyze", "--num", "   ", "--den", "1 1"]).names(&["--num"]),
        case("--den brackets only", &["analyze", "--num", "1", "--den", "[]"]).names(&["--den"]),
        case("--num hex", &["analyze", "--num", "0x10", "--den", "1 1"]).names(&["--num", "0x10"]),
        case("--num overflow literal", &["analyze", "--num", "1e400", "--den", "1 1"])
            .names(&["--num", "1e400"]),
        case("--den -1e999", &["analyze", "--num", "1", "--den", "1 -1e999"]).names(&["--den", "-1e999"]),
        case("--num NaN spelled", &["analyze", "--num", "NaN", "--den", "1 1"]).names(&["--num", "NaN"]),
        case("--num infinity spelled", &["analyze", "--num", "infinity", "--den", "1 1"])
            .names(&["--num", "infinity"]),
        case("--num semicolons", &["analyze", "--num", "1;2", "--den", "1 1 1"]).names(&["--num", "1;2"]),
        case("--den all zero (leading zeros)", &["analyze", "--num", "1", "--den", "0, 0, 0"])
            .names(&["den"]),
        case("--num all zero", &["analyze", "--num", "0 0", "--den", "1 1"]).names(&["num"]),
        case("static loop L = 1", &["analyze", "--num", "1", "--den", "1"]).names(&["loop"]),
        case("L(∞) = −1, ill-posed", &["analyze", "--num", "-1 0", "--den", "1 1"]).names(&["loop"]),
        case("improper after stripping zeros", &["analyze", "--num", "1 0", "--den", "0 0 1"])
            .names(&["improper"]),
        case("--num with physical --k", &["analyze", "--num", "1", "--den", "1 1", "--k", "3"])
            .names(&["--num"]),
        case("--gravity 0", &["analyze", "--gravity", "0"]).names(&["g_m_s2", "0"]),
        case("--length -1", &["analyze", "--length", "-1"]).names(&["l_m", "-1"]),
        case("--jm inf", &["analyze", "--jm", "inf"]).names(&["jm_kg_m2", "inf"]),
        case("--mass 0", &["analyze", "--mass", "0"]).names(&["mass_kg", "0"]),
        case("--mass -0.6", &["analyze", "--mass", "-0.6"]).names(&["mass_kg", "-0.6"]),
        case("--k with a transfer-function plant file", &["analyze", "--plant", "tf.toml", "--k", "3"])
            .file("tf.toml", "[plant]\nnum = [1.0]\nden = [1.0, 1.0]\n")
            .names(&["--k"]),
        case("--plant is a directory", &["analyze", "--plant", "."]).names(&["."]),
        case("--plant not UTF-8", &["analyze", "--plant", "bin.toml"])
            .file("bin.toml", "\u{0}\u{1}")
            .names(&["bin.toml"]),
        case("reproduce extra flag", &["reproduce", "--k", "3"]).names(&["--k"]),
        case("design missing file", &["design", "no-such.toml"]).names(&["no-such.toml"]),
        case("design unknown structure flag", &["design", "--structure", "pid9", "--out", "x.json"])
            .names(&["pid9"]),
        case("design empty structure flag", &["design", "--structure", "", "--out", "x.json"])
            .names(&["structure"]),
        case("design structure with dangling +", &["design", "--structure", "pid2+", "--out", "x.json"])
            .names(&["pid2+"]),
        case("design --seed not a number", &["design", "--seed", "one"]).names(&["--seed", "one"]),
        case("design --out exists", &["design", "--out", "x.json"])
            .file("x.json", "keep")
            .names(&["x.json", "--force"]),
        case("design --out is a directory", &["design", "d.toml", "--out", "."])
            .file("d.toml", &fj_with(TINY_SEARCH))
            .code(None)
            .names(&["."]),
        case("design --out in a missing directory", &["design", "d.toml", "--out", "no/such/dir/r.json"])
            .file("d.toml", &fj_with(TINY_SEARCH))
            .code(None)
            .names(&["no/such/dir/r.json"]),
        case("export missing file", &["export", "none.json", "--format", "json"]).names(&["none.json"]),
        case("export no --format", &["export", "r.json"]).file("r.json", &res).names(&["--format"]),
        case("export unknown format", &["export", "r.json", "--format", "rust"])
            .file("r.json", &res)
            .names(&["rust"]),
        case("export c without --ts", &["export", "r.json", "--format", "c"])
            .file("r.json", &res)
            .names(&["--ts"]),
        case("export bad method", &["export", "r.json", "--format", "json", "--method", "euler"])
            .file("r.json", &res)
            .names(&["euler"]),
        case(
            "export --prewarp with zoh",
            &["export", "r.json", "--format", "json", "--ts", "0.001", "--method", "zoh", "--prewarp", "10"],
        )
        .file("r.json", &res)
        .names(&["--prewarp"]),
        case("export --prewarp without --ts", &["export", "r.json", "--format", "json", "--prewarp", "10"])
            .file("r.json", &res)
            .names(&["--prewarp"]),
        case(
            "export --prewarp negative",
            &["export", "r.json", "--format", "json", "--ts", "0.001", "--prewarp", "-5"],
        )
        .file("r.json", &res)
        .names(&["prewarp", "-5"]),
        case(
            "export --prewarp NaN",
            &["export", "r.json", "--format", "json", "--ts", "0.001", "--prewarp", "nan"],
        )
        .file("r.json", &res)
        .names(&["prewarp", "NaN"]),
        case(
            "export --prewarp above Nyquist",
            &["export", "r.json", "--format", "json", "--ts", "0.001", "--prewarp", "1e9"],
        )
        .file("r.json", &res)
        .names(&["prewarp", "Nyquist"]),
        case(
            "export c bad identifier",
            &["export", "r.json", "--format", "c", "--ts", "0.001", "--name", "9lives"],
        )
        .file("r.json", &res)
        .names(&["9lives"]),
        case(
            "export c identifier with space",
            &["export", "r.json", "--format", "c", "--ts", "0.001", "--name", "a b"],
        )
        .file("r.json", &res)
        .names(&["a b"]),
        case("export --out exists", &["export", "r.json", "--format", "json", "--out", "r.json"])
            .file("r.json", &res)
            .names(&["r.json", "--force"]),
        case("compare missing file", &["compare", "none.json"]).names(&["none.json"]),
        case("compare no argument", &["compare"]).names(&["RESULT.json"]),
        case("report without --out", &["report", "r.json"]).file("r.json", &res).names(&["--out"]),
        case("report --out is a file", &["report", "r.json", "--out", "f"])
            .file("r.json", &res)
            .file("f", "x")
            .names(&["f"]),
        case("report --out exists", &["report", "r.json", "--out", "d"])
            .file("r.json", &res)
            .file("d/keep", "x")
            .names(&["d", "--force"]),
        case(
            "report --torque-limit not a number",
            &["report", "r.json", "--out", "d", "--torque-limit", "big"],
        )
        .file("r.json", &res)
        .names(&["--torque-limit", "big"]),
        case(
            "analyze --plant with designs/paper.toml and --num",
            &["analyze", "--plant", &r, "--num", "1", "--den", "1 1"],
        )
        .names(&["--plant"]),
    ];
    let root = scratch("flags");
    let mut bad = Vec::new();
    for (i, c) in cases.iter().enumerate() {
        let dir = root.join(format!("c{i}"));
        std::fs::create_dir_all(&dir).unwrap();
        let mut c = c.clone();
        if c.name == "report --out exists" {
            // A directory fixture: DIR exists with a file in it.
            c.files.retain(|(n, _)| n != "d/keep");
            std::fs::create_dir_all(dir.join("d")).unwrap();
            std::fs::write(dir.join("d/keep"), "x").unwrap();
        }
        if let Some(p) = check(&c, &dir) {
            bad.push(p);
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(
        bad.is_empty(),
        "{} of {} case(s) not handled cleanly:\n  {}",
        bad.len(),
        cases.len(),
        bad.join("\n  ")
    );
}

// ---------------------------------------------------------------- design TOML

#[test]
fn design_toml_fails_cleanly() {
    let t = |name: &str, toml: &str, names: &[&str]| {
        // Through both readers of a design file: analyze --plant and design.
        vec![
            case(&format!("analyze --plant: {name}"), &["analyze", "--plant", "d.toml"])
                .file("d.toml", toml)
                .names(names),
            case(&format!("design: {name}"), &["design", "d.toml", "--out", "r.json"])
                .file("d.toml", toml)
                .names(names),
        ]
    };
    let mut cases = Vec::new();
    cases.extend(t("not TOML at all", "this is not toml\n", &["d.toml", "line 1"]));
    cases.extend(t("unterminated string", "[plant]\ntype = \"flexible_joint\n", &["d.toml", "line 2"]));
    cases.extend(t("duplicate key", &fj_with("k_nm_per_rad = 10.0\n"), &["k_nm_per_rad", "line 9"]));
    cases.extend(t(
        "duplicate table",
        "[plant]\nnum = [1.0]\nden = [1.0, 1.0]\n[plant]\n",
        &["plant", "line 4"],
    ));
    cases.extend(t("unknown top-level table", "[plnat]\nk_nm_per_rad = 3.0\n", &["plnat", "line 1"]));
    cases.extend(t(
        "unknown key in [plant] (tf)",
        "[plant]\nnum = [1.0]\nden = [1.0, 1.0]\ngain = 3.0\n",
        &["gain", "line 4"],
    ));
    cases.extend(t("unknown key in [models]", "\n[models]\nstiffness = [1.0]\n", &["stiffness", "line 3"]));
    cases.extend(t(
        "unknown key in [design.search]",
        "[design.search]\n\nparticle = 3\n",
        &["particle", "line 3"],
    ));
    cases.extend(t(
        "unknown key in k_range",
        "[models]\nk_range = { from = 1.0, to = 2.0, n = 3 }\n",
        &["n", "line 2"],
    ));
    cases.extend(t(
        "wrong type: mass as string",
        &format!("{FJ_HEAD}k_nm_per_rad = 31.0\n").replace("mass_kg = 0.6", "mass_kg = \"heavy\""),
        &["mass_kg", "line 7"],
    ));
    cases.extend(t(
        "wrong type: num as table",
        "[plant]\nnum = { a = 1 }\nden = [1.0]\n",
        &["num", "line 2"],
    ));
    cases.extend(t(
        "wrong type: den of strings",
        "[plant]\nnum = [1.0]\nden = [\"1\", \"2\"]\n",
        &["den", "line 3"],
    ));
    cases.extend(t(
        "wrong type: boolean stiffness",
        &fj_with("").replace("k_nm_per_rad = 31.0", "k_nm_per_rad = true"),
        &["k_nm_per_rad", "line 8"],
    ));
    cases.extend(t("wrong type: type = 3", "[plant]\ntype = 3\n", &["type", "line 2"]));
    cases.extend(t("k = nan", &fj_with("").replace("31.0", "nan"), &["k_nm_per_rad", "NaN"]));
    cases.extend(t("k = +inf", &fj_with("").replace("31.0", "+inf"), &["k_nm_per_rad", "inf"]));
    cases.extend(t(
        "ja = -inf",
        &fj_with("").replace("ja_kg_m2 = 0.03", "ja_kg_m2 = -inf"),
        &["ja_kg_m2", "inf"],
    ));
    cases.extend(t(
        "jm = nan",
        &fj_with("").replace("jm_kg_m2 = 0.004", "jm_kg_m2 = nan"),
        &["jm_kg_m2", "NaN"],
    ));
    cases.extend(t("ja = 0", &fj_with("").replace("ja_kg_m2 = 0.03", "ja_kg_m2 = 0.0"), &["ja_kg_m2", "0"]));
    cases.extend(t(
        "jm negative",
        &fj_with("").replace("jm_kg_m2 = 0.004", "jm_kg_m2 = -0.004"),
        &["jm_kg_m2", "-0.004"],
    ));
    cases.extend(t("k = 0", &fj_with("").replace("31.0", "0.0"), &["k_nm_per_rad", "0"]));
    cases.extend(t("k negative", &fj_with("").replace("31.0", "-31.0"), &["k_nm_per_rad", "-31"]));
    cases.extend(t("mass = 0", &fj_with("").replace("mass_kg = 0.6", "mass_kg = 0.0"), &["mass_kg", "0"]));
    cases.extend(t(
        "mass negative",
        &fj_with("").replace("mass_kg = 0.6", "mass_kg = -0.6"),
        &["mass_kg", "-0.6"],
    ));
    cases.extend(t("torque limit nan", &fj_with("torque_limit_nm = nan\n"), &["torque_limit_nm", "NaN"]));
    cases.extend(t("num = []", "[plant]\nnum = []\nden = [1.0, 2.0]\n", &["num"]));
    cases.extend(t("den = []", "[plant]\nnum = [1.0]\nden = []\n", &["den"]));
    cases.extend(t("num all zero", "[plant]\nnum = [0.0, 0.0]\nden = [1.0, 2.0]\n", &["num", "zero"]));
    cases.extend(t("den all zero", "[plant]\nnum = [1.0]\nden = [0.0, 0.0, 0.0]\n", &["den", "zero"]));
    cases.extend(t("num nan", "[plant]\nnum = [1.0, nan]\nden = [1.0, 2.0]\n", &["num[1]", "NaN"]));
    cases.extend(t("den -inf", "[plant]\nnum = [1.0]\nden = [1.0, -inf]\n", &["den[1]", "inf"]));
    cases.extend(t(
        "improper plant",
        "[plant]\nnum = [1.0, 0.0, 0.0]\nden = [1.0, 2.0]\n",
        &["plant", "improper"],
    ));
    cases.extend(t(
        "improper after stripping den zeros",
        "[plant]\nnum = [1.0, 1.0]\nden = [0.0, 0.0, 5.0]\n",
        &["plant", "improper"],
    ));
    cases.extend(t(
        "num/den with flexible_joint type",
        "[plant]\ntype = \"flexible_joint\"\nnum = [1.0]\nden = [1.0]\n",
        &["num"],
    ));
    cases.extend(t(
        "physical key on a tf plant",
        "[plant]\nnum = [1.0]\nden = [1.0, 1.0]\nmass_kg = 1.0\n",
        &["mass_kg"],
    ));
    cases.extend(t("tf type without den", "[plant]\ntype = \"transfer_function\"\nnum = [1.0]\n", &["den"]));
    // Design-only sections (analyze reads only [plant], so only through design).
    let d = |name: &str, toml: &str, names: &[&str]| {
        case(&format!("design: {name}"), &["design", "d.toml", "--out", "r.json"])
            .file("d.toml", toml)
            .names(names)
    };
    cases.push(d("models.k_nm_per_rad = []", "[models]\nk_nm_per_rad = []\n", &["k_nm_per_rad"]));
    cases.push(d("models.k with nan", "[models]\nk_nm_per_rad = [31.0, nan]\n", &["k_nm_per_rad", "NaN"]));
    cases.push(d("models.k negative", "[models]\nk_nm_per_rad = [31.0, -1.0]\n", &["k_nm_per_rad", "-1"]));
    cases.push(d("models.mass zero", "[models]\nmass_kg = [0.0]\n", &["mass_kg", "0"]));
    cases.push(d(
        "models k list and range",
        "[models]\nk_nm_per_rad = [1.0]\nk_range = { from = 1.0, to = 2.0, points = 2 }\n",
        &["k_range"],
    ));
    cases.push(d(
        "k_range 0 points",
        "[models]\nk_range = { from = 1.0, to = 2.0, points = 0 }\n",
        &["k_range", "0 points"],
    ));
    cases.push(d(
        "k_range inf end",
        "[models]\nk_range = { from = 1.0, to = inf, points = 3 }\n",
        &["k_range", "inf"],
    ));
    cases.push(d(
        "k_range huge",
        "[models]\nk_range = { from = 1.0, to = 2.0, points = 100000000 }\n",
        &["k_range", "100000000"],
    ));
    cases.push(d(
        "k_range negative points",
        "[models]\nk_range = { from = 1.0, to = 2.0, points = -2 }\n",
        &["k_range", "-2", "line 2"],
    ));
    cases.push(d(
        "models.plants improper",
        "[models]\nplants = [{ num = [1.0, 0.0], den = [1.0] }]\n",
        &["models.plants[0]", "improper"],
    ));
    cases.push(d(
        "models.plants empty den",
        "[models]\nplants = [{ num = [1.0], den = [] }]\n",
        &["models.plants[0]", "den"],
    ));
    cases.push(d(
        "variations on a tf plant",
        "[plant]\nnum = [1.0]\nden = [1.0, 1.0]\n[models]\nk_nm_per_rad = [1.0]\n",
        &["models"],
    ));
    cases.push(d(
        "requirements gm nan",
        "[requirements]\ngain_margin_db = nan\n",
        &["gain_margin_db", "NaN"],
    ));
    cases.push(d(
        "requirements gm negative",
        "[requirements]\ngain_margin_db = -1.0\n",
        &["gain_margin_db", "-1"],
    ));
    cases.push(d(
        "requirements pm inf",
        "[requirements]\nphase_margin_deg = inf\n",
        &["phase_margin_deg", "inf"],
    ));
    cases.push(d(
        "requirements pm > 180",
        "[requirements]\nphase_margin_deg = 181.0\n",
        &["phase_margin_deg", "181"],
    ));
    cases.push(d(
        "requirements ts zero",
        "[requirements]\nmax_settling_time_s = 0.0\n",
        &["max_settling_time_s", "0"],
    ));
    cases.push(d(
        "requirements ts -inf",
        "[requirements]\nmax_settling_time_s = -inf\n",
        &["max_settling_time_s", "inf"],
    ));
    cases.push(d("requirements ms < 1", "[requirements]\nmax_ms = 0.5\n", &["max_ms", "0.5"]));
    cases.push(d(
        "requirements noise gain without band",
        "[requirements]\nmax_noise_gain = 10.0\n",
        &["noise_band_from_rad_s"],
    ));
    cases.push(d(
        "requirements damping ratio > 1",
        "[requirements]\nmin_damping_ratio = 1.5\n",
        &["min_damping_ratio", "1.5"],
    ));
    cases.push(d(
        "requirements torque step nan",
        "[requirements]\ntorque_step_rad = nan\n",
        &["torque_step_rad", "NaN"],
    ));
    cases.push(d(
        "requirements bool as number",
        "[requirements]\nzero_steady_state_error = 1\n",
        &["zero_steady_state_error", "line 2"],
    ));
    cases.push(d("design structure unknown", "[design]\nstructure = \"pid9\"\n", &["pid9"]));
    cases.push(d("design objective unknown", "[design]\nobjective = \"speed\"\n", &["speed", "line 2"]));
    cases.push(d(
        "design search negative particles",
        "[design.search]\nparticles = -3\n",
        &["particles", "line 2"],
    ));
    cases.push(d(
        "design search float iterations",
        "[design.search]\niterations = 2.5\n",
        &["iterations", "line 2"],
    ));
    cases.push(d("design search seed overflow", "[design.search]\nseed = -1\n", &["seed", "line 2"]));
    cases.push(d(
        "convex_warm_start in the wrong table",
        "[design.search]\nconvex_warm_start = false\n",
        &["convex_warm_start", "line 2"],
    ));
    check_all("toml", &cases);
}

/// Leading zeros in num/den are accepted and stripped: the results equal
/// those of the stripped lists, through --num/--den and a design file.
#[test]
fn leading_zeros_are_stripped_and_the_result_is_right() {
    let dir = scratch("zeros");
    let json = |args: &[&str]| -> serde_json::Value {
        let args: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        let r = run_in(&dir, &args, Duration::from_secs(20));
        assert_eq!(r.code, Some(0), "{args:?}: {}", r.stderr);
        serde_json::from_str(&r.stdout).unwrap()
    };
    let a = json(&["analyze", "--num", "0 0 2", "--den", "0, 1, 3, 2", "--json"]);
    let b = json(&["analyze", "--num", "2", "--den", "1 3 2", "--json"]);
    assert_eq!(a["open_loop"], b["open_loop"]);
    assert_eq!(a["margins"], b["margins"]);
    assert_eq!(a["closed_loop"], b["closed_loop"]);
    assert_eq!(a["open_loop"]["num"], serde_json::json!([2.0]));
    assert_eq!(a["open_loop"]["den"], serde_json::json!([1.0, 3.0, 2.0]));
    // Independent values: L = 2/((s+1)(s+2)): DC gain 1; T = 2/(s²+3s+4), final value 1/2.
    assert_eq!(a["open_loop"]["dc_gain"].as_f64(), Some(1.0));
    assert!((a["closed_loop"]["step"]["final_value"].as_f64().unwrap() - 0.5).abs() < 1e-12);
    // |L(jω)| = 1 at ω = 0 only (|L| = 2/√((2−ω²)² + 9ω²) < 1 for ω > 0): no gain crossover
    // above 0 within relative tolerance; no phase crossover (Im D(jω) = 3ω ≠ 0).
    assert!(a["margins"]["phase_crossovers"].as_array().unwrap().is_empty());
    // Through a design file too.
    std::fs::write(dir.join("z.toml"), "[plant]\nnum = [0.0, 0.0, 2.0]\nden = [0.0, 1.0, 3.0, 2.0]\n")
        .unwrap();
    std::fs::write(dir.join("s.toml"), "[plant]\nnum = [2.0]\nden = [1.0, 3.0, 2.0]\n").unwrap();
    let c = json(&["analyze", "--plant", "z.toml", "--json"]);
    let d = json(&["analyze", "--plant", "s.toml", "--json"]);
    assert_eq!(c["open_loop"], d["open_loop"]);
    assert_eq!(c["margins"], d["margins"]);
    assert_eq!(c["open_loop"], b["open_loop"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A degree-500 loop: must be rejected or analysed in bounded time, never hang.
/// (Measured: ~5 s for 1 + s + … + s⁵⁰⁰ in the opt-level-2 test build.)
#[test]
fn degree_500_polynomial_is_bounded() {
    let dir = scratch("deg500");
    let ones = vec!["1"; 501].join(" ");
    let args: Vec<String> = ["analyze", "--num", "1", "--den", &ones].iter().map(|s| s.to_string()).collect();
    let r = run_in(&dir, &args, Duration::from_secs(60));
    assert!(!r.timed_out, "degree-500 analyze did not finish in 60 s");
    assert_ne!(r.code, Some(101), "{}", r.stderr);
    assert!(r.code.is_some(), "killed by a signal");
    if r.code != Some(0) {
        assert!(r.stderr.starts_with("flexloop: ") && r.stderr.lines().count() == 1, "{:?}", r.stderr);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------- specifications no design can meet

#[test]
fn unmeetable_specifications_exit_3_naming_the_requirement() {
    let spec = |req: &str| format!("{}{TINY_SEARCH}\n[requirements]\n{req}\n", fj_with(""));
    let cases = vec![
        case("settling time 0.1 ms", &["design", "d.toml", "--out", "r.json"])
            .file("d.toml", &spec("max_settling_time_s = 0.0001"))
            .code(Some(3))
            .names(&["specification not met", "max_settling_time_s", "r.json"])
            .limit(60),
        case("torque 1 nN·m", &["design", "d.toml", "--out", "r.json"])
            .file("d.toml", &spec("max_torque_nm = 1e-9"))
            .code(Some(3))
            .names(&["specification not met", "max_torque_nm"])
            .limit(60),
        case("crossover above 1e7 rad/s", &["design", "d.toml", "--out", "r.json"])
            .file("d.toml", &spec("min_crossover_rad_s = 1e7"))
            .code(Some(3))
            // The tiny search ends on an unstable design here, so the binding requirement
            // named is `closed_loop_stable`; any named requirement is accepted.
            .names(&["specification not met", "(best design found written to r.json)"])
            .limit(60),
    ];
    check_all("unmeetable", &cases);
}

// ---------------------------------------------------------------- RESULT.json

#[test]
fn result_json_fails_cleanly() {
    let good = result_json();
    let mut cases = Vec::new();
    cases.extend(result_cases("empty file", "", &["r.json", "JSON"]));
    cases.extend(result_cases("foreign JSON", "{\"name\": \"not ours\"}", &["r.json", "format"]));
    cases.extend(result_cases("JSON array", "[1, 2, 3]", &["r.json", "format"]));
    cases.extend(result_cases(
        "other format marker",
        &result_with(|v| v["format"] = "matlab-session".into()),
        &["format", "matlab-session"],
    ));
    cases.extend(result_cases("truncated", &good[..good.len() / 2], &["r.json", "JSON"]));
    cases.extend(result_cases("version 3", &result_with(|v| v["version"] = 3.into()), &["version", "3"]));
    cases.extend(result_cases("version 0", &result_with(|v| v["version"] = 0.into()), &["version", "0"]));
    cases.extend(result_cases(
        "NaN literal in controller",
        &good.replacen("176.32059631685408", "NaN", 1),
        &["r.json", "JSON"],
    ));
    cases.extend(result_cases(
        "Infinity literal in controller",
        &good.replacen("176.32059631685408", "Infinity", 1),
        &["r.json", "JSON"],
    ));
    cases.extend(result_cases(
        "1e999 in controller",
        &good.replacen("176.32059631685408", "1e999", 1),
        &["r.json"],
    ));
    cases.extend(result_cases(
        "controller den all zero",
        &result_with(|v| v["controller"]["den"] = serde_json::json!([0.0, 0.0])),
        &["controller", "den"],
    ));
    cases.extend(result_cases(
        "controller num empty",
        &result_with(|v| v["controller"]["num"] = serde_json::json!([])),
        &["controller", "num"],
    ));
    cases.extend(result_cases(
        "controller improper",
        &result_with(|v| v["controller"]["num"] = serde_json::json!([1, 2, 3, 4, 5])),
        &["controller", "improper"],
    ));
    cases.extend(result_cases(
        "no models",
        &result_with(|v| v["models"] = serde_json::json!([])),
        &["models"],
    ));
    cases.extend(result_cases(
        "model plant den empty",
        &result_with(|v| v["models"][0]["plant"]["den"] = serde_json::json!([])),
        &["models[0]", "den"],
    ));
    cases.extend(result_cases(
        "model plant num zero",
        &result_with(|v| v["models"][0]["plant"]["num"] = serde_json::json!([0.0])),
        &["models[0]", "num"],
    ));
    cases.extend(result_cases(
        "missing controller",
        &result_with(|v| {
            v.as_object_mut().unwrap().remove("controller");
        }),
        &["controller"],
    ));
    cases.extend(result_cases(
        "missing models",
        &result_with(|v| {
            v.as_object_mut().unwrap().remove("models");
        }),
        &["models"],
    ));
    cases.extend(result_cases(
        "unknown plant type",
        &result_with(|v| v["plant"]["type"] = "rigid".into()),
        &["rigid"],
    ));
    cases.extend(result_cases(
        "unknown objective",
        &result_with(|v| v["objective"] = "speed".into()),
        &["speed"],
    ));
    check_all("result", &cases);
}

// ---------------------------------------------------------------- export --ts

#[test]
fn export_sample_time_fails_cleanly() {
    let res = result_json();
    let ts = |v: &str, fmt: &str, names: &[&str]| {
        case(&format!("--format {fmt} --ts {v}"), &["export", "r.json", "--format", fmt, "--ts", v])
            .file("r.json", &res)
            .names(names)
    };
    let mut cases = Vec::new();
    for fmt in ["c", "json", "matlab", "python", "text"] {
        cases.push(ts("0", fmt, &["--ts", "0"]));
        cases.push(ts("-0.01", fmt, &["--ts", "-0.01"]));
        cases.push(ts("nan", fmt, &["--ts", "NaN"]));
        cases.push(ts("inf", fmt, &["--ts", "inf"]));
        // Nyquist: π/ω_max = π/93.736 = 0.033515 s for the k = 31 arm.
        cases.push(ts("0.034", fmt, &["--ts", "0.034", "Nyquist"]));
        cases.push(ts("1", fmt, &["--ts", "Nyquist"]));
    }
    cases.push(ts("-0", "c", &["--ts"]));
    cases.push(ts("0.01s", "c", &["--ts", "0.01s"]));
    cases.push(ts("1e400", "c", &["--ts"]));
    cases.push(ts("1e300", "c", &["--ts", "Nyquist"]));
    cases.push(
        case("zoh above Nyquist", &["export", "r.json", "--format", "c", "--ts", "0.05", "--method", "zoh"])
            .file("r.json", &res)
            .names(&["--ts", "Nyquist"]),
    );
    check_all("ts", &cases);
    // Just below the limit is accepted.
    let dir = scratch("ts-ok");
    std::fs::write(dir.join("r.json"), &res).unwrap();
    let args: Vec<String> =
        ["export", "r.json", "--format", "c", "--ts", "0.001"].iter().map(|s| s.to_string()).collect();
    let r = run_in(&dir, &args, Duration::from_secs(30));
    assert_eq!(r.code, Some(0), "{}", r.stderr);
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------- extreme inputs

/// One extreme input under a 15 s guard, so that a hang fails fast.
fn extreme(c: Case) {
    let c = c.limit(15);
    let dir = scratch(&format!("extreme-{}", c.name.replace(|ch: char| !ch.is_ascii_alphanumeric(), "_")));
    let r = check(&c, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    if let Some(p) = r {
        panic!("{p}");
    }
}

#[test]
fn extreme_hang_pole_beyond_sqrt_f64_max() {
    extreme(case("pole at -1e160", &["analyze", "--num", "1", "--den", "1 1e160"]));
}

#[test]
fn extreme_hang_design_file_fast_pole() {
    extreme(
        case("tf plant with pole at -1e200", &["analyze", "--plant", "d.toml"])
            .file("d.toml", "[plant]\nnum = [1.0]\nden = [1e-200, 1.0]\n"),
    );
}

/// s³ + 1e200 s² + 1 has the roots −1e200 and ±j1e-100 (to 5e-401 of the
/// axis, by hand: δ = w²/(2A) with w² = 1/A): the roots are now found group
/// by group at their own scales, so the analysis completes (it used to hang,
/// then to be refused).
#[test]
fn extreme_hang_roots_companion_overflow() {
    bounded(case("companion entry 1e200", &["analyze", "--num", "1", "--den", "1 1e200 0 1"]));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flexloop"))
        .args(["analyze", "--num", "1", "--den", "1 1e200 0 1"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("poles: -1.00000e200, ±j1.00000e-100 rad/s (marginal)"), "{text}");
}

/// For inputs that are extreme but valid: the run must end within the limit
/// with either a complete analysis (exit 0, the margins section printed) or one
/// clean error line — never a hang, a panic or partial output.
fn bounded(c: Case) {
    let c = c.limit(15);
    let dir = scratch(&format!("bounded-{}", c.name.replace(|ch: char| !ch.is_ascii_alphanumeric(), "_")));
    let r = run_case(&c, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(!r.timed_out, "{}: did not finish within {:?} (hang)", c.name, c.limit);
    match r.code {
        Some(0) => assert!(
            r.stdout.contains("Margins") && r.stdout.contains("stability:"),
            "{}: exit 0 without a complete analysis: {}",
            c.name,
            r.stdout
        ),
        Some(k) if k != 101 => {
            assert!(
                r.stderr.lines().count() == 1 && r.stderr.starts_with("flexloop: "),
                "{}: {}",
                c.name,
                r.stderr
            )
        }
        other => panic!("{}: exit {other:?}: {}", c.name, r.stderr),
    }
}

#[test]
fn extreme_hang_margins_crossing_polynomial_overflow() {
    // Once hangs; now analysed (the real-root isolation never forms the
    // overflowing companion matrix) or refused, in bounded time.
    bounded(case("den 1 1 1e78 0", &["analyze", "--num", "1", "--den", "1 1 1e78 0"]));
    bounded(case("fuzz input", &["analyze", "--num", "31342", "--den", "23 0.0122 8.888888888888889e103 0"]));
    // Second fuzz finding: degree 24, coefficients only up to 3e35, hangs in phase_crossovers.
    bounded(case(
        "fuzz input, degree 24",
        &[
            "analyze",
            "--num",
            "31",
            "--den",
            "1 24 3e35 0 10 0 1 0 1 0 0 0 10 0 1 0 1e25 999999994 0 11 0 0 0 5 31",
        ],
    ));
}

/// Found while fixing the result hangs: a loop gain near f64::MAX made the
/// step response's matrix exponential ask for 2³¹ squarings and abort on a
/// 51 GB allocation (SIGABRT with a backtrace); now a numerical error.
#[test]
fn extreme_oom_huge_loop_gain() {
    extreme(
        case("--num 1e308", &["analyze", "--num", "1e308", "--den", "1 1"]).names(&["numerical failure"]),
    );
    extreme(
        case("--num 1 1e300", &["analyze", "--num", "1 1e300", "--den", "1 1 1"])
            .names(&["numerical failure"]),
    );
}

/// Fixed: reading the result checks that every loop can be analysed and names
/// the file, the model and the most extreme coefficient with its value.
#[test]
fn extreme_hang_result_huge_controller() {
    let r = result_with(|v| v["controller"]["num"] = serde_json::json!([1e308, 1e308, 1e308]));
    let mut cases =
        result_cases("huge controller", &r, &["r.json", "models[0]", "controller.num[0] = 1e308"]);
    cases.push(
        case("sweep: huge controller", &["sweep", "r.json", "--points", "3"])
            .file("r.json", &r)
            .names(&["r.json", "controller.num[0] = 1e308"]),
    );
    for c in cases {
        extreme(c);
    }
}

#[test]
fn extreme_hang_result_fast_plant_pole() {
    let r = result_with(|v| v["models"][0]["plant"]["den"] = serde_json::json!([1e-200, 1.0]));
    for c in
        result_cases("plant pole at -1e200", &r, &["r.json", "models[0]", "models[0].plant.den[0] = 1e-200"])
    {
        extreme(c);
    }
}

/// Fixed: type errors name the JSON path and the value
/// (`r.json: controller.num[0]: invalid type: null, expected f64`).
#[test]
fn extreme_result_type_errors_do_not_name_the_field() {
    let mut cases = result_cases(
        "controller num null",
        &result_with(|v| v["controller"]["num"][0] = serde_json::Value::Null),
        &["r.json", "controller.num[0]", "null"],
    );
    cases.extend(result_cases(
        "model plant den entry a string",
        &result_with(|v| v["models"][0]["plant"]["den"][1] = "zero".into()),
        &["r.json", "models[0].plant.den[1]", "zero"],
    ));
    cases.extend(result_cases(
        "requirements gm a boolean",
        &result_with(|v| v["requirements"]["gain_margin_db"] = true.into()),
        &["r.json", "requirements.gain_margin_db", "true"],
    ));
    cases.extend(result_cases(
        "version -1",
        &result_with(|v| v["version"] = (-1).into()),
        &["r.json", "version", "-1"],
    ));
    cases.extend(result_cases(
        "version \"1\"",
        &result_with(|v| v["version"] = "1".into()),
        &["r.json", "version", "\"1\""],
    ));
    cases.extend(result_cases(
        "version missing",
        &result_with(|v| {
            v.as_object_mut().unwrap().remove("version");
        }),
        &["r.json", "version", "missing"],
    ));
    check_all("extreme-type", &cases);
}

#[test]
fn extreme_result_physical_values_not_validated() {
    let mut cases = result_cases(
        "plant k = -5",
        &result_with(|v| v["plant"]["k_nm_per_rad"] = (-5.0).into()),
        &["k_nm_per_rad", "-5"],
    );
    cases.extend(result_cases(
        "requirements gm = -5",
        &result_with(|v| v["requirements"]["gain_margin_db"] = (-5.0).into()),
        &["gain_margin_db", "-5"],
    ));
    check_all("extreme-validate", &cases);
}

/// Fixed: a sample time too small for the exported coefficients is refused
/// up front, naming the flag, its value and the smallest accurate one
/// (≈ 1.3e-6 s here: below it the f64 second-order sections no longer
/// reproduce the controller, whose zero at 0.1425 rad/s sits 1.4e-7 from
/// z = 1, to 1e-4), and that sample time is accepted. Before, down to
/// 1e-12 s the export printed margins computed from z-polynomials that could
/// not hold the loop (PM 48.6° instead of 54.5° at 1e-8 s, "unstable" below).
#[test]
fn extreme_tiny_sample_time_error_does_not_name_ts() {
    let mut smallest = Vec::new();
    for (ts, method) in [
        ("1e-300", "tustin"),
        ("1e-300", "zoh"),
        ("1e-50", "tustin"),
        ("5e-12", "zoh"),
        ("1e-9", "zoh"),
        ("1e-8", "tustin"),
        ("1e-7", "zoh"),
    ] {
        for fmt in ["c", "json", "text", "python", "matlab"] {
            let c = case(
                &format!("--ts {ts} --method {method} --format {fmt}"),
                &["export", "r.json", "--format", fmt, "--ts", ts, "--method", method],
            )
            .file("r.json", &result_json())
            .names(&[&format!("--ts {ts} s is too small"), "use --ts ≥ "]);
            let dir = scratch(&format!("tiny-{ts}-{method}-{fmt}"));
            let args = c.args.clone();
            extreme(c);
            std::fs::write(dir.join("r.json"), result_json()).unwrap();
            let r = run_in(&dir, &args, Duration::from_secs(30));
            let t =
                r.stderr.split("use --ts ≥ ").nth(1).and_then(|s| s.split(' ').next()).unwrap().to_string();
            smallest.push((method, fmt, t));
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    // The suggested sample time is accepted.
    let dir = scratch("ts-small-ok");
    std::fs::write(dir.join("r.json"), result_json()).unwrap();
    for (method, fmt, t) in smallest {
        let args: Vec<String> = ["export", "r.json", "--format", fmt, "--ts", &t, "--method", method]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let r = run_in(&dir, &args, Duration::from_secs(30));
        assert_eq!(r.code, Some(0), "{args:?}: {}", r.stderr);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn extreme_overshoot_nan_is_not_rejected() {
    extreme(
        case("max_overshoot_pct = nan", &["design", "d.toml", "--out", "r.json"])
            .file(
                "d.toml",
                &format!("{}{TINY_SEARCH}\n[requirements]\nmax_overshoot_pct = nan\n", fj_with("")),
            )
            .names(&["max_overshoot_pct", "NaN"]),
    );
}

/// Fixed: `flexloop: missing subcommand: use one of analyze, reproduce, … (see `flexloop --help`)`.
#[test]
fn extreme_no_subcommand_message() {
    extreme(case("no subcommand", &[]).names(&[
        "missing subcommand",
        "analyze",
        "design",
        "export",
        "compare",
        "report",
        "sweep",
        "--help",
    ]));
}

/// Fixed: numeric flags take values with a leading hyphen (`-inf`, `-1`),
/// so the error names the flag and the value.
#[test]
fn extreme_negative_flag_values_misreported() {
    let res = result_json();
    let cases = vec![
        case("--k -inf", &["analyze", "--k", "-inf"]).names(&["--k", "k_nm_per_rad", "-inf"]),
        case("--mass -infinity", &["analyze", "--mass", "-infinity"]).names(&["--mass", "mass_kg", "-inf"]),
        case("--motor-damping -inf", &["analyze", "--motor-damping", "-inf"]).names(&[
            "--motor-damping",
            "motor_damping_nms_per_rad",
            "-inf",
        ]),
        case("--k -5 names the flag", &["analyze", "--k", "-5"]).names(&["--k", "k_nm_per_rad", "-5"]),
        case("design --seed negative", &["design", "--seed", "-1"]).names(&[
            "--seed",
            "-1",
            "non-negative integer",
        ]),
        case("design --seed fractional", &["design", "--seed", "1.5"]).names(&["--seed", "1.5"]),
        case("export --ts -inf", &["export", "r.json", "--format", "c", "--ts", "-inf"])
            .file("r.json", &res)
            .names(&["--ts", "-inf"]),
        case(
            "export --prewarp -inf",
            &["export", "r.json", "--format", "c", "--ts", "0.001", "--prewarp", "-inf"],
        )
        .file("r.json", &res)
        .names(&["--prewarp", "-inf"]),
        case("report --torque-limit -5", &["report", "r.json", "--out", "d", "--torque-limit", "-5"])
            .file("r.json", &res)
            .names(&["--torque-limit", "-5"]),
        case("report --step-rad -inf", &["report", "r.json", "--out", "d", "--step-rad", "-inf"])
            .file("r.json", &res)
            .names(&["--step-rad", "-inf"]),
        case("sweep --points -inf", &["sweep", "r.json", "--points", "-inf"])
            .file("r.json", &res)
            .names(&["--points", "-inf"]),
        case("a flag where a value belongs", &["export", "r.json", "--format", "c", "--ts", "--force"])
            .file("r.json", &res)
            .names(&["--ts", "--force"]),
    ];
    check_all("extreme-negative", &cases);
}
