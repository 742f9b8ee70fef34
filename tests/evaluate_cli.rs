//! `flexloop evaluate` end to end: a hand-made controller given as
//! coefficients is checked over a design file's models and box like a
//! design (exit 0 certified, 3 not, with the result written either way, 2
//! for bad input naming the flag and the value), and the RESULT.json it
//! writes is read by compare, export, sweep and certify like a design's.

use crate::support::{flexloop, scratch};
use std::path::{Path, PathBuf};
use std::process::Output;

/// The controller `flexloop design` finds on designs/paper-robust.toml.
const DEFAULT_NUM: &str = "62.44045508419392 17.538796083826885 484.07913270961075";
const DEFAULT_DEN: &str = "1.0 52.00900335966363 510.91883978324876 0.0";
/// Lightly damped zeros at 4 rad/s: unstable for light payloads.
const FRAGILE_NUM: &str = "64.806 0.5184 1036.9";
const FRAGILE_DEN: &str = "1 53.38268903453526 439.9552247915491 0";

fn design_file() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("designs/paper-robust.toml").display().to_string()
}

fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn evaluate(num: &str, den: &str, out: &Path) -> Output {
    flexloop(&["evaluate", &design_file(), "--num", num, "--den", den, "--out", out.to_str().unwrap()])
}

fn read(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out).expect("result written")).expect("result is JSON")
}

fn run_on(cmd: &[&str], result: &Path) -> (Option<i32>, String, String) {
    let mut args: Vec<&str> = vec![cmd[0], result.to_str().unwrap()];
    args.extend(&cmd[1..]);
    let o = flexloop(&args);
    let (out, err) = text(&o);
    (o.status.code(), out, err)
}

#[test]
fn the_default_designs_controller_is_certified_and_its_result_reads_everywhere() {
    let dir = scratch("evaluate-default");
    let out: PathBuf = dir.join("RESULT.json");
    let o = evaluate(DEFAULT_NUM, DEFAULT_DEN, &out);
    let (stdout, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{stdout}{stderr}");
    assert!(stdout.starts_with("flexloop evaluate — structure transfer_function (5 models)"), "{stdout}");
    assert!(stdout.contains("Certification: every requirement, worst case (exact checks)"), "{stdout}");
    assert!(stdout.contains("certified: YES — 5 scenarios exact; stability, GM and PM proved"), "{stdout}");
    assert!(!stdout.contains("FAIL"), "{stdout}");
    assert!(stdout.contains(&format!("result written to {}", out.display())), "{stdout}");
    let v = read(&out);
    assert_eq!(v["format"], "flexloop-design-result");
    assert_eq!(v["structure"], "transfer_function");
    assert_eq!(v["controller"]["structure"], "transfer_function");
    assert_eq!(v["parameters"], serde_json::json!([]));
    assert_eq!(v["certified"], true);
    assert_eq!(v["optimizer"]["best_start"], "given");
    assert_eq!(v["optimizer"]["evaluations"], 0);
    let num: Vec<f64> = DEFAULT_NUM.split_whitespace().map(|t| t.parse().unwrap()).collect();
    assert_eq!(v["controller"]["num"], serde_json::json!(num));
    assert!(v["box_proof"]["certified"] == true, "{}", v["box_proof"]);
    assert!(v["nonlinear"]["pass"] == true, "{}", v["nonlinear"]);
    assert_eq!(v["models"].as_array().unwrap().len(), 5);

    let (code, s, e) = run_on(&["compare"], &out);
    assert_eq!(code, Some(0), "{s}{e}");
    assert!(s.contains("meets the specification over the box: yes"), "{s}");
    let (code, s, e) = run_on(&["export", "--format", "text"], &out);
    assert_eq!(code, Some(0), "{s}{e}");
    assert!(s.contains("transfer_function"), "{s}");
    let (code, s, e) = run_on(&["sweep", "--points", "5"], &out);
    assert_eq!(code, Some(0), "{s}{e}");
    let (code, s, e) = run_on(&["certify"], &out);
    assert_eq!(code, Some(0), "{s}{e}");
    assert!(s.contains("certified over the box (proof)"), "{s}");

    // Without --force the written result is not replaced.
    let o = evaluate(DEFAULT_NUM, DEFAULT_DEN, &out);
    assert_eq!(o.status.code(), Some(2), "{:?}", text(&o));
}

#[test]
fn a_fragile_controller_exits_3_with_its_result_written() {
    let dir = scratch("evaluate-fragile");
    let out = dir.join("RESULT.json");
    let o = evaluate(FRAGILE_NUM, FRAGILE_DEN, &out);
    let (stdout, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(3), "{stdout}{stderr}");
    assert!(stdout.contains("certified: NO"), "{stdout}");
    assert!(stdout.contains("closed loop is unstable"), "{stdout}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("specification not met") && stderr.contains("closed_loop_stable"), "{stderr}");
    assert!(stderr.contains(&format!("result written to {}", out.display())), "{stderr}");
    let v = read(&out);
    assert_eq!(v["certified"], false);
    assert!(v["failing"]
        .as_array()
        .unwrap()
        .iter()
        .any(|f| f.as_str().unwrap().starts_with("closed_loop_stable")));

    // compare shows the failure (exit 0: it reports), export and sweep read
    // it, certify proves it unstable somewhere in the box (exit 3).
    let (code, s, e) = run_on(&["compare"], &out);
    assert_eq!(code, Some(0), "{s}{e}");
    assert!(s.contains("meets the specification over the box: NO (closed_loop_stable"), "{s}");
    let (code, s, e) = run_on(&["export", "--format", "text"], &out);
    assert_eq!(code, Some(0), "{s}{e}");
    let (code, s, e) = run_on(&["sweep", "--points", "5"], &out);
    assert_eq!(code, Some(0), "{s}{e}");
    let (code, s, e) = run_on(&["certify"], &out);
    assert_eq!(code, Some(3), "{s}{e}");
    assert!(e.contains("stability violated"), "{e}");
}

#[test]
fn bad_coefficients_exit_2_naming_the_flag_and_value_and_write_nothing() {
    let dir = scratch("evaluate-bad");
    let out = dir.join("RESULT.json");
    for (num, den, expect) in [
        ("1 x", "1 1", "--num: \"x\" is not a number"),
        ("1", "1 inf", "--den: value inf is not a finite number"),
        ("1 2 3", "1 1", "--num/--den: improper transfer function"),
        ("1", "0 0", "--den \"0 0\""),
        ("", "1", "--num: no coefficients given"),
    ] {
        let o = evaluate(num, den, &out);
        let (stdout, stderr) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{num} / {den}: {stdout}{stderr}");
        assert_eq!(stderr.lines().count(), 1, "{stderr}");
        assert!(stderr.contains(expect), "{num} / {den}: {stderr}");
        assert!(!out.exists(), "{num} / {den}: a result was written");
    }
}

/// The library path: `design::evaluate_controller` on the default design
/// file gives a result that reads back as a `ResultFile`, passes export's
/// parameter consistency check (nothing to rebuild: no parameters), and
/// keeps the controller's coefficients as given.
#[test]
fn the_evaluated_result_reads_back_and_passes_the_consistency_check() {
    let parse = |s: &str| s.split_whitespace().map(|t| t.parse::<f64>().unwrap()).collect::<Vec<_>>();
    let (num, den) = (parse(DEFAULT_NUM), parse(DEFAULT_DEN));
    let c = plant::TransferFunction::new(&num, &den).unwrap();
    let r = design::evaluate_controller(&design::DesignFile::paper_robust(), &c).unwrap();
    assert!(r.certified, "{:?}", r.failing);
    assert_eq!(r.structure, design::design::CUSTOM_STRUCTURE);
    assert!(r.parameters.is_empty() && r.warnings.is_empty() && r.rounds.is_empty());
    let json = serde_json::to_string(&r).unwrap();
    let back = design::result_file::ResultFile::from_json(&json).unwrap();
    assert!(back.stored_parameters().unwrap().is_none());
    export::consistency::check_parameters(&back).unwrap();
    assert_eq!(back.controller.num, num);
    assert_eq!(back.controller.den, den);
    assert!(back.uncertainty_box().unwrap().is_some_and(|b| b.is_continuous()));
}

/// The default design's pid2z parameters (designs/paper-robust.toml, seed 1),
/// as `flexloop design` prints them.
const PID2Z: [(&str, f64); 5] = [
    ("Kd", 0.12221208188502805),
    ("ωc", 2.7843584933935746),
    ("ζc", 0.05044040585529232),
    ("ωf", 22.60351388132493),
    ("ζf", 1.1504627915979377),
];

fn evaluate_params(params: &[String], out: &Path) -> Output {
    let mut args = vec!["evaluate".to_string(), design_file(), "--structure".into(), "pid2z".into()];
    for p in params {
        args.extend(["--param".to_string(), p.clone()]);
    }
    args.extend(["--out".to_string(), out.to_str().unwrap().to_string()]);
    let refs: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
    flexloop(&refs)
}

/// A controller given by a structure's parameters (issue 24, item 11): the
/// result names the structure and its parameters, has the coefficients of
/// the structure's formula worked by hand, Kd·ωf²·(s² + 2ζc·ωc·s + ωc²) /
/// (s·(s² + 2ζf·ωf·s + ωf²)), and reads back in export (which rebuilds the
/// controller from the parameters and checks it against the coefficients).
#[test]
fn a_structure_given_by_its_parameters_is_certified_and_reads_back_as_that_structure() {
    let dir = scratch("evaluate-params");
    let out = dir.join("RESULT.json");
    // By symbol and by ASCII name (wf_rad_s), in any order, one comma list.
    let params = vec![
        format!("zf={}", PID2Z[4].1),
        format!("Kd={},ωc={}", PID2Z[0].1, PID2Z[1].1),
        format!("ζc={}", PID2Z[2].1),
        format!("wf_rad_s={}", PID2Z[3].1),
    ];
    let o = evaluate_params(&params, &out);
    let (stdout, stderr) = text(&o);
    assert_eq!(o.status.code(), Some(0), "{stdout}{stderr}");
    assert!(stdout.starts_with("flexloop evaluate — structure pid2z (5 models)"), "{stdout}");
    assert!(stdout.contains("certified: YES"), "{stdout}");
    let v = read(&out);
    assert_eq!(v["structure"], "pid2z");
    let [kd, wc, zc, wf, zf] = PID2Z.map(|(_, x)| x);
    let g = kd * wf * wf;
    let want_num = [g, g * 2.0 * zc * wc, g * wc * wc];
    let want_den = [1.0, 2.0 * zf * wf, wf * wf, 0.0];
    let got = |k: &str| {
        v["controller"][k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect::<Vec<_>>()
    };
    for (name, got, want) in [("num", got("num"), &want_num[..]), ("den", got("den"), &want_den[..])] {
        assert_eq!(got.len(), want.len(), "{name}: {got:?}");
        for (a, b) in got.iter().zip(want) {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{name}: {got:?} vs {want:?}");
        }
    }
    let names: Vec<&str> =
        v["parameters"].as_array().unwrap().iter().map(|p| p["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["Kd", "ωc", "ζc", "ωf", "ζf", "Kp", "Ki"]);
    let (code, s, e) = run_on(&["export", "--format", "text"], &out);
    assert_eq!(code, Some(0), "{s}{e}");
    assert!(s.contains("pid2z"), "{s}");
    let (code, s, e) = run_on(&["compare"], &out);
    assert_eq!(code, Some(0), "{s}{e}");
}

#[test]
fn structure_parameters_that_do_not_describe_the_controller_exit_2_naming_them() {
    let dir = scratch("evaluate-params-bad");
    let out = dir.join("RESULT.json");
    let all: Vec<String> = PID2Z.iter().map(|(n, v)| format!("{n}={v}")).collect();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (all[..4].to_vec(), "missing: ζf"),
        ([&all[..], &["Kq=1".to_string()]].concat(), "pid2z has no parameter \"Kq\""),
        ([&all[..], &["Kd=1".to_string()]].concat(), "Kd is given twice"),
        ([&all[..4], &["ζf=abc".to_string()]].concat(), "--param \"ζf=abc\": value \"abc\" is not a number"),
        ([&all[..4], &["ζf".to_string()]].concat(), "--param \"ζf\": expected NAME=VALUE"),
        ([&all[..4], &["ζf=-1".to_string()]].concat(), "zf"),
    ];
    for (params, expect) in cases {
        let o = evaluate_params(&params, &out);
        let (stdout, stderr) = text(&o);
        assert_eq!(o.status.code(), Some(2), "{params:?}: {stdout}{stderr}");
        assert!(stderr.contains(expect), "{params:?}: {stderr}");
        assert!(!out.exists(), "{params:?}: a result was written");
    }
}
