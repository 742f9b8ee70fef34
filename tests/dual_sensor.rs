//! The arm with its motor encoder under a controller on both angles
//! (structure `pid2-dual`): flexloop's evaluation of the loop broken at the
//! plant input — every gain and phase crossover, Ms, the sampled loop
//! (Tustin per channel, ZOH of both outputs, one sample of delay), the
//! closed-loop poles and their damping, the reference step through C_r and
//! the load-torque step — against python-control's closed loop built by
//! `interconnect` from the arm's equations of motion
//! (`tests/reference/dual_sensor_loop.py` → `dual_sensor_fixtures.json`),
//! at k ∈ {10, 31, 55} × M ∈ {0.3, 0.6, 1.2}.

use design::controller::Controller;
use design::evaluate::{acceptance_member, ModelEvaluation};
use design::family::PlantMember;
use design::spec::{Objective, Requirements};
use design::structure::{structure_from_name, Scale};
use plant::{ArmSensor, FlexibleJoint, GainCrossover, Margins, PhaseCrossover, Stability};
use serde_json::Value;

fn fixtures() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/dual_sensor_fixtures.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// The fixture's controller through the catalog structure.
fn controller(fx: &Value) -> Controller {
    let p = &fx["controller"]["params"];
    let values: Vec<f64> =
        ["kp", "ki", "kd", "kpm", "kdm", "wf_rad_s", "zf", "b"].iter().map(|n| f(&p[*n])).collect();
    let st = structure_from_name("pid2-dual", &Scale::new(1.0, 1.0).unwrap()).unwrap();
    st.controller(&values).unwrap()
}

fn arm(k: f64, mass: f64) -> FlexibleJoint {
    FlexibleJoint {
        k_nm_per_rad: k,
        mass_kg: mass,
        sensors: vec![ArmSensor::Link, ArmSensor::Motor],
        ..FlexibleJoint::default()
    }
}

/// Every stage of the evaluation asked for: the sampled loop, Ms, the
/// damping below 400 rad/s, the reference step (settling, overshoot, peak
/// torque) and the load-torque step to 1 % of its peak.
fn requirements() -> Requirements {
    Requirements {
        max_ms: Some(1.3),
        min_damping_ratio: Some(0.2),
        damping_band_rad_s: Some(400.0),
        max_settling_time_s: Some(1.5),
        max_overshoot_pct: Some(10.0),
        max_torque_nm: Some(2.0),
        max_disturbance_settling_s: Some(2.0),
        disturbance_band_pct: Some(1.0),
        sample_time_s: Some(1e-3),
        delay_samples: 1,
        ..Requirements::default()
    }
}

fn close(what: &str, got: f64, want: f64, rel: f64, abs: f64) {
    assert!((got - want).abs() <= rel * want.abs() + abs, "{what}: flexloop {got}, python-control {want}");
}

/// Each reference crossover has one of flexloop's at the same frequency
/// with the same margin, and no other.
fn same_crossovers(what: &str, m: &Margins, reference: &Value) {
    let gc: &[GainCrossover] = &m.gain_crossovers;
    let want = reference["gain_crossovers"].as_array().unwrap();
    assert_eq!(gc.len(), want.len(), "{what}: gain crossovers {gc:?} vs {want:?}");
    for (g, w) in gc.iter().zip(want) {
        close(&format!("{what}: gain crossover"), g.freq_rad_s, f(&w["freq_rad_s"]), 1e-7, 0.0);
        close(&format!("{what}: PM"), g.phase_margin_deg, f(&w["phase_margin_deg"]), 0.0, 1e-6);
    }
    let pc: Vec<&PhaseCrossover> = m.phase_crossovers.iter().filter(|p| p.freq_rad_s > 1e-6).collect();
    let want = reference["phase_crossovers"].as_array().unwrap();
    assert_eq!(pc.len(), want.len(), "{what}: phase crossovers {pc:?} vs {want:?}");
    for (p, w) in pc.iter().zip(want) {
        close(&format!("{what}: phase crossover"), p.freq_rad_s, f(&w["freq_rad_s"]), 1e-7, 0.0);
        close(&format!("{what}: GM"), p.gain_margin_db, f(&w["gain_margin_db"]), 0.0, 1e-6);
    }
}

fn achieved(ev: &ModelEvaluation, requirement: &str) -> f64 {
    ev.checks.iter().find(|c| c.requirement == requirement).and_then(|c| c.achieved).unwrap()
}

#[test]
fn two_channel_margins_and_responses_match_python_control() {
    let fx = fixtures();
    let k = controller(&fx);
    assert_eq!(k.feedback().len(), 2);
    let req = requirements();
    for p in fx["points"].as_array().unwrap() {
        let (kk, mass) = (f(&p["k_nm_rad"]), f(&p["mass_kg"]));
        let at = format!("k = {kk}, M = {mass}");
        let member = PlantMember::arm(&arm(kk, mass)).unwrap();
        let ev = acceptance_member(&k, &member, &req, Objective::DisturbanceSettling).unwrap();

        // The continuous loop at the plant input.
        let li = &p["loop_at_input"];
        assert_eq!(ev.stability == Stability::Stable, li["closed_loop_stable"].as_bool().unwrap(), "{at}");
        same_crossovers(&format!("{at}, continuous"), ev.margins.as_ref().unwrap(), li);
        close(
            &format!("{at}: min |GM|"),
            achieved(&ev, "gain_margin_db"),
            f(&li["min_abs_gm_db"]),
            0.0,
            1e-6,
        );
        close(
            &format!("{at}: min |PM|"),
            achieved(&ev, "phase_margin_deg"),
            f(&li["min_abs_pm_deg"]),
            0.0,
            1e-6,
        );
        close(&format!("{at}: Ms"), ev.ms.unwrap(), f(&li["ms"]), 1e-7, 0.0);

        // The sampled loop.
        let sp = &p["sampled"];
        let s = ev.sampled.as_ref().unwrap();
        assert_eq!(s.stability == Stability::Stable, sp["closed_loop_stable"].as_bool().unwrap(), "{at}");
        same_crossovers(&format!("{at}, sampled"), &s.margins, sp);
        close(&format!("{at}: sampled GM"), s.gain_margin_db.unwrap(), f(&sp["min_abs_gm_db"]), 0.0, 1e-6);
        close(&format!("{at}: sampled PM"), s.phase_margin_deg.unwrap(), f(&sp["min_abs_pm_deg"]), 0.0, 1e-6);

        // The closed-loop poles: the same set, and the damping below 400 rad/s.
        let want: Vec<(f64, f64)> = p["poles"]["closed_loop_poles"]
            .as_array()
            .unwrap()
            .iter()
            .map(|z| (f(&z[0]), f(&z[1])))
            .collect();
        assert_eq!(ev.closed_loop_poles.len(), want.len(), "{at}: {:?}", ev.closed_loop_poles);
        for &(re, im) in &want {
            let scale = (re * re + im * im).sqrt();
            assert!(
                ev.closed_loop_poles.iter().any(|z| (z.re - re).hypot(z.im - im) <= 1e-7 * scale),
                "{at}: pole {re} + {im}j not among {:?}",
                ev.closed_loop_poles
            );
        }
        close(
            &format!("{at}: ζ below 400 rad/s"),
            ev.band_damping_ratio.unwrap(),
            f(&p["poles"]["min_damping_below_400_rad_s"]),
            1e-8,
            0.0,
        );

        // The reference step through C_r, and the torque it takes.
        let rs = &p["reference_step"];
        close(
            &format!("{at}: reference settling"),
            ev.settling_time_s.unwrap(),
            f(&rs["settling_time_2pct_s"]),
            0.0,
            1e-5,
        );
        close(&format!("{at}: overshoot"), ev.overshoot_pct.unwrap(), f(&rs["overshoot_pct"]), 0.0, 1e-5);
        close(&format!("{at}: peak |u|"), ev.peak_torque_nm.unwrap(), f(&rs["peak_abs_u_nm"]), 1e-6, 0.0);

        // The load-torque step.
        let ds = &p["disturbance_step"];
        close(
            &format!("{at}: disturbance peak"),
            ev.disturbance_peak_rad.unwrap(),
            f(&ds["peak_abs_qa_rad"]),
            1e-6,
            0.0,
        );
        close(
            &format!("{at}: disturbance settling"),
            ev.disturbance_settling_s.unwrap(),
            f(&ds["settling_time_1pct_of_peak_s"]),
            0.0,
            1e-5,
        );
    }
}

/// A design file of the arm with `sensors` (TOML list, or None: the key
/// absent) and `structure`, a tiny search; `extra` lines go under
/// `[requirements]`.
fn dual_file(sensors: Option<&str>, structure: &str, extra: &str) -> String {
    let sensors = sensors.map_or(String::new(), |s| format!("sensors = {s}"));
    format!(
        "[plant]\ntype = \"flexible_joint\"\nja_kg_m2 = 0.03\njm_kg_m2 = 0.004\ng_m_s2 = 9.81\nl_m = 0.135\n\
         mass_kg = 0.6\nk_nm_per_rad = 31.0\n{sensors}\n\n[requirements]\n{extra}\n\n[design]\n\
         structure = \"{structure}\"\n\n[design.search]\nparticles = 6\niterations = 3\nlocal_iterations = 20\n\
         local_starts = 1\nswarms = 1\nhops = 0\n"
    )
}

/// Exit 2 with one line on stderr naming every needle.
fn refused(dir: &std::path::Path, name: &str, toml: &str, needles: &[&str]) {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, toml).unwrap();
    let out = dir.join(format!("{name}.json"));
    let o = crate::support::flexloop(&["design", path.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    assert_eq!(err.lines().count(), 1, "{name}: {err}");
    for n in needles {
        assert!(err.contains(n), "{name}: {err} does not name {n}");
    }
    assert!(!out.exists(), "{name}: a result was written");
}

#[test]
fn measurements_and_structures_that_do_not_match_are_refused_naming_the_key() {
    let dir = crate::support::scratch("dual-refusals");
    refused(
        &dir,
        "motor-only",
        &dual_file(Some("[\"motor\"]"), "pid2-dual", ""),
        &["plant.sensors", "\"motor\""],
    );
    refused(
        &dir,
        "unknown",
        &dual_file(Some("[\"link\", \"tacho\"]"), "pid2-dual", ""),
        &["sensors", "tacho"],
    );
    refused(&dir, "twice", &dual_file(Some("[\"link\", \"link\"]"), "pid2-dual", ""), &["plant.sensors"]);
    // A structure on both angles needs both measured, and the other way round.
    refused(
        &dir,
        "dual-on-link",
        &dual_file(None, "pid2-dual", ""),
        &["design.structure", "pid2-dual", "sensors"],
    );
    refused(
        &dir,
        "pid-on-both",
        &dual_file(Some("[\"link\", \"motor\"]"), "pid2z", ""),
        &["design.structure", "pid2z", "pid2-dual"],
    );
    // The motor channel's noise bound needs a motor channel.
    refused(
        &dir,
        "motor-noise",
        &dual_file(None, "pid2z", "max_motor_noise_gain = 100.0\nnoise_band_from_rad_s = 1000.0"),
        &["requirements.max_motor_noise_gain"],
    );
    // It combines with nothing.
    refused(
        &dir,
        "series",
        &dual_file(Some("[\"link\", \"motor\"]"), "pid2-dual+notch", ""),
        &["design.structure", "pid2-dual", "does not combine"],
    );
    // A transfer-function plant has no sensors key.
    let tf = "[plant]\ntype = \"transfer_function\"\nnum = [1]\nden = [1, 1]\nsensors = [\"link\"]\n";
    refused(&dir, "tf-sensors", tf, &["plant.sensors", "flexible_joint"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_two_channel_result_reads_back_and_certify_proves_its_loop_at_the_input() {
    let dir = crate::support::scratch("dual-read-back");
    let src = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/two_channel_export_result.json");
    let text = std::fs::read_to_string(src).unwrap();
    // certify proves stability, GM ≥ 20 dB and PM ≥ 40° of L = C_link·G_link +
    // C_motor·G_motor over the result's box (its worst continuous GM over the
    // box, 20.07 dB, python-control: tests/reference/dual_sensor_loop.py).
    let o = crate::support::flexloop(&["certify", src, "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let cert: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(cert["certified"], true, "{cert}");
    // A version-3 file whose link channel disagrees with controller.num/den,
    // or whose motor channel is improper, is refused naming the field.
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["controller"]["link"]["num"][0] = 1.0.into();
    let bad = dir.join("link.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    let o = crate::support::flexloop(&["compare", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("controller.link"), "{err}");
    let mut v: Value = serde_json::from_str(&text).unwrap();
    v["controller"]["motor"]["num"] = serde_json::json!([1.0, 0.0, 0.0, 0.0]);
    let bad = dir.join("motor.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    let o = crate::support::flexloop(&["compare", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("controller.motor"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
