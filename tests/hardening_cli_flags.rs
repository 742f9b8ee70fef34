//! Hardening, bad CLI flags: the flags of analyze, design, export, compare,
//! report, reproduce and sweep, the --num/--den lists and export --ts, through
//! the harness of `hardening_inputs`.

use crate::hardening_inputs::{
    case, check, check_all, extreme, fj_with, result_json, run_case, run_in, Case, TINY_SEARCH,
};
use crate::support::scratch;
use std::path::Path;
use std::time::Duration;

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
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
        case("--gravity -9.81", &["analyze", "--gravity", "-9.81"]).names(&["g_m_s2", "-9.81"]),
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

#[test]
fn extreme_hang_pole_beyond_sqrt_f64_max() {
    extreme(case("pole at -1e160", &["analyze", "--num", "1", "--den", "1 1e160"]));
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
