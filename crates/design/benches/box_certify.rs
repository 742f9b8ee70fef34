//! Criterion benches of `design::box_certify`:
//! - `certify_default_box`: `certify_arm_box` over k ∈ [10, 55] N·m/rad,
//!   M ∈ [0.3, 1.2] kg (Table 1 otherwise) with GM ≥ 20 dB, PM ≥ 40°, for a
//!   robust PID with second-order filter (all three proved), flexloop's
//!   default `pid2` design (GM/PM violated at a corner) and a fragile PID2
//!   (instability region bisected to 1/128 of each range); the last two also
//!   without the bisection of the failing margin regions (`_verdicts_only`);
//! - `scaling_order`: the robust PID2 times 0, 1, 2, 3 pairs of roll-off poles
//!   at 3000 rad/s (loop order 7, 9, 11, 13);
//! - `scaling_parameters`: the same controller on the k = 31 arm with ±5 %
//!   intervals on 1 … 5 plant coefficients (`interval_plant_family`; 2^p
//!   vertices per sub-box).
//!
//! cargo bench -p design --bench box_certify

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use design::box_certify::{
    certify_arm_box, certify_arm_box_with, certify_family, interval_plant_family, ArmBox, CertifyOptions,
};
use plant::FlexibleJoint;
use plant::{Poly, TransferFunction};
use std::hint::black_box;

fn pid2(kd: f64, kp: f64, ki: f64, wf: f64, zf: f64) -> TransferFunction {
    TransferFunction::new(&[kd, kp, ki], &[1.0 / (wf * wf), 2.0 * zf / wf, 1.0, 0.0]).unwrap()
}

/// Meets GM ≥ 20 dB, PM ≥ 40° over the default box (proved by certify).
fn robust() -> TransferFunction {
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

fn certify_default_box(c: &mut Criterion) {
    let mut g = c.benchmark_group("certify_default_box");
    g.sample_size(20);
    let cases = [
        ("robust_pid2", robust()),
        (
            "default_design_pid2",
            TransferFunction::new(
                &[64.819277149653, 3.6808123537231525, 547.9487486225997],
                &[1.0, 53.38268903453526, 439.9552247915491, 0.0],
            )
            .unwrap(),
        ),
        (
            "fragile_pid2",
            TransferFunction::new(
                &[64.806, 0.5184, 1036.9],
                &[1.0, 53.38268903453526, 439.9552247915491, 0.0],
            )
            .unwrap(),
        ),
    ];
    for (name, ctl) in &cases {
        let cert = certify_arm_box(ctl, &default_box(), 20.0, 40.0).unwrap();
        eprintln!(
            "{name}: {} — {} sub-boxes, {} pair tests",
            cert.summary, cert.cost.boxes, cert.cost.pair_tests
        );
        g.bench_function(*name, |b| {
            b.iter(|| certify_arm_box(black_box(ctl), &default_box(), 20.0, 40.0).unwrap())
        });
    }
    // The verdicts alone (no bisection of the failing margin regions), as a
    // design loop would call it.
    let opts = CertifyOptions { margin_regions: false, ..CertifyOptions::default() };
    for (name, ctl) in &cases[1..] {
        g.bench_function(format!("{name}_verdicts_only"), |b| {
            b.iter(|| certify_arm_box_with(black_box(ctl), &default_box(), 20.0, 40.0, opts).unwrap())
        });
    }
    g.finish();
}

fn scaling_order(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling_order");
    g.sample_size(10);
    for pairs in 0..=3usize {
        let base = robust();
        let mut den = base.den().clone();
        for _ in 0..pairs {
            den =
                den.mul(&Poly::from_slice(&[1.0 / 3000.0, 1.0])).mul(&Poly::from_slice(&[1.0 / 3000.0, 1.0]));
        }
        let ctl = TransferFunction::from_polys(base.num().clone(), den).unwrap();
        let cert = certify_arm_box(&ctl, &default_box(), 20.0, 40.0).unwrap();
        eprintln!("order {}: {} — {} sub-boxes", cert.loop_order, cert.summary, cert.cost.boxes);
        g.bench_with_input(BenchmarkId::from_parameter(cert.loop_order), &ctl, |b, ctl| {
            b.iter(|| certify_arm_box(black_box(ctl), &default_box(), 20.0, 40.0).unwrap())
        });
    }
    g.finish();
}

fn scaling_parameters(c: &mut Criterion) {
    let mut g = c.benchmark_group("scaling_parameters");
    g.sample_size(10);
    let ctl = robust();
    let arm = FlexibleJoint::table1().transfer_function().unwrap();
    let num0 = arm.num().coeffs().to_vec();
    let den0 = arm.den().coeffs().to_vec();
    // Coefficients made uncertain, in this order: den s⁰, num, den s², den s⁴, den s¹ (damping 0…1e-3).
    for p in 1..=5usize {
        let widen = |v: f64| (0.95 * v, 1.05 * v);
        let mut num: Vec<(f64, f64)> = num0.iter().map(|v| (*v, *v)).collect();
        let mut den: Vec<(f64, f64)> = den0.iter().map(|v| (*v, *v)).collect();
        type Widen<'a> = &'a dyn Fn(&mut Vec<(f64, f64)>, &mut Vec<(f64, f64)>);
        let steps: [Widen; 5] = [
            &|_, d| d[4] = widen(d[4].0),
            &|n, _| n[0] = widen(n[0].0),
            &|_, d| d[2] = widen(d[2].0),
            &|_, d| d[0] = widen(d[0].0),
            &|_, d| d[3] = (0.0, 1e-3),
        ];
        for s in &steps[..p] {
            s(&mut num, &mut den);
        }
        let fam = interval_plant_family(&ctl, &num, &den).unwrap();
        let cert = certify_family(&fam, 20.0, 40.0).unwrap();
        eprintln!(
            "{p} parameters: {} — {} sub-boxes, {} pair tests",
            cert.summary, cert.cost.boxes, cert.cost.pair_tests
        );
        g.bench_with_input(BenchmarkId::from_parameter(p), &p, |b, _| {
            b.iter(|| {
                let fam = interval_plant_family(&ctl, &num, &den).unwrap();
                certify_family(black_box(&fam), 20.0, 40.0).unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, certify_default_box, scaling_order, scaling_parameters);
criterion_main!(benches);
