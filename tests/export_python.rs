//! `flexloop export --format python` runs with python-control and every
//! number it prints equals flexloop's: the margins of the continuous and the
//! sampled loops (`Cd * sample_system(G, Ts, 'zoh')`) to 1e-6 relative, the
//! step metrics to the resolution of the script's time grid. Checked on
//! lightly damped arm models and on the paper's undamped arm, where
//! python-control's own `stability_margins` is wrong (the script computes the
//! margins itself). Skipped visibly when python-control is missing (fails
//! under `.ci/run`).

use crate::support::export::*;

fn run_and_compare(name: &str, models: &[(&str, Vec<f64>, Vec<f64>)], ts: f64) {
    let dir = test_dir(name);
    let result = write_result_for(&dir, models);
    let script = dir.join("export_check.py");
    export_with_ts(&result, "python", ts, &script);
    let run = std::process::Command::new("python3").arg(&script).output().unwrap();
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "python failed:\n{out}\n{}", String::from_utf8_lossy(&run.stderr));
    println!("{out}");
    let m = model_for(models, Some(ts));
    let cont: Vec<_> = m.models.iter().map(|x| (x.label.clone(), x.continuous.clone())).collect();
    let worst = compare_margins(&parse_lines(&out, "margin"), &cont);
    println!("continuous: worst relative difference {worst:.2e}");
    assert!(worst < 1e-6, "continuous margins differ by {worst:e}");
    let samp: Vec<_> =
        m.models.iter().map(|x| (x.label.clone(), x.sampled.clone().unwrap().margins)).collect();
    let worst = compare_margins(&parse_lines(&out, "sampled margin"), &samp);
    println!("sampled: worst relative difference {worst:.2e}");
    assert!(worst < 1e-6, "sampled margins differ by {worst:e}");
    // Times on the script's grid of 200000 intervals over tfinal: within a few intervals.
    let worst = compare_steps(&out, &m, 2e-3);
    println!("step metrics: worst relative time difference {worst:.1e}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn have_python() -> bool {
    have_python_control("export_python", "the python-control run of the python export")
}

#[test]
fn python_script_runs_and_matches() {
    if have_python() {
        run_and_compare("python", &models(), 0.004);
    }
}

#[test]
fn python_script_matches_on_the_undamped_arm() {
    if have_python() {
        run_and_compare("python-undamped", &undamped_models(), 0.001);
    }
}
