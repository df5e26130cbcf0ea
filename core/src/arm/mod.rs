//! Arms: the kinematics, the limits and the motion law of a robot arm that follows the
//! blended Cartesian velocity command u*. [`SimulatedArm`] is what the actuator runs when
//! configured with `robot = "panda"`: it turns u* into joint velocities (damped least
//! squares, orientation held, joint limits avoided in the null space), executes them within
//! the joint limits in fixed control steps and reports what the hand actually does.

mod kinematics;
mod limits;
mod panda;
mod servo;
mod simulated;
mod workspace;

pub use kinematics::{Chain, DhRow, Jacobian, Pose, FLANGE_Z, JOINTS};
pub use limits::{step_joint, AxisLimits, JointLimits, JointMotion, Limited};
pub use panda::{ArmModel, PANDA};
pub use servo::{resolve, ServoConfig, ServoStep};
pub use simulated::{ArmError, ArmStep, Placement, SimulatedArm};
pub use workspace::{Clip, Workspace, WorkspaceError};

/// The robot at the end of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RobotKind {
    /// A point with perfect velocity tracking: every command followed exactly.
    #[default]
    Point,
    /// The Franka Panda ([`PANDA`]) as a [`SimulatedArm`].
    Panda,
}

impl RobotKind {
    pub fn name(self) -> &'static str {
        match self {
            RobotKind::Point => "point",
            RobotKind::Panda => "panda",
        }
    }
}

/// The arm's base turn about z in the pipeline's frame by default: π/2, so the arm reaches
/// along +y, the direction the scenes lead from their start positions to their goals.
pub const DEFAULT_ARM_YAW: f64 = std::f64::consts::FRAC_PI_2;

/// The arm's control step, seconds: Franka's controllers run at 1 kHz.
pub const CONTROL_STEP_S: f64 = 1e-3;

/// The arm for `kind` at rest with the hand at `start` (the pipeline's frame), its base
/// placed so that its home configuration is at `centre` (default: at `start`), or `None` for
/// the point.
pub fn arm_for(
    kind: RobotKind,
    start: [f64; 3],
    centre: Option<[f64; 3]>,
    yaw: f64,
) -> Result<Option<SimulatedArm>, ArmError> {
    let servo = ServoConfig::default();
    match (kind, centre) {
        (RobotKind::Point, _) => Ok(None),
        (RobotKind::Panda, None) => {
            SimulatedArm::at_home(PANDA, servo, start, yaw, CONTROL_STEP_S).map(Some)
        }
        (RobotKind::Panda, Some(c)) => {
            SimulatedArm::centred(PANDA, servo, c, start, yaw, CONTROL_STEP_S).map(Some)
        }
    }
}
