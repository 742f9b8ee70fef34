//! Cost of the loop evaluations a design search calls thousands of times:
//! `margins()`, `closed_loop()` and `step_info()`.
//!
//! Run: `cargo bench -p plant --bench margins -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use plant::step_info;
use plant::FlexibleJoint;
use plant::{closed_loop, Stability};
use plant::{margins, margins_opts, MarginOptions, MarginPeaks};
use plant::{Poly, TransferFunction};
use std::hint::black_box;

fn poly(c: &[f64]) -> Poly {
    Poly::from_coeffs(c.to_vec())
}

/// Product of second-order modes `s²/ω² + 2ζs/ω + 1`.
fn modes(ws: &[(f64, f64)]) -> Poly {
    ws.iter().fold(poly(&[1.0]), |d, &(w, z)| d.mul(&poly(&[1.0 / (w * w), 2.0 * z / w, 1.0])))
}

/// 4th order: 500/(s(s+1)(s² + 0.4s + 100)) — three gain crossovers, one phase crossover, stable.
fn loop4() -> TransferFunction {
    let den = poly(&[1.0, 1.0, 0.0]).mul(&poly(&[1.0, 0.4, 100.0]));
    TransferFunction::from_polys(poly(&[500.0]), den).unwrap()
}

/// 10th order: 2/(s(s+1)) · four lightly damped modes (20, 35, 60, 100 rad/s; ζ 0.02, 0.01, 0.03, 0.05).
fn loop10() -> TransferFunction {
    let den = poly(&[1.0, 1.0, 0.0]).mul(&modes(&[(20.0, 0.02), (35.0, 0.01), (60.0, 0.03), (100.0, 0.05)]));
    TransferFunction::from_polys(poly(&[2.0]), den).unwrap()
}

/// Paper plant (k = 31) with a pid2 compensator
/// C = (Kp + Ki/s + Kd s)/(s²/ωf² + 2ζs/ωf + 1), (Kp, Ki, Kd, ωf, ζ) = (0.9917, 2.754, 0.3919, 66.42, 0.3943): 7th order.
fn paper_pid2() -> TransferFunction {
    let (kp, ki, kd, wf, z) = (0.9917, 2.754, 0.3919, 66.42, 0.3943);
    let c = TransferFunction::from_polys(
        poly(&[kd, kp, ki]),
        poly(&[1.0 / (wf * wf), 2.0 * z / wf, 1.0]).mul(&poly(&[1.0, 0.0])),
    )
    .unwrap();
    c.series(&FlexibleJoint::table1().transfer_function().unwrap())
}

/// 6th order: k = 31 plant with C = (Kp + Kd s)/(s²/ωf² + 2ζs/ωf + 1), (5.851, 0.3230, 72.19, 0.3586).
fn paper_pd2() -> TransferFunction {
    let (kp, kd, wf, z) = (5.851, 0.3230, 72.19, 0.3586);
    let c =
        TransferFunction::from_polys(poly(&[kd, kp]), poly(&[1.0 / (wf * wf), 2.0 * z / wf, 1.0])).unwrap();
    c.series(&FlexibleJoint::table1().transfer_function().unwrap())
}

/// 8th order: 0.9/B8(s), Butterworth wc = 1 normalized to unit DC value.
fn butter8() -> TransferFunction {
    let n = 8;
    let den = (0..n / 2).fold(poly(&[1.0]), |d, k| {
        let th = std::f64::consts::PI * (2 * k + 1) as f64 / (2 * n) as f64;
        d.mul(&poly(&[1.0, 2.0 * th.sin(), 1.0]))
    });
    TransferFunction::from_polys(poly(&[0.9]), den).unwrap()
}

fn stable_t(l: &TransferFunction, order: usize) -> TransferFunction {
    assert_eq!(closed_loop(l).unwrap().stability, Stability::Stable);
    let t = l.unity_feedback().unwrap();
    assert_eq!(t.order(), order);
    t
}

fn bench(c: &mut Criterion) {
    let l4 = loop4();
    let l10 = loop10();
    let lp = paper_pid2();
    assert_eq!((l4.order(), l10.order(), lp.order()), (4, 10, 7));
    for l in [&l4, &l10, &lp] {
        assert_eq!(closed_loop(l).unwrap().stability, Stability::Stable);
    }
    c.bench_function("margins/4th-order", |b| b.iter(|| margins(black_box(&l4)).unwrap()));
    c.bench_function("stability_margins/10th-order", |b| {
        let ms_only = MarginOptions { peaks: MarginPeaks::Ms, ..Default::default() };
        b.iter(|| margins_opts(black_box(&l10), &ms_only).unwrap())
    });
    c.bench_function("margins/10th-order", |b| b.iter(|| margins(black_box(&l10)).unwrap()));
    c.bench_function("margins/paper-pid2-7th", |b| b.iter(|| margins(black_box(&lp)).unwrap()));
    c.bench_function("closed_loop/paper-pid2-7th", |b| b.iter(|| closed_loop(black_box(&lp)).unwrap()));
    c.bench_function("closed_loop/10th-order", |b| b.iter(|| closed_loop(black_box(&l10)).unwrap()));
    let t4 = stable_t(&l4, 4);
    let t6 = stable_t(&paper_pd2(), 6);
    let t8 = stable_t(&butter8(), 8);
    c.bench_function("step_info/4th-order", |b| b.iter(|| step_info(black_box(&t4)).unwrap()));
    c.bench_function("step_info/6th-order", |b| b.iter(|| step_info(black_box(&t6)).unwrap()));
    c.bench_function("step_info/8th-order", |b| b.iter(|| step_info(black_box(&t8)).unwrap()));
}

criterion_group!(benches, bench);
criterion_main!(benches);
