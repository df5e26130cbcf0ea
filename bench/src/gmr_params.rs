//! The synthetic model the f̂ benchmarks evaluate (shared by the criterion bench and the
//! CPU-time bin so both measure the same thing).

use shared_intent::behavior::{Component, SedsParams};

/// A deterministic K-component model: SPD covariances, stable A^k (A + Aᵀ ≺ 0).
pub fn params(k: usize, d: usize) -> SedsParams {
    let components = (0..k)
        .map(|i| {
            let t = i as f64;
            let mut sigma = vec![0.0; d * d];
            let mut a = vec![0.0; d * d];
            for r in 0..d {
                sigma[r * d + r] = 20.0 + 5.0 * ((t + r as f64) % 3.0);
                a[r * d + r] = -1.0 - 0.1 * t;
            }
            sigma[1] = 3.0;
            sigma[d] = 3.0;
            // Skew part: a rotation about z.
            a[1] = 0.5 + 0.05 * t;
            a[d] = -(0.5 + 0.05 * t);
            Component {
                prior: 1.0 / k as f64,
                mu_x: (0..d).map(|r| 10.0 * (t - 3.5) + r as f64).collect(),
                sigma_x: sigma,
                a,
            }
        })
        .collect();
    SedsParams { dim: d, components }
}
