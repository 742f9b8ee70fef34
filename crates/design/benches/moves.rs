//! `flexloop move`'s cost and figures: the motor-encoder design over the
//! whole workspace (tests/reference/dual_workspace_result.json, from
//! designs/paper-dual-workspace.toml) planning 0.5, 1 and 1.5 rad moves, and
//! the link-only design over angles to 1 rad (robust_angle_result.json, from
//! designs/paper-robust-angle.toml) 0.1, 0.5 and 1 rad, simulating the
//! nonlinear arm at the box's four corners and the nominal point: wall time
//! per move (five moves and five steps), the chosen duration, the worst
//! settling time, overshoot and peak torque, and the worst of the same move
//! as a step. A bench binary: the table is what matters.
//!
//! cargo bench -p design --bench moves

use design::model_set::PlantSpec;
use design::moves::{run_move, MoveRequest, DEFAULT_TORQUE_FRACTION};
use design::result_file::ResultFile;
use std::time::Instant;

fn main() {
    for (file, targets) in
        [("dual_workspace_result.json", [0.5, 1.0, 1.5]), ("robust_angle_result.json", [0.1, 0.5, 1.0])]
    {
        bench(file, &targets);
    }
}

fn bench(file: &str, targets: &[f64]) {
    let path = format!("{}/../../tests/reference/{file}", env!("CARGO_MANIFEST_DIR"));
    let r = ResultFile::from_json(&std::fs::read_to_string(path).expect("the result")).expect("a result");
    let PlantSpec::FlexibleJoint(base) = &r.plant else { panic!("an arm result") };
    let k = r.controller().expect("its controller");
    let bx = r.uncertainty_box().expect("its box");
    let acc = r.requirements.moves.clone().unwrap_or_default();
    println!("{file} (feedback on {:?})", base.sensors.iter().map(|s| s.name()).collect::<Vec<_>>());
    println!(
        "{:>6} {:>8} {:>9} {:>10} {:>8} {:>9} {:>12} {:>10}",
        "to rad", "T s", "wall ms", "settle s", "OS %", "peak N·m", "step settle", "step OS %"
    );
    for &to in targets {
        let req = MoveRequest {
            from_rad: 0.0,
            to_rad: to,
            duration_s: None,
            torque_fraction: DEFAULT_TORQUE_FRACTION,
        };
        let reps = 5;
        let t0 = Instant::now();
        let mut report = None;
        for _ in 0..reps {
            report = Some(run_move(&k, base, bx.as_ref(), None, &req, &acc).expect("a move"));
        }
        let ms = t0.elapsed().as_secs_f64() * 1e3 / reps as f64;
        let rep = report.unwrap();
        let worst = |f: &dyn Fn(&design::moves::MoveRun) -> f64| rep.runs.iter().map(f).fold(0.0, f64::max);
        println!(
            "{:>6} {:>8.3} {:>9.1} {:>10.3} {:>8.2} {:>9.3} {:>12.3} {:>10.2}",
            to,
            rep.trajectory.duration_s,
            ms,
            worst(&|r| r.settling_time_s.unwrap_or(f64::INFINITY)),
            worst(&|r| r.overshoot_pct),
            worst(&|r| r.peak_torque_nm),
            worst(&|r| r.step.and_then(|s| s.settling_time_s).unwrap_or(f64::INFINITY)),
            worst(&|r| r.step.map_or(f64::NAN, |s| s.overshoot_pct)),
        );
    }
}
