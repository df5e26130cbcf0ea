//! The simulated operator in the loop: unlike [`super::sim_user::SimulatedUser`], which moves
//! its hand as if the robot were not there, the operator looks at the robot and steers it
//! towards its goal through the device mapping, so it sees (and fights) the assistance.
//!
//! Per step the operator
//! - sees the robot as it was one reaction delay ago and predicts where it is now by adding
//!   its own commands since then (an efference copy; people do not wait for the screen to
//!   catch up with every stroke);
//! - wants the robot to move as its own behaviour would from there ([`user_params`] through
//!   [`Gmr::velocity_towards`]: a sweeping curve from afar, straight in near the goal);
//! - corrects what the assistance did against it: when the robot moved differently from what
//!   it commanded, the sideways and backwards part of the difference is integrated into a
//!   correction that pushes back (the forward part, help towards the goal, is accepted);
//! - adds hand tremor (white) and slow drift (correlated, scaled with the speed);
//! - starts moving one reaction delay after the trial begins, may change its mind once, at
//!   a set time, and holds still (dwells) at the goal once the robot is there, as a person
//!   does before letting go, so `record`'s rest segmentation cuts its approaches.
//!
//! Device mappings: in position control the hand's velocity is the command (the hand path is
//! ∫u); in velocity control the hand's deflection from a home point is the command, and the
//! hand reaches a new deflection with a first-order lag. Seeded and reproducible; a step
//! allocates nothing (the delay line is allocated once).
//!
//! [`user_params`]: super::scenario::user_params

use std::sync::Arc;

use glam::DVec3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::assist::clamp_speed;
use crate::behavior::Gmr;

/// How the operator's hand maps to the robot command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeviceMapping {
    /// u = the hand's velocity (a tracked hand, a haptic device in position mode).
    Position,
    /// u = gain × the hand's deflection from home (a joystick, a SpaceMouse).
    Velocity,
}

/// The operator's parameters. Distances in metres, times in seconds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OperatorConfig {
    pub rate_hz: f64,
    pub mapping: DeviceMapping,
    /// How old the robot state the operator reacts to is (visual-motor delay, ~0.2 s).
    pub reaction_delay_s: f64,
    /// Per-axis standard deviation of the tremor added to the command, m/s (white).
    pub tremor: f64,
    /// Per-axis standard deviation of the slow drift, as a fraction of the intended speed.
    pub drift: f64,
    /// Correlation time of the drift, s.
    pub drift_time_s: f64,
    /// The fastest the operator moves of its own accord, m/s: the speed limit of the
    /// demonstrations the behaviour model was learned from (`SimUserConfig::speed_limit`).
    pub cruise_speed: f64,
    /// The fastest it commands when pushing back against the assistance, m/s (the
    /// assistance's own speed limit: the device command is clamped to it anyway).
    pub max_speed: f64,
    /// Gain (1/s) of the correction against the assistance's sideways or backwards pull.
    pub correction_gain: f64,
    /// Time constant (s) with which an unneeded correction fades.
    pub correction_time_s: f64,
    /// The operator holds still once the robot is this close to the goal ...
    pub settle_radius: f64,
    /// ... for this long, then lets go (the trial ends).
    pub dwell_s: f64,
    /// Velocity control: m/s of command per metre of deflection.
    pub velocity_gain: f64,
    /// Velocity control: time constant of the hand reaching a deflection, s.
    pub hand_lag_s: f64,
    pub seed: u64,
}

impl Default for OperatorConfig {
    fn default() -> Self {
        Self {
            rate_hz: 50.0,
            mapping: DeviceMapping::Position,
            reaction_delay_s: 0.2,
            tremor: 0.003,
            drift: 0.15,
            drift_time_s: 1.0,
            cruise_speed: 0.25,
            max_speed: 0.5,
            correction_gain: 4.0,
            correction_time_s: 1.0,
            settle_radius: 0.006,
            dwell_s: 0.5,
            velocity_gain: 2.5,
            hand_lag_s: 0.08,
            seed: 1,
        }
    }
}

/// Why an operator configuration cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("operator.{field}: {reason}")]
pub struct OperatorConfigError {
    pub field: &'static str,
    pub reason: String,
}

impl OperatorConfig {
    /// Refuses values that make the model meaningless, naming the field.
    pub fn validate(&self) -> Result<(), OperatorConfigError> {
        let checks: [(&'static str, f64, bool); 13] = [
            ("rate_hz", self.rate_hz, self.rate_hz > 0.0),
            (
                "reaction_delay_s",
                self.reaction_delay_s,
                self.reaction_delay_s >= 0.0 && self.reaction_delay_s <= 2.0,
            ),
            ("tremor", self.tremor, self.tremor >= 0.0),
            ("drift", self.drift, self.drift >= 0.0),
            ("drift_time_s", self.drift_time_s, self.drift_time_s > 0.0),
            ("cruise_speed", self.cruise_speed, self.cruise_speed > 0.0),
            ("max_speed", self.max_speed, self.max_speed > 0.0),
            (
                "correction_gain",
                self.correction_gain,
                self.correction_gain >= 0.0,
            ),
            (
                "correction_time_s",
                self.correction_time_s,
                self.correction_time_s > 0.0,
            ),
            (
                "settle_radius",
                self.settle_radius,
                self.settle_radius > 0.0,
            ),
            ("dwell_s", self.dwell_s, self.dwell_s >= 0.0),
            (
                "velocity_gain",
                self.velocity_gain,
                self.velocity_gain > 0.0,
            ),
            ("hand_lag_s", self.hand_lag_s, self.hand_lag_s >= 0.0),
        ];
        for (field, v, ok) in checks {
            if !(v.is_finite() && ok) {
                return Err(OperatorConfigError {
                    field,
                    reason: format!("out of range: {v}"),
                });
            }
        }
        if self.cruise_speed > self.max_speed {
            return Err(OperatorConfigError {
                field: "cruise_speed",
                reason: format!(
                    "must not exceed max_speed ({} > {})",
                    self.cruise_speed, self.max_speed
                ),
            });
        }
        Ok(())
    }

    /// The reaction delay in whole samples.
    pub fn delay_steps(&self) -> usize {
        (self.reaction_delay_s * self.rate_hz).round() as usize
    }
}

/// What the operator does in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatorOutput {
    /// The device command u (m/s): what the robot does without assistance.
    pub command: DVec3,
    /// Where the hand (the tracked device) is: the pose a recorder or the pipeline sees.
    pub hand: DVec3,
    /// The goal the operator currently wants.
    pub target: DVec3,
    /// Holding still at the goal.
    pub dwelling: bool,
    /// The dwell is over: the operator has let go.
    pub done: bool,
}

/// The operator steering a robot towards `target`.
#[derive(Debug, Clone)]
pub struct Operator {
    own: Arc<Gmr>,
    cfg: OperatorConfig,
    rng: ChaCha8Rng,
    target: DVec3,
    change: Option<(usize, DVec3)>,
    /// Robot positions seen so far and the commands given, for the last `delay + 2` steps.
    seen: Vec<DVec3>,
    sent: Vec<DVec3>,
    step: usize,
    drift: DVec3,
    correction: DVec3,
    command: DVec3,
    hand: DVec3,
    home: DVec3,
    dwell_since: Option<usize>,
    done: bool,
}

impl Operator {
    /// An operator whose hand starts at `start` (position control: the robot's start; velocity
    /// control: the home point) and who wants the robot at `target`.
    pub fn new(own: Arc<Gmr>, start: DVec3, target: DVec3, cfg: OperatorConfig) -> Self {
        let cap = cfg.delay_steps() + 2;
        Self {
            own,
            rng: ChaCha8Rng::seed_from_u64(cfg.seed),
            cfg,
            target,
            change: None,
            seen: vec![start; cap],
            sent: vec![DVec3::ZERO; cap],
            step: 0,
            drift: DVec3::ZERO,
            correction: DVec3::ZERO,
            command: DVec3::ZERO,
            hand: start,
            home: start,
            dwell_since: None,
            done: false,
        }
    }

    /// At sample `step` the operator changes its mind and heads for `target` instead.
    pub fn change_mind_at(mut self, step: usize, target: DVec3) -> Self {
        self.change = Some((step, target));
        self
    }

    pub fn config(&self) -> &OperatorConfig {
        &self.cfg
    }

    pub fn target(&self) -> DVec3 {
        self.target
    }

    fn gauss3(&mut self) -> DVec3 {
        let mut g = || -> f64 { StandardNormal.sample(&mut self.rng) };
        DVec3::new(g(), g(), g())
    }

    /// One sample: the operator sees the robot now at `robot` (it reacts to the state one
    /// delay ago) and emits the device command. Never allocates.
    pub fn step(&mut self, robot: DVec3) -> OperatorOutput {
        let cap = self.seen.len();
        let k = self.step;
        let dt = 1.0 / self.cfg.rate_hz;
        if let Some((at, t)) = self.change {
            if at == k {
                self.target = t;
                self.dwell_since = None;
            }
        }
        self.seen[k % cap] = robot;
        let d = self.cfg.delay_steps().min(k);
        // What is on the operator's screen, and the motion it saw.
        let observed = self.seen[(k - d) % cap];
        let seen_motion = if k > d {
            (observed - self.seen[(k - d - 1) % cap]) / dt
        } else {
            DVec3::ZERO
        };
        // The command that produced that motion, and those given since (efference copy).
        let caused_by = if k > d {
            self.sent[(k - d - 1) % cap]
        } else {
            seen_motion
        };
        let mut in_flight = DVec3::ZERO;
        for j in (k - d)..k {
            in_flight += self.sent[j % cap] * dt;
        }
        let believed = observed + in_flight;

        let to_goal = self.target - believed;
        let settled = observed.distance(self.target) <= self.cfg.settle_radius
            && believed.distance(self.target) <= self.cfg.settle_radius;
        if settled && self.dwell_since.is_none() {
            self.dwell_since = Some(k);
        }
        if self.dwell_since.is_some()
            && observed.distance(self.target) > 2.0 * self.cfg.settle_radius
        {
            // Pushed off the goal while holding still: steer back, then dwell again.
            self.dwell_since = None;
        }
        let dwelling = self.dwell_since.is_some();
        if let Some(s) = self.dwell_since {
            if (k - s) as f64 * dt >= self.cfg.dwell_s {
                self.done = true;
            }
        }

        let mut wanted = clamp_speed(
            self.own.velocity_towards(believed, self.target),
            self.cfg.cruise_speed,
        );
        if !wanted.is_finite() {
            wanted = DVec3::ZERO;
        }
        // Correction: the part of the unexpected motion that went sideways or backwards.
        let deviation = seen_motion - caused_by;
        let dir = if to_goal.length() > 1e-9 {
            to_goal.normalize()
        } else {
            DVec3::ZERO
        };
        let along = deviation.dot(dir);
        let against = deviation - dir * along.max(0.0);
        let leak = (dt / self.cfg.correction_time_s).min(1.0);
        self.correction =
            self.correction * (1.0 - leak) - against * (self.cfg.correction_gain * dt);
        self.correction = clamp_speed(self.correction, self.cfg.max_speed);

        let rho = (-dt / self.cfg.drift_time_s).exp();
        let white = self.gauss3();
        self.drift = rho * self.drift + (1.0 - rho * rho).sqrt() * white;
        let tremor = self.gauss3() * self.cfg.tremor;
        let intended = if dwelling || k < self.cfg.delay_steps() {
            // Holding still at the goal, or not yet reacting to the start of the trial: only
            // the tremor moves the hand; drift is a property of motion.
            self.correction = DVec3::ZERO;
            DVec3::ZERO
        } else {
            wanted + self.correction + self.drift * (self.cfg.drift * wanted.length())
        };
        let mut desired = clamp_speed(intended, self.cfg.max_speed) + tremor;
        if self.own.dim() == 2 {
            desired.z = 0.0;
        }
        match self.cfg.mapping {
            DeviceMapping::Position => {
                self.command = desired;
                self.hand += desired * dt;
            }
            DeviceMapping::Velocity => {
                let a = if self.cfg.hand_lag_s > 0.0 {
                    (dt / self.cfg.hand_lag_s).min(1.0)
                } else {
                    1.0
                };
                self.command += (desired - self.command) * a;
                self.hand = self.home + self.command / self.cfg.velocity_gain;
            }
        }
        self.sent[k % cap] = self.command;
        self.step += 1;
        OperatorOutput {
            command: self.command,
            hand: self.hand,
            target: self.target,
            dwelling,
            done: self.done,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::scenario::user_params;

    fn own() -> Arc<Gmr> {
        Arc::new(Gmr::new(&user_params()).unwrap_or_else(|e| panic!("{e}")))
    }

    /// Runs the loop with a robot that executes `u + push(robot)`; returns the robot path.
    fn run(
        op: &mut Operator,
        start: DVec3,
        push: impl Fn(DVec3) -> DVec3,
        steps: usize,
    ) -> (Vec<DVec3>, Vec<OperatorOutput>) {
        let dt = 1.0 / op.config().rate_hz;
        let mut x = start;
        let mut path = vec![x];
        let mut outs = Vec::new();
        for _ in 0..steps {
            let o = op.step(x);
            outs.push(o);
            if o.done {
                break;
            }
            x += (o.command + push(x)) * dt;
            path.push(x);
        }
        (path, outs)
    }

    #[test]
    fn seeded_reproducible_and_dwells_at_the_goal() {
        let start = DVec3::new(0.1, -0.45, 0.05);
        let goal = DVec3::new(0.0, 0.0, 0.05);
        let cfg = OperatorConfig::default();
        let mut a = Operator::new(own(), start, goal, cfg);
        let mut b = Operator::new(own(), start, goal, cfg);
        let (pa, oa) = run(&mut a, start, |_| DVec3::ZERO, 1500);
        let (pb, _) = run(&mut b, start, |_| DVec3::ZERO, 1500);
        assert_eq!(pa, pb);
        let mut c = Operator::new(own(), start, goal, OperatorConfig { seed: 2, ..cfg });
        let (pc, _) = run(&mut c, start, |_| DVec3::ZERO, 1500);
        assert_ne!(pa, pc);
        let last = oa.last().copied().unwrap_or_else(|| panic!("no output"));
        assert!(last.done, "never let go");
        assert!(pa.last().is_some_and(|p| p.distance(goal) < 0.012));
        // The dwell lasted the configured time with the hand nearly still.
        let dwell: Vec<&OperatorOutput> = oa.iter().filter(|o| o.dwelling).collect();
        let dwell_s = dwell.len() as f64 / cfg.rate_hz;
        assert!(dwell_s >= cfg.dwell_s - 1e-9, "{dwell_s}");
        assert!(dwell.iter().all(|o| o.command.length() < 0.02));
    }

    #[test]
    fn corrects_when_pulled_sideways() {
        let start = DVec3::new(0.0, -0.45, 0.05);
        let goal = DVec3::new(0.0, 0.0, 0.05);
        let cfg = OperatorConfig {
            tremor: 0.0,
            drift: 0.0,
            ..OperatorConfig::default()
        };
        // The assistance pulls the robot to +x at 0.08 m/s until it is near the goal's line.
        let pull = |x: DVec3| {
            if x.y < -0.1 {
                DVec3::new(0.08, 0.0, 0.0)
            } else {
                DVec3::ZERO
            }
        };
        let mut op = Operator::new(own(), start, goal, cfg);
        let (path, outs) = run(&mut op, start, pull, 1500);
        assert!(
            outs.last().is_some_and(|o| o.done),
            "never reached the goal"
        );
        assert!(path.last().is_some_and(|p| p.distance(goal) < 0.012));
        // Pushing back: the operator's commands point to -x on the whole once it has seen it.
        let later = &outs[30..outs.len().min(80)];
        let mean_x: f64 = later.iter().map(|o| o.command.x).sum::<f64>() / later.len() as f64;
        assert!(mean_x < -0.03, "{mean_x}");
        // Without the explicit correction the operator still gets there (position feedback),
        // but it pushes back less.
        let mut weak = Operator::new(
            own(),
            start,
            goal,
            OperatorConfig {
                correction_gain: 0.0,
                ..cfg
            },
        );
        let (_, wo) = run(&mut weak, start, pull, 1500);
        let wlater = &wo[30..wo.len().min(80)];
        let wmean: f64 = wlater.iter().map(|o| o.command.x).sum::<f64>() / wlater.len() as f64;
        assert!(mean_x < wmean, "{mean_x} vs {wmean}");
    }

    #[test]
    fn changes_mind_and_velocity_mapping_works() {
        let start = DVec3::new(0.0, -0.45, 0.05);
        let g1 = DVec3::new(0.2, 0.0, 0.05);
        let g2 = DVec3::new(-0.2, 0.0, 0.05);
        for mapping in [DeviceMapping::Position, DeviceMapping::Velocity] {
            let cfg = OperatorConfig {
                mapping,
                ..OperatorConfig::default()
            };
            let mut op = Operator::new(own(), start, g1, cfg).change_mind_at(40, g2);
            let (path, outs) = run(&mut op, start, |_| DVec3::ZERO, 2000);
            assert!(outs.last().is_some_and(|o| o.done), "{mapping:?}");
            assert!(
                path.last().is_some_and(|p| p.distance(g2) < 0.012),
                "{mapping:?}"
            );
            assert_eq!(outs[39].target, g1);
            assert_eq!(outs[40].target, g2);
        }
        let bad = OperatorConfig {
            reaction_delay_s: -1.0,
            ..OperatorConfig::default()
        };
        assert_eq!(bad.validate().map_err(|e| e.field), Err("reaction_delay_s"));
    }
}
