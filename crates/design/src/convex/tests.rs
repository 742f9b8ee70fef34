use super::convex_concave::design_pid_fixed_filter;
use super::exact_check::SEARCH_REL_TOL;
use super::filter_search::find_stabilizing_initial_point;
use super::result::ConvexPidResult;
use super::specification::{forbidden_disk, ConvexPidSettings};
use plant::TransferFunction;

fn flex(k: f64) -> TransferFunction {
    let (ja, jm, g, l, m) = (0.03, 0.004, 9.81, 0.135, 0.6);
    TransferFunction::new(&[k], &[ja * jm, 0.0, ja * k + m * g * l * jm + k * jm, 0.0, m * g * l * k])
        .unwrap()
}

fn report(name: &str, r: &ConvexPidResult) {
    eprintln!(
        "{name}: kp={:.6} ki={:.6} kd={:.6} wf={} zf={} iters={} solver={:.3}s wall={:.3}s conv={} cert={} grid={}",
        r.kp, r.ki, r.kd, r.wf_rad_s, r.zf, r.iterations, r.solver_time_s, r.wall_time_s, r.converged, r.within_constraints, r.grid_size
    );
    for (i, m) in r.per_model.iter().enumerate() {
        eprintln!(
            "  model {i}: {} GM={:?} dB worst|GM|={:?} PM={:?} deg Ms={:?} Mt={:?} ok={}",
            m.stability, m.gm_db, m.worst_abs_gm_db, m.pm_deg, m.ms, m.mt, m.within_constraints
        );
    }
}

#[test]
fn disk_geometry() {
    let (c, r) = forbidden_disk(Some(20.0), None).unwrap();
    assert!((c + 5.05).abs() < 1e-6 && (r - 4.95).abs() < 1e-6);
    let p = 40f64.to_radians();
    let (c, r) = forbidden_disk(None, Some(40.0)).unwrap();
    assert!((c + p.cos()).abs() < 1e-6 && (r - p.sin()).abs() < 1e-6);
    let (c, r) = forbidden_disk(Some(20.0), Some(40.0)).unwrap();
    assert!((c + 5.05).abs() < 1e-6 && (r - 4.95).abs() < 1e-6);
    assert!(forbidden_disk(None, None).is_none());
}

/// Dense independent sample of max |S| over [1e-3, 1e4] rad/s.
fn sampled_ms(r: &ConvexPidResult, g: &TransferFunction) -> f64 {
    let l = r.controller().unwrap().series(g);
    (0..20000)
        .map(|i| 10f64.powf(-3.0 + 7.0 * (i as f64 + 0.5) / 20000.0))
        .map(|w| 1.0 / (1.0 + l.freq_response(w)).norm())
        .fold(0.0, f64::max)
}

#[test]
fn third_order_meets_ms_on_dense_grid() {
    let g = TransferFunction::new(&[1.0], &[1.0, 3.0, 3.0, 1.0]).unwrap();
    let s = ConvexPidSettings::default();
    let (wf, zf) = (16.0, 0.5);
    let x0 = find_stabilizing_initial_point(std::slice::from_ref(&g), wf, zf, None).unwrap().unwrap();
    let r = design_pid_fixed_filter(std::slice::from_ref(&g), wf, zf, x0, &s).unwrap();
    report("1/(s+1)^3", &r);
    assert!(r.within_constraints && r.per_model_stable == vec![true]);
    assert!(sampled_ms(&r, &g) <= s.ms_max * (1.0 + 1e-3));
    assert!(r.per_model[0].mt.unwrap() <= s.mt_max * (1.0 + 1e-5));
    assert!(r.ki > x0[1]);
}

#[test]
fn flexible_joint_k31_ms_mt() {
    let g = flex(31.0);
    let s = ConvexPidSettings::default();
    let (wf, zf) = (10.0, 0.5);
    let x0 = find_stabilizing_initial_point(std::slice::from_ref(&g), wf, zf, None).unwrap().unwrap();
    let r = design_pid_fixed_filter(std::slice::from_ref(&g), wf, zf, x0, &s).unwrap();
    report("k=31 Ms 1.4 Mt 1.3", &r);
    assert!(r.within_constraints && r.per_model_stable == vec![true]);
    assert!(sampled_ms(&r, &g) <= s.ms_max * (1.0 + 1e-3));
}

#[test]
fn flexible_joint_k31_forbidden_disk() {
    let g = flex(31.0);
    let s = ConvexPidSettings {
        gm_db: Some(20.0),
        pm_deg: Some(40.0),
        mt_max: f64::INFINITY,
        ..Default::default()
    };
    let (wf, zf) = (20.0, 0.3);
    let x0 = find_stabilizing_initial_point(std::slice::from_ref(&g), wf, zf, None).unwrap().unwrap();
    let r = design_pid_fixed_filter(std::slice::from_ref(&g), wf, zf, x0, &s).unwrap();
    report("k=31 GM 20 dB PM 40 deg (disk)", &r);
    assert!(r.within_constraints && r.per_model_stable == vec![true]);
    let m = &r.per_model[0];
    assert!(m.worst_abs_gm_db.is_none_or(|g| g >= 20.0));
    assert!(m.pm_deg.is_none_or(|p| p.abs() >= 40.0));
}

#[test]
fn flexible_joint_six_k_jointly() {
    let six: Vec<TransferFunction> = [10.0, 20.0, 25.0, 31.0, 33.0, 55.0].iter().map(|&k| flex(k)).collect();
    let s = ConvexPidSettings { grid_points: 200, ..Default::default() };
    let (wf, zf) = (20.0, 0.5);
    let x0 = find_stabilizing_initial_point(&six, wf, zf, None).unwrap().unwrap();
    let r = design_pid_fixed_filter(&six, wf, zf, x0, &s).unwrap();
    report("six k, Ms 1.4 Mt 1.3", &r);
    assert!(r.per_model_stable.iter().all(|&b| b));
    assert!(r.within_constraints);
}

#[test]
fn infeasible_spec_is_not_a_success() {
    let g = TransferFunction::new(&[1.0], &[1.0, 3.0, 3.0, 1.0]).unwrap();
    let (wf, zf) = (16.0, 0.5);
    let x0 = find_stabilizing_initial_point(std::slice::from_ref(&g), wf, zf, None).unwrap().unwrap();
    // Ms = 1.0001 is feasible (tiny gains); an answer within the
    // constraints must then really meet it (to the search tolerance).
    let near = ConvexPidSettings { ms_max: 1.0001, ..Default::default() };
    match design_pid_fixed_filter(std::slice::from_ref(&g), wf, zf, x0, &near) {
        Ok(r) if r.within_constraints => {
            assert!(r.per_model[0].ms.unwrap() <= 1.0001 * (1.0 + SEARCH_REL_TOL))
        }
        _ => {}
    }
    // Impossible: Mt < 1 (T(0) = 1 with the integrator), Ms < 1 (S(j∞) = 1).
    for s in [
        ConvexPidSettings { mt_max: 0.99, ..Default::default() },
        ConvexPidSettings { ms_max: 0.999, ..Default::default() },
    ] {
        match design_pid_fixed_filter(std::slice::from_ref(&g), wf, zf, x0, &s) {
            Err(e) => eprintln!("infeasible spec: {e}"),
            Ok(r) => assert!(!r.within_constraints, "false success: {r:?}"),
        }
    }
}

#[test]
#[ignore = "exploration over filters, slow"]
fn explore() {
    let six: Vec<TransferFunction> = [10.0, 20.0, 25.0, 31.0, 33.0, 55.0].iter().map(|&k| flex(k)).collect();
    let specs = [
        ("ms-mt", ConvexPidSettings::default()),
        (
            "disk",
            ConvexPidSettings {
                gm_db: Some(20.0),
                pm_deg: Some(40.0),
                mt_max: f64::INFINITY,
                ..Default::default()
            },
        ),
    ];
    for (name, s) in &specs {
        for (set, plants) in [("k31", vec![flex(31.0)]), ("six", six.clone())] {
            for wf in [5.0, 10.0, 20.0, 40.0] {
                for zf in [0.3, 0.5, 0.7] {
                    let x0 = find_stabilizing_initial_point(&plants, wf, zf, None).unwrap();
                    let Some(x0) = x0 else {
                        eprintln!("{name} {set} wf {wf} zf {zf}: no x0");
                        continue;
                    };
                    match design_pid_fixed_filter(&plants, wf, zf, x0, s) {
                        Ok(r) => report(&format!("{name} {set}"), &r),
                        Err(e) => eprintln!("{name} {set} wf {wf} zf {zf}: err {e}"),
                    }
                }
            }
        }
    }
}
