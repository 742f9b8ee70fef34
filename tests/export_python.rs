//! `flexloop export --format python` runs with python-control and its
//! `stability_margins` equal flexloop's margins to 1e-6 relative, for the
//! continuous loops and the sampled loops (`Cd * sample_system(G, Ts, 'zoh')`),
//! which checks the w-transform margins against an independent implementation.
//! Skipped with a message when `python3 -c "import control"` fails.

#[path = "export/common.rs"]
mod common;
#[path = "support/skip.rs"]
mod skip;

use common::*;

#[test]
fn python_script_runs_and_matches() {
    if !available("python3", &["-c", "import control"]) {
        skip::skip("python_script_runs_and_matches", "the python-control run of the python export", "python3 with python-control not installed (pip install control)");
        return;
    }
    let dir = test_dir("python");
    let result = write_result(&dir);
    let script = dir.join("export_check.py");
    let ts = 0.004;
    export_with_ts(&result, "python", ts, &script);
    let run = std::process::Command::new("python3").arg(&script).output().unwrap();
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "python failed:\n{out}\n{}", String::from_utf8_lossy(&run.stderr));
    println!("{out}");
    let m = model(Some(ts));
    let cont: Vec<_> = m.models.iter().map(|x| (x.label.clone(), x.continuous.clone())).collect();
    let worst = compare_margins(&parse_lines(&out, "margin"), &cont);
    println!("continuous: worst relative difference {worst:.2e}");
    assert!(worst < 1e-6, "continuous margins differ by {worst:e}");
    let samp: Vec<_> =
        m.models.iter().map(|x| (x.label.clone(), x.sampled.clone().unwrap().margins)).collect();
    let worst = compare_margins(&parse_lines(&out, "sampled margin"), &samp);
    println!("sampled: worst relative difference {worst:.2e}");
    assert!(worst < 1e-6, "sampled margins differ by {worst:e}");
    // python-control's step_info works on a sampled simulation: loose agreement only.
    let steps = parse_lines(&out, "stepinfo");
    for x in &m.models {
        let s = x.step.as_ref().unwrap();
        let st = rel(steps[&x.label]["SettlingTime"], s.settling_time_s.unwrap());
        println!("  {} settling time: python-control vs flexloop rel {st:.1e}", x.label);
        assert!(st < 0.05);
    }
}
