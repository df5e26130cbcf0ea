//! Gaussian mixture regression f̂(ξ) = Σ_k h_k(ξ) A^k ξ (paper eq. 4, with b^k = 0 because the
//! target is the origin), precomputed for the hot path.
//!
//! SPD, SDD and the planner evaluate f̂ thousands of times a second, so [`Gmr::velocity`]
//! does no allocation, no matrix inversion and no branching on the dimension: every
//! component stores the inverse Cholesky factor of Σ_ξ^k and its log-normaliser once, and
//! 2-D models are embedded in 3-D with the unused axis masked out.

use glam::DVec3;
use nalgebra::{DMatrix, DVector};

use super::params::{Component, SedsParams, MAX_COMPONENTS};
use super::BehaviorError;

#[derive(Debug, Clone, Copy)]
struct PrecomputedComponent {
    mean: DVec3,
    /// Rows of L⁻¹ (lower triangular) where Σ_ξ = L Lᵀ; z = L⁻¹(ξ − μ) gives the Mahalanobis norm.
    inv_chol: [DVec3; 3],
    /// ln π_k − ½ ln |Σ_ξ^k| (the (2π)^{d/2} factor is common to all components and cancels).
    log_weight: f64,
    /// Rows of A^k.
    a_rows: [DVec3; 3],
}

/// A ready-to-evaluate stable dynamical system with its attractor at the origin.
#[derive(Debug, Clone)]
pub struct Gmr {
    dim: usize,
    mask: DVec3,
    count: usize,
    components: [PrecomputedComponent; MAX_COMPONENTS],
}

impl Gmr {
    /// Precomputes the evaluator; fails when a covariance is not positive definite or the
    /// parameters are otherwise unusable, so a bad model never reaches the hot path.
    pub fn new(params: &SedsParams) -> Result<Self, BehaviorError> {
        params.validate()?;
        let d = params.dim;
        let zero = PrecomputedComponent {
            mean: DVec3::ZERO,
            inv_chol: [DVec3::X, DVec3::Y, DVec3::Z],
            log_weight: f64::NEG_INFINITY,
            a_rows: [DVec3::ZERO; 3],
        };
        let mut components = [zero; MAX_COMPONENTS];
        for (k, c) in params.components.iter().enumerate() {
            components[k] = precompute(k, d, c)?;
        }
        let mask = if d == 2 {
            DVec3::new(1.0, 1.0, 0.0)
        } else {
            DVec3::ONE
        };
        Ok(Self {
            dim: d,
            mask,
            count: params.components.len(),
            components,
        })
    }

    /// The dimension of the state space (2 or 3).
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The number of mixture components K.
    pub fn components(&self) -> usize {
        self.count
    }

    /// f̂(ξ) for a model whose target is the origin. For 2-D models the z input is ignored and
    /// the z output is zero.
    #[inline]
    pub fn velocity(&self, xi: DVec3) -> DVec3 {
        let x = xi * self.mask;
        let mut log_h = [0.0f64; MAX_COMPONENTS];
        let mut max_log = f64::NEG_INFINITY;
        for (k, c) in self.components[..self.count].iter().enumerate() {
            let diff = x - c.mean;
            let z = DVec3::new(
                c.inv_chol[0].dot(diff),
                c.inv_chol[1].dot(diff),
                c.inv_chol[2].dot(diff),
            );
            let l = c.log_weight - 0.5 * z.length_squared();
            log_h[k] = l;
            if l > max_log {
                max_log = l;
            }
        }
        if !max_log.is_finite() {
            return DVec3::ZERO;
        }
        let mut total = 0.0;
        let mut acc = DVec3::ZERO;
        for (k, c) in self.components[..self.count].iter().enumerate() {
            let dl = log_h[k] - max_log;
            // Weights below e^-40 ≈ 4e-18 of the largest cannot change the weighted mean in
            // f64; skipping their exp is most of the cost away from a component.
            if dl < -40.0 {
                continue;
            }
            let h = dl.exp();
            total += h;
            acc += h * DVec3::new(c.a_rows[0].dot(x), c.a_rows[1].dot(x), c.a_rows[2].dot(x));
        }
        acc / total
    }

    /// f̂(ξ − G): the model translated so that its attractor is `goal` (paper eq. 11).
    #[inline]
    pub fn velocity_towards(&self, xi: DVec3, goal: DVec3) -> DVec3 {
        self.velocity(xi - goal)
    }
}

fn precompute(k: usize, d: usize, c: &Component) -> Result<PrecomputedComponent, BehaviorError> {
    let sigma = DMatrix::from_row_slice(d, d, &c.sigma_x);
    let chol = sigma
        .clone()
        .cholesky()
        .ok_or_else(|| BehaviorError::InvalidModel {
            field: format!("components[{k}].sigma_x"),
            reason: "covariance is not positive definite".into(),
        })?;
    let l = chol.l();
    let l_inv = l
        .clone()
        .try_inverse()
        .ok_or_else(|| BehaviorError::InvalidModel {
            field: format!("components[{k}].sigma_x"),
            reason: "covariance is singular".into(),
        })?;
    let log_det: f64 = (0..d).map(|i| 2.0 * l[(i, i)].ln()).sum();
    let mut inv_chol = [DVec3::X, DVec3::Y, DVec3::Z];
    let mut a_rows = [DVec3::ZERO; 3];
    for i in 0..d {
        let mut row = DVec3::ZERO;
        let mut a_row = DVec3::ZERO;
        for j in 0..d {
            row[j] = l_inv[(i, j)];
            a_row[j] = c.a[i * d + j];
        }
        inv_chol[i] = row;
        a_rows[i] = a_row;
    }
    if d == 2 {
        // The unused axis contributes z = 0 because the input is masked; keep a unit row.
        inv_chol[2] = DVec3::ZERO;
    }
    let mean = DVector::from_column_slice(&c.mu_x);
    let mut mean3 = DVec3::ZERO;
    for i in 0..d {
        mean3[i] = mean[i];
    }
    Ok(PrecomputedComponent {
        mean: mean3,
        inv_chol,
        log_weight: c.prior.ln() - 0.5 * log_det,
        a_rows,
    })
}
