//! "None of these goals": detects that the operator is heading for a target outside the goal
//! set, so the arbitration can hand control back (α → 0) instead of pulling the robot to the
//! nearest known goal.
//!
//! The evidence is the one the behaviour model gives for free: if the operator were going
//! to goal G, its command u would point along f̂(ξ − G), the way it moves towards any goal.
//! The detector keeps, per goal, an exponential average of cos∠(u, f̂(ξ − G)) over the last
//! fraction of a second (the time scale of the predictors' window), and takes the best
//! agreement over all goals. When even the best goal disagrees by more than the operator's
//! motor noise explains, none of the goals is the one: the gate falls from 1 to 0 between
//! `angle_on` and `angle_off`. The same gate also releases a pull towards a wrong known goal
//! that the operator is fighting, since fighting makes u disagree with that goal's plan.
//!
//! Pure and allocation-free per step (fixed arrays of [`MAX_GOALS`]). It only needs f̂,
//! the goals, the position and u, so it can move into `assist` as a wrapper around `blend`
//! (α ← α · gate) without depending on anything in `eval`.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::behavior::Gmr;
use crate::intent::MAX_GOALS;

/// Settings of the detector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UnknownGoalConfig {
    /// Time constant of the average of the agreement, s (about the predictors' window,
    /// 12 samples at 50 Hz).
    pub time_s: f64,
    /// Commands slower than this (m/s) carry no direction and leave the state unchanged.
    pub min_speed: f64,
    /// Below this angle (rad) between u and the best goal's f̂, assistance is fully allowed.
    /// The default, 25°, is twice the angle the operator model's drift (15 % of the speed
    /// per axis) makes on its own.
    pub angle_on: f64,
    /// From this angle (rad) on, assistance is off: none of the goals explains the motion.
    pub angle_off: f64,
}

impl Default for UnknownGoalConfig {
    fn default() -> Self {
        Self {
            time_s: 0.25,
            min_speed: 0.02,
            angle_on: 25f64.to_radians(),
            angle_off: 45f64.to_radians(),
        }
    }
}

/// The detector's state for one approach.
#[derive(Debug, Clone)]
pub struct UnknownGoalDetector {
    cfg: UnknownGoalConfig,
    agreement: [f64; MAX_GOALS],
    seen: [bool; MAX_GOALS],
    gate: f64,
}

impl UnknownGoalDetector {
    pub fn new(cfg: UnknownGoalConfig) -> Self {
        Self {
            cfg,
            agreement: [0.0; MAX_GOALS],
            seen: [false; MAX_GOALS],
            gate: 1.0,
        }
    }

    /// Forgets the approach (a new one begins): no evidence, assistance allowed.
    pub fn reset(&mut self) {
        self.agreement = [0.0; MAX_GOALS];
        self.seen = [false; MAX_GOALS];
        self.gate = 1.0;
    }

    /// The current gate in [0, 1] (1: some goal explains the motion).
    pub fn gate(&self) -> f64 {
        self.gate
    }

    /// The angle (rad) between u and the best-agreeing goal's f̂, averaged; `None` before
    /// any evidence.
    pub fn best_angle(&self, goals: usize) -> Option<f64> {
        let n = goals.min(MAX_GOALS);
        (0..n)
            .filter(|&g| self.seen[g])
            .map(|g| self.agreement[g])
            .fold(None, |m: Option<f64>, c| Some(m.map_or(c, |m| m.max(c))))
            .map(|c| c.clamp(-1.0, 1.0).acos())
    }

    /// Feeds one sample (robot at `position`, operator command `command`, `dt` s since the
    /// last) and returns the gate α is multiplied by.
    pub fn update(
        &mut self,
        gmr: &Gmr,
        goals: &[DVec3],
        position: DVec3,
        command: DVec3,
        dt: f64,
    ) -> f64 {
        let speed = command.length();
        if !(speed.is_finite() && speed >= self.cfg.min_speed && dt > 0.0) {
            return self.gate;
        }
        let a = (dt / self.cfg.time_s.max(dt)).min(1.0);
        for (g, goal) in goals.iter().enumerate().take(MAX_GOALS) {
            let f = gmr.velocity_towards(position, *goal);
            let fl = f.length();
            if !(fl.is_finite() && fl > 1e-9) {
                continue;
            }
            let c = (f.dot(command) / (fl * speed)).clamp(-1.0, 1.0);
            if self.seen[g] {
                self.agreement[g] += a * (c - self.agreement[g]);
            } else {
                self.agreement[g] = c;
                self.seen[g] = true;
            }
        }
        self.gate = match self.best_angle(goals.len()) {
            Some(angle) => gate_of(angle, &self.cfg),
            None => 1.0,
        };
        self.gate
    }
}

/// 1 up to `angle_on`, 0 from `angle_off`, linear between.
pub fn gate_of(angle: f64, cfg: &UnknownGoalConfig) -> f64 {
    if !angle.is_finite() {
        return 0.0;
    }
    if angle <= cfg.angle_on {
        1.0
    } else if angle >= cfg.angle_off || cfg.angle_off <= cfg.angle_on {
        0.0
    } else {
        (cfg.angle_off - angle) / (cfg.angle_off - cfg.angle_on)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::straight;

    #[test]
    fn known_goal_keeps_assistance_and_unknown_target_hands_back() {
        let gmr = straight();
        let goals = [DVec3::new(0.3, 0.0, 0.0), DVec3::new(-0.3, 0.0, 0.0)];
        let dt = 0.02;
        // Heading for goal 0 from below: gate stays 1.
        let mut d = UnknownGoalDetector::new(UnknownGoalConfig::default());
        let mut x = DVec3::new(0.0, -0.5, 0.0);
        for _ in 0..50 {
            let u = (goals[0] - x).normalize() * 0.2;
            assert_eq!(d.update(&gmr, &goals, x, u, dt), 1.0);
            x += u * dt;
        }
        // Heading for a target straight ahead, between the goals and beyond them: no goal
        // explains it once the angle to both exceeds angle_off.
        d.reset();
        let target = DVec3::new(0.0, 0.4, 0.0);
        let mut x = DVec3::new(0.0, -0.1, 0.0);
        let mut last = 1.0;
        for _ in 0..50 {
            let u = (target - x).normalize() * 0.2;
            last = d.update(&gmr, &goals, x, u, dt);
            x += u * dt;
        }
        assert_eq!(last, 0.0);
        assert!(d.best_angle(2).is_some_and(|a| a > 45f64.to_radians()));
        // A resting hand gives no evidence: the gate holds.
        assert_eq!(d.update(&gmr, &goals, x, DVec3::ZERO, dt), 0.0);
    }

    #[test]
    fn gate_is_piecewise_linear() {
        let c = UnknownGoalConfig::default();
        assert_eq!(gate_of(0.0, &c), 1.0);
        assert_eq!(gate_of(c.angle_off + 0.1, &c), 0.0);
        let mid = 0.5 * (c.angle_on + c.angle_off);
        assert!((gate_of(mid, &c) - 0.5).abs() < 1e-12);
        assert_eq!(gate_of(f64::NAN, &c), 0.0);
        let d = UnknownGoalDetector::new(c);
        assert_eq!(d.gate(), 1.0);
        assert!(d.best_angle(2).is_none());
    }
}
