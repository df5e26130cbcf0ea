//! The shared-memory contract of shared-intent: the messages the four pipeline processes (and
//! any foreign process — a device driver, a robot driver, a GUI, a logger, in any language)
//! exchange over iceoryx2, the names of the services they meet on, and the checks every
//! receiver applies before trusting a message.
//!
//! Everything here is `#[repr(C)]` with a fixed layout (asserted by tests and documented in
//! docs/interfaces.md), carries an explicit `#[type_name]` so that a peer in another language can
//! name the same type, and uses SI units as in ROS REP 103: metres, metres per second,
//! nanoseconds of CLOCK_MONOTONIC.

mod messages;
mod names;
mod seq;
mod validate;

pub use messages::{
    command_flags, hand_pose_flags, intent_flags, joint_flags, method_codes, Command, GoalSet,
    HandPose, Intent, JointState, ObstacleSet, RobotState, GOAL_SET_TYPE_NAME, INTENT_TYPE_NAME,
    JOINT_STATE_TYPE_NAME, MAX_GOALS, MAX_JOINTS, MAX_OBSTACLES, NONE, OBSTACLE_SET_TYPE_NAME,
};
pub use names::{ServiceNames, Topic, DEFAULT_PREFIX};
pub use seq::{SeqTracker, SeqVerdict};
pub use validate::{IssueKind, Limits, ValidationError};
