//! The assistance parameters (paper section "Assistance under shared-control framework").

use serde::{Deserialize, Serialize};

/// The largest speed limit accepted: far beyond any arm in any length unit, and small
/// enough that the square of a speed at the limit cannot overflow.
pub const MAX_SPEED_LIMIT: f64 = 1e12;

/// α as a piecewise-linear function of the confidence c(G*): 0 below `sigma_min`, rising
/// linearly to `alpha_max` at `sigma_max`, constant above; plus the planner's speed limit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AssistConfig {
    /// Confidence below which assistance is off (α = 0).
    pub sigma_min: f64,
    /// Confidence from which α stays at `alpha_max`.
    pub sigma_max: f64,
    /// The most autonomy ever blended in, in [0, 1].
    pub alpha_max: f64,
    /// Upper bound on |p_T| and |u*|, model units per second (m/s in the pipeline).
    pub speed_limit: f64,
}

impl Default for AssistConfig {
    fn default() -> Self {
        Self {
            sigma_min: 0.2,
            sigma_max: 0.6,
            alpha_max: 0.6,
            speed_limit: 0.5,
        }
    }
}

/// A config value that cannot be used, named by its field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("assist.{field}: {reason}")]
pub struct AssistConfigError {
    pub field: &'static str,
    pub reason: String,
}

impl AssistConfig {
    /// Refuses values that would make α leave [0, 1] or the speed limit meaningless.
    pub fn validate(&self) -> Result<(), AssistConfigError> {
        let err = |field, reason: String| Err(AssistConfigError { field, reason });
        if !(0.0..=1.0).contains(&self.alpha_max) {
            return err(
                "alpha_max",
                format!("must be in [0, 1], got {}", self.alpha_max),
            );
        }
        if !(0.0..=1.0).contains(&self.sigma_min) {
            return err(
                "sigma_min",
                format!("must be in [0, 1], got {}", self.sigma_min),
            );
        }
        if !(0.0..=1.0).contains(&self.sigma_max) {
            return err(
                "sigma_max",
                format!("must be in [0, 1], got {}", self.sigma_max),
            );
        }
        if self.sigma_min > self.sigma_max {
            return err(
                "sigma_min",
                format!(
                    "must not exceed sigma_max ({} > {})",
                    self.sigma_min, self.sigma_max
                ),
            );
        }
        if !(self.speed_limit > 0.0 && self.speed_limit <= MAX_SPEED_LIMIT) {
            return err(
                "speed_limit",
                format!(
                    "must be in (0, {MAX_SPEED_LIMIT:e}], got {}",
                    self.speed_limit
                ),
            );
        }
        Ok(())
    }

    /// α(c): 0 below σ_min, α_max from σ_max, linear between. Non-finite confidence gives 0.
    pub fn alpha(&self, confidence: f64) -> f64 {
        if !confidence.is_finite() || confidence < self.sigma_min {
            return 0.0;
        }
        if confidence >= self.sigma_max || self.sigma_max <= self.sigma_min {
            return self.alpha_max;
        }
        self.alpha_max * (confidence - self.sigma_min) / (self.sigma_max - self.sigma_min)
    }
}
