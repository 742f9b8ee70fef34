//! Hardening: bad input through every entry point of the `flexloop` binary
//! (CLI flags of analyze, design, export, compare, report, reproduce; design
//! TOML; RESULT.json; --num/--den; export --ts). Extends the table of
//! tests/cli.rs without repeating its cases.
//!
//! Every case must: exit non-zero and never 101 (panic) or by a signal, print
//! exactly one stderr line starting `flexloop: `, name the offending field or
//! value, show no panic/backtrace text, and finish within a wall-clock guard
//! (a hang is a bug). The extreme inputs (overflowing poles and gains, huge
//! controllers, tiny sample times, misreported fields) run under a shorter
//! guard, each with its input.
//!
//! This module holds the harness, the fixtures and the fixture's sanity check;
//! the cases are in `hardening_cli_flags` (flags and --num/--den),
//! `hardening_design_files` (design TOML) and `hardening_result_files`
//! (RESULT.json), grouped by the kind of bad input they feed.

use crate::support::scratch;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::support::BIN;

/// Outcome of one run of the binary under a wall-clock guard.
pub(super) struct Run {
    pub(super) code: Option<i32>,
    pub(super) stdout: String,
    pub(super) stderr: String,
    pub(super) timed_out: bool,
    elapsed: Duration,
}

/// Run the binary in `cwd`, killing it after `limit`.
pub(super) fn run_in(cwd: &Path, args: &[String], limit: Duration) -> Run {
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
pub(super) struct Case {
    pub(super) name: String,
    pub(super) args: Vec<String>,
    pub(super) files: Vec<(String, String)>,
    /// Each must appear in the stderr line.
    names: Vec<String>,
    /// Required exit code (default: any non-zero, non-101).
    code: Option<i32>,
    pub(super) limit: Duration,
}

pub(super) fn case(name: &str, args: &[&str]) -> Case {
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
    pub(super) fn file(mut self, name: &str, content: &str) -> Case {
        self.files.push((name.into(), content.into()));
        self
    }
    pub(super) fn names(mut self, n: &[&str]) -> Case {
        self.names.extend(n.iter().map(|s| s.to_string()));
        self
    }
    pub(super) fn code(mut self, c: Option<i32>) -> Case {
        self.code = c;
        self
    }
    pub(super) fn limit(mut self, secs: u64) -> Case {
        self.limit = Duration::from_secs(secs);
        self
    }
}

/// Write a case's files into `dir` and run it there.
pub(super) fn run_case(c: &Case, dir: &Path) -> Run {
    std::fs::create_dir_all(dir).unwrap();
    for (n, t) in &c.files {
        std::fs::write(dir.join(n), t).unwrap();
    }
    run_in(dir, &c.args, c.limit)
}

/// What is wrong with a case's outcome, if anything.
pub(super) fn check(c: &Case, dir: &Path) -> Option<String> {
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

pub(super) fn check_all(tag: &str, cases: &[Case]) {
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

pub(super) const FJ_HEAD: &str = "[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\nl_m = 0.135\nmass_kg = 0.6\n";

/// The k = 31 arm with one more line appended after the Table-1 keys.
pub(super) fn fj_with(extra: &str) -> String {
    format!("{FJ_HEAD}k_nm_per_rad = 31.0\n{extra}")
}

/// The tiny search budget of the brief: a design run takes about a second.
pub(super) const TINY_SEARCH: &str = "[design]\nstructure = \"pid2\"\nconvex_warm_start = false\n\n[design.search]\nseed = 1\nparticles = 6\niterations = 2\nlocal_iterations = 10\nlocal_starts = 1\n";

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

pub(super) fn result_json() -> String {
    serde_json::to_string_pretty(&result_value()).unwrap()
}

pub(super) fn result_with(f: impl FnOnce(&mut serde_json::Value)) -> String {
    let mut v = result_value();
    f(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

/// The same bad RESULT.json through compare, export and report.
pub(super) fn result_cases(name: &str, content: &str, names: &[&str]) -> Vec<Case> {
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

// ---------------------------------------------------------------- extreme inputs

/// One extreme input under a 15 s guard, so that a hang fails fast.
pub(super) fn extreme(c: Case) {
    let c = c.limit(15);
    let dir = scratch(&format!("extreme-{}", c.name.replace(|ch: char| !ch.is_ascii_alphanumeric(), "_")));
    let r = check(&c, &dir);
    let _ = std::fs::remove_dir_all(&dir);
    if let Some(p) = r {
        panic!("{p}");
    }
}
