//! (Named `memory_based` rather than `memory` so it is not confused with the services
//! layer's `memory` module, which measures the processes' RSS; the method is still called
//! `memory` in configs, CLIs and on the wire.)
//!
//! The memory-based baseline of Dragan & Srinivasa (paper eq. 13):
//! P(g | ξ_{s→x}) ∝ P(g) · exp(−C(ξ_{s→x}) − C*(x→g)) / exp(−C*(s→g)).
//!
//! The history cost C(ξ_{s→x}) is the same for every goal and cancels in the normalisation,
//! so what ranks the goals is C*(x→g) − C*(s→g), the progress made towards g. With the
//! path-length cost that is |x − g| − |s − g|, which ties exactly for goals collinear with
//! the start; with the sum-of-squared-steps cost (the optimal value ∝ |a − b|²) it is
//! |x − g|² − |s − g|² = d² − 2 d·(g − s)… which favours the farther goal: the bias the paper
//! reports, and the default.
//!
//! The exponent is made unit-free by the mean optimal cost from the start, C̄ = mean_g C*(s→g):
//! β = −ln ε / C̄, so a goal whose excess cost equals C̄ has ε times the best goal's weight.

use glam::DVec3;

use super::config::{MemoryCost, PredictorConfig};
use super::goal_slots::GoalSlots;
use super::posterior::softmin;
use super::{GoalPredictor, Posterior, Window, MAX_GOALS};

pub struct MemoryBased {
    cost: MemoryCost,
    epsilon: f64,
    slots: GoalSlots,
    start: Option<DVec3>,
}

impl MemoryBased {
    pub fn new(cfg: &PredictorConfig) -> Self {
        Self {
            cost: cfg.memory.cost,
            epsilon: cfg.epsilon,
            slots: GoalSlots::new(cfg.priors.clone()),
            start: None,
        }
    }

    fn optimal(&self, a: DVec3, b: DVec3) -> f64 {
        match self.cost {
            MemoryCost::PathLength => a.distance(b),
            MemoryCost::SquaredSteps => a.distance_squared(b),
        }
    }
}

impl GoalPredictor for MemoryBased {
    fn name(&self) -> &'static str {
        "memory"
    }

    fn set_goals(&mut self, goals: &[DVec3]) {
        self.slots.set(goals);
        self.reset();
    }

    fn reset(&mut self) {
        self.start = None;
    }

    fn step(&mut self, window: &Window, out: &mut Posterior) {
        let Some(x) = window.latest().map(|o| o.position) else {
            softmin(
                &[f64::NAN; MAX_GOALS][..self.slots.count],
                &self.slots.priors,
                1.0,
                out,
            );
            return;
        };
        // A window holding a single observation is the start of a new approach.
        if self.start.is_none() || window.len() == 1 {
            self.start = Some(window.first().map_or(x, |o| o.position));
        }
        let s = self.start.unwrap_or(x);
        let mut costs = [0.0; MAX_GOALS];
        let mut mean_start = 0.0;
        for (c, g) in costs.iter_mut().zip(&self.slots.goals[..self.slots.count]) {
            let from_start = self.optimal(s, *g);
            mean_start += from_start;
            *c = self.optimal(x, *g) - from_start;
        }
        mean_start /= self.slots.count.max(1) as f64;
        let beta = if mean_start > 0.0 && mean_start.is_finite() {
            -self.epsilon.ln() / mean_start
        } else {
            0.0
        };
        softmin(&costs[..self.slots.count], &self.slots.priors, beta, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::intent::Observation;

    fn run(cost: MemoryCost, path: &[DVec3], goals: &[DVec3]) -> Posterior {
        let mut cfg = PredictorConfig::default();
        cfg.memory.cost = cost;
        let mut m = MemoryBased::new(&cfg);
        m.set_goals(goals);
        let mut w = Window::new(20);
        let mut out = Posterior::default();
        for (i, p) in path.iter().enumerate() {
            w.push(Observation {
                seq: i as u64,
                position: *p,
                ..Default::default()
            });
            m.step(&w, &mut out);
        }
        out
    }

    #[test]
    fn squared_cost_prefers_the_farther_collinear_goal() {
        let goals = [DVec3::new(0.3, 0.0, 0.0), DVec3::new(0.6, 0.0, 0.0)];
        let path: Vec<DVec3> = (0..10).map(|i| DVec3::X * (i as f64 * 0.02)).collect();
        let sq = run(MemoryCost::SquaredSteps, &path, &goals);
        assert_eq!(sq.best, Some(1));
        assert!(sq.confidence > 0.0);
        let pl = run(MemoryCost::PathLength, &path, &goals);
        assert!(pl.confidence < 1e-9, "{}", pl.confidence);
    }

    #[test]
    fn progress_towards_a_goal_wins() {
        let goals = [DVec3::new(0.5, 0.5, 0.0), DVec3::new(0.5, -0.5, 0.0)];
        let path: Vec<DVec3> = (0..10)
            .map(|i| DVec3::new(i as f64 * 0.03, i as f64 * 0.03, 0.0))
            .collect();
        for cost in [MemoryCost::PathLength, MemoryCost::SquaredSteps] {
            assert_eq!(run(cost, &path, &goals).best, Some(0));
        }
    }
}
