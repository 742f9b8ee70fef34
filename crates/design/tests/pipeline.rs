//! End-to-end tests of the design pipeline: certification, reproducibility,
//! infeasibility, a plant with a known answer, and both optimizer paths on
//! the paper's arm. Search budgets are small so the file runs in seconds.

use design::config::DesignFile;
use design::convex::{self, ConvexPidSettings};
use design::evaluate::{certify, evaluate, Mode};
use design::model_set::{ModelSetSpec, PlantSpec, TfSpec};
use design::optimize::SearchSettings;
use design::spec::{Objective, Requirements};
use plant::FlexibleJoint;
use plant::TransferFunction;

fn small_search() -> SearchSettings {
    SearchSettings {
        seed: 7,
        particles: 16,
        iterations: 20,
        local_iterations: 120,
        local_starts: 1,
        parallel: true,
        ..SearchSettings::default()
    }
}

fn k31_file(structure: &str) -> DesignFile {
    let mut f = DesignFile::paper_six_k();
    f.models = ModelSetSpec::default();
    f.design.structure = structure.into();
    f.design.convex_warm_start = false;
    f.design.search = small_search();
    f
}

#[test]
fn certification_refuses_a_loop_that_violates_requirements() {
    // C = 25, G = 1/(s³ + 10s² + 10s + 10): the MATLAB allmargin example.
    // By hand: GM = 3.6 (11.126 dB) at √10 rad/s; PM = 29.11°; no integrator.
    let c = TransferFunction::new(&[25.0], &[1.0]).unwrap();
    let g = TransferFunction::new(&[1.0], &[1.0, 10.0, 10.0, 10.0]).unwrap();
    let cert = certify(&c, &[g], &Requirements::default(), Objective::SettlingTime).unwrap();
    assert!(!cert.certified);
    let checks = &cert.models[0].checks;
    let get = |name: &str| checks.iter().find(|c| c.requirement == name).unwrap();
    assert!(get("closed_loop_stable").pass);
    let gm = get("gain_margin_db");
    assert!(!gm.pass);
    assert!((gm.achieved.unwrap() - 20.0 * 3.6f64.log10()).abs() < 1e-9);
    let pm = get("phase_margin_deg");
    assert!(!pm.pass && (pm.achieved.unwrap() - 29.1104).abs() < 1e-3);
    assert!(!get("zero_steady_state_error").pass);
    // Relaxed to what the loop achieves (but still requiring integral action off), it passes.
    let req = Requirements {
        gain_margin_db: 11.0,
        phase_margin_deg: 29.0,
        zero_steady_state_error: false,
        ..Requirements::default()
    };
    let g = TransferFunction::new(&[1.0], &[1.0, 10.0, 10.0, 10.0]).unwrap();
    assert!(certify(&c, &[g], &req, Objective::SettlingTime).unwrap().certified);
}

#[test]
fn certification_refuses_the_bare_paper_plant() {
    // A unit "controller" on the undamped arm: marginal closed loop, band of phase crossovers.
    let g = FlexibleJoint::default().transfer_function().unwrap();
    let c = TransferFunction::new(&[1.0], &[1.0]).unwrap();
    let req = Requirements { zero_steady_state_error: false, ..Requirements::default() };
    let ev = evaluate(&c, &g, &req, Objective::SettlingTime, Mode::Full).unwrap();
    assert!(!ev.pass);
    let st = ev.checks.iter().find(|c| c.requirement == "closed_loop_stable").unwrap();
    assert!(!st.pass);
    let gm = ev.checks.iter().find(|c| c.requirement == "gain_margin_db").unwrap();
    assert!(!gm.pass && gm.achieved == Some(0.0), "{gm:?}");
}

#[test]
fn same_seed_same_design() {
    let f = k31_file("pid2z");
    let a = design::run(&f).unwrap();
    let b = design::run(&f).unwrap();
    assert_eq!(a.controller.num, b.controller.num);
    assert_eq!(a.controller.den, b.controller.den);
    assert_eq!(a.optimizer.evaluations, b.optimizer.evaluations);
}

#[test]
fn paper_k31_design_is_certified_with_every_requirement_confirmed() {
    let r = design::run(&k31_file("pid2z")).unwrap();
    assert!(r.certified, "{:?}", r.binding_requirement);
    let m = &r.models[0].evaluation;
    // Certified means each number the certificate rests on was recomputed exactly here.
    let c = TransferFunction::new(&r.controller.num, &r.controller.den).unwrap();
    let g = FlexibleJoint::default().transfer_function().unwrap();
    let l = c.series(&g);
    let mm = plant::margins(&l).unwrap();
    assert_eq!(mm.closed_loop_stability, plant::Stability::Stable);
    assert!(mm.band_gain_margins.is_empty());
    assert!(mm.phase_crossovers.iter().all(|p| p.gain_margin_db.abs() >= 20.0));
    assert!(mm.gain_crossovers.iter().all(|g| g.phase_margin_deg.abs() >= 40.0));
    assert_eq!(m.gain_margin_db, mm.gain_margin_db);
    let ts = plant::step_info(&l.unity_feedback().unwrap()).unwrap().settling_time_s.unwrap();
    assert_eq!(m.settling_time_s, Some(ts));
    // The zero-form PID reports its parallel gains too.
    for name in ["Kp", "Ki", "Kd", "ωf", "ζf"] {
        assert!(r.parameters.iter().any(|p| p.name == name), "{name}");
    }
}

#[test]
fn infeasible_specification_is_reported_with_the_binding_requirement() {
    let mut f = k31_file("pid2z");
    f.requirements.gain_margin_db = 60.0;
    f.requirements.phase_margin_deg = 85.0;
    f.requirements.max_settling_time_s = Some(0.01);
    let r = design::run(&f).unwrap();
    assert!(!r.certified);
    let b = r.binding_requirement.expect("a binding requirement is named");
    assert!(!b.is_empty());
    assert!(r.models.iter().any(|m| m.evaluation.checks.iter().any(|c| !c.pass)));
}

#[test]
fn structure_without_integrator_is_refused_when_zero_error_is_required() {
    let f = k31_file("pd2");
    let e = design::run(&f).unwrap_err();
    assert!(e.to_string().contains("integral action"), "{e}");
}

#[test]
fn pi_on_first_order_plant_meets_the_cancellation_bound() {
    // G = 1/(s + 1), C = Kp + Ki/s, |C(j∞)| = Kp ≤ 2. With Ki = Kp the zero cancels the
    // pole and T = Kp/(s + Kp): 2 % settling ln(50)/Kp = 1.956 s at Kp = 2 — attainable,
    // so the optimum is at least that good. No phase crossover exists (phase > −180°).
    let mut f = DesignFile::paper_six_k();
    f.plant = PlantSpec::TransferFunction(TfSpec { num: vec![1.0], den: vec![1.0, 1.0] });
    f.models = ModelSetSpec::default();
    f.design.structure = "pi".into();
    f.design.convex_warm_start = false;
    f.design.search =
        SearchSettings { particles: 24, iterations: 40, local_iterations: 300, ..small_search() };
    f.requirements.max_noise_gain = Some(2.0);
    f.requirements.noise_band_from_rad_s = Some(100.0);
    let r = design::run(&f).unwrap();
    assert!(r.certified, "{:?}", r.binding_requirement);
    let ts = r.worst_objective.unwrap();
    assert!(ts <= 50f64.ln() / 2.0 * 1.001, "settling {ts} s");
    let kp = r.parameters.iter().find(|p| p.name == "Kp").unwrap().value;
    assert!(kp <= 2.0 * (1.0 + 1e-6), "Kp = {kp}");
    assert_eq!(r.models[0].evaluation.gain_margin_db, None);
}

#[test]
fn convex_path_is_certified_on_the_paper_plant() {
    let g = FlexibleJoint::default().transfer_function().unwrap();
    let s = ConvexPidSettings { gm_db: Some(20.0), pm_deg: Some(40.0), ..ConvexPidSettings::default() };
    let r = convex::design_pid_convex(std::slice::from_ref(&g), &s).expect("a convex design");
    let c = r.controller().unwrap();
    let cert = certify(&c, &[g], &Requirements::default(), Objective::SettlingTime).unwrap();
    assert!(cert.certified, "{:?}", cert.binding_requirement);
}
