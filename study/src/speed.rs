//! Workloads for timing the predictors: synthetic stable models of any K and dimension, a
//! goal set of any size, and an approach trajectory to step through, so that the cost of a
//! step can be measured as a function of goals, N and K.

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::behavior::{Component, Gmr, SedsParams};
use crate::intent::{build_predictor, Method, Observation, Posterior, PredictorConfig, Window};

/// A stable K-component model in d dimensions: every A^k is −g·I plus a random rotation
/// (A + Aᵀ = −2g·I ≺ 0), means spread over a 0.6-unit box in front of the target.
pub fn synthetic_params(dim: usize, k: usize, seed: u64) -> SedsParams {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let components = (0..k.max(1))
        .map(|_| {
            let g = rng.gen_range(1.5..4.0);
            let mut a = vec![0.0; dim * dim];
            for i in 0..dim {
                a[i * dim + i] = -g;
                for j in (i + 1)..dim {
                    let w = rng.gen_range(-1.5..1.5);
                    a[i * dim + j] = -w;
                    a[j * dim + i] = w;
                }
            }
            let mut sigma = vec![0.0; dim * dim];
            for i in 0..dim {
                let s: f64 = rng.gen_range(0.05..0.25);
                sigma[i * dim + i] = s * s;
            }
            let mu = (0..dim).map(|_| rng.gen_range(-0.3..0.3)).collect();
            Component {
                prior: 1.0 / k.max(1) as f64,
                mu_x: mu,
                sigma_x: sigma,
                a,
            }
        })
        .collect();
    SedsParams { dim, components }
}

/// `n` goals on a 0.15-unit grid in the plane y = 0.3, centred on x = 0.
pub fn goal_row(n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| DVec3::new((i as f64 - (n as f64 - 1.0) / 2.0) * 0.15, 0.3, 0.1))
        .collect()
}

/// An approach of `len` observations at 50 Hz towards `goal` under `gmr`, with a wobble so
/// that no two steps are alike.
pub fn approach(gmr: &Gmr, goal: DVec3, len: usize) -> Vec<Observation> {
    let mut x = DVec3::new(-0.2, -0.4, 0.0);
    (0..len)
        .map(|i| {
            let t = i as f64 * 0.02;
            let wobble = DVec3::new((7.0 * t).sin(), (5.0 * t).cos(), 0.0) * 0.05;
            let v = gmr.velocity_towards(x, goal) + wobble;
            let o = Observation {
                seq: i as u64,
                time: t,
                position: x,
                velocity: v,
            };
            x += v * 0.02;
            o
        })
        .collect()
}

/// Per-step time of one predictor, nanoseconds: the median and the 99th percentile of the
/// means of `batches` batches of `batch` steps each (sliding along a long approach, so the
/// caches do what they do in use).
#[derive(Debug, Clone, Copy)]
pub struct StepTiming {
    pub median_ns: f64,
    pub p99_ns: f64,
}

pub fn time_step(
    method: Method,
    cfg: &PredictorConfig,
    gmr: Arc<Gmr>,
    goals: &[DVec3],
    batches: usize,
    batch: usize,
) -> StepTiming {
    let obs = approach(&gmr, goals[0], 400);
    let mut p = build_predictor(method, cfg, gmr);
    p.set_goals(goals);
    let mut w = Window::new(cfg.window);
    let mut out = Posterior::default();
    let mut i = 0usize;
    let mut step = |w: &mut Window, out: &mut Posterior| {
        w.push(obs[i % obs.len()]);
        i += 1;
        p.step(std::hint::black_box(w), out);
        std::hint::black_box(&*out);
    };
    for _ in 0..(cfg.window * 2).max(50) {
        step(&mut w, &mut out);
    }
    let mut means: Vec<f64> = (0..batches.max(1))
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..batch.max(1) {
                step(&mut w, &mut out);
            }
            t0.elapsed().as_nanos() as f64 / batch.max(1) as f64
        })
        .collect();
    means.sort_by(f64::total_cmp);
    let q = |f: f64| means[((means.len() - 1) as f64 * f).round() as usize];
    StepTiming {
        median_ns: q(0.5),
        p99_ns: q(0.99),
    }
}
