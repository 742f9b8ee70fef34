//! `design::box_certify` against independent references: hand-derived
//! families (an instability island between grid points, a second-order loop
//! with an analytic stability boundary), Kharitonov's theorem, and dense grids
//! of exact point evaluations on the arm. Fixtures: tests/reference/
//! box_certify_fixtures.json, written by tests/reference/box_certify_reference.py
//! (mpmath roots).

use design::box_certify::{
    arm_family, certify_arm_box, certify_arm_box_with, certify_family, interval_plant_family, ArmBox,
    BoxCertificate, Budget, CertifyOptions, MultilinearFamily, SubBox, Verdict, MAX_BOXES,
};
use plant::exact::ExactPoly;
use plant::margins;
use plant::FlexibleJoint;
use plant::Stability;
use plant::{Poly, TransferFunction};
use serde_json::Value;

fn fixtures() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/reference/box_certify_fixtures.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("fixture file")).expect("fixture JSON")
}

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

fn inside(b: &SubBox, p: &[f64]) -> bool {
    p.iter().enumerate().all(|(i, x)| b.lo[i] <= *x && *x <= b.hi[i])
}

/// The island family of the fixture: unstable exactly on X² + T² < ρ.
fn island_family(rho: f64) -> MultilinearFamily<'static> {
    MultilinearFamily {
        names: vec!["X".into(), "T".into()],
        ranges: vec![(-2.0, 2.0), (-2.0, 2.0)],
        loop_at: Box::new(move |p: &[f64]| {
            let (x, t) = (p[0], p[1]);
            let d = Poly::from_slice(&[1.0, 1.0, 20.0 + 2.0 * x + 2.0 * t, 10.0 + x + t, 0.0]);
            let n = Poly::from_slice(&[100.0 + 20.0 * (x + t) + 2.0 * x * t + rho]);
            Ok((d, n))
        }),
        exact_at: Box::new(move |p: &[f64]| {
            // The same expressions without rounding.
            let c = ExactPoly::constant;
            let (x, t) = (c(p[0]), c(p[1]));
            let s2 = c(20.0).add(&x.scale(2.0)).add(&t.scale(2.0));
            let s1 = c(10.0).add(&x).add(&t);
            let d = c(1.0).shift_up(4).add(&c(1.0).shift_up(3)).add(&s2.shift_up(2)).add(&s1.shift_up(1));
            let n = c(100.0).add(&x.add(&t).scale(20.0)).add(&x.mul(&t).scale(2.0)).add(&c(rho));
            Ok((d, n))
        }),
    }
}

#[test]
fn island_smaller_than_a_1000_grid_step_is_found_and_named() {
    let fx = fixtures();
    let isl = &fx["island"];
    let rho = f(&isl["rho"]);
    // The reference says the grid misses it.
    assert!(f(&isl["nearest_grid_point_distance"]) > f(&isl["radius"]));
    assert!(f(&isl["centre_max_real_part"]) > 0.0);
    assert!(f(&isl["nearest_grid_point_max_real_part"]) < 0.0);

    let cert = certify_family(&island_family(rho), 0.0, 0.0).unwrap();
    let st = &cert.requirements[0];
    assert_eq!(st.verdict, Verdict::Violated, "{}", st.method);
    let w = st.worst_point.as_ref().expect("a witness point");
    // The named point is inside the island (hand-derived: X² + T² < ρ).
    assert!(w[0] * w[0] + w[1] * w[1] < rho, "witness {w:?} outside the island");
    // And the failing region is where the island is, not elsewhere.
    let reg = st.failing_region.as_ref().unwrap();
    let r = f(&isl["radius"]);
    for i in 0..2 {
        assert!(
            reg.bounding_box.lo[i] <= -r * 0.5 && reg.bounding_box.hi[i] >= r * 0.5,
            "{:?}",
            reg.bounding_box
        );
        assert!(reg.bounding_box.lo[i] > -0.05 && reg.bounding_box.hi[i] < 0.05, "{:?}", reg.bounding_box);
    }
    assert!(!cert.certified);
}

#[test]
fn same_family_without_the_island_is_proved_stable() {
    // ρ < 0: D3 = X² + T² + |ρ| > 0 everywhere, stable on the whole box.
    let cert = certify_family(&island_family(-4e-6), 0.0, 0.0).unwrap();
    assert_eq!(cert.requirements[0].verdict, Verdict::Proved, "{}", cert.requirements[0].method);
}

#[test]
fn second_order_loop_region_matches_the_analytic_boundary() {
    let fx = fixtures();
    let frac = f(&fx["second_order"]["unstable_area_fraction"]);
    // P = s² + (k m − 0.5) s + (k − m + 1): stable iff k m > 0.5 and m < k + 1.
    let fam = MultilinearFamily {
        names: vec!["k".into(), "m".into()],
        ranges: vec![(0.2, 2.0), (0.2, 2.0)],
        loop_at: Box::new(|p: &[f64]| {
            let (k, m) = (p[0], p[1]);
            Ok((Poly::from_slice(&[1.0, k * m - 0.5, 0.0]), Poly::from_slice(&[k - m + 1.0])))
        }),
        exact_at: Box::new(|p: &[f64]| {
            let c = ExactPoly::constant;
            let (k, m) = (c(p[0]), c(p[1]));
            let d = c(1.0).shift_up(2).add(&k.mul(&m).sub(&c(0.5)).shift_up(1));
            Ok((d, k.sub(&m).add(&c(1.0))))
        }),
    };
    let cert = certify_family(&fam, 0.0, 0.0).unwrap();
    let st = &cert.requirements[0];
    assert_eq!(st.verdict, Verdict::Violated);
    let reg = st.failing_region.as_ref().unwrap();
    assert!(reg.proved_failing_fraction <= frac + 1e-12, "{} > {frac}", reg.proved_failing_fraction);
    assert!(reg.proved_failing_fraction + reg.boundary_fraction >= frac - 1e-12);
    assert!(reg.boundary_fraction < 0.05, "boundary {:.4}", reg.boundary_fraction);
    assert_eq!(reg.failing_box_count, reg.failing_boxes.len());
    let unstable = |k: f64, m: f64| !(k * m > 0.5 && m < k + 1.0);
    for b in &reg.failing_boxes {
        // Every point of a proved-failing box is unstable: check a 5 × 5 sample
        // (the analytic boundary is closed, so allow points exactly on it).
        for i in 0..5 {
            for j in 0..5 {
                let k = b.lo[0] + (b.hi[0] - b.lo[0]) * i as f64 / 4.0;
                let m = b.lo[1] + (b.hi[1] - b.lo[1]) * j as f64 / 4.0;
                let on_boundary = (k * m - 0.5).abs() < 1e-12 || (m - k - 1.0).abs() < 1e-12;
                assert!(unstable(k, m) || on_boundary, "box {b:?} has a stable point ({k}, {m})");
            }
        }
    }
    for b in &reg.boundary_boxes {
        // A boundary box straddles the analytic boundary: both kinds of corner
        // (or a corner on it).
        let c = [(b.lo[0], b.lo[1]), (b.lo[0], b.hi[1]), (b.hi[0], b.lo[1]), (b.hi[0], b.hi[1])];
        let n_unstable = c.iter().filter(|(k, m)| unstable(*k, *m)).count();
        assert!(n_unstable >= 1, "boundary box {b:?} without an unstable corner");
    }
}

fn kharitonov_case(case: &Value) -> (Vec<(f64, f64)>, bool) {
    let iv: Vec<(f64, f64)> =
        case["intervals_descending"].as_array().unwrap().iter().map(|p| (f(&p[0]), f(&p[1]))).collect();
    (iv, case["box_stable"].as_bool().unwrap())
}

#[test]
fn interval_quartic_agrees_with_kharitonovs_theorem() {
    let fx = fixtures();
    let c = TransferFunction::gain(1.0).unwrap();
    for case in fx["kharitonov"].as_array().unwrap() {
        let (iv, stable) = kharitonov_case(case);
        // P = s⁴ + a3 s³ + a2 s² + a1 s + a0: plant a0/(s⁴ + a3 s³ + a2 s² + a1 s), C = 1.
        let num = vec![iv[4]];
        let den = vec![iv[0], iv[1], iv[2], iv[3], (0.0, 0.0)];
        let fam = interval_plant_family(&c, &num, &den).unwrap();
        assert_eq!(fam.ranges.len(), 4);
        let cert = certify_family(&fam, 0.0, 0.0).unwrap();
        let st = &cert.requirements[0];
        eprintln!("{}: {:?}", case["name"], st.cost);
        let want = if stable { Verdict::Proved } else { Verdict::Violated };
        assert_eq!(st.verdict, want, "{}: {}", case["name"], st.method);
        if !stable {
            // The witness is an actual unstable member (roots checked independently of the proof).
            let w = st.worst_point.as_ref().unwrap();
            let p = Poly::from_slice(&[1.0, w[1], w[2], w[3], w[0]]);
            let max_re = p.roots().unwrap().iter().map(|r| r.re).fold(f64::NEG_INFINITY, f64::max);
            assert!(max_re > -1e-9, "{}: witness {w:?} has max Re {max_re}", case["name"]);
        }
    }
}

fn pid2(kd: f64, kp: f64, ki: f64, wf: f64, zf: f64) -> TransferFunction {
    TransferFunction::new(&[kd, kp, ki], &[1.0 / (wf * wf), 2.0 * zf / wf, 1.0, 0.0]).unwrap()
}

/// Controllers checked against grids: a fragile one (zeros at 4 rad/s, the
/// fixture's), flexloop's default pid2 design, and a robust one.
fn controllers() -> Vec<(&'static str, TransferFunction)> {
    vec![
        (
            "fragile",
            TransferFunction::new(
                &[64.806, 0.5184, 1036.9],
                &[1.0, 53.38268903453526, 439.9552247915491, 0.0],
            )
            .unwrap(),
        ),
        (
            "default_pid2",
            TransferFunction::new(
                &[64.819277149653, 3.6808123537231525, 547.9487486225997],
                &[1.0, 53.38268903453526, 439.9552247915491, 0.0],
            )
            .unwrap(),
        ),
        ("robust", robust_pid2()),
    ]
}

/// A PID with second-order filter that meets GM ≥ 20 dB, PM ≥ 40° over the
/// default box (found by a seeded random search on a 5 × 5 grid of the box,
/// maximizing the worst of GM − 20 dB, (PM − 40°)/2 and 5·(ωc − 2 rad/s)).
fn robust_pid2() -> TransferFunction {
    pid2(0.036560768468155036, 0.01610631305769003, 0.1045323276723853, 19.26208307247704, 0.9242294236450981)
}

fn default_box() -> ArmBox {
    ArmBox {
        base: FlexibleJoint::table1(),
        k_nm_per_rad: (10.0, 55.0),
        mass_kg: (0.3, 1.2),
        angle_max_rad: 0.0,
    }
}

/// Certify, then check the verdicts against an n × n grid of exact point
/// evaluations (closed-loop stability and all margins, [`plant::margins`]).
fn check_against_grid(
    name: &str,
    c: &TransferFunction,
    bx: &ArmBox,
    n: usize,
    gm: f64,
    pm: f64,
) -> BoxCertificate {
    let cert = certify_arm_box(c, bx, gm, pm).unwrap();
    let fam = arm_family(c, bx);
    let (m1, m2) = bx.gravity_stiffness_range_nm_per_rad();
    let (mut any_unstable, mut min_gm, mut min_pm) = (false, f64::INFINITY, f64::INFINITY);
    let st = &cert.requirements[0];
    // A grid point where a margin fails must lie in that margin's reported region.
    let in_region = |r: &design::box_certify::RequirementResult, p: &[f64]| {
        r.failing_region.as_ref().is_some_and(|reg| reg.boundary_boxes.iter().any(|b| inside(b, p)))
    };
    for i in 0..n {
        for j in 0..n {
            let k = bx.k_nm_per_rad.0 + (bx.k_nm_per_rad.1 - bx.k_nm_per_rad.0) * i as f64 / (n - 1) as f64;
            let m = m1 + (m2 - m1) * j as f64 / (n - 1) as f64;
            let (d, nn) = (fam.loop_at)(&[k, m]).unwrap();
            let l = TransferFunction::from_polys(nn, d).unwrap();
            let mg = margins(&l).unwrap();
            let stable = mg.closed_loop_stability == Stability::Stable;
            if let Some(reg) = &st.failing_region {
                if reg.failing_boxes.iter().any(|b| inside(b, &[k, m])) {
                    assert!(
                        !stable,
                        "{name}: grid point ({k}, {m}) is stable inside a proved-unstable sub-box"
                    );
                }
            }
            if !stable {
                any_unstable = true;
                continue;
            }
            let gm_here =
                mg.phase_crossovers.iter().map(|c| c.gain_margin_db.abs()).fold(f64::INFINITY, f64::min);
            let pm_here =
                mg.gain_crossovers.iter().map(|c| c.phase_margin_deg.abs()).fold(f64::INFINITY, f64::min);
            if st.verdict == Verdict::Proved {
                if gm_here < gm {
                    assert!(
                        in_region(&cert.requirements[1], &[k, m]),
                        "{name}: GM {gm_here} at ({k}, {m}) outside the region"
                    );
                }
                if pm_here < pm {
                    assert!(
                        in_region(&cert.requirements[2], &[k, m]),
                        "{name}: PM {pm_here} at ({k}, {m}) outside the region"
                    );
                }
            }
            min_gm = min_gm.min(gm_here);
            min_pm = min_pm.min(pm_here);
        }
    }
    if any_unstable {
        assert_eq!(st.verdict, Verdict::Violated, "{name}: the grid finds an unstable point");
    }
    if st.verdict == Verdict::Proved {
        assert!(!any_unstable, "{name}: stability proved but the grid has an unstable point");
    }
    for (r, grid_min, req) in [(&cert.requirements[1], min_gm, gm), (&cert.requirements[2], min_pm, pm)] {
        if st.verdict != Verdict::Proved {
            continue;
        }
        if grid_min < req {
            assert_eq!(r.verdict, Verdict::Violated, "{name}: grid {} {grid_min} < {req}", r.requirement);
        }
        if r.verdict == Verdict::Proved {
            assert!(grid_min >= req, "{name}: {} proved but grid has {grid_min}", r.requirement);
        }
        if let Some(lb) = r.worst_lower_bound {
            assert!(
                lb <= grid_min + 1e-9,
                "{name}: {} lower bound {lb} above a grid value {grid_min}",
                r.requirement
            );
        }
        if let Some(obs) = r.worst_observed {
            // The observed worst is a point value: the grid cannot beat it by
            // more than the local search's resolution.
            assert!(
                obs <= grid_min + 0.05 * grid_min.abs().max(1.0),
                "{name}: observed {obs} vs grid {grid_min}"
            );
        }
    }
    cert
}

#[test]
fn verdicts_agree_with_a_dense_grid() {
    for (name, c) in controllers() {
        check_against_grid(name, &c, &default_box(), 41, 20.0, 40.0);
    }
}

#[test]
#[ignore = "10^6-point grid per controller (3 × 10^6 exact point evaluations): 50 s to 3 min in release on 2 cores; run with --ignored"]
fn verdicts_agree_with_a_million_point_grid() {
    for (name, c) in controllers() {
        check_against_grid(name, &c, &default_box(), 1000, 20.0, 40.0);
    }
}

#[test]
fn fragile_design_is_refused_and_its_region_matches_the_mpmath_boundary() {
    let fx = fixtures();
    let fr = &fx["fragile_arm"];
    let num: Vec<f64> = fr["controller_num"].as_array().unwrap().iter().map(f).collect();
    let den: Vec<f64> = fr["controller_den"].as_array().unwrap().iter().map(f).collect();
    let c = TransferFunction::new(&num, &den).unwrap();
    let cert = certify_arm_box(&c, &default_box(), 20.0, 40.0).unwrap();
    assert!(!cert.certified);
    let st = &cert.requirements[0];
    assert_eq!(st.verdict, Verdict::Violated);
    let reg = st.failing_region.as_ref().unwrap();
    for pt in fr["boundary_k_m"].as_array().unwrap() {
        let (k, mb) = (f(&pt[0]), f(&pt[1]));
        // Proved-unstable boxes lie below the boundary, and the boundary point is
        // covered by the boundary boxes (or touches a failing box).
        for b in reg.failing_boxes.iter().filter(|b| b.lo[0] <= k && k <= b.hi[0]) {
            assert!(b.hi[1] <= mb + 1e-9, "failing box {b:?} reaches above m_b({k}) = {mb}");
        }
        let covered = reg.boundary_boxes.iter().chain(&reg.failing_boxes).any(|b| inside(b, &[k, mb]));
        assert!(covered, "boundary point ({k}, {mb}) not in the reported region");
    }
    // The exact slices put the boundary where mpmath does.
    let mut matched = 0;
    for sl in &reg.slices {
        for pt in fr["boundary_k_m"].as_array().unwrap() {
            let (k, mb) = (f(&pt[0]), f(&pt[1]));
            if (sl.point[0] - k).abs() < 1e-9 {
                assert_eq!(sl.crossings.len(), 1, "{sl:?}");
                let c = sl.crossings[0];
                assert!((c.value - mb).abs() < 1e-7 * mb, "k = {k}: crossing {} vs mpmath {mb}", c.value);
                assert_eq!(sl.classes, vec![Stability::Unstable, Stability::Stable]);
                matched += 1;
            }
        }
    }
    assert_eq!(matched, 3, "slices at k = 10, 32.5, 55");
    // The named point is unstable (independent check by the roots).
    let w = st.worst_arm_point.unwrap();
    let g = default_box().arm_at(w.k_nm_per_rad, w.gravity_stiffness_nm_per_rad).transfer_function().unwrap();
    let cl = plant::closed_loop(&c.series(&g)).unwrap();
    assert_ne!(cl.stability, Stability::Stable);
}

#[test]
fn damped_arm_and_operating_angle_are_handled() {
    let mut base = FlexibleJoint::table1();
    base.link_damping_nms_per_rad = 0.002;
    base.motor_damping_nms_per_rad = 0.001;
    let bx = ArmBox { base, k_nm_per_rad: (10.0, 55.0), mass_kg: (0.3, 1.2), angle_max_rad: 0.5 };
    let (m1, m2) = bx.gravity_stiffness_range_nm_per_rad();
    assert!(
        (m1 - 0.3 * 9.81 * 0.135 * 0.5f64.cos()).abs() < 1e-12 && (m2 - 1.2 * 9.81 * 0.135).abs() < 1e-12
    );
    let cert = check_against_grid("damped robust", &robust_pid2(), &bx, 21, 20.0, 40.0);
    assert_ne!(cert.requirements[0].verdict, Verdict::Undecided, "{}", cert.requirements[0].method);
}

#[test]
fn bad_boxes_are_refused_with_the_field_named() {
    let c = robust_pid2();
    let mut bx = default_box();
    bx.k_nm_per_rad = (55.0, 10.0);
    let e = certify_arm_box(&c, &bx, 20.0, 40.0).unwrap_err().to_string();
    assert!(e.contains("k_nm_per_rad.from") && e.contains("55"), "{e}");
    let mut bx = default_box();
    bx.mass_kg = (f64::NAN, 1.0);
    let e = certify_arm_box(&c, &bx, 20.0, 40.0).unwrap_err().to_string();
    assert!(e.contains("mass_kg.from"), "{e}");
    let mut bx = default_box();
    bx.angle_max_rad = 2.0;
    let e = certify_arm_box(&c, &bx, 20.0, 40.0).unwrap_err().to_string();
    assert!(e.contains("angle_max_rad"), "{e}");
}

/// A pid2+notch controller with lightly damped notch zeros (ζz ≈ 0.003; a
/// design of the catalog round trip) on the arm over k ∈ [10, 55] N·m/rad at
/// M = 0.6 kg: the margin hulls pass the floating-point screen on many
/// sub-boxes, each then decided exactly, and without a work budget its
/// certification ran for minutes. With a budget of 300 exact pair tests per
/// proof it ends, what is left is undecided — never proved — and the
/// certificate says the budget ran out.
#[test]
fn a_proof_that_exhausts_its_work_budget_ends_undecided_and_says_so() {
    let c = TransferFunction::new(
        &[
            0.0007563932196628382,
            0.06540798870332203,
            0.05005833435781434,
            2.4088035699370303,
            0.0886004870445076,
        ],
        &[1.0, 7.344911608041756, 42.17631949369468, 29.529588756016757, 1.6738972277181945, 0.0],
    )
    .unwrap();
    let bx = ArmBox {
        base: FlexibleJoint::default(),
        k_nm_per_rad: (10.0, 55.0),
        mass_kg: (0.6, 0.6),
        angle_max_rad: 0.0,
    };
    let budget = Budget { boxes: MAX_BOXES, exact_pair_tests: 300 };
    let opts = CertifyOptions { budget, ..CertifyOptions::default() };
    let cert = certify_arm_box_with(&c, &bx, 20.0, 40.0, opts).unwrap();
    let gm = cert.requirements.iter().find(|r| r.requirement == "gain_margin").unwrap();
    assert_eq!(gm.verdict, Verdict::Undecided, "{}", gm.method);
    assert!(gm.cost.budget_exhausted);
    assert!(gm.method.contains("the work budget (300 exact pair tests per proof)"), "{}", gm.method);
    assert!(!cert.certified);
    // Each proof stops within one sub-box's pairs of its budget: a few
    // proofs (levels, the failing region) of at most 300 + 28 tests each.
    for r in &cert.requirements {
        assert!(r.cost.exact_pair_tests <= 8 * (300 + 28), "{}: {:?}", r.requirement, r.cost);
    }
}
