//! Gaussian mixture regression f̂(ξ) = Σ_k h_k(ξ) A^k ξ (paper eq. 4, with b^k = 0 because the
//! target is the origin), precomputed for the hot path.
//!
//! SPD, SDD and the planner evaluate f̂ thousands of times a second, so [`Gmr::velocity`]
//! does no allocation, no matrix inversion and no branching on the dimension: every
//! component stores the inverse Cholesky factor of Σ_ξ^k and its log-normaliser once, and
//! 2-D models are embedded in 3-D with the unused axis masked out.

use glam::DVec3;
use nalgebra::{DMatrix, DVector};

use super::lanes::{f64x4, Lanes};
use super::params::{Component, SedsParams, MAX_COMPONENTS};
use super::simd::{isa, Fma, Fused, Isa, Portable, Vector};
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
/// A general vector exp adds overflow and non-finite handling that cannot arise here and
/// costs a third of its instructions on SSE2, so it is spelled out: Cody–Waite reduction
/// x = n ln 2 + r with |r| ≤ ½ ln 2, then the Taylor polynomial of e^r to degree 12, whose
/// truncation error |r|¹³/13! < 1.7e-16 is below one ulp; the result is within a few ulp of
/// the library `exp` in both builds (tested below; the fused one rounds less), far inside
/// the 1e-9 agreement the numpy reference test asserts.
#[inline(always)]
fn exp_weights<F: Fma, V: Vector>(x: V) -> V {
    let t = x.mul_add::<F>(V::splat(std::f64::consts::LOG2_E), V::splat(ROUND));
    let n = t - V::splat(ROUND);
    // n · LN2_HI is exact, so fusing the first step changes nothing; the second gains.
    let minus_n = V::ZERO - n;
    let r = minus_n.mul_add::<F>(V::splat(LN2_HI), x);
    let r = minus_n.mul_add::<F>(V::splat(LN2_LO), r);
    let mut p = V::splat(INV_FACT[0]);
    for c in &INV_FACT[1..] {
        p = p.mul_add::<F>(r, V::splat(*c));
    }
    p = p.mul_add::<F>(r, V::ONE);
    p = p.mul_add::<F>(r, V::ONE);
    p * t.pow2_of_rounded()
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
    /// The model's direction error ė on its own training demonstrations, when known
    /// (`TrainingReport::train_edot`): carried with the evaluator so that a predictor
    /// built from it can judge how sharply demonstrated motion follows f̂.
    train_edot: Option<f64>,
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
            train_edot: None,
        })
    }

    /// The same evaluator, recording the model's training direction error ė (finite and
    /// in [0, 2], else none).
    pub fn with_train_edot(mut self, edot: Option<f64>) -> Self {
        self.train_edot = edot.filter(|e| e.is_finite() && (0.0..=2.0).contains(e));
        self
    }

    /// ė on the training demonstrations, when the model recorded it.
    pub fn train_edot(&self) -> Option<f64> {
        self.train_edot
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
    /// weighted mean in f64), the rest go through a vector e^x (Cody–Waite reduction and a
    /// degree-12 polynomial, within a few ulp of the library `exp`: tested below, far
    /// inside the numpy reference test's 1e-9). A lane whose every ln h_k is −∞ or NaN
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
    /// `velocity_lanes`. Runs the AVX2+FMA build where the processor has it (see
    /// [`super::simd`]).
    #[inline]
    pub fn velocity_blocks<const B: usize>(&self, xi: &[Lanes; B]) -> [Lanes; B] {
        match isa() {
            // SAFETY: the processor has AVX-512 F and VL, AVX2 and FMA (`isa` checked).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { self.velocity_blocks_avx512(xi) },
            // SAFETY: the processor has AVX2 and FMA (`isa` checked).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Fma => unsafe { self.velocity_blocks_avx2(xi) },
            _ => self.velocity_blocks_in::<Portable, B>(xi),
        }
    }

    /// [`Gmr::velocity_blocks_in`] compiled for AVX-512 ([`Isa::Avx512`]).
    ///
    /// # Safety
    ///
    /// The processor must support AVX-512 F and VL, AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
    unsafe fn velocity_blocks_avx512<const B: usize>(&self, xi: &[Lanes; B]) -> [Lanes; B] {
        self.velocity_blocks_in::<Fused, B>(xi)
    }

    /// [`Gmr::velocity_blocks_in`] compiled for AVX2 and FMA.
    ///
    /// # Safety
    ///
    /// The processor must support AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn velocity_blocks_avx2<const B: usize>(&self, xi: &[Lanes; B]) -> [Lanes; B] {
        self.velocity_blocks_in::<Fused, B>(xi)
    }

    /// The kernel of [`Gmr::velocity_blocks`] in build `F`, inlined into its caller so a
    /// caller compiled for AVX2 (a whole rollout) gets it in AVX2 too. With `F` =
    /// [`Portable`] the arithmetic is exactly that of a plain multiply-add loop; the
    /// [`Fused`] build rounds each multiply-add once.
    #[inline(always)]
    pub(crate) fn velocity_blocks_in<F: Fma, const B: usize>(&self, xi: &[Lanes; B]) -> [Lanes; B] {
        let p = xi.map(|v| [v.x, v.y, v.z]);
        self.velocity_xyz_in::<F, f64x4, B>(&p)
            .map(|[x, y, z]| Lanes { x, y, z })
    }

    /// [`Gmr::velocity_blocks_in`] on coordinates held in any [`Vector`] width: `p[b]` is
    /// block b's x, y and z. Every lane is the same arithmetic whatever the width, so the
    /// eight-lane AVX-512 rollouts give bit for bit the four-lane fused build's velocities.
    #[inline(always)]
    pub(crate) fn velocity_xyz_in<F: Fma, V: Vector, const B: usize>(
        &self,
        p: &[[V; 3]; B],
    ) -> [[V; 3]; B] {
        let w = V::widen_splat;
        let mask = [self.mask.x, self.mask.y, self.mask.z].map(V::splat);
        let p = p.map(|v| [v[0] * mask[0], v[1] * mask[1], v[2] * mask[2]]);
        let comps = &self.lanes[..self.count];
        let minus_half = V::splat(-0.5);
        let mut log_h = [[V::ZERO; B]; MAX_COMPONENTS];
        let mut max_log = [V::splat(f64::NEG_INFINITY); B];
        for (c, lh) in comps.iter().zip(log_h.iter_mut()) {
            let [r0, r1, r2] = c.inv_chol.map(|r| r.map(w));
            let mean = c.mean.map(w);
            let log_weight = w(c.log_weight);
            for b in 0..B {
                let dx = p[b][0] - mean[0];
                let dy = p[b][1] - mean[1];
                let dz = p[b][2] - mean[2];
                // L⁻¹ is lower triangular: its zero entries are skipped (for finite input
                // they added exact zeros).
                let z0 = r0[0] * dx;
                let z1 = r1[1].mul_add::<F>(dy, r1[0] * dx);
                let z2 = r2[2].mul_add::<F>(dz, r2[1].mul_add::<F>(dy, r2[0] * dx));
                let q = z2.mul_add::<F>(z2, z1.mul_add::<F>(z1, z0 * z0));
                let v = minus_half.mul_add::<F>(q, log_weight);
                lh[b] = v;
                // maxpd: `v > max_log ? v : max_log`, so a NaN ln h_k is passed over.
                max_log[b] = v.fast_max(max_log[b]);
            }
        }
        let cut = V::splat(WEIGHT_CUT);
        let mut total = [V::ZERO; B];
        let mut acc = [[V::ZERO; 3]; B];
        for (c, lh) in comps.iter().zip(log_h.iter()) {
            let mut dl = [V::ZERO; B];
            let mut any = false;
            for b in 0..B {
                dl[b] = lh[b] - max_log[b];
                any |= V::any(dl[b].cmp_ge(cut));
            }
            // A component far from all the points (the usual case for most of them) costs
            // no exp at all, as in a one-point loop that skips it.
            if !any {
                continue;
            }
            let [a0, a1, a2] = c.a_rows.map(|r| r.map(w));
            for b in 0..B {
                // The exp runs on every lane, so a cut lane's argument is clamped into range.
                let keep = dl[b].cmp_ge(cut);
                let h = V::blend(keep, exp_weights::<F, V>(dl[b].fast_max(cut)), V::ZERO);
                let [x, y, z] = p[b];
                let dot = |a: &[V; 3]| a[2].mul_add::<F>(z, a[1].mul_add::<F>(y, a[0] * x));
                total[b] += h;
                acc[b][0] = h.mul_add::<F>(dot(&a0), acc[b][0]);
                acc[b][1] = h.mul_add::<F>(dot(&a1), acc[b][1]);
                acc[b][2] = h.mul_add::<F>(dot(&a2), acc[b][2]);
            }
        }
        std::array::from_fn(|b| {
            let ok = max_log[b].is_finite();
            acc[b].map(|a| V::blend(ok, a / total[b], V::ZERO))
        })
    }

    /// f̂(ξ − G): the model translated so that its attractor is `goal` (paper eq. 11).
    #[inline]
    pub fn velocity_towards(&self, xi: DVec3, goal: DVec3) -> DVec3 {
        self.velocity(xi - goal)
    }

    /// ln Σ_k π_k |Σ_ξ^k|^{-1/2} e^{−½ |L_k⁻¹(ξ − μ_k)|²}: the log of the mixture's density of
    /// positions, p(ξ) = Σ_k π_k N(ξ; μ_ξ^k, Σ_ξ^k), without the (2π)^{d/2} every model of the
    /// same dimension shares. The same weights GMR normalises into h_k, summed instead of
    /// normalised, so it says how much the learned motion visits ξ at all, which f̂ alone
    /// cannot tell (f̂ is defined everywhere). Log-sum-exp, so far points give a finite,
    /// quadratically falling value rather than 0 and −∞; a non-finite input gives −∞.
    /// Scalar: the goal predictors call it once per observation and goal, not per rollout step.
    pub fn log_density(&self, xi: DVec3) -> f64 {
        let p = xi * self.mask;
        let mut logs = [f64::NEG_INFINITY; MAX_COMPONENTS];
        for (c, l) in self.lanes[..self.count].iter().zip(logs.iter_mut()) {
            let lane0 = |v: f64x4| v.as_array_ref()[0];
            let d = p - DVec3::from_array(c.mean.map(lane0));
            let z = DVec3::new(
                DVec3::from_array(c.inv_chol[0].map(lane0)).dot(d),
                DVec3::from_array(c.inv_chol[1].map(lane0)).dot(d),
                DVec3::from_array(c.inv_chol[2].map(lane0)).dot(d),
            );
            *l = lane0(c.log_weight) - 0.5 * z.length_squared();
        }
        let logs = &logs[..self.count];
        let max = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !max.is_finite() {
            return f64::NEG_INFINITY;
        }
        max + logs.iter().map(|l| (l - max).exp()).sum::<f64>().ln()
    }

    /// max_k (ln π_k − ½ ln |Σ_ξ^k|): [`Gmr::log_density`] at the centre of the heaviest
    /// component ignoring the others, the reference a Mahalanobis radius is measured from.
    pub fn peak_log_weight(&self) -> f64 {
        self.lanes[..self.count]
            .iter()
            .map(|c| c.log_weight.as_array_ref()[0])
            .fold(f64::NEG_INFINITY, f64::max)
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
        // L⁻¹ is lower triangular (nalgebra's closed-form inverse for d ≤ 3 gives exact
        // zeros above the diagonal); the kernel skips those entries.
        for j in 0..=i {
            row[j] = l_inv[(i, j)];
        }
        for j in 0..d {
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
    use crate::behavior::lanes::{f64x8, Lanes8, PointBlock};

    /// The lane e^x agrees with the library's over the whole range the weights use, in both
    /// builds (the fused build off AVX2 uses libm's `fma`, which rounds as the instruction).
    #[test]
    fn lane_exp_is_within_a_few_ulp_of_the_library_exp() {
        lane_exp_within::<Portable>();
        lane_exp_within::<Fused>();
    }

    fn lane_exp_within<F: Fma>() {
        let steps = 400_000;
        let mut worst = 0.0f64;
        for i in 0..=steps {
            let x = WEIGHT_CUT * i as f64 / steps as f64;
            let fast = exp_weights::<F, f64x4>(f64x4::from([x, 0.5 * x, x, 0.0]));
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

    /// The log density is the mixture's Gaussian density (less its (2π)^{d/2}), computed
    /// straight from the parameters here with nalgebra.
    #[test]
    fn log_density_is_the_mixture_density() {
        let comps = [
            (0.3, [1.0, 2.0], [2.0, 0.5, 0.5, 1.0]),
            (0.7, [-3.0, 0.5], [1.5, -0.2, -0.2, 0.8]),
        ];
        let p = SedsParams {
            dim: 2,
            components: comps
                .iter()
                .map(|(pi, mu, s)| Component {
                    prior: *pi,
                    mu_x: mu.to_vec(),
                    sigma_x: s.to_vec(),
                    a: vec![-1.0, 0.0, 0.0, -1.0],
                })
                .collect(),
        };
        let g = Gmr::new(&p).unwrap_or_else(|e| panic!("{e}"));
        for x in [
            DVec3::new(0.5, 1.0, 7.0),
            DVec3::new(-2.0, -1.0, 0.0),
            DVec3::new(40.0, 3.0, 0.0),
        ] {
            let mut sum = 0.0;
            for (pi, mu, s) in &comps {
                let sig = DMatrix::from_row_slice(2, 2, s);
                let d = DVector::from_column_slice(&[x.x - mu[0], x.y - mu[1]]);
                let inv = sig
                    .clone()
                    .try_inverse()
                    .unwrap_or_else(|| panic!("singular"));
                let q = (d.transpose() * inv * &d)[(0, 0)];
                sum += pi * sig.determinant().powf(-0.5) * (-0.5 * q).exp();
            }
            let got = g.log_density(x);
            assert!(
                (got - sum.ln()).abs() < 1e-9 * sum.ln().abs().max(1.0),
                "{x}: {got} vs {}",
                sum.ln()
            );
        }
        let peak = comps
            .iter()
            .map(|(pi, _, s)| pi.ln() - 0.5 * DMatrix::from_row_slice(2, 2, s).determinant().ln())
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((g.peak_log_weight() - peak).abs() < 1e-12);
        assert_eq!(
            g.log_density(DVec3::new(f64::NAN, 0.0, 0.0)),
            f64::NEG_INFINITY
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

    /// The AVX2+FMA and AVX-512 builds are the fused kernel bit for bit, and the fused kernel agrees with
    /// the portable one to rounding (each multiply-add rounds once instead of twice).
    #[test]
    fn builds_agree() {
        let p = SedsParams {
            dim: 3,
            components: (0..8)
                .map(|k| Component {
                    prior: 0.125,
                    mu_x: vec![10.0 * (k as f64 - 3.5), 1.0 + k as f64, -2.0],
                    sigma_x: vec![24.0, 3.0, 1.0, 3.0, 20.0, 0.5, 1.0, 0.5, 28.0],
                    a: vec![-1.0, 0.5, 0.1, -0.5, -1.0, 0.0, 0.0, 0.2, -2.0],
                })
                .collect(),
        };
        let g = Gmr::new(&p).unwrap_or_else(|e| panic!("{e}"));
        let mut worst = 0.0f64;
        for i in 0..500 {
            let t = i as f64 * 0.37;
            let mut xi = [Lanes::default(); 2];
            for (b, block) in xi.iter_mut().enumerate() {
                for l in 0..4 {
                    let s = t + (b * 4 + l) as f64;
                    block.set(
                        l,
                        DVec3::new(40.0 * s.sin(), 30.0 * (0.7 * s).cos(), 5.0 * s.sin()),
                    );
                }
            }
            let portable = g.velocity_blocks_in::<Portable, 2>(&xi);
            let fused = g.velocity_blocks_in::<Fused, 2>(&xi);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // SAFETY: the processor has AVX2 and FMA (checked just above).
                let avx = unsafe { g.velocity_blocks_avx2(&xi) };
                assert_eq!(avx, fused, "point {i}");
            }
            #[cfg(target_arch = "x86_64")]
            if isa() == Isa::Avx512 {
                // SAFETY: the processor has AVX-512 F and VL, AVX2 and FMA (`isa` checked).
                let wide = unsafe { g.velocity_blocks_avx512(&xi) };
                assert_eq!(wide, fused, "point {i}");
            }
            // The eight-lane kernel of the AVX-512 rollouts: the four-lane fused arithmetic.
            let [eight] = g.velocity_xyz_in::<Fused, f64x8, 1>(&[Lanes8::load(&xi).xyz()]);
            let mut halves = [Lanes::default(); 2];
            Lanes8::from_xyz(eight).store(&mut halves);
            assert_eq!(halves, fused, "point {i}, eight lanes");
            for b in 0..2 {
                for l in 0..4 {
                    let (a, f) = (portable[b].get(l), fused[b].get(l));
                    worst = worst.max((a - f).length() / a.length().max(1e-300));
                }
            }
        }
        assert!(
            worst > 0.0 && worst < 1e-13,
            "worst relative difference {worst:e}"
        );
    }
}
