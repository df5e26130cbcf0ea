//! One predictor step, per method, at the operating point (8 goals, N = 20, K = 8,
//! d = 3) and SPD/SDD over goals, N and K. The intent_study binary reports the same figures
//! with its own harness into BENCHMARKS.md; this is the criterion cross-check.
//!
//! cargo bench -p shared-intent-bench --bench predictors

use std::sync::Arc;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use shared_intent::behavior::Gmr;
use shared_intent::eval::speed::{approach, goal_row, synthetic_params};
use shared_intent::intent::{build_predictor, Method, Posterior, PredictorConfig, Window};

fn model(k: usize) -> Arc<Gmr> {
    match Gmr::new(&synthetic_params(3, k, 7)) {
        Ok(g) => Arc::new(g),
        Err(e) => panic!("synthetic model: {e}"),
    }
}

fn bench_step(
    c: &mut Criterion,
    group: &str,
    id: String,
    m: Method,
    n: usize,
    goals: usize,
    k: usize,
) {
    let gmr = model(k);
    let goals = goal_row(goals);
    let cfg = PredictorConfig {
        window: n,
        ..Default::default()
    };
    let obs = approach(&gmr, goals[0], 400);
    let mut p = build_predictor(m, &cfg, gmr);
    p.set_goals(&goals);
    let mut w = Window::new(n);
    let mut out = Posterior::default();
    let mut i = 0usize;
    for _ in 0..2 * n {
        w.push(obs[i % obs.len()]);
        i += 1;
        p.step(&w, &mut out);
    }
    let mut g = c.benchmark_group(group);
    g.bench_function(BenchmarkId::from_parameter(id), |b| {
        b.iter(|| {
            w.push(obs[i % obs.len()]);
            i += 1;
            p.step(std::hint::black_box(&w), &mut out);
            std::hint::black_box(&out);
        })
    });
    g.finish();
}

fn headline(c: &mut Criterion) {
    for m in Method::ALL {
        bench_step(c, "step_8goals_n20_k8", m.to_string(), m, 20, 8, 8);
    }
}

fn growth(c: &mut Criterion) {
    for m in [Method::Spd, Method::Sdd] {
        for goals in [2, 4, 16] {
            bench_step(c, &format!("{m}_goals"), goals.to_string(), m, 20, goals, 8);
        }
        for n in [10, 40] {
            bench_step(c, &format!("{m}_window"), n.to_string(), m, n, 8, 8);
        }
        for k in [1, 4, 16] {
            bench_step(c, &format!("{m}_components"), k.to_string(), m, 20, 8, k);
        }
    }
}

criterion_group!(benches, headline, growth);
criterion_main!(benches);
