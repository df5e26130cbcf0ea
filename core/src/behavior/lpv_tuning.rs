//! The LPV-DS learner's settings, apart from the learner so that a model file can record
//! them without the file format depending on the learner (which writes model files).

use serde::{Deserialize, Serialize};

use super::LearnConfigError;

/// The LPV-DS learner's settings. The defaults are a candidate of the leave-shapes-out
/// cross-validation grid on LASA (`bench/src/bin/lasa_learners.rs`, BENCHMARKS.md, the
/// behaviour model), the one two of its three folds chose and the best by the criterion
/// over all folds: ten refinement rounds with the scheduling covariances widened 2.5
/// times, local-fit 3, ε 0.02, β 0.5, γ 0.5.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LpvTuning {
    /// Weight β of the unit velocity direction in the features EM clusters, [ξ, β ξ̇/|ξ̇|]
    /// (positions in units of their RMS). 0 is the plain GMM on positions (EM-LPV-DS).
    /// β > 0 keeps samples that pass the same place in different directions in different
    /// components — what the physically-consistent GMM of the paper achieves with its
    /// direction-aware prior — while γ_k still depends on position only (the position
    /// marginal of that GMM).
    pub direction_feature: f64,
    /// Decay margin ε: A^kᵀP + PA^k ≼ −2εP, so V falls at least at rate 2ε (in units of the
    /// data's RMS speed over RMS distance); it bounds the time to reach the target from far.
    pub margin: f64,
    /// Ridge λ on the A^k (normalised units): keeps components that few samples weigh on
    /// from taking arbitrary large matrices that only matter away from the demonstrations.
    pub ridge: f64,
    /// Weight μ of the local-fit term Σ_i Σ_k γ_ik |A^k ξ_i − ξ̇_i|²: each component must fit
    /// the samples it is responsible for, not only the mixture as a whole, which stops
    /// overlapping components from cancelling large opposite rotations (see SEDS's term).
    pub local_fit: f64,
    /// Exponent γ of the slow-sample weights of the velocity error (as for SEDS); 0 = plain.
    pub speed_weight_gamma: f64,
    /// EM runs per K (the best log-likelihood kept).
    pub em_inits: usize,
    /// Rounds of the physically-consistent refinement ([`super::lpv_refine`]): joint EM
    /// that moves each position Gaussian to the samples its A^k explains, then a re-fit of
    /// the A^k. 0 keeps the GMM of the clustering features.
    #[serde(default)]
    pub refine_rounds: usize,
    /// Factor τ on the position covariances the scheduling weights γ_k use (the model's
    /// GMR uses the same): τ > 1 blends neighbouring A^k over a wider region, a smoother
    /// f̂ between and beside the demonstrations; 1 is the fitted GMM.
    #[serde(default = "unit_scale")]
    pub schedule_scale: f64,
}

fn unit_scale() -> f64 {
    1.0
}

/// Most refinement rounds accepted: the refinement settles within a few rounds, and each
/// costs a full fit of the A^k.
pub const MAX_REFINE_ROUNDS: usize = 50;

impl Default for LpvTuning {
    fn default() -> Self {
        Self {
            direction_feature: 0.5,
            margin: 0.02,
            ridge: 1e-4,
            local_fit: 3.0,
            speed_weight_gamma: 0.5,
            em_inits: 1,
            refine_rounds: 10,
            schedule_scale: 2.5,
        }
    }
}

impl LpvTuning {
    /// Refuses settings that cannot give a model, naming the field (`lpv.…`).
    pub fn check(&self) -> Result<(), LearnConfigError> {
        let non_negative = |v: f64| v.is_finite() && v >= 0.0;
        if !non_negative(self.direction_feature) {
            return Err(LearnConfigError::new(
                "lpv.direction_feature",
                format!("must be finite and ≥ 0, got {}", self.direction_feature),
            ));
        }
        if !(self.margin.is_finite() && self.margin > 0.0) {
            return Err(LearnConfigError::new(
                "lpv.margin",
                format!(
                    "must be positive (0 would allow a model that never arrives), got {}",
                    self.margin
                ),
            ));
        }
        if !(self.schedule_scale.is_finite() && self.schedule_scale > 0.0) {
            return Err(LearnConfigError::new(
                "lpv.schedule_scale",
                format!("must be finite and > 0, got {}", self.schedule_scale),
            ));
        }
        for (field, v) in [
            ("lpv.ridge", self.ridge),
            ("lpv.local_fit", self.local_fit),
            ("lpv.speed_weight_gamma", self.speed_weight_gamma),
        ] {
            if !non_negative(v) {
                return Err(LearnConfigError::new(
                    field,
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        if self.refine_rounds > MAX_REFINE_ROUNDS {
            return Err(LearnConfigError::new(
                "lpv.refine_rounds",
                format!(
                    "must be at most {MAX_REFINE_ROUNDS}, got {}",
                    self.refine_rounds
                ),
            ));
        }
        if !(1..=super::seds::MAX_EM_INITS).contains(&self.em_inits) {
            return Err(LearnConfigError::new(
                "lpv.em_inits",
                format!(
                    "must be in 1..={}, got {}",
                    super::seds::MAX_EM_INITS,
                    self.em_inits
                ),
            ));
        }
        Ok(())
    }
}
