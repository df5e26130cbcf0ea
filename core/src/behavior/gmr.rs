//! Gaussian mixture regression f̂(ξ) = Σ_k h_k(ξ) A^k ξ (paper eq. 4, with b^k = 0 because the
//! target is the origin), precomputed for the hot path.
//!
//! SPD, SDD and the planner evaluate f̂ thousands of times a second, so [`Gmr::velocity`]
//! does no allocation, no matrix inversion and no branching on the dimension: every
//! component stores the inverse Cholesky factor of Σ_ξ^k and its log-normaliser once, and
//! 2-D models are embedded in 3-D with the unused axis masked out.

use glam::DVec3;
use nalgebra::{DMatrix, DVector};

use wide::{CmpGe, CmpGt};

use super::lanes::{f64x4, Lanes};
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

/// ln of the smallest weight relative to the largest that [`Gmr::velocity_lanes`] keeps.
const WEIGHT_CUT: f64 = -40.0;

/// A [`PrecomputedComponent`] with every coefficient broadcast to all lanes, so the vector
/// loop loads them instead of shuffling scalars on every call.
#[derive(Debug, Clone, Copy)]
struct LaneComponent {
    mean: [f64x4; 3],
    inv_chol: [[f64x4; 3]; 3],
    log_weight: f64x4,
    a_rows: [[f64x4; 3]; 3],
}

impl From<&PrecomputedComponent> for LaneComponent {
    fn from(c: &PrecomputedComponent) -> Self {
        let v = |p: DVec3| [p.x, p.y, p.z].map(f64x4::splat);
        Self {
            mean: v(c.mean),
            inv_chol: c.inv_chol.map(v),
            log_weight: f64x4::splat(c.log_weight),
            a_rows: c.a_rows.map(v),
        }
    }
}

/// A ready-to-evaluate stable dynamical system with its attractor at the origin.
#[derive(Debug, Clone)]
pub struct Gmr {
    dim: usize,
    mask: DVec3,
    count: usize,
    lanes: [LaneComponent; MAX_COMPONENTS],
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
            lanes: components.each_ref().map(LaneComponent::from),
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

    /// f̂ at [`LANES`](super::lanes::LANES) points at once (structure of arrays, every lane the same vector
    /// operations). The hot path: SPD rolls out towards several goals in step, one lane per
    /// goal.
    ///
    /// Per lane: ln h_k = ln π_k − ½ ln|Σ_k| − ½ |L_k⁻¹(ξ − μ_k)|², normalised by the largest;
    /// weights below e^-40 ≈ 4e-18 of the largest are cut to zero (they cannot change the
    /// weighted mean in f64), the rest go through `wide`'s vector e^x (Cody–Waite reduction
    /// and a degree-13 polynomial, within an ulp or two of the library `exp`: tested below,
    /// far inside the numpy reference test's 1e-9). A lane whose every ln h_k is −∞ or NaN
    /// (a non-finite input) gives zero.
    #[inline]
    pub fn velocity_lanes(&self, xi: &Lanes) -> Lanes {
        let x = xi.x * f64x4::splat(self.mask.x);
        let y = xi.y * f64x4::splat(self.mask.y);
        let z = xi.z * f64x4::splat(self.mask.z);
        let comps = &self.lanes[..self.count];
        let half = f64x4::splat(0.5);
        let mut log_h = [f64x4::ZERO; MAX_COMPONENTS];
        let mut max_log = f64x4::splat(f64::NEG_INFINITY);
        for (c, lh) in comps.iter().zip(log_h.iter_mut()) {
            let dx = x - c.mean[0];
            let dy = y - c.mean[1];
            let dz = z - c.mean[2];
            let [r0, r1, r2] = &c.inv_chol;
            let z0 = r0[0] * dx + r0[1] * dy + r0[2] * dz;
            let z1 = r1[0] * dx + r1[1] * dy + r1[2] * dz;
            let z2 = r2[0] * dx + r2[1] * dy + r2[2] * dz;
            let v = c.log_weight - half * (z0 * z0 + z1 * z1 + z2 * z2);
            *lh = v;
            max_log = v.cmp_gt(max_log).blend(v, max_log);
        }
        let cut = f64x4::splat(WEIGHT_CUT);
        let mut total = f64x4::ZERO;
        let mut acc = Lanes::default();
        for (c, lh) in comps.iter().zip(log_h.iter()) {
            let dl = *lh - max_log;
            let h = dl.cmp_ge(cut).blend(dl.exp(), f64x4::ZERO);
            let [a0, a1, a2] = &c.a_rows;
            total += h;
            acc.x += h * (a0[0] * x + a0[1] * y + a0[2] * z);
            acc.y += h * (a1[0] * x + a1[1] * y + a1[2] * z);
            acc.z += h * (a2[0] * x + a2[1] * y + a2[2] * z);
        }
        let ok = max_log.is_finite();
        Lanes {
            x: ok.blend(acc.x / total, f64x4::ZERO),
            y: ok.blend(acc.y / total, f64x4::ZERO),
            z: ok.blend(acc.z / total, f64x4::ZERO),
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector e^x agrees with the library's over the whole range the weights use.
    #[test]
    fn vector_exp_is_within_two_ulp_of_the_library_exp() {
        let steps = 100_000;
        let mut worst = 0.0f64;
        for i in 0..=steps {
            let x = WEIGHT_CUT * i as f64 / steps as f64;
            let fast = f64x4::splat(x).exp().as_array_ref()[0];
            worst = worst.max(((fast - x.exp()) / x.exp()).abs());
        }
        assert!(
            worst <= 2.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
    }
}
