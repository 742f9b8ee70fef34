//! Unit tests of the pair test and of the margin level proofs.

use super::exclusion::{characteristic_frequency, pair_clear, CPoly, Multiplier, Pair};
use super::margins::{point_margins, prove_level, LevelOutcome, PointMargins};
use super::*;
use plant::{Complex64, FlexibleJoint};

fn cpoly(re: &[f64]) -> CPoly {
    re.iter().map(|v| Complex64::new(*v, 0.0)).collect()
}

fn robust_pid2_on_default_box() -> (TransferFunction, ArmBox) {
    let (kd, kp, ki, wf, zf) = (
        0.036560768468155036,
        0.01610631305769003,
        0.1045323276723853,
        19.26208307247704,
        0.9242294236450981,
    );
    let c = TransferFunction::new(&[kd, kp, ki], &[1.0 / (wf * wf), 2.0 * zf / wf, 1.0, 0.0]).unwrap();
    let bx = ArmBox {
        base: FlexibleJoint::table1(),
        k_nm_per_rad: (10.0, 55.0),
        mass_kg: (0.3, 1.2),
        angle_max_rad: 0.0,
    };
    (c, bx)
}

#[test]
fn margin_proofs_hold_below_the_worst_point_and_fail_above_it() {
    // The worst margins at a point of the box (exact point margins at the
    // corner k = 10, M = 1.2, where the grid puts them): a proof at a level
    // above them must fail, one slightly below must succeed.
    let (c, bx) = robust_pid2_on_default_box();
    let fam = arm_family(&c, &bx);
    let (w0, _) = characteristic_frequency(&fam).unwrap();
    let corner = [10.0, bx.gravity_stiffness_range_nm_per_rad().1];
    let pm = point_margins(&fam, &corner).unwrap();
    assert!(pm.stable && pm.gm_db.is_finite() && pm.pm_deg.is_finite());
    let mut cost = ProofCost::default();
    for (mult, worst, pick) in [
        (Multiplier::Gain, pm.gm_db, (|m: &PointMargins| m.gm_db) as fn(&PointMargins) -> f64),
        (Multiplier::Phase, pm.pm_deg, |m: &PointMargins| m.pm_deg),
    ] {
        let above = prove_level(&fam, w0, mult, worst + 0.2, pick, &mut cost, VERDICT_BUDGET).unwrap();
        assert!(!matches!(above, LevelOutcome::Proved), "{mult:?}: proved above the worst {worst}");
        let below = prove_level(&fam, w0, mult, worst - 0.2, pick, &mut cost, VERDICT_BUDGET).unwrap();
        assert!(matches!(below, LevelOutcome::Proved), "{mult:?}: not proved below the worst {worst}");
    }
}

#[test]
fn pair_of_stable_polynomials_with_stable_segment_is_clear() {
    // (s+1)(s+2) = s²+3s+2 and (s+1)(s+3) = s²+4s+3: every convex combination
    // s² + (3+λ)s + (2+λ) is Hurwitz.
    let mut cost = ProofCost::default();
    assert!(matches!(pair_clear(&cpoly(&[2.0, 3.0, 1.0]), &cpoly(&[3.0, 4.0, 1.0]), &mut cost), Pair::Clear));
}

#[test]
fn segment_through_an_axis_root_is_not_clear() {
    // s² + 2s + 1 and s² − 2s + 1: the midpoint s² + 1 has roots ±j.
    let mut cost = ProofCost::default();
    assert!(matches!(
        pair_clear(&cpoly(&[1.0, 2.0, 1.0]), &cpoly(&[1.0, -2.0, 1.0]), &mut cost),
        Pair::NotClear
    ));
    // s + 1 and s − 1: the midpoint s has a root at 0.
    assert!(matches!(pair_clear(&cpoly(&[1.0, 1.0]), &cpoly(&[-1.0, 1.0]), &mut cost), Pair::NotClear));
}
