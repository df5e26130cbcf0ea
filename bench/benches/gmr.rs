//! One evaluation of f̂ (GMR, paper eq. 4) for K = 8, d = 3 — the kernel SPD, SDD and the
//! planner call thousands of times a second — plus a 2-D model and a 500-step rollout.
//!
//! `cargo bench -p shared-intent-bench --bench gmr`

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use glam::DVec3;
use shared_intent::behavior::{Gmr, RolloutOptions};

use shared_intent_bench::gmr_params::params;

fn bench(c: &mut Criterion) {
    let p3 = params(8, 3);
    assert!(p3.max_sym_eig() < 0.0);
    let g3 = Gmr::new(&p3).expect("valid parameters");
    let x3 = DVec3::new(12.0, -7.0, 3.0);
    c.bench_function("gmr_velocity_k8_d3", |b| {
        b.iter(|| g3.velocity(black_box(x3)))
    });
    let g2 = Gmr::new(&params(8, 2)).expect("valid parameters");
    c.bench_function("gmr_velocity_k8_d2", |b| {
        b.iter(|| g2.velocity(black_box(x3)))
    });
    let opts = RolloutOptions {
        dt: 0.01,
        tolerance: 0.0,
        max_steps: 500,
    };
    let mut out = Vec::with_capacity(opts.max_steps + 1);
    c.bench_function("gmr_rollout_500_steps_k8_d3", |b| {
        b.iter(|| g3.rollout_into(black_box(x3), DVec3::ZERO, &[], &opts, &mut out))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
