//! Criterion bench of the complete certified design (`design::run`, default
//! structure and search settings, swarm on all cores): the paper's arm at
//! k = 31 alone (`models = ModelSetSpec::default()`) and over the six
//! stiffness values (`DesignFile::paper_six_k()`). One run takes seconds, so
//! sample_size(10).
//!
//! cargo bench -p design --bench design_time

use criterion::{criterion_group, criterion_main, Criterion};
use design::config::DesignFile;
use design::model_set::ModelSetSpec;
use std::hint::black_box;
use std::time::Duration;

fn design_time(cr: &mut Criterion) {
    let mut g = cr.benchmark_group("design");
    g.sample_size(10).warm_up_time(Duration::from_millis(100)).measurement_time(Duration::from_secs(20));
    let mut k31 = DesignFile::paper_six_k();
    k31.models = ModelSetSpec::default();
    g.bench_function("k31", |b| b.iter(|| black_box(design::run(&k31).unwrap())));
    let six = DesignFile::paper_six_k();
    g.bench_function("six_k", |b| b.iter(|| black_box(design::run(&six).unwrap())));
    g.finish();
}

criterion_group!(benches, design_time);
criterion_main!(benches);
