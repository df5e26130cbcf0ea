//! The assistance parameters (paper section "Assistance under shared-control framework").

use serde::{Deserialize, Serialize};

/// The largest speed limit accepted: far beyond any arm in any length unit, and small
/// enough that the square of a speed at the limit cannot overflow.
pub const MAX_SPEED_LIMIT: f64 = 1e12;

/// Which arbitration the blend uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ArbitrationKind {
    /// α(confidence) and p_T at the model's speed, as the paper has it.
    Paper,
    /// α(confidence) × agreement gate, p_T at the operator's pace (see the module doc).
    Agreement,
}

impl ArbitrationKind {
    pub fn as_str(self) -> &'static str {
        match self {
            ArbitrationKind::Paper => "paper",
            ArbitrationKind::Agreement => "agreement",
        }
    }
}

/// α as a piecewise-linear function of the confidence c(G*): 0 below `sigma_min`, rising
/// linearly to `alpha_max` at `sigma_max`, constant above; the planner's speed limit; and
/// the arbitration around them ([`super::Arbitration`]). The defaults are the ones the
/// closed-loop study chose (on its training scenes, with the `novice` operator).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AssistConfig {
    /// Confidence below which assistance is off (α = 0).
    pub sigma_min: f64,
    /// Confidence from which α stays at `alpha_max`.
    pub sigma_max: f64,
    /// The most autonomy ever blended in, in [0, 1]. Below 1 the operator can always
    /// override: at 1 a confident plan ignores the command altogether.
    pub alpha_max: f64,
    /// Upper bound on |p_T| and |u*|, model units per second (m/s in the pipeline).
    pub speed_limit: f64,
    /// `paper`: α(confidence) alone; `agreement`: α(confidence) × the agreement gate, and
    /// p_T at the operator's pace.
    pub arbitration: ArbitrationKind,
    /// Agreement: the distance the operator's command travels over which u and p_T are
    /// averaged (model units: m in the pipeline).
    pub agreement_length_m: f64,
    /// Agreement: commands slower than this (model units/s) carry no direction.
    pub min_speed: f64,
    /// Agreement: up to this angle (rad) between u and p_T the gate is fully open ...
    pub angle_on: f64,
    /// ... and from this one on, closed (the operator is not going where the plan goes).
    pub angle_off: f64,
    /// Agreement: up to this (smoothed) operator speed the whole plan acts ...
    pub slow_speed: f64,
    /// ... and from this one on only its part along the operator's direction and
    /// `fast_lateral` of its part across it (model units/s).
    pub fast_speed: f64,
    /// Agreement: the share of the plan's sideways part a fast operator gets, in [0, 1].
    pub fast_lateral: f64,
    /// Agreement: the slowest the plan closes in while the operator is slow (model units/s;
    /// 0: the model's own speed).
    pub approach_speed: f64,
    /// Agreement: the plan is never faster than this many times the larger of the
    /// operator's speed and `approach_speed` (0: no bound, the model's own speed counts
    /// however fast). Why: a still or slow operator gave no sign of wanting to move fast; a
    /// posterior that flips to another goal while the hand settles (the likelihood's view of
    /// a hand circling a goal by millimetres) would otherwise pull the robot away at the
    /// model's speed far from that goal, up to the speed limit (docs/design-notes.md).
    pub pace_ratio: f64,
    /// Agreement: `approach_speed` acts only where the plan's own speed is below this (model
    /// units/s; 0: everywhere). A stable field's speed fades towards its goal, so this is
    /// "near the predicted goal" without the blend knowing where the goal is. Why: an
    /// operator holding still 15 cm from the predicted goal (at a target outside the goal
    /// set, or at the right goal while the posterior named a neighbour) is not arriving
    /// there; the approach floor dragged the robot off the place the person held, and they
    /// had to bring it back (unknown-goal, table-4 in the closed-loop study).
    pub near_speed: f64,
    /// Agreement: the plan's pace is at least this many times the operator's speed (≥ 1; 1:
    /// no lead). Why: help that only matches the person's speed leaves them every
    /// centimetre to command; a plan a little ahead along the predicted approach moves the
    /// robot further than the hand, and the person, seeing it ahead, commands less.
    /// `pace_ratio` still bounds it.
    pub lead_ratio: f64,
    /// Agreement: the lead acts only when the predicted goal's nearest other goal is at
    /// least this far (model units: m in the pipeline; 0: always). Why: a lead multiplies
    /// whatever the prediction gets wrong, and among crowded goals it gets the neighbour
    /// wrong most: on a shelf of objects 7 cm apart the lead carried the robot ahead towards
    /// a named neighbour and the novice took 1.5× as long as unassisted (the clutter scene
    /// the search is constrained by; docs/design-notes.md). Where goals stand apart a wrong
    /// neighbour is a wrong direction, which the hand-back gate sees.
    pub lead_clearance: f64,
}

impl Default for AssistConfig {
    fn default() -> Self {
        Self {
            sigma_min: 0.1,
            sigma_max: 0.3,
            alpha_max: 0.8,
            speed_limit: 0.5,
            arbitration: ArbitrationKind::Agreement,
            agreement_length_m: 0.2,
            min_speed: 0.02,
            angle_on: 45f64.to_radians(),
            angle_off: 75f64.to_radians(),
            slow_speed: 0.05,
            fast_speed: 0.15,
            fast_lateral: 0.0,
            approach_speed: 0.06,
            pace_ratio: 3.0,
            near_speed: 0.1,
            lead_ratio: 3.0,
            lead_clearance: 0.15,
        }
    }
}

impl AssistConfig {
    /// The paper's arbitration as this project ran it before the closed-loop study chose
    /// the agreement arbitration: α from the confidence alone (0 below 0.2, rising to 0.6 at
    /// a confidence of 0.6),
    /// p_T at the model's speed. The study's peer conditions use it; `assist.arbitration =
    /// "paper"` with `alpha_max = 0.6`, `sigma_min = 0.2` and `sigma_max = 0.6` selects it in
    /// the pipeline.
    pub fn paper() -> Self {
        Self {
            arbitration: ArbitrationKind::Paper,
            alpha_max: 0.6,
            sigma_min: 0.2,
            sigma_max: 0.6,
            ..Self::default()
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
        if !(self.agreement_length_m.is_finite()
            && self.agreement_length_m > 0.0
            && self.agreement_length_m <= 60.0)
        {
            return err(
                "agreement_length_m",
                format!(
                    "must be in (0, 60] model units, got {}",
                    self.agreement_length_m
                ),
            );
        }
        if !(self.min_speed.is_finite() && self.min_speed >= 0.0) {
            return err(
                "min_speed",
                format!("must be non-negative, got {}", self.min_speed),
            );
        }
        let pi = std::f64::consts::PI;
        if !(self.angle_on.is_finite() && (0.0..pi).contains(&self.angle_on)) {
            return err(
                "angle_on",
                format!("must be in [0, π) rad, got {}", self.angle_on),
            );
        }
        if !(self.angle_off.is_finite() && self.angle_off > self.angle_on && self.angle_off <= pi) {
            return err(
                "angle_off",
                format!(
                    "must be in (angle_on, π] rad = ({}, {pi}], got {}",
                    self.angle_on, self.angle_off
                ),
            );
        }
        if !(self.slow_speed.is_finite() && self.slow_speed >= 0.0) {
            return err(
                "slow_speed",
                format!("must be non-negative, got {}", self.slow_speed),
            );
        }
        if !(self.fast_speed.is_finite() && self.fast_speed > self.slow_speed) {
            return err(
                "fast_speed",
                format!(
                    "must be above slow_speed ({}), got {}",
                    self.slow_speed, self.fast_speed
                ),
            );
        }
        if !(self.approach_speed.is_finite() && self.approach_speed >= 0.0) {
            return err(
                "approach_speed",
                format!(
                    "must be non-negative (the speed limit bounds it), got {}",
                    self.approach_speed
                ),
            );
        }
        if !(self.pace_ratio == 0.0 || (self.pace_ratio.is_finite() && self.pace_ratio >= 1.0)) {
            return err(
                "pace_ratio",
                format!(
                    "must be 0 (no bound) or a finite ratio ≥ 1, got {}",
                    self.pace_ratio
                ),
            );
        }
        if !(self.near_speed.is_finite() && self.near_speed >= 0.0) {
            return err(
                "near_speed",
                format!(
                    "must be 0 (everywhere) or a finite speed > 0, got {}",
                    self.near_speed
                ),
            );
        }
        if !(self.lead_ratio.is_finite() && self.lead_ratio >= 1.0) {
            return err(
                "lead_ratio",
                format!("must be a finite ratio ≥ 1, got {}", self.lead_ratio),
            );
        }
        if !(self.lead_clearance.is_finite() && self.lead_clearance >= 0.0) {
            return err(
                "lead_clearance",
                format!(
                    "must be a finite distance ≥ 0 (0: always), got {}",
                    self.lead_clearance
                ),
            );
        }
        if !(0.0..=1.0).contains(&self.fast_lateral) {
            return err(
                "fast_lateral",
                format!("must be in [0, 1], got {}", self.fast_lateral),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn near_speed_and_lead_ratio_are_checked() {
        let with = |near_speed, lead_ratio| AssistConfig {
            near_speed,
            lead_ratio,
            ..AssistConfig::default()
        };
        assert!(with(0.0, 1.0).validate().is_ok());
        for bad in [-0.1, f64::NAN, f64::INFINITY] {
            let e = with(bad, 1.0).validate().expect_err("refused");
            assert_eq!(e.field, "near_speed", "{bad}: {e}");
        }
        for bad in [0.9, 0.0, f64::NAN, f64::INFINITY] {
            let e = with(0.1, bad).validate().expect_err("refused");
            assert_eq!(e.field, "lead_ratio", "{bad}: {e}");
        }
        for bad in [-0.01, f64::NAN, f64::INFINITY] {
            let cfg = AssistConfig {
                lead_clearance: bad,
                ..AssistConfig::default()
            };
            let e = cfg.validate().expect_err("refused");
            assert_eq!(e.field, "lead_clearance", "{bad}: {e}");
        }
    }

    #[test]
    fn pace_ratio_is_zero_or_at_least_one() {
        for ok in [0.0, 1.0, 3.0] {
            let cfg = AssistConfig {
                pace_ratio: ok,
                ..AssistConfig::default()
            };
            assert!(cfg.validate().is_ok(), "{ok}");
        }
        for bad in [0.5, -1.0, f64::NAN, f64::INFINITY] {
            let cfg = AssistConfig {
                pace_ratio: bad,
                ..AssistConfig::default()
            };
            let e = cfg.validate().expect_err("refused");
            assert_eq!(e.field, "pace_ratio", "{bad}: {e}");
        }
    }
}
