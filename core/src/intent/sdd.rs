//! SDD, short-term directionality deviation (paper eq. 8):
//! C_G = Σ_{t=T−(N−1)}^{T} |1 − cos∠(f̂(ξ_t − G), ξ̇_t)|.
//!
//! Each observation's N terms are computed once, when it enters the window, and cached per
//! goal, so a step costs one f̂ per goal plus a sum.
//!
//! Near-zero velocities: where the observed speed is below `min_speed`, or the model's speed
//! below `min_model_speed` (the model has arrived at G), the direction is undefined and the
//! sample carries no evidence: it scores 1, the deviation of an orthogonal motion (cos = 0),
//! the same for every goal whose direction is undefined. A resting hand therefore leaves the
//! goals tied (confidence 0). Non-finite inputs are treated the same way.

use std::sync::Arc;

use glam::DVec3;

use super::config::{PredictorConfig, SddConfig};
use super::goal_slots::GoalSlots;
use super::mirror::Mirror;
use super::posterior::max_entropy;
use super::{GoalPredictor, Observation, Posterior, Window, MAX_GOALS};
use crate::assist::Obstacles;
use crate::behavior::{Gmr, Lanes, LANES};

pub struct Sdd {
    gmr: Arc<Gmr>,
    cfg: SddConfig,
    epsilon: f64,
    slots: GoalSlots,
    mirror: Mirror,
    /// terms[slot * MAX_GOALS + g]: the deviation of the observation in `slot` from goal g.
    terms: Vec<f64>,
    /// The field is modulated round these ([`GoalPredictor::set_obstacles`]).
    obstacles: Obstacles,
}

impl Sdd {
    pub fn new(cfg: &PredictorConfig, gmr: Arc<Gmr>) -> Self {
        let mirror = Mirror::new(cfg.window);
        let terms = vec![0.0; mirror.capacity() * MAX_GOALS];
        Self {
            gmr,
            cfg: cfg.sdd,
            epsilon: cfg.epsilon,
            slots: GoalSlots::new(cfg.priors.clone()),
            mirror,
            terms,
            obstacles: Obstacles::none(),
        }
    }

    /// The observation's term for every goal, f̂ evaluated for [`LANES`] goals at once.
    fn compute_slot(&mut self, i: usize) {
        let o = *self.mirror.get(i);
        let slot = self.mirror.slot(i);
        let row = &mut self.terms[slot * MAX_GOALS..(slot + 1) * MAX_GOALS];
        let count = self.slots.count;
        let pos = Lanes::splat(o.position);
        for (b, goals) in self.slots.goals[..count].chunks(LANES).enumerate() {
            let mut g = Lanes::splat(goals[goals.len() - 1]);
            for (l, goal) in goals.iter().enumerate() {
                g.set(l, *goal);
            }
            let f = self.gmr.velocity_lanes(&pos.sub(&g));
            for l in 0..goals.len() {
                let f = self.obstacles.modulate(o.position, f.get(l));
                row[b * LANES + l] = deviation(&self.cfg, &o, f);
            }
        }
    }
}

/// One term of eq. 8 given the model's velocity `f` = f̂(ξ_t − G), with the near-zero rules
/// of the module docs.
pub(super) fn deviation(cfg: &SddConfig, o: &Observation, f: DVec3) -> f64 {
    let v = o.velocity;
    let speed = v.length();
    if !(speed.is_finite() && speed > cfg.min_speed) || speed == 0.0 {
        return 1.0;
    }
    let model_speed = f.length();
    if !(model_speed.is_finite() && model_speed > cfg.min_model_speed) || model_speed == 0.0 {
        return 1.0;
    }
    let cos = (f.dot(v) / (model_speed * speed)).clamp(-1.0, 1.0);
    (1.0 - cos).abs()
}

impl GoalPredictor for Sdd {
    fn name(&self) -> &'static str {
        "sdd"
    }

    fn set_goals(&mut self, goals: &[DVec3]) {
        self.slots.set(goals);
        self.reset();
    }

    fn reset(&mut self) {
        self.mirror.clear();
    }

    fn set_obstacles(&mut self, obstacles: &Obstacles) {
        self.obstacles = *obstacles;
        self.reset();
    }

    fn step(&mut self, window: &Window, out: &mut Posterior) {
        for i in self.mirror.sync(window).stale(self.mirror.view()) {
            self.compute_slot(i);
        }
        let costs = self.mirror.sum_in_view(&self.terms, self.slots.count);
        max_entropy(
            &costs[..self.slots.count],
            &self.slots.priors,
            self.epsilon,
            out,
        );
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::behavior::{Component, SedsParams};

    /// f̂(ξ) = −ξ: straight lines to the goal.
    pub(crate) fn radial() -> Arc<Gmr> {
        let p = SedsParams {
            dim: 3,
            components: vec![Component {
                prior: 1.0,
                mu_x: vec![0.0; 3],
                sigma_x: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                a: vec![-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0],
            }],
        };
        Arc::new(Gmr::new(&p).unwrap_or_else(|e| panic!("{e}")))
    }

    fn obs(seq: u64, position: DVec3, velocity: DVec3) -> Observation {
        Observation {
            seq,
            time: seq as f64 * 0.02,
            position,
            velocity,
        }
    }

    #[test]
    fn heading_goal_wins_and_cached_equals_fresh() {
        let cfg = PredictorConfig {
            window: 5,
            ..Default::default()
        };
        let goals = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];
        let mut sdd = Sdd::new(&cfg, radial());
        sdd.set_goals(&goals);
        let mut w = Window::new(5);
        let mut out = Posterior::default();
        for s in 0..12 {
            let p = DVec3::new(s as f64 * 0.05, 0.0, 0.0);
            w.push(obs(s, p, DVec3::X));
            sdd.step(&w, &mut out);
        }
        assert_eq!(out.best, Some(0));
        assert!(out.confidence > 0.9);
        // A fresh predictor on the same window computes the same costs.
        let mut fresh = Sdd::new(&cfg, radial());
        fresh.set_goals(&goals);
        let mut out2 = Posterior::default();
        fresh.step(&w, &mut out2);
        assert_eq!(out.costs, out2.costs);
    }

    #[test]
    fn resting_hand_ties_and_arrival_costs_one() {
        let cfg = PredictorConfig::default();
        let g = radial();
        let dev = |o: &Observation, goal: DVec3| {
            deviation(&cfg.sdd, o, g.velocity_towards(o.position, goal))
        };
        let o = obs(0, DVec3::X, DVec3::ZERO);
        assert_eq!(dev(&o, DVec3::ZERO), 1.0);
        let at_goal = obs(0, DVec3::X, DVec3::Y);
        assert_eq!(dev(&at_goal, DVec3::X), 1.0);
        let away = obs(0, DVec3::X, DVec3::X);
        assert!((dev(&away, DVec3::ZERO) - 2.0).abs() < 1e-12);
        let mut sdd = Sdd::new(&cfg, g);
        sdd.set_goals(&[DVec3::ZERO, DVec3::Y]);
        let mut w = Window::new(20);
        w.push(o);
        let mut out = Posterior::default();
        sdd.step(&w, &mut out);
        assert_eq!(out.confidence, 0.0);
        assert!((out.probabilities[0] - 0.5).abs() < 1e-12);
    }
}
