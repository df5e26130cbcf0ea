//! The simulated user: a hand that approaches a goal following a behaviour model of its own
//! (its own dynamical system, not the learned one), with correlated noise, at 50 Hz by
//! default, and that can change its mind at given steps; or the replay of a recorded
//! trajectory. Both yield samples one at a time, so the pipeline's publisher and the offline
//! evaluation consume them alike.

use std::sync::Arc;

use glam::DVec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::data::Trajectory;
use crate::behavior::Gmr;

/// One sample of the user's hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UserSample {
    /// Seconds since the approach began.
    pub time: f64,
    pub position: DVec3,
    /// The velocity the hand moves with from this sample on (simulated) or the backward
    /// difference (replay).
    pub velocity: DVec3,
    /// Index of the goal the user intends at this sample.
    pub goal: usize,
}

/// How the simulated user moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimUserConfig {
    /// Sample rate, Hz (the paper records at 50 Hz).
    pub rate_hz: f64,
    /// Velocity noise, as a fraction of the current speed (signal-dependent, as human motor
    /// noise is), per axis standard deviation.
    pub noise: f64,
    /// Correlation of the noise from one sample to the next, in [0, 1): hands drift, they do
    /// not jitter white.
    pub noise_correlation: f64,
    /// The hand never moves faster than this (model units/s).
    pub speed_limit: f64,
    /// The approach ends once within this distance of the final goal.
    pub tolerance: f64,
    /// Hard limit on samples.
    pub max_steps: usize,
    pub seed: u64,
}

impl Default for SimUserConfig {
    fn default() -> Self {
        Self {
            rate_hz: 50.0,
            noise: 0.15,
            noise_correlation: 0.8,
            speed_limit: 0.25,
            tolerance: 0.03,
            max_steps: 1000,
            seed: 1,
        }
    }
}

/// A user approaching `goals[goal]` along its own dynamics ξ̇ = f(ξ − G) + noise.
#[derive(Debug, Clone)]
pub struct SimulatedUser {
    own: Arc<Gmr>,
    goals: Vec<DVec3>,
    goal: usize,
    /// (step, new goal index), applied when the step is reached.
    changes: Vec<(usize, usize)>,
    cfg: SimUserConfig,
    rng: ChaCha8Rng,
    noise: DVec3,
    position: DVec3,
    step: usize,
    done: bool,
}

impl SimulatedUser {
    /// A user at `start` heading for `goals[goal]`. `goal` must index `goals`.
    pub fn new(
        own: Arc<Gmr>,
        goals: Vec<DVec3>,
        start: DVec3,
        goal: usize,
        cfg: SimUserConfig,
    ) -> Self {
        Self {
            own,
            goal: goal.min(goals.len().saturating_sub(1)),
            goals,
            changes: Vec::new(),
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            noise: DVec3::ZERO,
            position: start,
            step: 0,
            done: false,
        }
    }

    /// From sample `step` on, the user heads for `goals[goal]` instead (the paper's change of
    /// goal at the 40th motion step).
    pub fn change_goal_at(mut self, step: usize, goal: usize) -> Self {
        if goal < self.goals.len() {
            self.changes.push((step, goal));
            self.changes.sort_by_key(|c| c.0);
        }
        self
    }

    /// The next sample, or `None` once the hand has arrived (or `max_steps` passed).
    pub fn next_sample(&mut self) -> Option<UserSample> {
        if self.done || self.step >= self.cfg.max_steps || self.goals.is_empty() {
            return None;
        }
        for &(s, g) in &self.changes {
            if s == self.step {
                self.goal = g;
            }
        }
        let target = self.goals[self.goal];
        let pending = self.changes.iter().any(|c| c.0 > self.step);
        let arrived = self.position.distance(target) <= self.cfg.tolerance;
        let dt = 1.0 / self.cfg.rate_hz;
        let mut v = self.own.velocity_towards(self.position, target);
        let speed = v.length();
        if speed > self.cfg.speed_limit {
            v *= self.cfg.speed_limit / speed;
        }
        let rho = self.cfg.noise_correlation.clamp(0.0, 0.999);
        let white = DVec3::new(self.gauss(), self.gauss(), self.gauss());
        self.noise = rho * self.noise + (1.0 - rho * rho).sqrt() * white;
        let mut moved = v + self.noise * (self.cfg.noise * v.length());
        if self.own.dim() == 2 {
            moved.z = 0.0;
        }
        if arrived && !pending {
            moved = DVec3::ZERO;
            self.done = true;
        }
        let sample = UserSample {
            time: self.step as f64 * dt,
            position: self.position,
            velocity: moved,
            goal: self.goal,
        };
        self.position += moved * dt;
        self.step += 1;
        Some(sample)
    }

    fn gauss(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    /// Runs the approach to the end and records it as an evaluation trajectory.
    pub fn record(mut self, id: &str) -> Trajectory {
        let mut tr = Trajectory {
            id: id.to_string(),
            times: Vec::new(),
            positions: Vec::new(),
            goals: Vec::new(),
        };
        while let Some(s) = self.next_sample() {
            tr.times.push(s.time);
            tr.positions.push(s.position);
            tr.goals.push(s.goal);
        }
        tr
    }
}

impl Iterator for SimulatedUser {
    type Item = UserSample;

    fn next(&mut self) -> Option<UserSample> {
        self.next_sample()
    }
}

/// Replays a recorded trajectory sample by sample, velocities by backward difference.
#[derive(Debug, Clone)]
pub struct Replay {
    trajectory: Trajectory,
    next: usize,
}

impl Replay {
    pub fn new(trajectory: Trajectory) -> Self {
        Self {
            trajectory,
            next: 0,
        }
    }
}

impl Iterator for Replay {
    type Item = UserSample;

    fn next(&mut self) -> Option<UserSample> {
        let i = self.next;
        let tr = &self.trajectory;
        if i >= tr.len() {
            return None;
        }
        self.next += 1;
        Some(UserSample {
            time: tr.times[i] - tr.times[0],
            position: tr.positions[i],
            velocity: tr.velocity(i),
            goal: tr.goals[i],
        })
    }
}

/// Either source of user input, for callers that take one or the other from a flag.
#[derive(Debug, Clone)]
pub enum UserInput {
    Simulated(Box<SimulatedUser>),
    Replay(Replay),
}

impl Iterator for UserInput {
    type Item = UserSample;

    fn next(&mut self) -> Option<UserSample> {
        match self {
            UserInput::Simulated(u) => u.next_sample(),
            UserInput::Replay(r) => r.next(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::{Component, SedsParams};

    fn linear() -> Arc<Gmr> {
        let p = SedsParams {
            dim: 3,
            components: vec![Component {
                prior: 1.0,
                mu_x: vec![0.0; 3],
                sigma_x: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                a: vec![-2.0, -1.0, 0.0, 1.0, -2.0, 0.0, 0.0, 0.0, -2.0],
            }],
        };
        Arc::new(Gmr::new(&p).unwrap_or_else(|e| panic!("{e}")))
    }

    #[test]
    fn arrives_changes_goal_and_is_reproducible() {
        let goals = vec![DVec3::new(0.3, 0.0, 0.0), DVec3::new(-0.3, 0.0, 0.0)];
        let start = DVec3::new(0.0, -0.5, 0.1);
        let user = SimulatedUser::new(linear(), goals.clone(), start, 0, SimUserConfig::default())
            .change_goal_at(40, 1);
        let tr = user.clone().record("a");
        assert_eq!(tr.changes(), vec![40]);
        assert!(tr
            .positions
            .last()
            .is_some_and(|p| p.distance(goals[1]) <= SimUserConfig::default().tolerance + 1e-9));
        assert_eq!(tr, user.record("a"));
        assert!((tr.times[1] - 0.02).abs() < 1e-12);
        let replayed: Vec<UserSample> = Replay::new(tr.clone()).collect();
        assert_eq!(replayed.len(), tr.len());
        assert_eq!(replayed[40].goal, 1);
    }
}
