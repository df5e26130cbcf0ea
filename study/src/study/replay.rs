//! The pipeline's clock, replayed in process: the twin of a pipeline trial
//! ([`super::PipelineTwin`]) runs the same loop as the study, but where the pipeline's timing
//! enters, it takes the timing the actuator logged instead of the nominal period.
//!
//! Why: the closed loop amplifies a one-sample difference without bound (a reach that misses
//! the 1 cm dwell by a hair needs another submovement, 0.5 s or more), and a loaded host (CI,
//! steal up to 20 %) moves the pipeline's timing by whole periods. Three places carry it:
//! - the user's command u is the hand's finite difference over the poses' stamps (blend and
//!   infer divide by the stamp gap, not by the nominal period);
//! - the robot moves each command for the wall-clock time until the next one arrives (at most
//!   the command timeout, after which it stops);
//! - the operator and infer see the robot as the newest state published before the pose,
//!   moved on by its velocity ([`RobotFeedback`]), which under load can be a command older.
//!
//! With those replayed, what is left between the pipeline and its twin is what the log does
//! not record (when a state reached each reader), so the twin's tolerance can stay tight on
//! a loaded host and a difference beyond it is the pipeline diverging.

use glam::DVec3;
use ipc_types::RobotState;

use super::PipelineTwin;
use crate::assist::clamp_speed;
use shared_intent_runtime::stamps::finite_difference_dt;
use shared_intent_runtime::stamps::RobotFeedback;

/// When the pipeline handled one step, CLOCK_MONOTONIC ns, from the actuator's log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StepTiming {
    /// The hand pose's stamp (when the publisher sent it; the operator looked just before).
    pub pose_ns: u64,
    /// When the actuator took the command for that pose.
    pub received_ns: u64,
}

/// A twin's trial clock: the logged timing where the log has the step, the nominal period
/// where it does not (a step past the pipeline's last command, a command that was lost).
pub struct Replay<'a> {
    twin: &'a PipelineTwin,
    dt: f64,
    period_ns: u64,
    speed_limit: f64,
    /// What the pipeline's readers knew of the robot (the states published so far).
    feedback: RobotFeedback,
    /// The commands executed so far: when each arrived, where the robot then was, and the
    /// velocity it then held (the state the actuator published).
    executed: Vec<(u64, DVec3, DVec3)>,
    /// Executed commands already given to `feedback`.
    seen_up_to: usize,
}

impl<'a> Replay<'a> {
    /// The replay of `twin` for a trial starting at `start`, poses every `dt` s nominally.
    pub fn new(twin: &'a PipelineTwin, start: DVec3, dt: f64, speed_limit: f64) -> Self {
        Self {
            twin,
            dt,
            period_ns: (dt * 1e9).round() as u64,
            speed_limit,
            feedback: RobotFeedback::new(start.to_array(), twin.command_timeout_ns),
            executed: Vec::new(),
            seen_up_to: 0,
        }
    }

    fn timing(&self, k: usize) -> Option<StepTiming> {
        self.twin.timing.get(k).copied().flatten()
    }

    /// Where the operator (and infer, planning from the robot) saw the robot at step `k`:
    /// the newest state published before the pose, moved on to the pose's stamp. `x` where
    /// the step's timing is not known.
    pub fn seen(&mut self, k: usize, x: DVec3) -> DVec3 {
        let Some(t) = self.timing(k) else { return x };
        while let Some(&(at, position, velocity)) = self.executed.get(self.seen_up_to) {
            if at > t.pose_ns {
                break;
            }
            self.feedback.update(&RobotState {
                seq: self.seen_up_to as u64,
                stamp_ns: at,
                position: position.to_array(),
                velocity: velocity.to_array(),
            });
            self.seen_up_to += 1;
        }
        self.feedback.position_at(t.pose_ns)
    }

    /// The user's command at step `k ≥ 1` as blend derives it: the hand's motion of the step
    /// (`command · dt`, position control) over the poses' stamp gap, speed-clamped.
    pub fn user_command(&self, k: usize, command: DVec3) -> DVec3 {
        let (Some(before), Some(now)) = (
            k.checked_sub(1).and_then(|j| self.timing(j)),
            self.timing(k),
        ) else {
            return command;
        };
        let gap = now.pose_ns.saturating_sub(before.pose_ns);
        let step = finite_difference_dt(gap, 1, self.period_ns);
        if step < 1.0 {
            clamp_speed(command * (self.dt / step), self.speed_limit)
        } else {
            DVec3::ZERO
        }
    }

    /// The time of step `k`'s observation, s since the first pose.
    pub fn time(&self, k: usize) -> f64 {
        match (self.timing(0), self.timing(k)) {
            (Some(first), Some(now)) => now.pose_ns.saturating_sub(first.pose_ns) as f64 * 1e-9,
            _ => k as f64 * self.dt,
        }
    }

    /// Command `k` (u*) taken with the robot at `x`: where the robot is when the next command
    /// arrives (it moves for the gap, at most the command timeout, then stops).
    pub fn execute(&mut self, k: usize, x: DVec3, u_star: DVec3) -> DVec3 {
        let nominal = self.period_ns;
        let at = match self.timing(k) {
            Some(t) => t.received_ns,
            None => self
                .executed
                .last()
                .map_or(0, |&(last, _, _)| last + nominal),
        };
        self.executed.push((at, x, u_star));
        let gap_ns = self
            .timing(k + 1)
            .map_or(nominal, |n| n.received_ns.saturating_sub(at))
            .min(self.twin.command_timeout_ns);
        x + u_star * (gap_ns as f64 * 1e-9)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn twin(timing: &[(u64, u64)]) -> PipelineTwin {
        PipelineTwin {
            intent_missed: Vec::new(),
            timing: timing
                .iter()
                .map(|&(p, r)| {
                    Some(StepTiming {
                        pose_ns: p * MS,
                        received_ns: r * MS,
                    })
                })
                .collect(),
            command_timeout_ns: 100 * MS,
        }
    }

    #[test]
    fn nominal_timing_is_the_study_loop() {
        // Poses every 20 ms, commands 1 ms later: u, time and motion are the nominal ones.
        let t = twin(&[(0, 1), (20, 21), (40, 41)]);
        let mut r = Replay::new(&t, DVec3::ZERO, 0.02, 10.0);
        let u = DVec3::new(0.1, 0.0, 0.0);
        assert!((r.user_command(1, u) - u).length() < 1e-12);
        assert!((r.time(2) - 0.04).abs() < 1e-12);
        assert_eq!(r.seen(0, DVec3::ZERO), DVec3::ZERO);
        let x1 = r.execute(0, DVec3::ZERO, u);
        assert!((x1.x - 0.002).abs() < 1e-12);
        // At pose 1 the operator saw command 0's state moved on by 19 ms.
        assert!((r.seen(1, x1).x - 0.0019).abs() < 1e-12);
    }

    #[test]
    fn a_late_pose_and_a_late_command_are_replayed() {
        // Pose 1 comes 40 ms after pose 0: the hand's step over 40 ms is half the speed.
        // Command 0 arrives after pose 1 was stamped: pose 1 still sees the start.
        let t = twin(&[(0, 45), (40, 50), (60, 61)]);
        let mut r = Replay::new(&t, DVec3::ZERO, 0.02, 10.0);
        let u = DVec3::new(0.1, 0.0, 0.0);
        assert!((r.user_command(1, u).x - 0.05).abs() < 1e-12);
        let x1 = r.execute(0, DVec3::ZERO, u);
        assert!((x1.x - 0.1 * 0.005).abs() < 1e-12, "moved for 5 ms");
        assert_eq!(r.seen(1, x1), DVec3::ZERO);
        let x2 = r.execute(1, x1, u);
        assert!(r.seen(2, x2).x > x1.x);
    }

    #[test]
    fn the_robot_stops_after_the_command_timeout() {
        let t = twin(&[(0, 1), (500, 501)]);
        let mut r = Replay::new(&t, DVec3::ZERO, 0.02, 10.0);
        let x1 = r.execute(0, DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0));
        assert!((x1.x - 0.1).abs() < 1e-12, "{x1}");
    }
}
