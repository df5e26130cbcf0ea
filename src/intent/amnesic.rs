//! The amnesic baseline: only the current point counts, and the nearest goal wins. Costs are
//! the distances |U_T − G|, turned into probabilities by the same max-entropy rule (eq. 9).

use glam::DVec3;

use super::config::PredictorConfig;
use super::posterior::{max_entropy, normalised_priors};
use super::{GoalPredictor, Posterior, Window, MAX_GOALS};

pub struct Amnesic {
    epsilon: f64,
    priors_cfg: Option<Vec<f64>>,
    priors: [f64; MAX_GOALS],
    goals: [DVec3; MAX_GOALS],
    count: usize,
}

impl Amnesic {
    pub fn new(cfg: &PredictorConfig) -> Self {
        Self {
            epsilon: cfg.epsilon,
            priors_cfg: cfg.priors.clone(),
            priors: [0.0; MAX_GOALS],
            goals: [DVec3::ZERO; MAX_GOALS],
            count: 0,
        }
    }
}

impl GoalPredictor for Amnesic {
    fn name(&self) -> &'static str {
        "amnesic"
    }

    fn set_goals(&mut self, goals: &[DVec3]) {
        self.count = goals.len().min(MAX_GOALS);
        self.goals[..self.count].copy_from_slice(&goals[..self.count]);
        normalised_priors(self.priors_cfg.as_deref(), self.count, &mut self.priors);
    }

    fn reset(&mut self) {}

    fn step(&mut self, window: &Window, out: &mut Posterior) {
        let mut costs = [f64::INFINITY; MAX_GOALS];
        if let Some(o) = window.latest() {
            for (c, g) in costs.iter_mut().zip(&self.goals[..self.count]) {
                *c = o.position.distance(*g);
            }
        }
        max_entropy(&costs[..self.count], &self.priors, self.epsilon, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::intent::Observation;

    #[test]
    fn nearest_goal_wins() {
        let mut a = Amnesic::new(&PredictorConfig::default());
        a.set_goals(&[DVec3::ZERO, DVec3::X]);
        let mut w = Window::new(2);
        w.push(Observation {
            position: DVec3::new(0.8, 0.0, 0.0),
            ..Default::default()
        });
        let mut out = Posterior::default();
        a.step(&w, &mut out);
        assert_eq!(out.best, Some(1));
        // Costs 0.8 and 0.2: goal 0 gets ε^4 relative to ε.
        let ratio = out.probabilities[0] / out.probabilities[1];
        assert!((ratio - 0.01f64.powi(3)).abs() < 1e-12);
    }
}
