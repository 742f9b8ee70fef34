//! Criterion benches of the evaluation kernels:
//! - `evaluate_paper_set`: one full design evaluation — `evaluate` on all six
//!   models of the paper set with a fixed good (certified) controller, in
//!   `Mode::Search` (the optimizer's inner loop) and `Mode::Full` (certification);
//! - `scaling_order`: margins (all crossings, Ms, disk margin) and step_info of
//!   T = L/(1+L) vs loop order 4…12 (a PID with a first-order derivative filter
//!   times 1…5 lightly damped modes, ζ = 0.05);
//! - `scaling_models`: evaluating the same controller on 1, 2, 4, 8, 16 models
//!   (k linearly spaced over 10…55 N·m/rad), Search and Full.
//!
//! cargo bench -p design --bench evaluate

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use design::evaluate::{evaluate, Mode};
use design::model_set::PAPER_K_VALUES_NM_PER_RAD;
use design::spec::{Objective, Requirements};
use plant::FlexibleJoint;
use plant::{Poly, TransferFunction};
use std::hint::black_box;

/// A pid2z design certified (GM ≥ 20 dB, PM ≥ 40°) on the six paper stiffnesses
/// (the controller of example-result-robust.json).
fn robust_controller() -> TransferFunction {
    TransferFunction::new(
        &[36.93761308660812, 0.5642988628313125, 850.8534762121328],
        &[1.0, 39.603369244845524, 308.3469283892904, 0.0],
    )
    .unwrap()
}

fn arm(k: f64) -> TransferFunction {
    FlexibleJoint::default().with_stiffness(k).transfer_function().unwrap()
}

/// PID (Kd s² + Kp s + Ki)/(s(τ s + 1)) times (order − 2)/2 modes ω²/(s² + 2ζω s + ω²).
pub fn mode_loop(order: usize) -> TransferFunction {
    let mut num = Poly::from_coeffs(vec![0.01, 0.2, 0.1]);
    let mut den = Poly::from_coeffs(vec![0.01, 1.0, 0.0]);
    for &w in &[2.0, 5.0, 11.0, 23.0, 47.0][..(order - 2) / 2] {
        num = num.mul(&Poly::from_coeffs(vec![w * w]));
        den = den.mul(&Poly::from_coeffs(vec![1.0, 0.1 * w, w * w]));
    }
    TransferFunction::from_polys(num, den).unwrap()
}

fn eval_all(c: &TransferFunction, plants: &[TransferFunction], req: &Requirements, mode: Mode) {
    for g in plants {
        black_box(evaluate(c, g, req, Objective::SettlingTime, mode).unwrap());
    }
}

fn evaluate_paper_set(cr: &mut Criterion) {
    let c = robust_controller();
    let req = Requirements::default();
    let plants: Vec<TransferFunction> = PAPER_K_VALUES_NM_PER_RAD.iter().map(|&k| arm(k)).collect();
    let mut g = cr.benchmark_group("evaluate_paper_set");
    g.bench_function("search_six_models", |b| b.iter(|| eval_all(&c, &plants, &req, Mode::Search)));
    g.bench_function("full_six_models", |b| b.iter(|| eval_all(&c, &plants, &req, Mode::Full)));
    g.finish();
}

fn scaling_order(cr: &mut Criterion) {
    let mut g = cr.benchmark_group("scaling_order");
    for order in [4usize, 6, 8, 10, 12] {
        let l = mode_loop(order);
        let t = l.unity_feedback().unwrap();
        g.bench_with_input(BenchmarkId::new("margins", order), &l, |b, l| {
            b.iter(|| black_box(plant::margins(black_box(l)).unwrap()))
        });
        g.bench_with_input(BenchmarkId::new("step_info", order), &t, |b, t| {
            b.iter(|| black_box(plant::step_info(black_box(t)).unwrap()))
        });
    }
    g.finish();
}

fn scaling_models(cr: &mut Criterion) {
    let c = robust_controller();
    let req = Requirements::default();
    let mut g = cr.benchmark_group("scaling_models");
    for n in [1usize, 2, 4, 8, 16] {
        let ks: Vec<f64> = if n == 1 {
            vec![31.0]
        } else {
            (0..n).map(|i| 10.0 + 45.0 * i as f64 / (n - 1) as f64).collect()
        };
        let plants: Vec<TransferFunction> = ks.iter().map(|&k| arm(k)).collect();
        g.bench_with_input(BenchmarkId::new("search", n), &plants, |b, p| {
            b.iter(|| eval_all(&c, p, &req, Mode::Search))
        });
        g.bench_with_input(BenchmarkId::new("full", n), &plants, |b, p| {
            b.iter(|| eval_all(&c, p, &req, Mode::Full))
        });
    }
    g.finish();
}

criterion_group!(benches, evaluate_paper_set, scaling_order, scaling_models);
criterion_main!(benches);
