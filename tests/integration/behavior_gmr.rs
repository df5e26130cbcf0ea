//! The precomputed evaluator against a direct evaluation of GMR (paper eq. 4) with
//! general-purpose matrices, near and far from the components, in 2-D and 3-D.

use glam::DVec3;
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use shared_intent::behavior::{Component, Gmr, SedsParams};

fn random_params(d: usize, k: usize, rng: &mut impl Rng) -> SedsParams {
    let mut priors: Vec<f64> = (0..k).map(|_| rng.gen_range(0.1..1.0)).collect();
    let s: f64 = priors.iter().sum();
    priors.iter_mut().for_each(|p| *p /= s);
    let components = priors
        .into_iter()
        .map(|prior| {
            let l = DMatrix::from_fn(d, d, |i, j| {
                if i == j {
                    rng.gen_range(1.0..6.0)
                } else if i > j {
                    rng.gen_range(-2.0..2.0)
                } else {
                    0.0
                }
            });
            let sigma = &l * l.transpose();
            let m = DMatrix::from_fn(d, d, |_, _| rng.gen_range(-1.0..1.0));
            let w = DMatrix::from_fn(d, d, |_, _| rng.gen_range(-1.0..1.0));
            let a = (&w - w.transpose()) * 0.5 - &m * m.transpose() - DMatrix::identity(d, d) * 0.1;
            let flat = |x: &DMatrix<f64>| (0..d * d).map(|i| x[(i / d, i % d)]).collect();
            Component {
                prior,
                mu_x: (0..d).map(|_| rng.gen_range(-30.0..30.0)).collect(),
                sigma_x: flat(&sigma),
                a: flat(&a),
            }
        })
        .collect();
    SedsParams { dim: d, components }
}

/// Σ_k h_k(x) A^k x with h_k ∝ π_k N(x; μ_k, Σ_k), in log space for far points.
fn reference(p: &SedsParams, x: &[f64]) -> Vec<f64> {
    let d = p.dim;
    let xv = DVector::from_column_slice(x);
    let logs: Vec<f64> = p
        .components
        .iter()
        .map(|c| {
            let s = DMatrix::from_row_slice(d, d, &c.sigma_x);
            let r = &xv - DVector::from_column_slice(&c.mu_x);
            let q = (r.transpose() * s.clone().try_inverse().unwrap() * &r)[(0, 0)];
            c.prior.ln() - 0.5 * s.determinant().ln() - 0.5 * q
        })
        .collect();
    let max = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let h: Vec<f64> = logs.iter().map(|l| (l - max).exp()).collect();
    let total: f64 = h.iter().sum();
    let mut f = DVector::zeros(d);
    for (c, hk) in p.components.iter().zip(&h) {
        f += DMatrix::from_row_slice(d, d, &c.a) * &xv * (*hk / total);
    }
    f.iter().copied().collect()
}

#[test]
fn matches_direct_gmr_near_and_far() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for &(d, k) in &[(2, 1), (2, 5), (3, 8), (3, 16)] {
        let p = random_params(d, k, &mut rng);
        let g = Gmr::new(&p).unwrap();
        for scale in [1.0, 10.0, 200.0] {
            for _ in 0..50 {
                let x: Vec<f64> = (0..d).map(|_| scale * rng.gen_range(-40.0..40.0)).collect();
                let want = reference(&p, &x);
                let got = g.velocity(DVec3::new(x[0], x[1], if d == 3 { x[2] } else { 0.0 }));
                let norm = want.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-9);
                for i in 0..d {
                    assert!(
                        (got[i] - want[i]).abs() <= 1e-9 * norm,
                        "d={d} k={k} x={x:?}: {got} vs {want:?}"
                    );
                }
                if d == 2 {
                    assert_eq!(got.z, 0.0);
                }
            }
        }
    }
}

#[test]
fn zero_at_the_target_and_towards_a_goal() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let p = random_params(3, 4, &mut rng);
    let g = Gmr::new(&p).unwrap();
    assert_eq!(g.velocity(DVec3::ZERO), DVec3::ZERO);
    let goal = DVec3::new(5.0, -2.0, 1.0);
    let x = DVec3::new(9.0, 3.0, -4.0);
    assert_eq!(g.velocity_towards(x, goal), g.velocity(x - goal));
}
