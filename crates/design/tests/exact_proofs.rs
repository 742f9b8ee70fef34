//! The proofs rest on exact decisions: against references computed
//! independently (tests/reference/exact_stability.py: exact rationals,
//! mpmath roots at 400 bits, exact Routh arrays), and a property test on
//! fresh random seeds.

use design::box_certify::{certify_arm_box, ArmBox, Verdict};
use plant::exact::{self, ExactPoly};
use plant::{FlexibleJoint, Stability, TransferFunction};
use serde_json::Value;

fn fixtures() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/reference/exact_fixtures.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("fixture file")).expect("fixture JSON")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

fn arm_box(k: (f64, f64)) -> ArmBox {
    ArmBox { base: FlexibleJoint::default(), k_nm_per_rad: k, mass_kg: (0.6, 0.6), angle_max_rad: 0.0 }
}

/// Exact right-half-plane count of the arm's closed loop at stiffness k.
fn rhp_at(c: &TransferFunction, bx: &ArmBox, k: f64) -> usize {
    let m = bx.gravity_stiffness_range_nm_per_rad().0;
    let chi = ExactPoly::from_poly(c.den())
        .mul(&bx.base.exact_denominator(k, m))
        .add(&ExactPoly::from_poly(c.num()).scale(k));
    exact::stability(&chi).unwrap().rhp_roots
}

#[test]
fn exact_counts_match_the_reference() {
    let fx = fixtures();
    for case in fx["polynomials"].as_array().unwrap() {
        let desc = floats(&case["desc"]);
        let got = exact::stability(&ExactPoly::from_f64_desc("desc", &desc).unwrap()).unwrap();
        let want =
            (case["lhp"].as_u64().unwrap(), case["axis"].as_u64().unwrap(), case["rhp"].as_u64().unwrap());
        assert_eq!(
            (got.lhp_roots as u64, got.axis_roots as u64, got.rhp_roots as u64),
            want,
            "{desc:?}: {got:?}"
        );
    }
}

/// The default controller times a lightly damped biquad near the joint mode
/// makes the loop unstable on a thin band of stiffness: never "proved".
#[test]
fn thin_unstable_bands_are_never_proved_stable() {
    let fx = fixtures();
    for (i, case) in fx["thin_band"].as_array().unwrap().iter().enumerate() {
        let c = TransferFunction::new(&floats(&case["num"]), &floats(&case["den"])).unwrap();
        let kb = floats(&case["k_box"]);
        let bx = arm_box((kb[0], kb[1]));
        let pts = case["points"].as_array().unwrap();
        let mut unstable = 0;
        for p in pts {
            let k = p["k"].as_f64().unwrap();
            let want = p["rhp"].as_u64().unwrap() as usize;
            assert_eq!(rhp_at(&c, &bx, k), want, "case {i}, k = {k}");
            unstable += usize::from(want > 0);
        }
        let cert = certify_arm_box(&c, &bx, 0.0, 0.0).unwrap();
        let st = &cert.requirements[0];
        if unstable > 0 {
            assert_eq!(
                st.verdict,
                Verdict::Violated,
                "case {i}: {} unstable points, {}",
                unstable,
                st.method
            );
            assert!(!cert.certified);
        } else {
            assert_ne!(st.verdict, Verdict::Violated, "case {i}: no unstable reference point, {}", st.method);
        }
        // Over the whole default stiffness range too (the first cases: cost).
        if i < 3 {
            let cert = certify_arm_box(&c, &arm_box((10.0, 55.0)), 0.0, 0.0).unwrap();
            if unstable > 0 {
                assert_ne!(cert.requirements[0].verdict, Verdict::Proved, "case {i} over [10, 55]");
            }
        }
    }
}

/// xorshift64*.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// Random controllers built like the false-proof cases, on a fresh seed
/// (`FLEXLOOP_SEED` to repeat one): wherever an exact check at a point of the
/// box finds a right-half-plane root, `certify` does not say "proved"; where
/// it says "proved", no checked point is unstable.
#[test]
fn random_thin_bands_on_a_fresh_seed() {
    let seed = std::env::var("FLEXLOOP_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or_else(|| {
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap().as_nanos() as u64 | 1
    });
    eprintln!("random_thin_bands_on_a_fresh_seed: FLEXLOOP_SEED={seed}");
    let mut rng = Rng(seed);
    let base = TransferFunction::new(
        &[62.44045508419392, 17.538796083826885, 484.07913270961075],
        &[1.0, 52.00900335966363, 510.91883978324876, 0.0],
    )
    .unwrap();
    let arm = FlexibleJoint::default();
    let (mut with_band, mut proved) = (0, 0);
    for case in 0..8 {
        let w = rng.uniform(55.0, 75.0);
        let zn = 10f64.powf(rng.uniform(-7.0, -5.5));
        let zd = 10f64.powf(rng.uniform(-5.5, -4.5));
        let bq = TransferFunction::new(&[1.0, 2.0 * zn * w, w * w], &[1.0, 2.0 * zd * w, w * w]).unwrap();
        let c = base.series(&bq);
        // The stiffness where the undamped joint mode is at w.
        let (mut lo, mut hi) = (10.0, 55.0);
        for _ in 0..60 {
            let k = 0.5 * (lo + hi);
            let a = FlexibleJoint { k_nm_per_rad: k, ..arm.clone() };
            if a.mode_frequencies_rad_s().1 < w {
                lo = k;
            } else {
                hi = k;
            }
        }
        let kc = 0.5 * (lo + hi);
        let bx = arm_box((kc - 0.02, kc + 0.02));
        let unstable =
            (0..=200).filter(|i| rhp_at(&c, &bx, kc - 0.02 + 0.04 * *i as f64 / 200.0) > 0).count();
        let cert = certify_arm_box(&c, &bx, 0.0, 0.0).unwrap();
        let v = cert.requirements[0].verdict;
        with_band += usize::from(unstable > 0);
        proved += usize::from(v == Verdict::Proved);
        assert!(
            !(unstable > 0 && v == Verdict::Proved),
            "seed {seed} case {case}: w {w} ζn {zn:e} ζd {zd:e}: {unstable} unstable points, proved"
        );
    }
    eprintln!("  {with_band} of 8 with an unstable band found at a point, {proved} proved stable");
}

/// The plain cases of exact decisions on loops (issue cases 3 and 4).
#[test]
fn hair_and_multiplicity() {
    let l = TransferFunction::new(&[1.0, 1.00000001], &[1.0, 1.0, 0.0, 0.0]).unwrap();
    let cl = plant::closed_loop(&l).unwrap();
    assert_eq!(cl.stability, Stability::Unstable);
    assert!(cl.verdict().contains("by a hair"), "{}", cl.verdict());
    let l = TransferFunction::new(&[1.0, 0.99999999], &[1.0, 1.0, 0.0, 0.0]).unwrap();
    assert_eq!(plant::closed_loop(&l).unwrap().stability, Stability::Stable);
    // (s² + 1)³ + 1·0 … as open-loop poles: L = 1/(s² + 1)³; closed loop (s²+1)³ + 1.
    let d = exact::stability(&ExactPoly::from_f64_desc("d", &[1.0, 0.0, 3.0, 0.0, 3.0, 0.0, 1.0]).unwrap())
        .unwrap();
    assert_eq!(d.axis_pairs.len(), 1);
    assert_eq!((d.axis_pairs[0].freq_rad_s, d.axis_pairs[0].multiplicity), (1.0, 3));
}

/// The default design's controller (designs/paper-robust.toml, seed 1).
fn default_controller() -> TransferFunction {
    TransferFunction::new(
        &[62.44045508419392, 17.538796083826885, 484.07913270961075],
        &[1.0, 52.00900335966363, 510.91883978324876, 0.0],
    )
    .unwrap()
}

/// A margin is only a margin of a stable loop. The default controller is
/// unstable once M·cos q0 < 0.18 kg: over M ∈ [0.1, 1.5] kg the sweep's worst
/// GM/PM is an unstable point, and over |q0| ≤ 1 rad certify reports the
/// margins as unstable at the stability witness, not a value that meets the bound.
#[test]
fn margins_at_unstable_points_are_not_reported_as_margins() {
    let c = default_controller();
    let base = FlexibleJoint::default();
    let ks: Vec<f64> = (0..10).map(|i| 10.0 + 5.0 * i as f64).collect();
    let req = design::spec::Requirements::paper_robust();
    let rep = design::sweep::sweep(
        &design::controller::Controller::single(c.clone()),
        &base,
        &ks,
        &[0.1, 0.6, 1.5],
        &req,
        design::spec::Objective::default(),
    )
    .unwrap();
    assert!(rep.points_unstable > 0);
    for metric in ["gain_margin_db", "phase_margin_deg"] {
        let w = rep.worst.iter().find(|w| w.metric == metric).unwrap();
        assert!(w.unstable && w.value.is_none(), "{metric}: {w:?}");
        let p =
            rep.points.iter().find(|p| p.k_nm_per_rad == w.k_nm_per_rad && p.mass_kg == w.mass_kg).unwrap();
        assert_ne!(p.stability, Stability::Stable, "{w:?}");
    }
    let bx = ArmBox { base, k_nm_per_rad: (10.0, 55.0), mass_kg: (0.3, 1.2), angle_max_rad: 1.0 };
    let cert = certify_arm_box(&c, &bx, 20.0, 40.0).unwrap();
    assert_eq!(cert.requirements[0].verdict, Verdict::Violated);
    for r in &cert.requirements[1..] {
        assert_eq!(r.verdict, Verdict::Violated, "{}", r.requirement);
        assert!(r.worst_observed.is_none(), "{}: {:?}", r.requirement, r.worst_observed);
        assert!(r.method.contains("unstable"), "{}", r.method);
    }
}

/// A parameter that ends at a bound of its search range is flagged (the
/// optimum may lie beyond); one inside is not.
#[test]
fn parameters_at_their_search_bounds_are_flagged() {
    let scale = design::structure::Scale::new(10.0, 1.0).unwrap();
    let st = design::structure::structure_from_name("pid2", &scale).unwrap();
    let specs = st.params();
    let mid: Vec<f64> = specs.iter().map(|p| p.initial).collect();
    assert!(design::design::at_bound_warnings(st.as_ref(), &mid).is_empty());
    let mut at = mid.clone();
    at[specs.len() - 2] = specs[specs.len() - 2].upper;
    let w = design::design::at_bound_warnings(st.as_ref(), &at);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].contains(&specs[specs.len() - 2].symbol) && w[0].contains("upper bound"), "{w:?}");
}
