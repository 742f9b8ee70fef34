//! Parametric plants, disturbance requirements and the ACC benchmark
//! (issue 26).
//!
//! - The ACC benchmark's committed result (`tests/reference/acc_result.json`,
//!   from `flexloop design designs/acc-benchmark.toml`) re-checked against
//!   python-control (`tests/reference/acc_benchmark.py` →
//!   `acc_fixtures.json`): every gain and phase crossover, the closed-loop
//!   poles, the impulse settling of x2 and the peak |u| on a 1 ms grid.
//! - `certify` proves that result over k ∈ [0.5, 2] and refuses to call a
//!   family that is not multilinear proved.
//! - The members of a parametric plant and the disturbance responses against
//!   hand derivations; errors naming the field.

use crate::support::{flexloop, scratch};
use design::model_set::{Param, ParamPoint};
use design::DesignFile;
use plant::TransferFunction;
use serde_json::Value;

const ACC_FILE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/designs/acc-benchmark.toml");
const ACC_RESULT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/acc_result.json");
const ACC_FIXTURES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/acc_fixtures.json");

fn acc_file() -> DesignFile {
    toml::from_str(&std::fs::read_to_string(ACC_FILE).unwrap()).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn member_at(f: &DesignFile, k: f64) -> design::family::PlantMember {
    let bx = f.models.uncertainty_box(&f.plant).unwrap().expect("an interval of k");
    bx.model_at(&ParamPoint { values: vec![(Param::named("k"), k)] }).unwrap().member
}

#[test]
fn the_acc_result_agrees_with_python_control_at_every_crossing_and_on_the_impulse_grid() {
    let fx: Value = serde_json::from_str(&std::fs::read_to_string(ACC_FIXTURES).unwrap()).unwrap();
    let r: Value = serde_json::from_str(&std::fs::read_to_string(ACC_RESULT).unwrap()).unwrap();
    let (num, den) = (floats(&r["controller"]["num"]), floats(&r["controller"]["den"]));
    // The fixtures were made from these very coefficients.
    assert_eq!(num, floats(&fx["controller"]["num"]));
    assert_eq!(den, floats(&fx["controller"]["den"]));
    let c = TransferFunction::new(&num, &den).unwrap();
    let f = acc_file();
    let dt = fx["generator"]["dt_s"].as_f64().unwrap();
    let points = fx["points"].as_array().unwrap();
    assert_eq!(points.len(), 16);
    for p in points {
        let k = p["k"].as_f64().unwrap();
        let m = member_at(&f, k);
        // Every crossing of L = C·G.
        let l = c.series(&m.controlled().unwrap());
        let mg = plant::margins(&l).unwrap();
        let gcs = p["gain_crossovers"].as_array().unwrap();
        assert_eq!(mg.gain_crossovers.len(), gcs.len(), "k = {k}: {:?}", mg.gain_crossovers);
        for (ours, theirs) in mg.gain_crossovers.iter().zip(gcs) {
            let w = theirs["freq_rad_s"].as_f64().unwrap();
            assert!((ours.freq_rad_s - w).abs() <= 1e-8 * w, "k = {k}: {} vs {w}", ours.freq_rad_s);
            let pm = theirs["phase_margin_deg"].as_f64().unwrap();
            assert!(
                (ours.phase_margin_deg - pm).abs() <= 1e-7,
                "k = {k}: PM {} vs {pm}",
                ours.phase_margin_deg
            );
        }
        let pcs = p["phase_crossovers"].as_array().unwrap();
        assert_eq!(mg.phase_crossovers.len(), pcs.len(), "k = {k}: {:?}", mg.phase_crossovers);
        for (ours, theirs) in mg.phase_crossovers.iter().zip(pcs) {
            let w = theirs["freq_rad_s"].as_f64().unwrap();
            assert!((ours.freq_rad_s - w).abs() <= 1e-8 * w, "k = {k}: {} vs {w}", ours.freq_rad_s);
            let gm = theirs["gain_margin_db"].as_f64().unwrap();
            assert!((ours.gain_margin_db - gm).abs() <= 1e-7, "k = {k}: GM {} vs {gm}", ours.gain_margin_db);
        }
        // The evaluation the design and certification use.
        let ev = design::evaluate::acceptance_member(
            &design::controller::Controller::single(c.clone()),
            &m,
            &f.requirements,
            f.design.objective,
        )
        .unwrap();
        let sigma = ev.closed_loop_poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
        let sigma_ref = p["max_pole_real_part"].as_f64().unwrap();
        assert!((sigma - sigma_ref).abs() <= 1e-7, "k = {k}: {sigma} vs {sigma_ref}");
        // The settling time lies between the last grid sample with |x2| ≥ 0.1 and the next.
        let ts = ev.disturbance_settling_s.expect("settles");
        let after = p["settling_after_s"].as_f64().unwrap();
        assert!(ts >= after - 1e-9 && ts <= after + dt + 1e-9, "k = {k}: {ts} vs [{after}, {}]", after + dt);
        // The exact peak |u| is at least the grid's, and above it by less
        // than the curvature allows over half a sample.
        let u = ev.disturbance_control_peak.expect("a peak |u|");
        let u_ref = p["peak_abs_u"].as_f64().unwrap();
        assert!(u >= u_ref - 1e-12 && u <= u_ref * (1.0 + 1e-5), "k = {k}: {u} vs {u_ref}");
        assert!(ev.checks.iter().all(|c| c.pass), "k = {k}: {:?}", ev.checks);
    }
}

#[test]
fn certify_proves_the_acc_result_and_calls_a_non_multilinear_family_not_proved() {
    let o = flexloop(&["certify", ACC_RESULT]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("certified over the box (proof)"), "{out}");
    assert!(out.contains("k ∈ [0.5, 2]"), "{out}");
    for req in ["stability", "gain_margin", "phase_margin"] {
        assert!(out.lines().any(|l| l.starts_with(req) && l.contains("proved")), "{req}: {out}");
    }
    // The same controller on the file's family: proved; on a family with k²
    // in a coefficient: not proved (exit 3), saying why.
    let r: Value = serde_json::from_str(&std::fs::read_to_string(ACC_RESULT).unwrap()).unwrap();
    let join = |v: &Value| floats(v).iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(" ");
    let (num, den) = (join(&r["controller"]["num"]), join(&r["controller"]["den"]));
    let o = flexloop(&["certify", "--num", &num, "--den", &den, "--plant", ACC_FILE]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let dir = scratch("parametric_k2");
    let k2 = dir.join("k2.toml");
    let text = std::fs::read_to_string(ACC_FILE)
        .unwrap()
        .replace("den = [1, 0, \"2*k\", 0, 0]", "den = [1, 0, \"2*k\", 0, \"0.01*k^2\"]");
    std::fs::write(&k2, text).unwrap();
    let o = flexloop(&["certify", "--num", &num, "--den", &den, "--plant", k2.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("not proved") && err.contains("\"0.01*k^2\" is of degree 2 in k"), "{err}");
}

#[test]
fn a_parametric_member_is_the_hand_derived_plant_and_disturbance_path() {
    // k = 0.5: x2/u = 0.5/(s⁴ + s²), x2/w = (s² + 0.5)/(s⁴ + s²).
    let m = member_at(&acc_file(), 0.5);
    let g = m.controlled().unwrap();
    assert_eq!(g.num().coeffs(), &[0.5]);
    assert_eq!(g.den().coeffs(), &[1.0, 0.0, 1.0, 0.0, 0.0]);
    assert_eq!(m.disturbance()[0].coeffs(), &[1.0, 0.0, 0.5]);
}

/// Plant 1/(s + 1), the disturbance at its input, C = 3: y/d = 1/(s + 4),
/// u/d = −3/(s + 4). By hand: after a unit impulse y = e^{−4t}, u = −3e^{−4t}
/// (|y| ≤ 0.1 from ln(10)/4 s, peak |u| = 3 at t = 0⁺); after a unit step
/// y = (1 − e^{−4t})/4, within 1 % of its peak 0.25 from ln(100)/4 s, and
/// u = −3(1 − e^{−4t})/4, peak |u| = 0.75.
#[test]
fn disturbance_settling_and_control_peak_match_the_hand_derivation() {
    let file = |signal: &str, band: &str| -> DesignFile {
        toml::from_str(&format!(
            "[plant]\ntype = \"transfer_function\"\nnum = [1.0]\nden = [1.0, 1.0]\n[requirements]\n\
             gain_margin_db = 6.0\nphase_margin_deg = 30.0\nzero_steady_state_error = false\n\
             disturbance_signal = \"{signal}\"\n{band}\nmax_disturbance_settling_s = 10.0\n\
             max_disturbance_control = 5.0\n"
        ))
        .unwrap()
    };
    let c = TransferFunction::new(&[3.0], &[1.0]).unwrap();
    let cases = [
        ("impulse", "disturbance_band_abs = 0.1", 10f64.ln() / 4.0, 3.0),
        ("step", "disturbance_band_pct = 1.0", 100f64.ln() / 4.0, 0.75),
    ];
    for (signal, band, ts, u) in cases {
        let r = design::design::evaluate_controller(&file(signal, band), &c).unwrap();
        let e = &r.models[0].evaluation;
        let got_ts = e.disturbance_settling_s.unwrap();
        assert!((got_ts - ts).abs() <= 1e-9, "{signal}: settling {got_ts} vs {ts}");
        let got_u = e.disturbance_control_peak.unwrap();
        assert!((got_u - u).abs() <= 1e-9 * u, "{signal}: peak |u| {got_u} vs {u}");
    }
}

#[test]
fn parametric_file_errors_name_the_field_and_the_line() {
    let dir = scratch("parametric_errors");
    let cases: [(&str, &str, &[&str]); 4] = [
        (
            "undeclared name in an expression",
            "[plant]\nnum = [\"k\"]\nden = [1, \"2*c\"]\n[plant.parameters]\nk = 1.0\n",
            &["plant.den[1]", "c"],
        ),
        (
            "a [models] name the plant does not declare",
            "[plant]\nnum = [\"k\"]\nden = [1, \"2*k\"]\n[plant.parameters]\nk = 1.0\n[models]\nc = [1.0, 2.0]\n",
            &["models.c", "line 7", "not a parameter of the plant"],
        ),
        (
            "an arm parameter on a parametric plant",
            "[plant]\nnum = [\"k\"]\nden = [1, \"2*k\"]\n[plant.parameters]\nk = 1.0\n[models]\nmass_kg = [1.0, 2.0]\n",
            &["models.mass_kg", "line 7", "parametric"],
        ),
        (
            "a malformed expression",
            "[plant]\nnum = [\"k\"]\nden = [1, \"2*(k\"]\n[plant.parameters]\nk = 1.0\n",
            &["plant.den[1]", "2*(k"],
        ),
    ];
    for (what, text, needles) in cases {
        let f = dir.join("p.toml");
        std::fs::write(&f, text).unwrap();
        let out = dir.join("r.json");
        let o = flexloop(&["design", f.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.starts_with("flexloop: ") && err.lines().count() == 1, "{what}: {err}");
        for n in needles {
            assert!(err.contains(n), "{what}: `{n}` not in {err}");
        }
        assert!(!out.exists(), "{what}: an output was written");
    }
}

/// A lead cannot stabilize the benchmark (s²(s² + 2k) with one zero and
/// one pole: the Routh array has a zero first-column entry at every gain):
/// the design says so, with the best decay reached, and exits 3.
#[test]
fn an_unstabilizable_structure_is_reported_with_the_best_decay_reached() {
    let dir = scratch("parametric_lead");
    let text = std::fs::read_to_string(ACC_FILE).unwrap();
    let f = dir.join("lead.toml");
    std::fs::write(&f, text.split("[design.search]").next().unwrap()).unwrap();
    let out = dir.join("r.json");
    let o = flexloop(&["design", f.to_str().unwrap(), "--structure", "lead", "--out", out.to_str().unwrap()]);
    let all = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(3), "{all}");
    assert!(all.contains("no lead controller was found that stabilizes every scenario"), "{all}");
    assert!(all.contains("stabilizing needs ≤ -0.001 rad/s"), "{all}");
    let last = String::from_utf8_lossy(&o.stderr);
    assert!(last.lines().last().unwrap().contains("closed_loop_stable"), "{last}");
}

/// `search.restarts`: a design that fails its requirements restarts the
/// whole search from the next seeds, as many times as allowed, and says so
/// in its progress and result; one that meets them never restarts.
#[test]
fn a_failing_design_restarts_as_often_as_allowed_and_a_passing_one_never() {
    let dir = scratch("parametric_restarts");
    let text = |settling: &str| {
        format!(
            "[plant]\ntype = \"transfer_function\"\nnum = [\"k\"]\nden = [1, 1, 0]\n[plant.parameters]\nk = 1.0\n\
             [models]\nk = {{ from = 0.5, to = 2.0 }}\n[requirements]\ngain_margin_db = 6.0\n\
             phase_margin_deg = 30.0\nzero_steady_state_error = false\n{settling}\n[design]\n\
             structure = \"pd2\"\n[design.search]\nparticles = 12\niterations = 10\nrestarts = 2\n"
        )
    };
    for (settling, code, restarts) in [("max_settling_time_s = 0.001", 3, 2), ("", 0, 0)] {
        let f = dir.join("r.toml");
        std::fs::write(&f, text(settling)).unwrap();
        let out = dir.join("r.json");
        let o = flexloop(&[
            "design",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--force",
            "--progress",
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{settling}: {err}");
        let r: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        assert_eq!(r["optimizer"]["restarts"].as_u64().unwrap_or(0), restarts, "{settling}");
        for i in 1..=2 {
            let line = format!("restart {i} of 2");
            assert_eq!(err.contains(&line), i <= restarts, "{settling}: `{line}` in {err}");
        }
    }
}

/// The ACC result goes through every command that reads a result: compare
/// (the plant alone is unstable or marginal, the loop stable at every
/// scenario), export in each format (the coefficients read back), report
/// (the disturbance figure in the plant's own words, with the band), and
/// sweep refuses it naming why.
#[test]
fn the_acc_result_goes_through_compare_export_and_report() {
    let dir = scratch("parametric_commands");
    let o = flexloop(&["compare", ACC_RESULT]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.contains("structure tf4/4") && out.contains("model k=0.5"), "{out}");
    assert!(!out.contains("link angle"), "{out}");
    let r: Value = serde_json::from_str(&std::fs::read_to_string(ACC_RESULT).unwrap()).unwrap();
    let o = flexloop(&["export", ACC_RESULT, "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let e: Value = serde_json::from_slice(&o.stdout).unwrap();
    let text = e.to_string();
    for x in floats(&r["controller"]["num"]).iter().chain(&floats(&r["controller"]["den"])) {
        assert!(text.contains(&format!("{x:?}")) || text.contains(&format!("{x}")), "{x} not in {text}");
    }
    for format in ["python", "matlab", "text"] {
        let o = flexloop(&["export", ACC_RESULT, "--format", format]);
        assert_eq!(o.status.code(), Some(0), "{format}: {}", String::from_utf8_lossy(&o.stderr));
    }
    let rep = dir.join("report");
    let o = flexloop(&["report", ACC_RESULT, "--out", rep.to_str().unwrap(), "--force"]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(rep.join("report.html")).unwrap();
    assert!(
        html.contains("Disturbance: the output after a unit impulse of the disturbance"),
        "no disturbance figure"
    );
    assert!(html.contains("settling band ±0.1"), "no band in the caption");
    assert!(!html.contains("link angle") && !html.contains("load torque"), "arm wording in a non-arm report");
    let o = flexloop(&["sweep", ACC_RESULT]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("not a flexible_joint arm"), "{err}");
}

/// A parametric design varied by lists alone: its result carries the lists,
/// so `certify RESULT.json` proves over their hull and finds what the
/// design found at k = 8 (GM 9.2 dB for this pid2), not the nominal plant
/// alone. A fixed parameter may enter with any degree (`m*m` with only k
/// varied is still a multilinear family); a reserved parameter name is
/// refused; a leading coefficient that changes sign between listed values
/// leaves the box unproved, saying why, without refusing the design.
#[test]
fn list_families_fixed_parameters_and_reserved_names() {
    let dir = scratch("parametric_lists");
    let file = |den: &str, params: &str, models: &str| {
        format!(
            "[plant]\ntype = \"transfer_function\"\nnum = [\"k\"]\nden = {den}\n[plant.parameters]\n{params}\n\
             [models]\n{models}\n[requirements]\ngain_margin_db = 6.0\nphase_margin_deg = 30.0\n\
             zero_steady_state_error = false\n[design]\nstructure = \"pid2\"\n[design.search]\n\
             particles = 12\niterations = 10\n"
        )
    };
    let run = |name: &str, text: String| {
        let f = dir.join(format!("{name}.toml"));
        std::fs::write(&f, text).unwrap();
        let out = dir.join(format!("{name}.json"));
        let o = flexloop(&["design", f.to_str().unwrap(), "--out", out.to_str().unwrap(), "--force"]);
        (o, out)
    };
    // Lists only: certify proves over the hull and sees the k = 8 loop.
    let (o, out) = run("lists", file("[1, 1, 0]", "k = 1.0", "k = [0.5, 1.0, 8.0]"));
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let gm_at_8 = r["models"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["parameters"]["k"].as_f64() == Some(8.0))
        .and_then(|m| m["gain_margin_db"].as_f64())
        .expect("the k = 8 model");
    let above = format!("{}", gm_at_8 + 1.0);
    let o = flexloop(&["certify", out.to_str().unwrap(), "--gm", &above]);
    let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(3), "GM {gm_at_8} at k = 8 must fail a {above} dB proof: {text}");
    assert!(text.contains("k ∈ [0.5, 8]"), "{text}");
    // m enters squared but is not varied: proved like any multilinear family.
    let (o, out) = run("fixed", file("[1, \"m*m\", 0]", "k = 1.0\nm = 1.0", "k = { from = 0.5, to = 2.0 }"));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    let r: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert!(r["box_proof"].is_object(), "no proof: {}", r["certification_method"]);
    // A reserved name.
    let (o, _) = run("reserved", file("[1, \"lists\", 0]", "lists = 1.0", "lists = [1.0, 2.0]"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("plant.parameters.lists") && err.contains("reserved"), "{err}");
    // The leading coefficient k changes sign between the listed values.
    let (o, out) = run("lead", file("[\"k\", 1, 1]", "k = 1.0", "k = [-0.5, 1.0]"));
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    let o = flexloop(&["certify", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("not proved") && err.contains("leading coefficient"), "{err}");
}

/// More varied parameters than the proof takes (its cost doubles with each):
/// `certify` says not proved, at once, instead of running out of memory.
#[test]
fn too_many_varied_parameters_are_not_proved_and_say_why() {
    let dir = scratch("parametric_many");
    let names = ["a", "b", "c", "d", "e", "f", "g"];
    let params: String = names.iter().map(|n| format!("{n} = 1.0\n")).collect();
    let models: String = names.iter().map(|n| format!("{n} = {{ from = 1.0, to = 2.0 }}\n")).collect();
    let den: Vec<String> = names.iter().map(|n| format!("\"{n}\"")).collect();
    let text = format!(
        "[plant]\ntype = \"transfer_function\"\nnum = [1]\nden = [1, {}]\n[plant.parameters]\n{params}[models]\n{models}",
        den.join(", ")
    );
    let f = dir.join("many.toml");
    std::fs::write(&f, text).unwrap();
    let o = flexloop(&["certify", "--num", "1", "--den", "1", "--plant", f.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(err.contains("not proved: 7 parameters vary; at most 6"), "{err}");
}
