//! `flexloop export --format matlab` runs unchanged in GNU Octave (control
//! package) and its `margin` results equal flexloop's own margins to 1e-6
//! relative for the continuous loops, and the step metrics of its stepinfo
//! fallback agree with flexloop's. Skipped with a message when octave is absent.

#[path = "export/common.rs"]
mod common;
#[path = "support/skip.rs"]
mod skip;

use common::*;

#[test]
fn matlab_script_runs_in_octave_and_matches() {
    if !available("octave", &["--version"]) {
        skip::skip("matlab_script_runs_in_octave_and_matches", "the Octave run of the MATLAB export", "octave not installed (apt-get install -y octave octave-control)");
        return;
    }
    let dir = test_dir("octave");
    let result = write_result(&dir);
    let script = dir.join("export_check.m");
    let ts = 0.004;
    export_with_ts(&result, "matlab", ts, &script);
    let run = std::process::Command::new("octave")
        .args(["--no-gui", "--quiet", script.to_str().unwrap()])
        .current_dir(&dir)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "octave failed:\n{out}\n{}", String::from_utf8_lossy(&run.stderr));
    println!("{out}");

    let m = model(Some(ts));
    let cont: Vec<_> = m.models.iter().map(|x| (x.label.clone(), x.continuous.clone())).collect();
    let worst = compare_margins(&parse_lines(&out, "margin"), &cont);
    println!("continuous: worst relative difference {worst:.2e}");
    assert!(worst < 1e-6, "continuous margins differ by {worst:e}");
    // Octave 9's margin() is wrong on the sampled loops (Gm ≈ 1e22 at π/Ts, Wcp = NaN,
    // with Octave's own c2d too), so the sampled lines are checked by the python test.
    assert!(out.contains("sampled margin:"));
    // Step metrics: Octave has no stepinfo, the script's dense-grid fallback vs flexloop's exact ones.
    let steps = parse_lines(&out, "stepinfo");
    for x in &m.models {
        let s = x.step.as_ref().unwrap();
        let p = &steps[&x.label];
        let rt = rel(p["RiseTime"], s.rise_time_s.unwrap());
        let st = rel(p["SettlingTime"], s.settling_time_s.unwrap());
        let os = (p["Overshoot"] - s.overshoot_pct.unwrap()).abs();
        println!("  {} step: rise rel {rt:.1e}, settling rel {st:.1e}, overshoot abs {os:.1e} %", x.label);
        assert!(rt < 1e-3 && st < 1e-3 && os < 1e-2);
    }
}
