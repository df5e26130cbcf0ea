//! Fusion of SDD and SPD: the product of their two posteriors, P(G) ∝ P(G) ε^{r_SDD + r_SPD}
//! with r = C_G / C_min the cost ratio each method's own posterior is built on (eq. 9 with
//! β = −ln ε / C_min).
//!
//! Why: on real motion the two fail on different shapes — SDD compares local directions,
//! so it is fooled where the model's field is poor between demonstrations; SPD compares
//! short paths, so it is fooled where a wrong goal's rollout happens to run along the same
//! stretch (BENCHMARKS.md, LASA per shape). Multiplying the posteriors (a product of
//! experts) keeps a goal only when both find it plausible, and because each factor
//! depends on cost *ratios* only, the combination needs no weight between a
//! dimensionless angle sum and a path distance in length units, and it is the same in
//! millimetres and metres. No setting is added, so nothing had to be tuned.
//!
//! SDD and SPD run unchanged inside; a step costs one step of each and allocates nothing.

use std::sync::Arc;

use glam::DVec3;

use super::config::PredictorConfig;
use super::goal_slots::GoalSlots;
use super::posterior::softmin;
use super::sdd::Sdd;
use super::spd::Spd;
use super::{GoalPredictor, Posterior, Window, MAX_GOALS};
use crate::behavior::Gmr;

pub struct Fusion {
    sdd: Sdd,
    spd: Spd,
    epsilon: f64,
    slots: GoalSlots,
    sdd_out: Posterior,
    spd_out: Posterior,
}

impl Fusion {
    pub fn new(cfg: &PredictorConfig, gmr: Arc<Gmr>) -> Self {
        // Every SPD cost exactly: SPD's skipping bounds a goal's probability under SPD's own
        // posterior, not under the fused one, where SDD's evidence can lift it.
        let mut exact = cfg.clone();
        exact.spd.skip_below = 0.0;
        Self {
            sdd: Sdd::new(cfg, gmr.clone()),
            spd: Spd::new(&exact, gmr),
            epsilon: cfg.epsilon,
            slots: GoalSlots::new(cfg.priors.clone()),
            sdd_out: Posterior::default(),
            spd_out: Posterior::default(),
        }
    }
}

/// r_G = C_G / C_min over the finite costs: 1 for the best goal, k for k times its cost.
/// A zero minimum makes every other goal infinitely worse (as β = ∞ does in eq. 9); no
/// finite cost at all is no evidence (every r = 0, so the other method decides alone).
fn ratios(costs: &[f64], out: &mut [f64]) {
    let c_min = costs
        .iter()
        .copied()
        .filter(|c| c.is_finite())
        .map(|c| c.max(0.0))
        .fold(f64::INFINITY, f64::min);
    for (r, &c) in out.iter_mut().zip(costs) {
        *r = if !c_min.is_finite() {
            0.0
        } else if c.is_nan() || !c.is_finite() {
            f64::INFINITY
        } else if c_min > 0.0 {
            c.max(0.0) / c_min
        } else if c <= 0.0 {
            0.0
        } else {
            f64::INFINITY
        };
    }
}

impl GoalPredictor for Fusion {
    fn name(&self) -> &'static str {
        "fusion"
    }

    fn set_goals(&mut self, goals: &[DVec3]) {
        self.slots.set(goals);
        self.sdd.set_goals(goals);
        self.spd.set_goals(goals);
    }

    fn reset(&mut self) {
        self.sdd.reset();
        self.spd.reset();
    }

    fn set_obstacles(&mut self, obstacles: &crate::assist::Obstacles) {
        self.sdd.set_obstacles(obstacles);
        self.spd.set_obstacles(obstacles);
    }

    fn step(&mut self, window: &Window, out: &mut Posterior) {
        self.sdd.step(window, &mut self.sdd_out);
        self.spd.step(window, &mut self.spd_out);
        let n = self.slots.count;
        let mut r_sdd = [0.0; MAX_GOALS];
        let mut r_spd = [0.0; MAX_GOALS];
        ratios(&self.sdd_out.costs[..n], &mut r_sdd[..n]);
        ratios(&self.spd_out.costs[..n], &mut r_spd[..n]);
        let mut fused = [0.0; MAX_GOALS];
        for g in 0..n {
            fused[g] = r_sdd[g] + r_spd[g];
        }
        // P ∝ prior · ε^{fused}: softmin with β = −ln ε on the summed ratios.
        softmin(&fused[..n], &self.slots.priors, -self.epsilon.ln(), out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::intent::posterior::max_entropy;
    use crate::intent::sdd::tests::radial;
    use crate::intent::Observation;

    #[test]
    fn the_fused_posterior_is_the_normalised_product_of_both() {
        let cfg = PredictorConfig {
            window: 6,
            ..Default::default()
        };
        let goals = [
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.7, 0.7, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        let gmr = radial();
        let mut fusion = Fusion::new(&cfg, gmr.clone());
        let mut sdd = Sdd::new(&cfg, gmr.clone());
        let mut spd = Spd::new(&cfg, gmr);
        fusion.set_goals(&goals);
        sdd.set_goals(&goals);
        spd.set_goals(&goals);
        let mut w = Window::new(6);
        let (mut o, mut a, mut b) = Default::default();
        for s in 0..10u64 {
            // A slightly curved approach towards the first goal.
            let t = s as f64 * 0.04;
            let p = DVec3::new(t, 0.1 * t * (1.0 - t), 0.0);
            let v = DVec3::new(1.0, 0.1 - 0.2 * t, 0.0);
            w.push(Observation {
                seq: s,
                time: s as f64 * 0.02,
                position: p,
                velocity: v,
            });
            fusion.step(&w, &mut o);
            sdd.step(&w, &mut a);
            spd.step(&w, &mut b);
        }
        let a: &Posterior = &a;
        let b: &Posterior = &b;
        let o: &Posterior = &o;
        let prod: Vec<f64> = (0..3)
            .map(|g| a.probabilities[g] * b.probabilities[g] * 3.0)
            .collect();
        let sum: f64 = prod.iter().sum();
        for (g, p) in prod.iter().enumerate() {
            assert!(
                (o.probabilities[g] - p / sum).abs() < 1e-9,
                "goal {g}: fused {} vs product {}",
                o.probabilities[g],
                p / sum
            );
        }
        assert_eq!(o.best, Some(0));
        // And both factors are the methods' own eq.-9 posteriors.
        let mut again = Posterior::default();
        max_entropy(&a.costs[..3], &[1.0 / 3.0; 3], cfg.epsilon, &mut again);
        assert_eq!(again.probabilities, a.probabilities);
    }

    #[test]
    fn ratios_handle_zero_and_missing_costs() {
        let mut r = [0.0; 3];
        ratios(&[2.0, 4.0, f64::NAN], &mut r);
        assert_eq!(r, [1.0, 2.0, f64::INFINITY]);
        ratios(&[0.0, 1.0, 0.0], &mut r);
        assert_eq!(r, [0.0, f64::INFINITY, 0.0]);
        ratios(&[f64::INFINITY, f64::NAN, f64::INFINITY], &mut r);
        assert_eq!(r, [0.0, 0.0, 0.0]);
    }
}
