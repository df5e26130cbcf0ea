//! shared-intent: shared-control teleoperation with user-behaviour-aware intent inference.
//!
//! Layers, each depending only on those above it: [`behavior`] (the learned dynamical
//! system), [`intent`] (goal predictors), [`assist`] (planner and blend), [`eval`] (offline
//! evaluation), [`services`] (the iceoryx2 shell), [`cli`].
//!
//! Two modules beyond the architecture's table, both pure: [`plot`] renders pictures
//! (model fields, latency curves) for the cli and eval layers, kept apart so that the
//! plotting dependency stays out of the computational layers; [`workflow`] holds the logic of
//! `record` and `monitor` (segmenting poses into demonstrations, the monitor's text frame)
//! so it is testable without IPC, while the cli files own their iceoryx2 ports.

// The pure layers live in the `shared-intent-core` crate (no iceoryx2, plotters, clap or
// ctrlc); re-exported so `crate::behavior::…` and `shared_intent::intent::…` keep working.
pub use shared_intent_core::{arm, assist, behavior, intent};

pub mod cli;
pub mod eval;
pub mod plot;
/// The ROS 2 bridge, a stage with its own transport (feature `ros2`; its config always).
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
