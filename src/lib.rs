//! shared-intent: shared-control teleoperation with user-behaviour-aware intent inference.
//!
//! The app of the workspace, whose crates are its layers, each depending only on those
//! above it:
//! - `ipc_types`: the shared-memory contract;
//! - `shared-intent-core`, re-exported as [`behavior`], [`intent`], [`assist`] and [`arm`]:
//!   the pure layers (the learned dynamical system, the goal predictors, planner and blend,
//!   the arm's kinematics);
//! - `shared-intent-runtime`, re-exported as [`runtime`]: the stage runner and its transports;
//! - `shared-intent-ros2` (its DDS part with the feature `ros2`), re-exported as
//!   `ros2::bridge`: the ROS 2 transport and stage, the message layouts and conversions;
//! - `shared-intent-zenoh` (feature `zenoh`), re-exported as `zenoh_edge`: the two-host link;
//! - `shared-intent-study`, re-exported as [`eval`] and [`plot`]: predictor evaluation, the
//!   closed-loop study, the pictures;
//! - this crate: the stages ([`services`]), the ROS 2 launch, supervision and MCAP log
//!   ([`ros2`], feature `ros2`), the
//!   logic of `record` and `monitor` that needs no IPC ([`workflow`]), and the [`cli`].
//!
//! Every stage receives through the runner; the CLI only parses, builds a stage and runs it.

// The pure layers live in the `shared-intent-core` crate (no iceoryx2, plotters, clap or
// ctrlc); re-exported so `crate::behavior::…` and `shared_intent::intent::…` keep working.
pub use shared_intent_core::{arm, assist, behavior, intent};

pub mod cli;
/// The study crate (`shared-intent-study`, `study/`): evaluation, the closed-loop study, plots.
pub use shared_intent_study as eval;
pub use shared_intent_study::plot;
/// The app's side of the ROS 2 bridge: launch, `run --ros2`, MCAP (feature `ros2`; the
/// bridge's config always).
pub mod ros2;
/// The stage runtime lives in its own crate (`shared-intent-runtime`, which of the
/// workspace depends on `ipc_types` only); re-exported so `crate::runtime::…` keeps working.
pub use shared_intent_runtime as runtime;
pub mod services;
pub mod workflow;
/// The Zenoh transport of the two-host bridge (feature `zenoh`): the crate
/// `shared-intent-zenoh` (`bridges/zenoh/`), a `runtime::Transport`.
#[cfg(feature = "zenoh")]
pub use shared_intent_zenoh as zenoh_edge;

// The core crate cannot depend on the contract (ipc_types pulls in iceoryx2), so it keeps
// its own MAX_GOALS; the application crate, which links both, holds them equal at compile
// time (a Posterior and a GoalSet message must have the same number of slots).
const _: () = assert!(intent::MAX_GOALS == ipc_types::MAX_GOALS);

#[cfg(test)]
mod tests {
    #[test]
    fn max_goals_agree_across_layers() {
        assert_eq!(crate::intent::MAX_GOALS, ipc_types::MAX_GOALS);
    }
}
