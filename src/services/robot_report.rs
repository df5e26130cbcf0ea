//! The robot's figures in `actuate`'s report (its [`super::actuate::ActuateFigures`]):
//! plain data, filled in by `services::robot`.

use serde::{Deserialize, Serialize};

/// One stop: from the moment commands were found missing to standstill.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StopRecord {
    /// Seconds since the robot started.
    pub at_s: f64,
    /// Hand speed when the stop began, m/s.
    pub speed: f64,
    /// Time to standstill, s (0 for the point).
    pub time_s: f64,
    /// Distance the hand travelled to standstill, m.
    pub distance_m: f64,
}

/// Most stops a report lists one by one (a flapping link could stop thousands of times);
/// the count and the worst are kept beyond it.
pub const STOP_RECORD_CAP: usize = 1_000;

/// The robot's part of `actuate`'s report.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotReport {
    pub robot: String,
    /// Control steps simulated (the arm), or commands followed (the point).
    pub steps: u64,
    /// Distance from the commanded path (the commands integrated) to the hand, mm.
    pub tracking_p50_mm: f64,
    pub tracking_p99_mm: f64,
    pub tracking_max_mm: f64,
    /// Control steps in which the joint velocity was scaled down to the velocity limits.
    pub velocity_saturated_steps: u64,
    /// Control steps in which an acceleration or jerk limit held a joint back.
    pub dynamics_limited_steps: u64,
    /// Control steps in which a joint braked to stay inside its position limits.
    pub position_limited_steps: u64,
    /// Control steps damped near a singularity.
    pub singular_steps: u64,
    /// Commands the workspace box changed, and the first one's field and wall.
    pub clipped_commands: u64,
    pub first_clip: Option<String>,
    /// Commands the obstacles' fixture held back from a margin, and the first obstacle.
    #[serde(default)]
    pub obstacle_held_commands: u64,
    #[serde(default)]
    pub first_obstacle: Option<usize>,
    /// The smallest distance of any joint to its position limit, rad (the arm).
    pub min_joint_margin_rad: Option<f64>,
    /// Joint states found beyond a limit (position, velocity): must stay 0.
    pub limit_violations: u64,
    pub stops: Vec<StopRecord>,
    /// Stops beyond [`STOP_RECORD_CAP`].
    pub stops_not_listed: u64,
}

impl RobotReport {
    /// Lines for the run's summary.
    pub fn table(&self) -> String {
        let mut s =
            format!(
            "  robot {}: tracking error p50 {:.2} mm, p99 {:.2} mm, max {:.2} mm over {} steps\n",
            self.robot, self.tracking_p50_mm, self.tracking_p99_mm, self.tracking_max_mm, self.steps
        );
        if self.robot != "point" {
            s += &format!(
                "  limits: velocity-saturated {} steps, acceleration/jerk-limited {}, position-braked {}, near-singular {}; closest joint {:.3} rad from its limit; violations {}\n",
                self.velocity_saturated_steps,
                self.dynamics_limited_steps,
                self.position_limited_steps,
                self.singular_steps,
                self.min_joint_margin_rad.unwrap_or(f64::NAN),
                self.limit_violations
            );
        }
        s += &format!("  workspace: {} commands clipped", self.clipped_commands);
        if let Some(c) = &self.first_clip {
            s += &format!(" (first: {c})");
        }
        s += "\n";
        if self.obstacle_held_commands > 0 {
            s += &format!(
                "  obstacles: {} commands held out of a margin (first: obstacle {})\n",
                self.obstacle_held_commands,
                self.first_obstacle.unwrap_or_default()
            );
        }
        for st in &self.stops {
            s += &format!(
                "  stop at {:.2} s from {:.3} m/s: {:.3} s and {:.1} mm to standstill\n",
                st.at_s,
                st.speed,
                st.time_s,
                st.distance_m * 1e3
            );
        }
        if self.stops_not_listed > 0 {
            s += &format!("  … and {} more stops\n", self.stops_not_listed);
        }
        s
    }
}
