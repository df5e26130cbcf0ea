//! Gaussian mixture regression f̂(ξ) = Σ_k h_k(ξ) A^k ξ (paper eq. 4, with b^k = 0 because the
//! target is the origin), precomputed for the hot path.
//!
//! SPD, SDD and the planner evaluate f̂ thousands of times a second, so [`Gmr::velocity`]
//! does no allocation, no matrix inversion and no branching on the dimension: every
//! component stores the inverse Cholesky factor of Σ_ξ^k and its log-normaliser once, and
//! 2-D models are embedded in 3-D with the unused axis masked out.

use glam::DVec3;
use nalgebra::{DMatrix, DVector};

use super::fast_exp::{exp_weight, EXP_WEIGHT_MIN};
use super::lanes::{Lanes, LANES};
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
    /// the z output is zero. The same arithmetic as [`Gmr::velocity_lanes`], lane 0 of it.
    #[inline]
    pub fn velocity(&self, xi: DVec3) -> DVec3 {
        self.velocity_lanes(&Lanes::splat(xi)).get(0)
    }

    /// f̂ at [`LANES`] points at once (structure of arrays, every lane the same operations,
    /// so the loops below compile to vector instructions). The hot path: SPD rolls out
    /// towards several goals in step, one lane per goal.
    ///
    /// Per lane: ln h_k = ln π_k − ½ ln|Σ_k| − ½ |L_k⁻¹(ξ − μ_k)|², normalised by the largest,
    /// weights below e^-40 ≈ 4e-18 of the largest cut to zero (they cannot change the
    /// weighted mean in f64), e^x by [`exp_weight`]. A lane whose every ln h_k is −∞ or NaN
    /// gives zero; a NaN input gives NaN.
    #[inline]
    pub fn velocity_lanes(&self, xi: &Lanes) -> Lanes {
        let mut x = *xi;
        for l in 0..LANES {
            x.x[l] *= self.mask.x;
            x.y[l] *= self.mask.y;
            x.z[l] *= self.mask.z;
        }
        let comps = &self.components[..self.count];
        let mut log_h = [[0.0f64; LANES]; MAX_COMPONENTS];
        let mut max_log = [f64::NEG_INFINITY; LANES];
        for (c, lh) in comps.iter().zip(log_h.iter_mut()) {
            let [r0, r1, r2] = c.inv_chol;
            for l in 0..LANES {
                let dx = x.x[l] - c.mean.x;
                let dy = x.y[l] - c.mean.y;
                let dz = x.z[l] - c.mean.z;
                let z0 = r0.x * dx + r0.y * dy + r0.z * dz;
                let z1 = r1.x * dx + r1.y * dy + r1.z * dz;
                let z2 = r2.x * dx + r2.y * dy + r2.z * dz;
                let v = c.log_weight - 0.5 * (z0 * z0 + z1 * z1 + z2 * z2);
                lh[l] = v;
                max_log[l] = if v > max_log[l] { v } else { max_log[l] };
            }
        }
        let mut total = [0.0f64; LANES];
        let mut acc = Lanes::default();
        for (c, lh) in comps.iter().zip(log_h.iter()) {
            let [a0, a1, a2] = c.a_rows;
            for l in 0..LANES {
                let dl = lh[l] - max_log[l];
                let e = exp_weight(if dl < EXP_WEIGHT_MIN { 0.0 } else { dl });
                let h = if dl < EXP_WEIGHT_MIN { 0.0 } else { e };
                total[l] += h;
                acc.x[l] += h * (a0.x * x.x[l] + a0.y * x.y[l] + a0.z * x.z[l]);
                acc.y[l] += h * (a1.x * x.x[l] + a1.y * x.y[l] + a1.z * x.z[l]);
                acc.z[l] += h * (a2.x * x.x[l] + a2.y * x.y[l] + a2.z * x.z[l]);
            }
        }
        for l in 0..LANES {
            let ok = max_log[l].is_finite();
            acc.x[l] = if ok { acc.x[l] / total[l] } else { 0.0 };
            acc.y[l] = if ok { acc.y[l] / total[l] } else { 0.0 };
            acc.z[l] = if ok { acc.z[l] / total[l] } else { 0.0 };
        }
        acc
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
