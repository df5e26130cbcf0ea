//! Gaussian mixture regression f̂(ξ) = Σ_k h_k(ξ) A^k ξ (paper eq. 4, with b^k = 0 because the
//! target is the origin), precomputed for the hot path.
//!
//! SPD, SDD and the planner evaluate f̂ thousands of times a second, so [`Gmr::velocity`]
//! does no allocation, no matrix inversion and no branching on the dimension: every
//! component stores the inverse Cholesky factor of Σ_ξ^k and its log-normaliser once, and
//! 2-D models are embedded in 3-D with the unused axis masked out.

use glam::DVec3;
use nalgebra::{DMatrix, DVector};

use bytemuck::cast;
use wide::{u64x4, CmpGe};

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

/// 1.5 · 2⁵²: adding it rounds to an integer held in the low mantissa bits.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// ln 2 split (fdlibm): the high part has 32 significant bits, so n · LN2_HI is exact.
const LN2_HI: f64 = f64::from_bits(0x3fe62e42fee00000); // 6.93147180369123816490e-01
const LN2_LO: f64 = f64::from_bits(0x3dea39ef35793c76); // 1.90821492927058770002e-10
/// 1/k! for k = 12 down to 2 (Horner order).
const INV_FACT: [f64; 11] = [
    1.0 / 479_001_600.0,
    1.0 / 39_916_800.0,
    1.0 / 3_628_800.0,
    1.0 / 362_880.0,
    1.0 / 40_320.0,
    1.0 / 5_040.0,
    1.0 / 720.0,
    1.0 / 120.0,
    1.0 / 24.0,
    1.0 / 6.0,
    1.0 / 2.0,
];

/// e^x for x ∈ [[`WEIGHT_CUT`], 0], the only arguments GMR's weights need, on four lanes.
/// `wide::f64x4::exp` is the same algorithm plus overflow and non-finite handling that
/// cannot arise here and costs a third of its instructions on SSE2, so it is spelled out:
/// Cody–Waite reduction x = n ln 2 + r with |r| ≤ ½ ln 2, then the Taylor polynomial of e^r
/// to degree 12, whose truncation error |r|¹³/13! < 1.7e-16 is below one ulp; the result
/// is within a few ulp of the library `exp` (tested below), far inside the 1e-9 agreement
/// the numpy reference test asserts.
#[inline(always)]
fn exp_weights(x: f64x4) -> f64x4 {
    let t = x * f64x4::splat(std::f64::consts::LOG2_E) + f64x4::splat(ROUND);
    let n = t - f64x4::splat(ROUND);
    let r = (x - n * f64x4::splat(LN2_HI)) - n * f64x4::splat(LN2_LO);
    let mut p = f64x4::splat(INV_FACT[0]);
    for c in &INV_FACT[1..] {
        p = p * r + f64x4::splat(*c);
    }
    p = p * r + f64x4::ONE;
    p = p * r + f64x4::ONE;
    // 2ⁿ: t's bits are ROUND's plus n, and ROUND's bits shifted by 52 vanish, so shifting
    // t's bits plus the exponent bias gives the exponent field of 2ⁿ.
    let bits: u64x4 = cast(t);
    let scale: f64x4 = cast((bits + u64x4::splat(1023)) << 52);
    p * scale
}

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
        let [v] = self.velocity_blocks(&[*xi]);
        v
    }

    /// [`Gmr::velocity_lanes`] for `B` blocks of lanes, their operations interleaved: one
    /// evaluation is a long dependency chain (weights → max → e^x → sums → divide), and a
    /// rollout's next step waits for it, so two independent blocks in one loop keep the
    /// processor busy where one leaves it waiting. Every lane is the same arithmetic as
    /// `velocity_lanes`.
    #[inline]
    pub fn velocity_blocks<const B: usize>(&self, xi: &[Lanes; B]) -> [Lanes; B] {
        let mask = [self.mask.x, self.mask.y, self.mask.z].map(f64x4::splat);
        let p = xi.map(|v| [v.x * mask[0], v.y * mask[1], v.z * mask[2]]);
        let comps = &self.lanes[..self.count];
        let half = f64x4::splat(0.5);
        let mut log_h = [[f64x4::ZERO; B]; MAX_COMPONENTS];
        let mut max_log = [f64x4::splat(f64::NEG_INFINITY); B];
        for (c, lh) in comps.iter().zip(log_h.iter_mut()) {
            let [r0, r1, r2] = &c.inv_chol;
            for b in 0..B {
                let dx = p[b][0] - c.mean[0];
                let dy = p[b][1] - c.mean[1];
                let dz = p[b][2] - c.mean[2];
                let z0 = r0[0] * dx + r0[1] * dy + r0[2] * dz;
                let z1 = r1[0] * dx + r1[1] * dy + r1[2] * dz;
                let z2 = r2[0] * dx + r2[1] * dy + r2[2] * dz;
                let v = c.log_weight - half * (z0 * z0 + z1 * z1 + z2 * z2);
                lh[b] = v;
                // maxpd: `v > max_log ? v : max_log`, so a NaN ln h_k is passed over.
                max_log[b] = v.fast_max(max_log[b]);
            }
        }
        let cut = f64x4::splat(WEIGHT_CUT);
        let mut total = [f64x4::ZERO; B];
        let mut acc = [[f64x4::ZERO; 3]; B];
        for (c, lh) in comps.iter().zip(log_h.iter()) {
            let mut dl = [f64x4::ZERO; B];
            let mut keep = [f64x4::ZERO; B];
            let mut any = false;
            for b in 0..B {
                dl[b] = lh[b] - max_log[b];
                keep[b] = dl[b].cmp_ge(cut);
                any |= keep[b].any();
            }
            // A component far from all the points (the usual case for most of them) costs
            // no exp at all, as in a one-point loop that skips it.
            if !any {
                continue;
            }
            let [a0, a1, a2] = &c.a_rows;
            for b in 0..B {
                // The exp runs on every lane, so a cut lane's argument is clamped into range.
                let h = keep[b].blend(exp_weights(dl[b].fast_max(cut)), f64x4::ZERO);
                let [x, y, z] = p[b];
                total[b] += h;
                acc[b][0] += h * (a0[0] * x + a0[1] * y + a0[2] * z);
                acc[b][1] += h * (a1[0] * x + a1[1] * y + a1[2] * z);
                acc[b][2] += h * (a2[0] * x + a2[1] * y + a2[2] * z);
            }
        }
        std::array::from_fn(|b| {
            let ok = max_log[b].is_finite();
            Lanes {
                x: ok.blend(acc[b][0] / total[b], f64x4::ZERO),
                y: ok.blend(acc[b][1] / total[b], f64x4::ZERO),
                z: ok.blend(acc[b][2] / total[b], f64x4::ZERO),
            }
        })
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

    /// The lane e^x agrees with the library's over the whole range the weights use.
    #[test]
    fn lane_exp_is_within_a_few_ulp_of_the_library_exp() {
        let steps = 400_000;
        let mut worst = 0.0f64;
        for i in 0..=steps {
            let x = WEIGHT_CUT * i as f64 / steps as f64;
            let fast = exp_weights(f64x4::from([x, 0.5 * x, x, 0.0]));
            assert_eq!(fast.as_array_ref()[3], 1.0);
            for (v, e) in fast.as_array_ref()[..2]
                .iter()
                .zip([x.exp(), (0.5 * x).exp()])
            {
                worst = worst.max(((v - e) / e).abs());
            }
        }
        // Both are within an ulp or so of e^x; 4 ulp (≈ 8.9e-16) bounds their difference.
        assert!(
            worst <= 4.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
    }

    /// Lanes are independent: each equals the point evaluated alone, whatever its
    /// neighbours (near, far, non-finite).
    #[test]
    fn lanes_equal_single_points() {
        let p = SedsParams {
            dim: 3,
            components: (0..4)
                .map(|k| Component {
                    prior: 0.25,
                    mu_x: vec![10.0 * k as f64, 1.0, -2.0],
                    sigma_x: vec![4.0, 1.0, 0.0, 1.0, 3.0, 0.0, 0.0, 0.0, 2.0],
                    a: vec![-1.0, 0.5, 0.0, -0.5, -1.0, 0.0, 0.0, 0.0, -2.0],
                })
                .collect(),
        };
        let g = Gmr::new(&p).unwrap_or_else(|e| panic!("{e}"));
        let pts = [
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(300.0, -200.0, 5.0),
            DVec3::new(f64::NAN, 0.0, 0.0),
            DVec3::new(25.0, 1.0, -2.0),
        ];
        let mut lanes = Lanes::default();
        for (l, p) in pts.iter().enumerate() {
            lanes.set(l, *p);
        }
        let v = g.velocity_lanes(&lanes);
        for (l, p) in pts.iter().enumerate() {
            assert_eq!(v.get(l), g.velocity(*p), "lane {l}");
        }
        assert_eq!(v.get(2), DVec3::ZERO);
        assert!(v.get(0).length() > 0.0 && v.get(1).is_finite());
    }
}
