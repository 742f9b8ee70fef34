//! `flexloop export --format matlab` runs unchanged in GNU Octave (control
//! package) and every number it prints equals flexloop's: the margins of the
//! continuous and the sampled loops to 1e-6 relative, the step metrics to the
//! resolution of the script's time grid. Checked on lightly damped arm models
//! and on the paper's undamped arm, where Octave's own `margin` returns
//! Gm = Inf, Pm = 180 (the script computes the margins itself). Skipped
//! visibly when octave is missing (fails under `.ci/run`).

use crate::support::export::*;

fn run_and_compare(name: &str, models: &[(&str, Vec<f64>, Vec<f64>)], ts: f64) {
    let dir = test_dir(name);
    let result = write_result_for(&dir, models);
    let script = dir.join("export_check.m");
    export_with_ts(&result, "matlab", ts, &script);
    let run = std::process::Command::new("octave")
        .args(["--no-gui", "--quiet", script.to_str().unwrap()])
        .current_dir(&dir)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "octave failed:\n{out}\n{}", String::from_utf8_lossy(&run.stderr));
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
    let worst = compare_steps(&out, &m, 2e-3);
    println!("step metrics: worst relative time difference {worst:.1e}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn have_octave() -> bool {
    have_octave_control("export_octave", "the Octave run of the MATLAB export")
}

#[test]
fn matlab_script_runs_in_octave_and_matches() {
    if have_octave() {
        run_and_compare("octave", &models(), 0.004);
    }
}

#[test]
fn matlab_script_matches_in_octave_on_the_undamped_arm() {
    if have_octave() {
        run_and_compare("octave-undamped", &undamped_models(), 0.001);
    }
}
