//! The operator in the loop as the publisher's source: one trial of the closed-loop study
//! run through the real pipeline. Each period the simulated operator looks at the robot —
//! the actuator's newest [`RobotState`](ipc_types::RobotState), moved on to now (see
//! [`RobotFeedback`]) — and its hand pose goes out as the next [`HandPose`](ipc_types::HandPose);
//! `infer`, `blend` and `actuate` do the rest, so the robot the operator sees next is the one
//! the pipeline moved. The feedback is the actuator's robot-state topic, which the pipeline
//! already publishes: nothing in the chain knows it is being studied.
//!
//! The trial (start, target, change of mind, operator noise) is the in-process study's
//! ([`crate::eval::study::trial_setup`]) for the same scene, index and seed, so trials can be
//! compared one by one. Position control only: the pipeline derives the user's command from
//! the hand's motion, which is the command only when the hand's velocity is the command.

use anyhow::{bail, Context};
use glam::DVec3;

use super::config::PipelineConfig;
use super::source::{PoseSource, SourcePose};
use crate::eval::operator::{DeviceMapping, Operator};
use crate::eval::study::{trial_operator, trial_setup, Scene, TrialSetup};
use crate::runtime::clock::monotonic_ns;
use crate::runtime::stamps::RobotFeedback;

/// One study trial, driven by the robot state.
pub struct OperatorSource {
    goals: Vec<[f64; 3]>,
    goal_vecs: Vec<DVec3>,
    operator: Operator,
    robot: RobotFeedback,
    setup: TrialSetup,
    max_steps: usize,
    step: usize,
    done: bool,
}

impl OperatorSource {
    /// The trial of `cfg.publish.operator`; the robot is taken to start where the actuator
    /// is configured to.
    pub fn from_config(cfg: &PipelineConfig) -> anyhow::Result<Self> {
        let t = &cfg.publish.operator;
        if t.operator.mapping != DeviceMapping::Position {
            bail!(
                "publish.operator.operator.mapping: the pipeline derives the user's command \
                 from the hand's motion, so the operator source needs position control"
            );
        }
        if (t.operator.rate_hz - cfg.rate_hz).abs() > 1e-9 {
            bail!(
                "publish.operator.operator.rate_hz ({}) must equal rate_hz ({}): the operator \
                 acts once per pose",
                t.operator.rate_hz,
                cfg.rate_hz
            );
        }
        let scene = Scene::load(&t.scene, cfg.rate_hz).context("publish.operator.scene")?;
        let setup = trial_setup(&scene, t.trial, t.seed, t.change_probability);
        let operator = trial_operator(&t.operator, &setup, &scene.obstacles);
        Ok(Self {
            goals: scene.goals.iter().map(|g| g.to_array()).collect(),
            goal_vecs: scene.goals.clone(),
            operator,
            robot: RobotFeedback::new(
                cfg.actuate.start,
                cfg.actuate.command_timeout_ms * 1_000_000,
            ),
            setup,
            max_steps: (t.max_time_s * cfg.rate_hz).ceil() as usize,
            step: 0,
            done: false,
        })
    }

    /// The trial being run.
    pub fn setup(&self) -> &TrialSetup {
        &self.setup
    }
}

impl PoseSource for OperatorSource {
    fn goals(&self) -> &[[f64; 3]] {
        &self.goals
    }

    /// Until the operator lets go after its dwell at the goal, or the time limit.
    fn next_pose(&mut self) -> Option<SourcePose> {
        if self.done || self.step >= self.max_steps {
            return None;
        }
        let out = self.operator.step(self.robot.position_at(monotonic_ns()));
        if out.done {
            self.done = true;
            return None;
        }
        self.step += 1;
        let true_goal = self
            .goal_vecs
            .iter()
            .position(|g| g.distance(out.target) < 1e-9)
            .map(|g| g as u32);
        Some(SourcePose {
            position: out.hand.to_array(),
            true_goal,
        })
    }

    fn wants_robot_state(&self) -> bool {
        true
    }

    fn on_robot_state(&mut self, state: &ipc_types::RobotState) {
        self.robot.update(state);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services::config::SourceKind;

    fn cfg() -> PipelineConfig {
        let mut c = PipelineConfig::default();
        c.publish.source = SourceKind::Operator;
        c
    }

    #[test]
    fn steers_the_robot_it_is_shown() {
        let c = cfg();
        let mut s = OperatorSource::from_config(&c).unwrap_or_else(|e| panic!("{e:#}"));
        let start = s.setup().start;
        assert_eq!(s.goals().len(), 2);
        // The robot never moves: the operator keeps pushing its hand on (position control).
        let first = s.next_pose().map(|p| p.position);
        let mut last = first;
        for _ in 0..60 {
            last = s.next_pose().map(|p| p.position);
        }
        let (Some(first), Some(last)) = (first, last) else {
            panic!("no pose")
        };
        assert!(DVec3::from_array(first).distance(start) < 0.01);
        assert!(DVec3::from_array(last).distance(start) > 0.05);
        assert!(s.wants_robot_state());
    }

    #[test]
    fn refuses_velocity_control_and_a_rate_mismatch() {
        let mut c = cfg();
        c.publish.operator.operator.mapping = DeviceMapping::Velocity;
        let e = OperatorSource::from_config(&c).err().map(|e| e.to_string());
        assert!(e.is_some_and(|e| e.contains("position control")));
        let mut c = cfg();
        c.rate_hz = 100.0;
        let e = OperatorSource::from_config(&c).err().map(|e| e.to_string());
        assert!(e.is_some_and(|e| e.contains("rate_hz")));
    }
}
