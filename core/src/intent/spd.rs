//! SPD, short-term path distance (paper eq. 7): C_G = DTW(ζ_{U_{T−(N−1)}→U_T} ⊕ ξ*_{U_T→G},
//! ζ*_{U_{T−(N−1)}→G}), the distance between the observed window continued by the model's
//! path from U_T and the path the model would have taken from the window's first point.
//!
//! Rollouts dominate the cost, so each is computed once: when an observation enters the
//! window its rollout to every goal (N + horizon points) is stored in a per-goal ring slot.
//! That same rollout serves twice: now as ξ*_{U_T→G}, and N − 1 steps later, when the
//! observation has become the window's first, as the reference ζ*_{U_{T−(N−1)}→G}. A step
//! therefore rolls out once per goal and runs one DTW per goal; nothing is allocated.

use std::sync::Arc;

use glam::DVec3;

use super::config::{PredictorConfig, SpdConfig};
use super::goal_slots::GoalSlots;
use super::mirror::{Mirror, Sync};
use super::posterior::max_entropy;
use super::{GoalPredictor, Posterior, Window, MAX_GOALS};
use crate::behavior::{dtw_distance, DtwScratch, Gmr};

/// Rollout step used before two observations give a sample interval (50 Hz, the paper's rate).
const FALLBACK_DT: f64 = 0.02;

pub struct Spd {
    gmr: Arc<Gmr>,
    cfg: SpdConfig,
    epsilon: f64,
    slots: GoalSlots,
    mirror: Mirror,
    /// Points per stored rollout: N + horizon.
    len: usize,
    /// rollouts[(slot * count + g) * len ..][..len]: the rollout from that slot's position to g.
    rollouts: Vec<DVec3>,
    /// Points actually used of each rollout (fewer than `len` when it converged early).
    lengths: Vec<usize>,
    joined: Vec<DVec3>,
    dtw: DtwScratch,
}

impl Spd {
    pub fn new(cfg: &PredictorConfig, gmr: Arc<Gmr>) -> Self {
        let mirror = Mirror::new(cfg.window);
        let len = mirror.capacity() + cfg.spd.horizon.max(1);
        Self {
            gmr,
            cfg: cfg.spd,
            epsilon: cfg.epsilon,
            slots: GoalSlots::new(cfg.priors.clone()),
            mirror,
            len,
            rollouts: Vec::new(),
            lengths: Vec::new(),
            joined: Vec::with_capacity(2 * len),
            dtw: DtwScratch::with_capacity(2 * len),
        }
    }

    fn dt(&self, window: &Window) -> f64 {
        if let Some(dt) = self.cfg.dt {
            return dt;
        }
        match (window.first(), window.latest()) {
            (Some(a), Some(b)) if window.len() >= 2 => {
                let dt = (b.time - a.time) / (window.len() - 1) as f64;
                if dt.is_finite() && dt > 0.0 {
                    dt
                } else {
                    FALLBACK_DT
                }
            }
            _ => FALLBACK_DT,
        }
    }

    fn compute_slot(&mut self, i: usize, dt: f64) {
        let start = self.mirror.get(i).position;
        let slot = self.mirror.slot(i);
        for g in 0..self.slots.count {
            let base = (slot * self.slots.count + g) * self.len;
            let path = &mut self.rollouts[base..base + self.len];
            self.lengths[slot * self.slots.count + g] = rollout(
                &self.gmr,
                start,
                self.slots.goals[g],
                dt,
                self.cfg.tolerance,
                path,
            );
        }
    }
}

/// Forward Euler of ξ̇ = f̂(ξ − G) into `path`, at most `path.len()` points, stopping after
/// the first point within `tolerance` of the goal; returns the number of points written. A
/// non-finite state repeats the last finite point, so the path stays usable.
fn rollout(
    gmr: &Gmr,
    start: DVec3,
    goal: DVec3,
    dt: f64,
    tolerance: f64,
    path: &mut [DVec3],
) -> usize {
    let mut x = start;
    let tol2 = tolerance * tolerance;
    for (i, p) in path.iter_mut().enumerate() {
        *p = x;
        if tol2 > 0.0 && x.distance_squared(goal) <= tol2 {
            return i + 1;
        }
        let next = x + gmr.velocity_towards(x, goal) * dt;
        if next.is_finite() {
            x = next;
        }
    }
    path.len()
}

impl GoalPredictor for Spd {
    fn name(&self) -> &'static str {
        "spd"
    }

    fn set_goals(&mut self, goals: &[DVec3]) {
        self.slots.set(goals);
        self.rollouts = vec![DVec3::ZERO; self.mirror.capacity() * self.slots.count * self.len];
        self.lengths = vec![1; self.mirror.capacity() * self.slots.count];
        self.reset();
    }

    fn reset(&mut self) {
        self.mirror.clear();
    }

    fn step(&mut self, window: &Window, out: &mut Posterior) {
        let dt = self.dt(window);
        match self.mirror.sync(window) {
            Sync::Unchanged => {}
            Sync::Appended => self.compute_slot(self.mirror.view() - 1, dt),
            Sync::Rebuilt => {
                for i in 0..self.mirror.view() {
                    self.compute_slot(i, dt);
                }
            }
        }
        let n = self.mirror.view();
        let mut costs = [f64::INFINITY; MAX_GOALS];
        if n > 0 {
            let first = self.mirror.slot(0);
            let last = self.mirror.slot(n - 1);
            for (g, cost) in costs.iter_mut().enumerate().take(self.slots.count) {
                let reference = (first * self.slots.count + g) * self.len;
                let reference_len = self.lengths[first * self.slots.count + g];
                let tail = (last * self.slots.count + g) * self.len;
                let tail_len = self.lengths[last * self.slots.count + g];
                self.joined.clear();
                for i in 0..n {
                    self.joined.push(self.mirror.get(i).position);
                }
                // ξ*_{U_T→G} without U_T itself, cut so the joined path is no longer than the
                // stored rollouts (a model-following user then scores exactly zero).
                let take = (tail_len - 1).min(self.len.saturating_sub(n));
                self.joined
                    .extend_from_slice(&self.rollouts[tail + 1..tail + 1 + take]);
                *cost = dtw_distance(
                    &self.joined,
                    &self.rollouts[reference..reference + reference_len],
                    &mut self.dtw,
                );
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
    use crate::behavior::{Component, SedsParams};
    use crate::intent::Observation;

    fn spiral() -> Arc<Gmr> {
        let w = 1.0;
        let p = SedsParams {
            dim: 2,
            components: vec![Component {
                prior: 1.0,
                mu_x: vec![0.0; 2],
                sigma_x: vec![1.0, 0.0, 0.0, 1.0],
                a: vec![-2.0, -2.0 * w, 2.0 * w, -2.0],
            }],
        };
        Arc::new(Gmr::new(&p).unwrap_or_else(|e| panic!("{e}")))
    }

    #[test]
    fn model_following_user_scores_zero_for_its_goal() {
        let gmr = spiral();
        let goals = [DVec3::new(0.3, 0.1, 0.0), DVec3::new(-0.3, 0.2, 0.0)];
        let cfg = PredictorConfig {
            window: 6,
            ..Default::default()
        };
        let mut spd = Spd::new(&cfg, gmr.clone());
        spd.set_goals(&goals);
        let mut path = vec![DVec3::ZERO; 30];
        rollout(
            &gmr,
            DVec3::new(0.0, -0.5, 0.0),
            goals[0],
            0.02,
            0.0,
            &mut path,
        );
        let mut w = Window::new(6);
        let mut out = Posterior::default();
        for (s, p) in path.iter().enumerate() {
            w.push(Observation {
                seq: s as u64,
                time: s as f64 * 0.02,
                position: *p,
                velocity: gmr.velocity_towards(*p, goals[0]),
            });
            spd.step(&w, &mut out);
        }
        assert_eq!(out.best, Some(0));
        assert!(out.costs[0] < 1e-9, "{}", out.costs[0]);
        assert!(out.costs[1] > 1e-3);
        // Cached rollouts give the same costs as a fresh predictor on the same window.
        let mut fresh = Spd::new(&cfg, gmr);
        fresh.set_goals(&goals);
        let mut out2 = Posterior::default();
        fresh.step(&w, &mut out2);
        for g in 0..2 {
            assert!((out.costs[g] - out2.costs[g]).abs() < 1e-12);
        }
    }
}
