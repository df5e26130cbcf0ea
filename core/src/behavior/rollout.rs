//! Rollouts: integrating ξ̇ = f̂(ξ − G) from a start towards a goal by forward Euler, as the
//! SEDS reference does, with an optional change of goal part-way (paper Fig. 3d).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::gmr::Gmr;

/// How a rollout integrates and when it stops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RolloutOptions {
    /// Euler step, seconds.
    pub dt: f64,
    /// The rollout has converged once it is within this distance of the goal (model units).
    pub tolerance: f64,
    /// Hard limit on steps, so a rollout always ends.
    pub max_steps: usize,
}

impl Default for RolloutOptions {
    fn default() -> Self {
        Self {
            dt: 0.01,
            tolerance: 1e-3,
            max_steps: 5000,
        }
    }
}

/// A goal that takes effect from a given step on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalChange {
    pub step: usize,
    pub goal: DVec3,
}

/// The path of a rollout, start included, and whether it reached its (last) goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollout {
    pub points: Vec<DVec3>,
    pub converged: bool,
}

impl Gmr {
    /// Rolls out from `start` to `goal`.
    pub fn rollout(&self, start: DVec3, goal: DVec3, opts: &RolloutOptions) -> Rollout {
        self.rollout_with_changes(start, goal, &[], opts)
    }

    /// Rolls out from `start` towards `goal`, switching to each `changes[i].goal` at its step.
    pub fn rollout_with_changes(
        &self,
        start: DVec3,
        goal: DVec3,
        changes: &[GoalChange],
        opts: &RolloutOptions,
    ) -> Rollout {
        let mut points = Vec::with_capacity(opts.max_steps.min(4096) + 1);
        let converged = self.rollout_into(start, goal, changes, opts, &mut points);
        Rollout { points, converged }
    }

    /// Rolls out into `out` (cleared first) and returns whether it converged. Allocation-free
    /// when `out` already has capacity for `max_steps + 1` points, which is how the
    /// predictors call it on the hot path.
    pub fn rollout_into(
        &self,
        start: DVec3,
        goal: DVec3,
        changes: &[GoalChange],
        opts: &RolloutOptions,
        out: &mut Vec<DVec3>,
    ) -> bool {
        out.clear();
        let mask = if self.dim() == 2 {
            DVec3::new(1.0, 1.0, 0.0)
        } else {
            DVec3::ONE
        };
        let mut goal = goal * mask;
        let mut x = start * mask;
        let tol2 = opts.tolerance * opts.tolerance;
        out.push(x);
        for step in 0..opts.max_steps {
            if let Some(c) = changes.iter().rev().find(|c| c.step <= step) {
                goal = c.goal * mask;
            }
            if changes.iter().all(|c| c.step <= step) && (x - goal).length_squared() <= tol2 {
                return true;
            }
            x += self.velocity_towards(x, goal) * opts.dt;
            if !x.is_finite() {
                return false;
            }
            out.push(x);
        }
        (x - goal).length_squared() <= tol2
    }
}
