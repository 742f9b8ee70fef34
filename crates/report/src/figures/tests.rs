use super::pole_zero::{light_clusters, zoomed_clusters};
use super::*;

#[test]
fn branch_phase_of_an_undamped_plant_is_exact() {
    // G = 1/((s² + 1)(s² + 100)): 0° below 1 rad/s, −180° between, −360° above,
    // whatever sign the root finder gives the (zero) real parts.
    let g = TransferFunction::new(&[1.0], &[1.0, 0.0, 101.0, 0.0, 100.0]).unwrap();
    let ph = branch_phase_deg(&g, &[0.5, 3.0, 20.0]).unwrap();
    assert_eq!(ph, vec![0.0, -180.0, -360.0]);
    // An integrator and a lag: −90° − atan(ω).
    let l = TransferFunction::new(&[1.0], &[1.0, 1.0, 0.0]).unwrap();
    let ph = branch_phase_deg(&l, &[1.0]).unwrap();
    assert!((ph[0] + 135.0).abs() < 1e-12, "{ph:?}");
}

#[test]
fn compression_keeps_the_unit_disc_and_logs_the_rest() {
    assert_eq!(compress((-0.5, 0.0)), (-0.5, 0.0));
    let (x, y) = compress((0.0, 1000.0));
    assert!(x.abs() < 1e-12 && (y - 4.0).abs() < 1e-12);
}

#[test]
fn encirclements_of_an_unstable_loop() {
    // L = 2/(s − 1): one open-loop pole in the right half plane (P = 1),
    // the closed loop s + 1 is stable (Z = 0), so N = Z − P = −1: the
    // contour encircles −1 once counter-clockwise.
    let l = TransferFunction::new(&[2.0], &[1.0, -1.0]).unwrap();
    assert_eq!(curve_encirclements(&l).unwrap(), Some(-1));
    assert_eq!(encirclement_text(&l).unwrap(), "N = Z − P = 0 − 1 = −1 clockwise encirclements of −1");
    // L = 0.5/(s + 1): no encirclement.
    let l = TransferFunction::new(&[0.5], &[1.0, 1.0]).unwrap();
    assert_eq!(curve_encirclements(&l).unwrap(), Some(0));
}

#[test]
fn encirclements_with_undamped_open_loop_poles() {
    // L = K/((s² + 1)(s + 1)): poles ±j on the axis (passed on the right), P = 0.
    // D + N = s³ + s² + s + 1 + K; Routh (hand): first column 1, 1, −K, 1 + K.
    // K = 2: two sign changes, Z = 2, so N = 2. K = −0.5: no sign change, N = 0.
    let den = [1.0, 1.0, 1.0, 1.0];
    let l = TransferFunction::new(&[2.0], &den).unwrap();
    assert_eq!(curve_encirclements(&l).unwrap(), Some(2));
    assert_eq!(encirclement_text(&l).unwrap(), "N = Z − P = 2 − 0 = 2 clockwise encirclements of −1");
    let l = TransferFunction::new(&[-0.5], &den).unwrap();
    assert_eq!(curve_encirclements(&l).unwrap(), Some(0));
    // With an integrator as well: L = K/(s (s² + 1)(s + 1)), D + N =
    // s⁴ + s³ + s² + s + K; Routh (hand): 1, 1, 0 → ε, 1 − K/ε < 0: two sign
    // changes for every K > 0 (Z = 2), N = 2.
    let l = TransferFunction::new(&[0.1], &[1.0, 1.0, 1.0, 1.0, 0.0]).unwrap();
    assert_eq!(curve_encirclements(&l).unwrap(), Some(2));
    // Closed-loop poles on the axis (L = 1/(s² + 1): s² + 2): −1 is on the curve.
    let l = TransferFunction::new(&[1.0], &[1.0, 0.0, 1.0]).unwrap();
    assert!(encirclement_text(&l).unwrap().starts_with("−1 on the curve"));
}

/// The controller of the default design (`flexloop design
/// designs/paper-robust.toml`, seed 1: pid2z), as its result file
/// stores it, on the arm of Table 1 at each (k N·m/rad, M kg) of
/// `models`: a result file (only the sections the report reads).
fn default_design(models: &[(f64, f64)]) -> design::result_file::ResultFile {
    let ms: Vec<serde_json::Value> = models
        .iter()
        .map(|&(k, m)| {
            let arm =
                plant::FlexibleJoint { mass_kg: m, ..plant::FlexibleJoint::default() }.with_stiffness(k);
            let g = arm.transfer_function().unwrap();
            serde_json::json!({
                "label": format!("k={k} M={m}"),
                "k": k,
                "plant": {"num": g.num().coeffs(), "den": g.den().coeffs()},
            })
        })
        .collect();
    let v = serde_json::json!({
        "format": design::result_file::RESULT_FORMAT,
        "version": design::result_file::RESULT_VERSION,
        "structure": "pid2z",
        "controller": {
            "structure": "pid2z",
            "num": [62.44045508419392, 17.538796083826885, 484.07913270961075],
            "den": [1.0, 52.00900335966363, 510.91883978324876, 0.0],
        },
        "plant": {"type": "flexible_joint", "ja_kg_m2": 0.03, "jm_kg_m2": 0.004, "g_m_s2": 9.81,
                  "l_m": 0.135, "mass_kg": 0.6, "k_nm_per_rad": 31.0, "torque_limit_nm": 2.0},
        "requirements": {"gain_margin_db": 20.0, "phase_margin_deg": 40.0, "zero_steady_state_error": true},
        "objective": "settling_time",
        "models": ms,
        "certified": false,
    });
    design::result_file::ResultFile::from_json(&v.to_string()).unwrap()
}

fn loops_of(rf: &design::result_file::ResultFile) -> Vec<ModelLoops> {
    let c = rf.controller_tf().unwrap();
    rf.models
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let g = TransferFunction::new(&m.plant.num, &m.plant.den).unwrap();
            let l = c.series(&g);
            let reference = l.unity_feedback().unwrap();
            ModelLoops {
                label: m.label.clone(),
                index: i,
                l,
                reference,
                channels: Vec::new(),
                member: m.member().unwrap(),
                g,
            }
        })
        .collect()
}

fn labels(fig: &Figure) -> Vec<String> {
    fig.panels
        .iter()
        .flat_map(|p| p.items.iter())
        .filter_map(|i| match i {
            Item::Line { label: Some(l), .. } => Some(l.clone()),
            _ => None,
        })
        .collect()
}

/// Issue 24: "k=10 M=0.3 C·G (2 clockwise encirclements of −1)" on a
/// loop that is closed-loop stable with no open-loop pole in the right
/// half plane. By the Nyquist theorem the count is Z − P = 0 − 0 = 0,
/// Z and P counted exactly (Routh–Hurwitz on D + N and on D).
#[test]
fn nyquist_legend_of_the_default_design_claims_no_encirclement() {
    for models in [vec![(10.0, 0.3)], vec![(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (55.0, 1.2), (32.5, 0.75)]]
    {
        let rf = default_design(&models);
        let cmp = crate::compare(&rf).unwrap();
        let loops = loops_of(&rf);
        for ml in &loops {
            let cl = plant::closed_loop(&ml.l).unwrap();
            assert_eq!(
                (cl.pole_count.rhp, cl.pole_count.axis, cl.open_loop_rhp_poles),
                (0, 0, 0),
                "{}",
                ml.label
            );
        }
        let fig = nyquist(&cmp, &loops).unwrap();
        let counts: Vec<String> = labels(&fig).into_iter().filter(|l| l.contains("encirclement")).collect();
        assert_eq!(counts.len(), models.len(), "{counts:?}");
        for l in &counts {
            assert!(l.contains(" 0 clockwise encirclements of −1)"), "{l}");
            assert!(!l.contains("unreliable") && !l.contains("cannot be read"), "{l}");
        }
    }
}

/// Issue 24: the pole-zero map dropped every zoom after the fifth, and
/// with it the joint mode of k = 55 N·m/rad, M = 0.3 kg near 124.8 rad/s
/// (hand, eq. 6: Ja·Jm·ω⁴ − (Ja·k + M·g·l·Jm + k·Jm)·ω² + M·g·l·k = 0,
/// 1.2e-4·ω⁴ − 1.87158922·ω² + 21.851775 = 0, ω² = 15584.9, ω = 124.84 rad/s),
/// where the least-damped closed-loop pole of the five models sits.
#[test]
fn pole_zero_map_zooms_on_every_group() {
    let rf = default_design(&[(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (55.0, 1.2), (32.5, 0.75)]);
    let cmp = crate::compare(&rf).unwrap();
    let loops = loops_of(&rf);
    let fig = pole_zero(&cmp, &loops).unwrap();
    let zooms: Vec<&Panel> = fig.panels.iter().filter(|p| p.title.starts_with("zoom")).collect();
    let groups = light_clusters(&loops).unwrap().len();
    assert!(groups > 5 && groups <= MAX_POLE_ZERO_ZOOMS, "{groups} groups");
    assert_eq!(zooms.len(), groups);
    assert!(fig.caption.contains(&format!("each of the {groups} groups")), "{}", fig.caption);
    let inside =
        |p: &Panel, s: Complex64| p.x.min <= s.re && s.re <= p.x.max && p.y.min <= s.im && s.im <= p.y.max;
    let w = 124.84;
    assert!(
        zooms.iter().any(|p| inside(p, Complex64::new(0.0, w)) || p.title.contains("near 124.8 rad/s")),
        "{:?}",
        zooms.iter().map(|p| &p.title).collect::<Vec<_>>()
    );
    // The least-damped closed-loop pole (Im > 0) of all models is in a zoom.
    let least = loops
        .iter()
        .flat_map(|ml| plant::closed_loop(&ml.l).unwrap().poles)
        .filter(|p| p.im > 0.0)
        .min_by(|a, b| (-a.re / a.norm()).total_cmp(&(-b.re / b.norm())))
        .unwrap();
    assert!((least.im - w).abs() < 0.05 * w, "least-damped closed-loop pole {least}");
    assert!(zooms.iter().any(|p| inside(p, least)), "{least} in no zoom");
}

/// With fewer zooms than groups, the least-damped closed-loop pole's
/// group is kept and the caption names the groups left out.
#[test]
fn pole_zero_ranking_keeps_the_least_damped_group() {
    let rf = default_design(&[(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (55.0, 1.2), (32.5, 0.75)]);
    let loops = loops_of(&rf);
    let clusters = light_clusters(&loops).unwrap();
    let cl: Vec<Complex64> = loops.iter().flat_map(|ml| plant::closed_loop(&ml.l).unwrap().poles).collect();
    let z = zoomed_clusters(&clusters, &cl, 2);
    assert_eq!(z.len(), 2);
    let least = cl.iter().filter(|p| p.im > 0.0).map(|p| -p.re / p.norm()).fold(f64::INFINITY, f64::min);
    assert!(z.iter().any(|(_, d)| *d == Some(least)), "{z:?} {least}");
    assert!(z[0].0 < z[1].0, "frequency order");
}

/// Issue 24, item 12: k=10 M=0.3 was hidden under the other models in
/// the Bode and disturbance plots (same mass: same low-frequency gain;
/// same stiffness: same high-frequency gain). The compensated curves are
/// drawn with distinct patterns, the least robust (smallest disk margin
/// α) last, on top, and last in the legend.
#[test]
fn overlapping_curves_have_distinct_patterns_and_the_least_robust_last() {
    let rf = default_design(&[(10.0, 0.3), (10.0, 1.2), (55.0, 0.3), (55.0, 1.2), (32.5, 0.75)]);
    let cmp = crate::compare(&rf).unwrap();
    let loops = loops_of(&rf);
    let alpha = |label: &str| {
        cmp.models
            .iter()
            .find(|m| label.starts_with(&format!("{}:", m.label)) || label == m.label)
            .unwrap()
            .after
            .disk_alpha
            .unwrap()
    };
    let least = cmp.models.iter().map(|m| m.after.disk_alpha.unwrap()).fold(f64::INFINITY, f64::min);
    let check = |items: &[Item]| {
        let bold: Vec<(String, Dash)> = items
            .iter()
            .filter_map(|i| match i {
                Item::Line { label: Some(l), dash, width: 2, .. } => Some((l.clone(), *dash)),
                _ => None,
            })
            .collect();
        assert_eq!(bold.len(), 5, "{bold:?}");
        let mut dashes: Vec<Dash> = bold.iter().map(|b| b.1).collect();
        dashes.dedup();
        for (a, d) in dashes.iter().enumerate() {
            assert!(dashes[a + 1..].iter().all(|e| e != d), "repeated pattern {d:?} in {bold:?}");
        }
        assert_eq!(dashes.len(), 5, "{bold:?}");
        // Drawn (and listed) in decreasing α: the least robust last.
        let alphas: Vec<f64> = bold.iter().map(|b| alpha(&b.0)).collect();
        assert!(alphas.windows(2).all(|w| w[0] >= w[1]), "{alphas:?}");
        assert_eq!(*alphas.last().unwrap(), least);
        assert!(bold.last().unwrap().0.starts_with("k=10 M=0.3"), "{bold:?}");
    };
    let bode = bode(&cmp, &loops).unwrap();
    check(&bode.panels[0].items);
    let c = rf.controller().unwrap();
    let dist = crate::robustness::disturbance(
        &c,
        &loops,
        &worst_last(&cmp, &loops),
        30.0,
        &Default::default(),
        true,
    )
    .unwrap();
    check(&dist.panels[0].items);
}

/// The winding of the indented contour agrees with the Nyquist theorem
/// (N = Z − P, Z and P counted exactly) for the default design over its
/// box, and for the loop with its gain raised ×20 (unstable, Z = 2).
#[test]
fn curve_winding_agrees_with_z_minus_p_over_the_box() {
    let mut unstable = 0;
    for k in [10.0, 19.0, 28.0, 37.0, 46.0, 55.0] {
        for m in [0.3, 0.6, 0.9, 1.2] {
            let rf = default_design(&[(k, m)]);
            let l = loops_of(&rf).remove(0).l;
            for l in [l.clone(), l.scale(20.0).unwrap()] {
                let cl = plant::closed_loop(&l).unwrap();
                if cl.pole_count.axis > 0 {
                    continue;
                }
                let n = cl.pole_count.rhp as i64 - cl.open_loop_rhp_poles as i64;
                unstable += usize::from(n > 0);
                assert_eq!(curve_encirclements(&l).unwrap(), Some(n), "k={k} M={m}");
            }
        }
    }
    assert!(unstable > 0, "no unstable loop was checked");
}
