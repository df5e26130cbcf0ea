//! The candidate goals and their normalised priors, held the same way by every predictor.

use glam::DVec3;

use super::posterior::normalised_priors;
use super::MAX_GOALS;

/// Fixed-size storage for the goal set, so that setting goals is the only place that
/// touches the configured priors and a step never allocates.
#[derive(Debug, Clone)]
pub struct GoalSlots {
    priors_cfg: Option<Vec<f64>>,
    /// Normalised P(G), entries past `count` zero.
    pub priors: [f64; MAX_GOALS],
    pub goals: [DVec3; MAX_GOALS],
    pub count: usize,
}

impl GoalSlots {
    pub fn new(priors_cfg: Option<Vec<f64>>) -> Self {
        Self {
            priors_cfg,
            priors: [0.0; MAX_GOALS],
            goals: [DVec3::ZERO; MAX_GOALS],
            count: 0,
        }
    }

    /// Takes the first `MAX_GOALS` of `goals` and normalises the configured priors for them.
    pub fn set(&mut self, goals: &[DVec3]) {
        self.count = goals.len().min(MAX_GOALS);
        self.goals[..self.count].copy_from_slice(&goals[..self.count]);
        normalised_priors(self.priors_cfg.as_deref(), self.count, &mut self.priors);
    }
}
