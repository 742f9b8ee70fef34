//! `flexloop move`'s cost and figures: the motor-encoder design over the
//! whole workspace (tests/reference/dual_workspace_result.json, from
//! designs/paper-dual-workspace.toml) planning 0.5, 1 and 1.5 rad moves and
//! simulating the nonlinear arm at the box's four corners and the nominal
//! point: wall time per move (five simulations), the chosen duration and the
//! worst settling time, overshoot and peak torque. A bench binary: the table
//! is what matters.
//!
//! cargo bench -p design --bench moves

use design::model_set::PlantSpec;
use design::moves::{run_move, MoveRequest, DEFAULT_TORQUE_FRACTION};
use design::result_file::ResultFile;
use std::time::Instant;

fn main() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/reference/dual_workspace_result.json");
    let r = ResultFile::from_json(&std::fs::read_to_string(path).expect("the result")).expect("a result");
    let PlantSpec::FlexibleJoint(base) = &r.plant else { panic!("an arm result") };
    let k = r.controller().expect("its controller");
    let bx = r.uncertainty_box().expect("its box");
    let acc = r.requirements.moves.clone().unwrap_or_default();
    println!(
        "{:>6} {:>8} {:>9} {:>10} {:>8} {:>9}",
        "to rad", "T s", "wall ms", "settle s", "OS %", "peak N·m"
    );
    for to in [0.5, 1.0, 1.5] {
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
            "{:>6} {:>8.3} {:>9.1} {:>10.3} {:>8.2} {:>9.3}",
            to,
            rep.trajectory.duration_s,
            ms,
            worst(&|r| r.settling_time_s.unwrap_or(f64::INFINITY)),
            worst(&|r| r.overshoot_pct),
            worst(&|r| r.peak_torque_nm)
        );
    }
}
