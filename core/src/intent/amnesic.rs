//! The amnesic baseline: only the current point counts, and the nearest goal wins. Costs are
//! the distances |U_T − G|, turned into probabilities by the same max-entropy rule (eq. 9).

use glam::DVec3;

use super::config::PredictorConfig;
use super::goal_slots::GoalSlots;
use super::posterior::max_entropy;
use super::{GoalPredictor, Posterior, Window, MAX_GOALS};

pub struct Amnesic {
    epsilon: f64,
    slots: GoalSlots,
}

impl Amnesic {
    pub fn new(cfg: &PredictorConfig) -> Self {
        Self {
            epsilon: cfg.epsilon,
            slots: GoalSlots::new(cfg.priors.clone()),
        }
    }
}

impl GoalPredictor for Amnesic {
    fn name(&self) -> &'static str {
        "amnesic"
    }

    fn set_goals(&mut self, goals: &[DVec3]) {
        self.slots.set(goals);
    }

    fn reset(&mut self) {}

    fn step(&mut self, window: &Window, out: &mut Posterior) {
        let mut costs = [f64::INFINITY; MAX_GOALS];
        if let Some(o) = window.latest() {
            for (c, g) in costs.iter_mut().zip(&self.slots.goals[..self.slots.count]) {
                *c = o.position.distance(*g);
            }
        }
        max_entropy(
            &costs[..self.slots.count],
            &self.slots.priors,
            self.epsilon,
            out,
        );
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
