//! Reading the contract's stamps over time: the time step between two hand poses, and where
//! the robot is now from the last [`RobotState`] the actuator published. Here, beside the
//! clock, because every reader of the pipeline's messages (infer, blend, the operator in
//! the loop, the study's replay of a pipeline run) must read them the same way.
//!
//! The actuator publishes its state when it takes a command: the position it has reached
//! and the velocity it will now hold until the next command. A reader that needs the robot's
//! position at a later moment (the operator in the loop looking at the robot, `infer`
//! planning from the robot) therefore moves the state on by that velocity for the time
//! since its stamp — without this, each would see the robot one period late. The
//! extrapolation is bounded by the actuator's own command timeout: after that the arm holds
//! still (safe stop), so moving the state on further would invent motion.

use glam::DVec3;
use ipc_types::RobotState;

/// The time step (s) between two poses `seq_gap` apart whose stamps differ by `stamp_gap_ns`:
/// the stamp difference, but at least a quarter of the nominal interval, so a burst of
/// poses after a stall does not turn a normal step into an absurd speed.
#[inline]
pub fn finite_difference_dt(stamp_gap_ns: u64, seq_gap: u64, period_ns: u64) -> f64 {
    let floor = seq_gap.saturating_mul(period_ns) / 4;
    stamp_gap_ns.max(floor).max(1) as f64 * 1e-9
}

/// The newest robot state a reader has, or where the robot starts before the first one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotFeedback {
    position: DVec3,
    velocity: DVec3,
    stamp_ns: Option<u64>,
    max_extrapolation_ns: u64,
}

impl RobotFeedback {
    /// Before any state arrives the robot is at `start` (the actuator's configured start),
    /// still. `max_extrapolation_ns`: the actuator's command timeout.
    pub fn new(start: [f64; 3], max_extrapolation_ns: u64) -> Self {
        Self {
            position: DVec3::from_array(start),
            velocity: DVec3::ZERO,
            stamp_ns: None,
            max_extrapolation_ns,
        }
    }

    /// Takes a (validated) state unless it is older than the one held (a late duplicate).
    pub fn update(&mut self, state: &RobotState) {
        if self.stamp_ns.is_some_and(|s| state.stamp_ns < s) {
            return;
        }
        self.position = DVec3::from_array(state.position);
        self.velocity = DVec3::from_array(state.velocity);
        self.stamp_ns = Some(state.stamp_ns);
    }

    /// Whether a state has arrived yet.
    pub fn has_state(&self) -> bool {
        self.stamp_ns.is_some()
    }

    /// The robot's position at `t_ns` (CLOCK_MONOTONIC).
    #[inline]
    pub fn position_at(&self, t_ns: u64) -> DVec3 {
        match self.stamp_ns {
            Some(s) => {
                let dt = t_ns.saturating_sub(s).min(self.max_extrapolation_ns) as f64 * 1e-9;
                self.position + self.velocity * dt
            }
            None => self.position,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_the_state_on_by_its_velocity_up_to_the_timeout() {
        let mut f = RobotFeedback::new([1.0, 0.0, 0.0], 100_000_000);
        assert_eq!(f.position_at(5), DVec3::new(1.0, 0.0, 0.0));
        assert!(!f.has_state());
        f.update(&RobotState {
            seq: 3,
            stamp_ns: 1_000_000_000,
            position: [0.0, 0.0, 0.0],
            velocity: [0.1, 0.0, 0.0],
        });
        assert!(f.has_state());
        // 20 ms later: 2 mm on.
        assert!((f.position_at(1_020_000_000).x - 0.002).abs() < 1e-12);
        // Not before its stamp, and not past the timeout (the arm stops there).
        assert_eq!(f.position_at(900_000_000).x, 0.0);
        assert!((f.position_at(5_000_000_000).x - 0.01).abs() < 1e-12);
        // An older state does not replace a newer one.
        f.update(&RobotState {
            stamp_ns: 999_000_000,
            position: [9.0; 3],
            ..RobotState::default()
        });
        assert_eq!(f.position_at(1_000_000_000).x, 0.0);
    }
}
