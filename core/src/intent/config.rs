//! One configuration for every predictor: the window, the max-entropy ε, the goal priors and
//! the per-method options. Loaded from TOML/JSON by the CLIs and the pipeline.

use serde::{Deserialize, Serialize};

use super::error::invalid;
use super::{IntentError, MAX_GOALS};

/// Longest window accepted; far beyond anything useful, it only keeps allocations bounded.
pub const MAX_WINDOW: usize = 10_000;

/// Predictor settings shared by all methods.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PredictorConfig {
    /// N, the number of latest observations SDD and SPD look at. The paper does not give
    /// its value; 12 samples (0.24 s at 50 Hz) is the default because after a change of goal
    /// both follow in about N/2 steps (see BENCHMARKS.md for the sweep over N).
    pub window: usize,
    /// ε of β = −ln ε / C_min (eq. 9): the probability ratio of a goal whose cost is twice
    /// the best one's. Must lie in (0, 1).
    pub epsilon: f64,
    /// P(G) per goal, in the order of the goal set; `None` for uniform. Normalised on use.
    pub priors: Option<Vec<f64>>,
    pub sdd: SddConfig,
    pub spd: SpdConfig,
    pub memory: MemoryConfig,
    pub likelihood: LikelihoodConfig,
}

impl Default for PredictorConfig {
    fn default() -> Self {
        Self {
            window: 12,
            epsilon: 0.01,
            priors: None,
            sdd: SddConfig::default(),
            spd: SpdConfig::default(),
            memory: MemoryConfig::default(),
            likelihood: LikelihoodConfig::default(),
        }
    }
}

/// Options of SDD (eq. 8).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SddConfig {
    /// Observed speeds below this (model units/s) carry no direction: such a sample costs 1
    /// (cos = 0) for every goal, so a resting hand leaves the goals tied.
    pub min_speed: f64,
    /// Where |f̂(ξ − G)| is below this the model has arrived at G and gives no direction; the
    /// sample then costs 1 for that goal, the value of an orthogonal motion.
    pub min_model_speed: f64,
}

impl Default for SddConfig {
    fn default() -> Self {
        Self {
            min_speed: 1e-3,
            min_model_speed: 1e-9,
        }
    }
}

/// Options of SPD (eq. 7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpdConfig {
    /// Points of the predicted continuation ξ*_{U_T→G} joined to the window; the reference
    /// rollout from U_{T−(N−1)} has N + horizon points, so both paths have equal length and
    /// a user moving exactly as the model scores zero. Bounds the rollouts' cost.
    pub horizon: usize,
    /// Euler step of the rollouts, seconds; `None` uses the window's mean sample interval,
    /// so the rollouts are sampled like the observations they are compared with.
    pub dt: Option<f64>,
    /// A rollout stops early once within this distance of its goal (model units); 0 keeps
    /// every rollout at its full length. With a large horizon and a tolerance this computes
    /// eq. 7 with rollouts run to convergence, as a straightforward implementation would.
    pub tolerance: f64,
    /// Goals whose posterior probability provably stays below this are not given an exact
    /// DTW: their cost's lower bound ([`crate::behavior::dtw_lower_bounds_lanes`]) already
    /// says so, and they get probability 0 (the posterior moves by at most this much in
    /// all). 0 computes every goal's cost. Why: in a goal-rich scene most goals are far
    /// from the motion, and their exact DTWs were two fifths of a step (issue 27).
    pub skip_below: f64,
}

impl Default for SpdConfig {
    fn default() -> Self {
        Self {
            horizon: 10,
            dt: None,
            tolerance: 0.0,
            skip_below: 1e-6,
        }
    }
}

/// Options of the likelihood predictor (`likelihood.rs`): the settings of its joint
/// density of a position and a direction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LikelihoodConfig {
    /// κ, the concentration of the von Mises–Fisher density of the observed direction about
    /// the model's direction f̂(ξ − G): the weight of direction evidence against position
    /// evidence. 0 uses positions only.
    pub concentration: f64,
    /// R, the Mahalanobis radius beyond which a position counts as an outlier of the learned
    /// motion: the density has a floor equal to the heaviest component's at distance R, so
    /// a point far from every demonstration (relative to some goal) says "unlikely", not
    /// "impossible", and cannot outweigh all direction evidence by itself.
    pub outlier_radius: f64,
    /// L, the most one observation's position may say about the goal, in nats: each goal's
    /// position term is at most L above the best goal's for that observation. `None`:
    /// unbounded. Why a bound: the positions in one window are nearly one place, so their
    /// terms are not independent evidence, and a place that lies inside the demonstrations
    /// relative to one goal and outside relative to another would otherwise outvote every
    /// direction in the window.
    pub evidence_cap: Option<f64>,
    /// Count a goal's position evidence (its density above the floor) only as far as the
    /// observed direction agrees with the model's there, weighted by max(cos θ, 0): being
    /// where the demonstrations were is evidence for a goal only when the hand also moves
    /// as they did there.
    pub gate_position: bool,
    /// κ_in, the direction concentration of the observations the demonstrations explain;
    /// `None`: the same as `concentration`, which makes the density the product
    /// (p + p_R) · vMF(κ). When set, each observation's density is a two-component
    /// mixture, p(ξ − G) · vMF(κ_in) + p_R · vMF(κ): "where and how the demonstrations
    /// moved" against "outside them", whose directions spread more (κ = `concentration`).
    /// Why: a place the demonstrations visited is evidence for a goal only together with
    /// the direction they took there; with κ_in ≫ κ a hand inside one goal's
    /// demonstrations but moving otherwise is explained by the outside component, which
    /// the floor p_R weighs, so its position stops counting and the direction decides.
    /// Cannot be combined with `evidence_cap` or `gate_position`, which bound the
    /// position term of the product form.
    pub inside_concentration: Option<f64>,
    /// Take κ_in from the model itself: the maximum-likelihood concentration of its
    /// training demonstrations' directions about f̂, estimated from its recorded training ė
    /// (mean cos θ = 1 − ė). Why: how sharply demonstrated motion follows the field is a
    /// property of the fit, not a constant — a model that follows its demonstrations'
    /// directions closely may demand the same of the hand, a loose one may not. A model
    /// without a recorded ė (an imported or older file) uses `inside_concentration`, or the
    /// product when that is unset.
    pub inside_from_model: bool,
    /// β, the weight of the window's log likelihood in the posterior:
    /// P(G) ∝ P(G) e^{−β (C_G − C_min)}. Bayes' rule with independent observations is
    /// β = 1, but the window's observations are 20 ms apart and far from independent (the
    /// hand's direction and place change slowly), so β = 1 counts the same evidence many
    /// times: among crowded goals P(best) was near 1 while it was right half of the time
    /// (its expected calibration error over 0.4, BENCHMARKS.md). β only spreads or sharpens
    /// the posterior: the best goal, and so the accuracy, does not depend on it.
    /// `target/release/clutter` chooses the β that calibrates P(best) on the clutter scenes
    /// grid-8, grid-16 and shelf-32 (0.07) and reports the other clutter scenes held out;
    /// the default stays 1 because the closed-loop search scores the calibrated posterior
    /// worse (docs/design-notes.md).
    pub evidence_weight: f64,
    /// σ_s, how far the hand's speed spreads about the model's at the same place, as the SD
    /// of ln speed; `None` or 0: places and directions only. When set, each observation's density
    /// gains a log-normal factor of its speed about |f̂(ξ − G)|, both floored at
    /// `rest_speed`. Why: a direction alone says nothing about how far the goal is, and near
    /// a goal it is the hand's millimetre jitter: a hand settling 8 mm from one goal showed
    /// the direction of a neighbour 20 cm away often enough to give that neighbour
    /// probability 1, and the plan pulled the robot off the goal it was on (table-4 in the
    /// closed-loop study). A stable field's speed fades towards its goal, so relative to the
    /// goal the hand is at, a hand at rest is what the model expects, and relative to a goal
    /// 20 cm away it is not. Off by default: the closed-loop search (`study_search`) scores
    /// it 0.0004 behind its choice, a tie within the noise of 60 trials, and its order
    /// decides (docs/design-notes.md).
    pub speed_spread: Option<f64>,
    /// s₀, the speed below which the hand (and the model) count as at rest, model units per
    /// second (m/s in the pipeline): tremor and the last millimetres of settling move a
    /// hand at rest by a few mm/s, whose ratios to the model's fading speed mean nothing.
    pub rest_speed: f64,
    /// ν, the prior probability that the hand is heading for none of the goals; `None` or 0:
    /// one of them always is (0 is how a config file writes it). The closed-loop search chose
    /// 0.1. With the mixture form, "none" explains every observation by the
    /// outside component alone (the density floor, any direction, any speed), and the
    /// confidence is eq. 10 with "none" as one more rival: c(G*) = P(G*) − max(P(G₂),
    /// P(none)). The goals' probabilities stay those given that one of them is meant (they
    /// sum to 1). Why: a posterior over the goals alone is certain of one of them however
    /// badly it explains the motion; an operator heading for a place outside the goal set
    /// was pulled towards a goal with confidence 1 (unknown-goal in the closed-loop study).
    pub none_prior: Option<f64>,
}

impl Default for LikelihoodConfig {
    /// Chosen by leave-shapes-out cross-validation on the LASA intent benchmark
    /// (`intent_learners`, which reports the choice of every fold).
    fn default() -> Self {
        Self {
            concentration: 0.0,
            outlier_radius: 4.0,
            evidence_cap: None,
            gate_position: false,
            inside_concentration: None,
            inside_from_model: true,
            evidence_weight: 1.0,
            speed_spread: None,
            rest_speed: 0.02,
            none_prior: Some(0.1),
        }
    }
}

/// The trajectory cost of the memory-based predictor (eq. 13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MemoryCost {
    /// C = path length; optimal cost |a − b|. Collinear goals tie exactly.
    PathLength,
    /// C = Σ|Δξ|² (Dragan & Srinivasa's sum of squared velocities); optimal cost ∝ |a − b|².
    /// Biased to the farther of two collinear goals, as the paper reports; the default.
    SquaredSteps,
}

/// Options of the memory-based predictor.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MemoryConfig {
    pub cost: MemoryCost,
}

impl Default for MemoryConfig {
    fn default() -> Self {
        Self {
            cost: MemoryCost::SquaredSteps,
        }
    }
}

impl PredictorConfig {
    /// Refuses values that would make a predictor meaningless, naming the field.
    pub fn validate(&self) -> Result<(), IntentError> {
        if self.window < 2 || self.window > MAX_WINDOW {
            return Err(invalid(
                "window",
                format!("must be in 2..={MAX_WINDOW}, got {}", self.window),
            ));
        }
        if !(self.epsilon > 0.0 && self.epsilon < 1.0) {
            return Err(invalid(
                "epsilon",
                format!("must lie in (0, 1), got {}", self.epsilon),
            ));
        }
        if let Some(p) = &self.priors {
            if p.len() < 2 || p.len() > MAX_GOALS {
                return Err(invalid(
                    "priors",
                    format!("must hold 2..={MAX_GOALS} values, got {}", p.len()),
                ));
            }
            if let Some(i) = p.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(invalid(
                    &format!("priors[{i}]"),
                    format!("must be positive and finite, got {}", p[i]),
                ));
            }
        }
        let s = &self.sdd;
        if !(s.min_speed.is_finite() && s.min_speed >= 0.0) {
            return Err(invalid(
                "sdd.min_speed",
                format!("must be finite and ≥ 0, got {}", s.min_speed),
            ));
        }
        if !(s.min_model_speed.is_finite() && s.min_model_speed >= 0.0) {
            return Err(invalid(
                "sdd.min_model_speed",
                format!("must be finite and ≥ 0, got {}", s.min_model_speed),
            ));
        }
        if self.spd.horizon < 1 || self.spd.horizon > MAX_WINDOW {
            return Err(invalid(
                "spd.horizon",
                format!("must be in 1..={MAX_WINDOW}, got {}", self.spd.horizon),
            ));
        }
        if !(self.spd.tolerance.is_finite() && self.spd.tolerance >= 0.0) {
            return Err(invalid(
                "spd.tolerance",
                format!("must be finite and ≥ 0, got {}", self.spd.tolerance),
            ));
        }
        let p = self.spd.skip_below;
        if !(0.0..1e-2).contains(&p) {
            return Err(invalid(
                "spd.skip_below",
                format!("must lie in [0, 0.01) (0: skip nothing), got {p}"),
            ));
        }
        if let Some(dt) = self.spd.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(invalid(
                    "spd.dt",
                    format!("must be positive and finite, got {dt}"),
                ));
            }
        }
        let l = &self.likelihood;
        if !(l.concentration.is_finite() && l.concentration >= 0.0) {
            return Err(invalid(
                "likelihood.concentration",
                format!("must be finite and ≥ 0, got {}", l.concentration),
            ));
        }
        if !(l.outlier_radius.is_finite() && l.outlier_radius > 0.0) {
            return Err(invalid(
                "likelihood.outlier_radius",
                format!("must be positive and finite, got {}", l.outlier_radius),
            ));
        }
        if let Some(cap) = l.evidence_cap {
            if !(cap.is_finite() && cap > 0.0) {
                return Err(invalid(
                    "likelihood.evidence_cap",
                    format!("must be positive and finite, got {cap}"),
                ));
            }
        }
        if !(l.evidence_weight.is_finite() && l.evidence_weight > 0.0 && l.evidence_weight <= 1.0) {
            return Err(invalid(
                "likelihood.evidence_weight",
                format!("must be in (0, 1], got {}", l.evidence_weight),
            ));
        }
        if let Some(sigma) = l.speed_spread {
            if !(sigma.is_finite() && sigma >= 0.0) {
                return Err(invalid(
                    "likelihood.speed_spread",
                    format!("must be finite and ≥ 0 (0: no speed evidence), got {sigma}"),
                ));
            }
        }
        if !(l.rest_speed.is_finite() && l.rest_speed > 0.0) {
            return Err(invalid(
                "likelihood.rest_speed",
                format!("must be positive and finite, got {}", l.rest_speed),
            ));
        }
        if let Some(nu) = l.none_prior {
            if !(0.0..1.0).contains(&nu) {
                return Err(invalid(
                    "likelihood.none_prior",
                    format!("must lie in [0, 1) (0: off), got {nu}"),
                ));
            }
        }
        if let Some(k) = l.inside_concentration {
            if !(k.is_finite() && k >= 0.0) {
                return Err(invalid(
                    "likelihood.inside_concentration",
                    format!("must be finite and ≥ 0, got {k}"),
                ));
            }
        }
        if l.inside_concentration.is_some() || l.inside_from_model {
            let field = if l.inside_from_model {
                "likelihood.inside_from_model"
            } else {
                "likelihood.inside_concentration"
            };
            if l.evidence_cap.is_some() || l.gate_position {
                return Err(invalid(
                    field,
                    "the mixture cannot be combined with likelihood.evidence_cap or \
                     likelihood.gate_position, which act on the product form"
                        .to_string(),
                ));
            }
        }
        Ok(())
    }

    /// Checks the config against a goal set of `goals` goals: at least two, at most
    /// [`MAX_GOALS`], and one prior per goal when priors are given.
    pub fn validate_for_goals(&self, goals: usize) -> Result<(), IntentError> {
        self.validate()?;
        if !(2..=MAX_GOALS).contains(&goals) {
            return Err(invalid(
                "goals",
                format!("need 2..={MAX_GOALS} goals to predict among, got {goals}"),
            ));
        }
        if let Some(p) = &self.priors {
            if p.len() != goals {
                return Err(invalid(
                    "priors",
                    format!("has {} values but there are {goals} goals", p.len()),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(c: &PredictorConfig) -> Option<String> {
        match c.validate() {
            Err(IntentError::InvalidConfig { field, .. }) => Some(field),
            _ => None,
        }
    }

    #[test]
    fn default_is_valid_and_round_trips() {
        let c = PredictorConfig::default();
        assert!(c.validate().is_ok());
        let text = toml::to_string(&c).unwrap_or_default();
        let back: PredictorConfig = toml::from_str(&text).unwrap_or_default();
        assert_eq!(back, c);
        assert_eq!(c.memory.cost, MemoryCost::SquaredSteps);
    }

    #[test]
    fn bad_values_name_their_field() {
        let mut c = PredictorConfig {
            window: 1,
            ..Default::default()
        };
        assert_eq!(field_of(&c).as_deref(), Some("window"));
        c.window = 20;
        for eps in [0.0, 1.0, f64::NAN, -0.5] {
            c.epsilon = eps;
            assert_eq!(field_of(&c).as_deref(), Some("epsilon"));
        }
        c.epsilon = 0.01;
        c.priors = Some(vec![1.0, -1.0]);
        assert_eq!(field_of(&c).as_deref(), Some("priors[1]"));
        c.priors = Some(vec![1.0, 2.0]);
        assert!(c.validate().is_ok());
        assert!(c.validate_for_goals(3).is_err());
        assert!(c.validate_for_goals(2).is_ok());
        c.spd.dt = Some(0.0);
        assert_eq!(field_of(&c).as_deref(), Some("spd.dt"));
        c.spd.dt = None;
        for p in [0.5, f64::NAN, -1e-6] {
            c.spd.skip_below = p;
            assert_eq!(field_of(&c).as_deref(), Some("spd.skip_below"));
        }
        c.spd.skip_below = 0.0;
        assert!(c.validate().is_ok());
        c.spd.skip_below = 1e-6;
        // The product form, which the cap applies to.
        c.likelihood.inside_from_model = false;
        c.likelihood.concentration = -1.0;
        assert_eq!(field_of(&c).as_deref(), Some("likelihood.concentration"));
        c.likelihood.concentration = 1.0;
        for r in [0.0, f64::INFINITY, f64::NAN] {
            c.likelihood.outlier_radius = r;
            assert_eq!(field_of(&c).as_deref(), Some("likelihood.outlier_radius"));
        }
        c.likelihood.outlier_radius = 6.0;
        for sigma in [-1.0, f64::NAN, f64::INFINITY] {
            c.likelihood.speed_spread = Some(sigma);
            assert_eq!(field_of(&c).as_deref(), Some("likelihood.speed_spread"));
        }
        c.likelihood.speed_spread = None;
        for s0 in [0.0, -0.1, f64::NAN] {
            c.likelihood.rest_speed = s0;
            assert_eq!(field_of(&c).as_deref(), Some("likelihood.rest_speed"));
        }
        c.likelihood.rest_speed = 0.02;
        for nu in [1.0, -0.5, f64::NAN] {
            c.likelihood.none_prior = Some(nu);
            assert_eq!(field_of(&c).as_deref(), Some("likelihood.none_prior"));
        }
        c.likelihood.none_prior = None;
        for cap in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            c.likelihood.evidence_cap = Some(cap);
            assert_eq!(field_of(&c).as_deref(), Some("likelihood.evidence_cap"));
        }
        c.likelihood.evidence_cap = Some(2.0);
        assert!(c.validate().is_ok());
        c.likelihood.inside_concentration = Some(16.0);
        assert_eq!(
            field_of(&c).as_deref(),
            Some("likelihood.inside_concentration")
        );
        c.likelihood.evidence_cap = None;
        assert!(c.validate().is_ok());
        for k in [-1.0, f64::NAN, f64::INFINITY] {
            c.likelihood.inside_concentration = Some(k);
            assert_eq!(
                field_of(&c).as_deref(),
                Some("likelihood.inside_concentration")
            );
        }
        c.likelihood.inside_concentration = Some(16.0);
        c.likelihood.gate_position = true;
        assert_eq!(
            field_of(&c).as_deref(),
            Some("likelihood.inside_concentration")
        );
        c.likelihood.inside_concentration = None;
        c.likelihood.inside_from_model = true;
        assert_eq!(
            field_of(&c).as_deref(),
            Some("likelihood.inside_from_model")
        );
        c.likelihood.gate_position = false;
        assert!(c.validate().is_ok());
    }

    #[test]
    fn unknown_fields_are_refused() {
        let r: Result<PredictorConfig, _> = toml::from_str("windw = 10\n");
        assert!(r.is_err());
        let r: Result<PredictorConfig, _> = toml::from_str("[memory]\ncost = \"path-length\"\n");
        assert_eq!(r.map(|c| c.memory.cost).ok(), Some(MemoryCost::PathLength));
    }

    #[test]
    fn a_window_below_two_is_refused_by_the_check() {
        for window in [0, 1, MAX_WINDOW + 1] {
            let c = PredictorConfig {
                window,
                ..PredictorConfig::default()
            };
            match c.validate() {
                Err(IntentError::InvalidConfig { field, .. }) => assert_eq!(field, "window"),
                other => panic!("window {window}: {other:?}"),
            }
        }
    }
}
