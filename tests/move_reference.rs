//! Planned moves against an independent simulation: scipy `solve_ivp`
//! (DOP853, rtol 1e-11; cross-checked by a second integrator) of eqs. 4–5
//! with the same reference, feedforward and control law — the link
//! channel's integral split off for back-calculation anti-windup —
//! written by `tests/reference/move_simulation.py` into
//! `move_fixtures.json`, for the motor-encoder design over the workspace
//! (`tests/reference/dual_workspace_result.json`).

use design::moves::{run_move, MoveAcceptance, MoveRequest, DEFAULT_TORQUE_FRACTION};
use design::result_file::ResultFile;
use plant::{FlexibleJoint, MoveLaw, OdeOptions, RestToRest};
use serde_json::Value;

fn read(name: &str) -> String {
    std::fs::read_to_string(format!("{}/tests/reference/{name}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn setup() -> (ResultFile, FlexibleJoint, Value) {
    let r = ResultFile::from_json(&read("dual_workspace_result.json")).unwrap();
    let design::model_set::PlantSpec::FlexibleJoint(base) = r.plant.clone() else { panic!("an arm") };
    (r, base, serde_json::from_str(&read("move_fixtures.json")).unwrap())
}

fn close(what: &str, got: f64, want: f64, abs: f64) {
    assert!((got - want).abs() <= abs, "{what}: flexloop {got}, scipy {want}");
}

/// The arm's states through the move at the fixture's sample instants.
fn samples(
    base: &FlexibleJoint,
    r: &ResultFile,
    fx: &Value,
    move_: &Value,
    run: &Value,
    tracking: Option<f64>,
) {
    let k = r.controller().unwrap();
    // The feedforward's model arm: the box's softest joint and lightest payload.
    let set = &fx["settings"];
    let model = FlexibleJoint {
        k_nm_per_rad: f(&set["model_k_nm_per_rad"]),
        mass_kg: f(&set["model_mass_kg"]),
        ..base.clone()
    };
    let arm =
        FlexibleJoint { k_nm_per_rad: f(&run["k_nm_per_rad"]), mass_kg: f(&run["mass_kg"]), ..base.clone() };
    let traj = RestToRest::new(f(&move_["from_rad"]), f(&move_["to_rad"]), f(&move_["duration_s"])).unwrap();
    let law = MoveLaw {
        feedback: k.feedback(),
        trajectory: traj,
        model: &model,
        feedforward: true,
        tracking_time_s: tracking,
    };
    let pts = run["samples"].as_array().unwrap();
    let t: Vec<f64> = std::iter::once(0.0).chain(pts.iter().map(|p| f(&p["t_s"]))).collect();
    let opts = OdeOptions { rtol: 1e-11, atol: 1e-13, max_steps: 5_000_000, ..Default::default() };
    let sim = arm.simulate_move(&law, &t, &opts).unwrap();
    for (i, p) in pts.iter().enumerate() {
        let at = format!("{} at t = {} s", run["mass_kg"], p["t_s"]);
        let tr = &sim.trajectory;
        close(&format!("qa, {at}"), tr.link_angle_rad[i + 1], f(&p["qa_rad"]), 1e-7);
        close(&format!("qm, {at}"), tr.motor_angle_rad[i + 1], f(&p["qm_rad"]), 1e-7);
        close(&format!("τ, {at}"), tr.torque_nm[i + 1], f(&p["tau_nm"]), 1e-6);
        close(&format!("u, {at}"), tr.controller_output_nm[i + 1], f(&p["u_nm"]), 1e-6);
    }
}

#[test]
fn planned_moves_match_an_independent_simulation() {
    let (r, base, fx) = setup();
    let k = r.controller().unwrap();
    let bx = r.uncertainty_box().unwrap();
    for m in fx["moves"].as_array().unwrap() {
        let req = MoveRequest {
            from_rad: f(&m["from_rad"]),
            to_rad: f(&m["to_rad"]),
            duration_s: None,
            torque_fraction: DEFAULT_TORQUE_FRACTION,
        };
        let rep = run_move(&k, &base, bx.as_ref(), None, &req, &MoveAcceptance::default()).unwrap();
        // The same bisection (to 0.1 % of T) from the same bracket, and
        // the same floor of three joint periods (the 0.5 rad move's T).
        close("duration", rep.trajectory.duration_s, f(&m["duration_s"]), 1e-9);
        for want in m["runs"].as_array().unwrap() {
            let got = rep
                .runs
                .iter()
                .find(|g| g.k_nm_per_rad == f(&want["k_nm_per_rad"]) && g.mass_kg == f(&want["mass_kg"]))
                .unwrap_or_else(|| panic!("no run at {want}"));
            let at = &got.label;
            // flexloop samples every 2.5 ms and interpolates the band's
            // crossing; scipy refines it by root finding.
            close(
                &format!("{at}: settling"),
                got.settling_time_s.unwrap(),
                f(&want["settling_time_2pct_s"]),
                2e-3,
            );
            close(&format!("{at}: overshoot"), got.overshoot_pct, f(&want["overshoot_pct"]), 0.02);
            close(&format!("{at}: peak |τ|"), got.peak_torque_nm, f(&want["peak_abs_tau_nm"]), 2e-3);
            close(&format!("{at}: saturated"), got.saturated_s, f(&want["saturation_time_s"]), 2e-3);
            samples(&base, &r, &fx, m, want, None);
        }
    }
}

/// A 1 rad move in 0.2 s saturates the 2 N·m motor at k = 10, M = 0.3:
/// with back-calculation (T_t = Kp/Ki of the link channel) the overshoot is
/// scipy's 7.9 %, without it 25.3 %.
#[test]
fn anti_windup_cuts_the_overshoot_of_a_saturating_move() {
    let (r, base, fx) = setup();
    let s = &fx["saturating"];
    for (key, tracking) in [("anti_windup", None), ("no_anti_windup", Some(f64::INFINITY))] {
        samples(&base, &r, &fx, s, &s[key], tracking);
    }
    let (aw, none) = (f(&s["anti_windup"]["overshoot_pct"]), f(&s["no_anti_windup"]["overshoot_pct"]));
    assert!(aw < 0.5 * none, "anti-windup {aw} %, without {none} %");
}
