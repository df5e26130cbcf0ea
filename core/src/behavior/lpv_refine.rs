//! Physically-consistent refinement of the LPV-DS scheduling GMM: EM on the joint model
//! p(ξ, ξ̇) = Σ_k π_k N(ξ; μ_k, Σ_k) N(ξ̇; A^k ξ, σ_k² I) with the A^k held fixed in the
//! E-step.
//!
//! Why: the GMM that EM fits on positions (plus the velocity direction) places components
//! where the samples are dense, not where one linear system A^k ξ explains the motion. The
//! paper's physically-consistent GMM (Figueroa & Billard, CoRL 2018) fixes that with a
//! prior that groups samples of similar velocity; here the same aim is reached by asking
//! each component to explain the velocities of the samples it owns. The E-step weighs a
//! sample's position likelihood by how well each component's dynamics predict its velocity,
//! the M-step moves μ_k, Σ_k, π_k to the samples each system fits, and the A^k are then
//! re-fitted under the Lyapunov parameterisation (stable by construction, so every round
//! yields a stable model). Its GMR is still Σ_k γ_k(ξ) A^k ξ with γ_k from the position
//! marginal, so rollouts and predictors take the result unchanged.

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

use super::gmm::Gmm;
use super::linalg;
use super::BehaviorError;

/// Smallest per-component velocity variance σ_k² (normalised units, where the RMS speed is
/// one): a component that fits its few samples almost exactly must not take every sample
/// with near-certainty.
const MIN_VARIANCE: f64 = 1e-4;

/// ln π_k + ln N(ξ_i; μ_k, Σ_k) up to a constant common to all k, row-major n × K.
pub(super) fn position_log_terms(g: &Gmm, x: &[f64], d: usize) -> Result<Vec<f64>, BehaviorError> {
    let k = g.priors.len();
    let n = x.len() / d;
    let mut factors = Vec::with_capacity(k);
    for c in 0..k {
        let l = linalg::cholesky(&g.covs[c], d).ok_or_else(|| BehaviorError::Learning {
            reason: format!("the position covariance of component {c} is not positive definite"),
        })?;
        let log_w = g.priors[c].ln() - 0.5 * linalg::log_det_from_cholesky(&l, d);
        factors.push((linalg::lower_inverse(&l, d), log_w));
    }
    let mut out = vec![0.0; n * k];
    for i in 0..n {
        let xi = &x[i * d..(i + 1) * d];
        for (c, (inv, log_w)) in factors.iter().enumerate() {
            let mut m2 = 0.0;
            for r in 0..d {
                let z: f64 = (0..=r)
                    .map(|j| inv[r * d + j] * (xi[j] - g.means[c][j]))
                    .sum();
                m2 += z * z;
            }
            out[i * k + c] = log_w - 0.5 * m2;
        }
    }
    Ok(out)
}

/// Turns each row of log terms into weights summing to one (log-sum-exp), in place.
pub(super) fn normalise_rows(logs: &mut [f64], k: usize) {
    for row in logs.chunks_mut(k) {
        let max = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut sum = 0.0;
        for v in row.iter_mut() {
            *v = (*v - max).exp();
            sum += *v;
        }
        row.iter_mut().for_each(|v| *v /= sum);
    }
}

/// The joint responsibilities h_ik ∝ π_k N(ξ_i; μ_k, Σ_k) N(ξ̇_i; A^k ξ_i, σ_k² I), where
/// σ_k² is the mean squared residual of component k under the previous weights `prev`
/// (n × K); rows sum to one.
pub(super) fn joint_responsibilities(
    g: &Gmm,
    a: &[DMatrix<f64>],
    prev: &[f64],
    x: &[f64],
    v: &[f64],
    d: usize,
) -> Result<Vec<f64>, BehaviorError> {
    let k = g.priors.len();
    let n = x.len() / d;
    let mut residual = vec![0.0; n * k];
    for i in 0..n {
        for c in 0..k {
            let mut r2 = 0.0;
            for r in 0..d {
                let pred: f64 = (0..d).map(|j| a[c][(r, j)] * x[i * d + j]).sum();
                let e = pred - v[i * d + r];
                r2 += e * e;
            }
            residual[i * k + c] = r2;
        }
    }
    let variance: Vec<f64> = (0..k)
        .map(|c| {
            let (mut num, mut den) = (0.0, 0.0);
            for i in 0..n {
                num += prev[i * k + c] * residual[i * k + c];
                den += prev[i * k + c];
            }
            (num / (d as f64 * den.max(f64::MIN_POSITIVE))).max(MIN_VARIANCE)
        })
        .collect();
    let mut logs = position_log_terms(g, x, d)?;
    for i in 0..n {
        for c in 0..k {
            logs[i * k + c] +=
                -0.5 * d as f64 * variance[c].ln() - residual[i * k + c] / (2.0 * variance[c]);
        }
    }
    if logs.iter().any(|l| l.is_nan()) {
        return Err(BehaviorError::Learning {
            reason: "the joint responsibilities of the LPV-DS refinement became NaN".into(),
        });
    }
    normalise_rows(&mut logs, k);
    Ok(logs)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two components with the same position Gaussian but different dynamics: each sample
    /// must go to the component whose A^k predicts its velocity.
    #[test]
    fn samples_go_to_the_component_whose_dynamics_explain_them() {
        let g = Gmm {
            dim: 2,
            priors: vec![0.5, 0.5],
            means: vec![vec![0.0, 0.0]; 2],
            covs: vec![vec![1.0, 0.0, 0.0, 1.0]; 2],
        };
        let a = vec![
            DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -1.0]),
            DMatrix::from_row_slice(2, 2, &[-1.0, 2.0, -2.0, -1.0]),
        ];
        let x = [0.5, 0.2, -0.3, 0.4];
        // Sample 0 follows A^0, sample 1 follows A^1.
        let v = [-0.5, -0.2, -0.3 * -1.0 + 0.8, 0.6 - 0.4];
        let prev = [0.5; 4];
        let h = joint_responsibilities(&g, &a, &prev, &x, &v, 2).unwrap();
        assert!(h[0] > 0.8 && h[3] > 0.8, "{h:?}");
        for row in h.chunks(2) {
            assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
        // Same input, same output: no randomness.
        assert_eq!(h, joint_responsibilities(&g, &a, &prev, &x, &v, 2).unwrap());
    }
}
