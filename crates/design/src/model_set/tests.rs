use super::*;

/// M·l·cos q0 of a point, with the base plant's values where the point has none.
fn gravity(bx: &UncertaintyBox, p: &ParamPoint) -> f64 {
    let m = p.get(Param::Mass).unwrap_or(bx.arm().unwrap().mass_kg);
    let l = p.get(Param::Length).unwrap_or(bx.arm().unwrap().l_m);
    let q = p.get(Param::Angle).unwrap_or(0.0);
    m * l * q.cos()
}

fn paper_box_with_angle(from: f64, to: f64) -> UncertaintyBox {
    let spec = ModelSetSpec {
        angle_rad: Some(ParamValues::Interval(Interval { from, to })),
        ..ModelSetSpec::paper_box()
    };
    spec.uncertainty_box(&PlantSpec::FlexibleJoint(FlexibleJoint::default())).unwrap().unwrap()
}

#[test]
fn payload_and_angle_are_one_gravity_axis() {
    // k × M × q0 ∈ [10, 55] × [0.3, 1.2] × [0, 1]: two searched axes,
    // n² points, and the gravity values evenly spaced from
    // 0.3·cos 1 = 0.16209 to 1.2·cos 0 = 1.2 (times l = 0.135 m).
    let bx = paper_box_with_angle(0.0, 1.0);
    assert_eq!(bx.grid_axes(), 2);
    assert!(bx.has_gravity_axis());
    let grid = bx.grid(5);
    assert_eq!(grid.len(), 25);
    assert_eq!(bx.grid_size(5), 25);
    let l = bx.arm().unwrap().l_m;
    let mut g: Vec<f64> = grid.iter().map(|p| gravity(&bx, p) / l).collect();
    g.sort_by(f64::total_cmp);
    g.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let lo = 0.3 * 1f64.cos();
    assert_eq!(g.len(), 5);
    for (i, v) in g.iter().enumerate() {
        let want = lo + (1.2 - lo) * i as f64 / 4.0;
        assert!((v - want).abs() < 1e-12, "gravity value {i}: {v} vs {want}");
    }
    // Every point lies in the box, k takes its 5 grid values.
    for p in &grid {
        let (m, q, k) = (p.get(Param::Mass).unwrap(), p.get(Param::Angle).unwrap(), p.get(Param::K).unwrap());
        assert!((0.3..=1.2).contains(&m) && (0.0..=1.0).contains(&q) && (10.0..=55.0).contains(&k));
    }
    // The path: the angle goes to 0 first, then the mass grows, so the
    // light end is (M 0.3, q0 1) and the heavy end (M 1.2, q0 0).
    let ends: Vec<(f64, f64)> = grid
        .iter()
        .filter(|p| p.get(Param::K) == Some(10.0))
        .map(|p| (p.get(Param::Mass).unwrap(), p.get(Param::Angle).unwrap()))
        .collect();
    assert!((ends[0].0 - 0.3).abs() < 1e-12 && (ends[0].1 - 1.0).abs() < 1e-12, "{ends:?}");
    assert!((ends[4].0 - 1.2).abs() < 1e-12 && ends[4].1.abs() < 1e-12, "{ends:?}");
}

#[test]
fn angle_interval_across_zero_reaches_full_gravity() {
    // q0 ∈ [−0.5, 0.8]: cos q0 from cos 0.8 to 1 (at q0 = 0).
    let bx = paper_box_with_angle(-0.5, 0.8);
    let l = bx.arm().unwrap().l_m;
    let g: Vec<f64> = bx.grid(3).iter().map(|p| gravity(&bx, p) / l).collect();
    let (lo, hi) = g.iter().fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
    assert!((lo - 0.3 * 0.8f64.cos()).abs() < 1e-12, "{lo}");
    assert!((hi - 1.2).abs() < 1e-12, "{hi}");
}

#[test]
fn one_gravity_interval_keeps_the_product_grid() {
    let spec = ModelSetSpec::paper_box();
    let bx = spec.uncertainty_box(&PlantSpec::FlexibleJoint(FlexibleJoint::default())).unwrap().unwrap();
    assert_eq!(bx.grid_axes(), 2);
    assert!(!bx.has_gravity_axis());
    let grid = bx.grid(4);
    assert_eq!(grid.len(), 16);
    let masses: Vec<f64> =
        grid.iter().filter(|p| p.get(Param::K) == Some(10.0)).map(|p| p.get(Param::Mass).unwrap()).collect();
    for (m, want) in masses.iter().zip([0.3, 0.6, 0.9, 1.2]) {
        assert!((m - want).abs() < 1e-12, "{masses:?}");
    }
    assert_eq!(masses.len(), 4);
}

#[test]
fn scenarios_are_the_gravity_axis_ends_and_midpoint() {
    let spec = ModelSetSpec {
        angle_rad: Some(ParamValues::Interval(Interval { from: 0.0, to: 1.0 })),
        ..ModelSetSpec::paper_box()
    };
    let pts = scenario_points(&spec.params(&PlantSpec::default()).unwrap());
    // Two k corners × two gravity ends, plus the centre (the paper's k
    // values inside the stiffness interval are not added: k is not alone).
    let grav: Vec<f64> =
        pts.iter().map(|p| p.get(Param::Mass).unwrap() * p.get(Param::Angle).unwrap().cos()).collect();
    let lo = 0.3 * 1f64.cos();
    assert!(grav.iter().any(|g| (g - lo).abs() < 1e-12), "{grav:?}");
    assert!(grav.iter().any(|g| (g - 1.2).abs() < 1e-12), "{grav:?}");
    assert!(grav.iter().any(|g| (g - 0.5 * (lo + 1.2)).abs() < 1e-12), "{grav:?}");
    assert_eq!(pts.len(), 5, "{:?}", pts.iter().map(|p| p.label()).collect::<Vec<_>>());
}

#[test]
fn gravity_stiffness_range_of_the_box_by_hand() {
    // Table 1: g = 9.81 m/s², l = 0.135 m. k × M: M·g·l from 0.3·g·l to
    // 1.2·g·l; with q0 ∈ [0, 1] the least is 0.3·g·l·cos 1.
    let gl = 9.81 * 0.135;
    let plain = ModelSetSpec::paper_box()
        .uncertainty_box(&PlantSpec::FlexibleJoint(FlexibleJoint::default()))
        .unwrap()
        .unwrap();
    let (lo, hi) = plain.gravity_stiffness_range_nm_per_rad().unwrap();
    assert!((lo - 0.3 * gl).abs() < 1e-12 && (hi - 1.2 * gl).abs() < 1e-12, "{lo} {hi}");
    let (lo, hi) = paper_box_with_angle(0.0, 1.0).gravity_stiffness_range_nm_per_rad().unwrap();
    assert!((lo - 0.3 * gl * 1f64.cos()).abs() < 1e-12 && (hi - 1.2 * gl).abs() < 1e-12, "{lo} {hi}");
    // A list of angles and the nominal mass 0.6 kg: 0.6·g·l·cos 0.5 to 0.6·g·l.
    let listed = ModelSetSpec { angle_rad: Some(ParamValues::List(vec![0.0, 0.5])), ..ModelSetSpec::paper() }
        .uncertainty_box(&PlantSpec::FlexibleJoint(FlexibleJoint::default()))
        .unwrap()
        .unwrap();
    let (lo, hi) = listed.gravity_stiffness_range_nm_per_rad().unwrap();
    assert!((lo - 0.6 * gl * 0.5f64.cos()).abs() < 1e-12 && (hi - 0.6 * gl).abs() < 1e-12, "{lo} {hi}");
}
