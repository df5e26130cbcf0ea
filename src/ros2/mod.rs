//! The ROS 2 bridge (`shared-intent ros2`, `run --ros2`): ROS 2 devices, robots and tools
//! talk to the pipeline over DDS, with no ROS installation (`ros2-client` over RustDDS,
//! pure Rust). Behind the cargo feature `ros2`, so the main job builds without DDS; only
//! [`config`] (the `[ros2]` TOML section, plain data) is always compiled, so one config
//! file works in every build.
//!
//! ```text
//!  ROS 2 (DDS)                         bridge (one stage)                 iceoryx2
//!  /shared_intent/hand_pose  PoseStamped ─┐                      ┌─► PREFIX/hand_pose
//!  /shared_intent/hand_twist TwistStamped ┼─► BridgeTransport ──►│
//!  /shared_intent/goals      PoseArray ───┘   (convert, refuse)  └─► PREFIX/goals
//!  /shared_intent/command    TwistStamped ◄─┐
//!  /shared_intent/intent     Float64MultiArray ◄─ Ros2Stage ◄──── PREFIX/intent, command
//!  /shared_intent/markers    MarkerArray ◄──┤
//!  /diagnostics              DiagnosticArray ◄┘ (1 Hz)
//! ```
//!
//! How DDS samples enter the runner, and why: through a [`Transport`](crate::runtime::Transport)
//! ([`transport::BridgeTransport`]) that serves the hand-pose and goal inputs from the DDS
//! readers and everything else from iceoryx2. So the ROS input gets what every input gets
//! from the runner — the contract's validation, sequence and latency accounting, deadlines,
//! waiting — with no receive loop here, and a pose wakes the stage through the DDS readers'
//! poll as fast as an iceoryx2 event would. The alternative, a stage polling DDS from its
//! `process` step, would add up to a polling period to every pose. The outputs to ROS are the
//! stage's own writers, since none of them is one of the pipeline's five messages.
//!
//! A module of its own beside `services/` (the project's intended layout has each bridge a
//! crate of its own; until that split, a module): the bridge brings a transport, message types and a recorder besides its stage, and all of
//! it compiles only with the feature, so it is kept together behind one `cfg`.
//!
//! Files: [`msgs`] (the ROS types, Jazzy layouts), [`time`] (ROS time ↔ CLOCK_MONOTONIC),
//! [`convert`] (messages ↔ contract, and the refusals), [`markers`], [`diagnostics`] (pure
//! builders), [`node`] (the DDS node, QoS), [`transport`], [`stage`], [`pipeline`]
//! (`run --ros2`), [`mcap`] (recordings as rosbag2 writes them, and demonstrations from
//! them), `mcap_foxglove` (with the `view` feature too: the live view's Foxglove channels
//! in the same recording).

pub mod config;

#[cfg(feature = "ros2")]
pub mod convert;
#[cfg(feature = "ros2")]
pub mod diagnostics;
#[cfg(feature = "ros2")]
pub mod markers;
#[cfg(feature = "ros2")]
pub mod mcap;
#[cfg(all(feature = "ros2", feature = "view"))]
pub mod mcap_foxglove;
#[cfg(feature = "ros2")]
pub mod msgs;
#[cfg(feature = "ros2")]
pub mod node;
#[cfg(feature = "ros2")]
pub mod pipeline;
#[cfg(feature = "ros2")]
pub mod stage;
#[cfg(feature = "ros2")]
pub mod time;
#[cfg(feature = "ros2")]
pub mod transport;

#[cfg(feature = "ros2")]
pub use launch::run;

#[cfg(feature = "ros2")]
mod launch {
    use std::cell::RefCell;
    use std::rc::Rc;

    use anyhow::Context;
    use ipc_types::Limits;

    use super::node;
    use super::stage::Ros2Stage;
    use super::transport::{BridgeTransport, Intake};
    use crate::runtime::iceoryx::IceoryxTransport;
    use crate::runtime::report::ServiceReport;
    use crate::runtime::{RunOptions, StopToken};
    use crate::services::PipelineConfig;

    /// Runs the bridge on the pipeline `cfg.prefix` with `cfg.ros2` until `stop`.
    ///
    /// Always with event waits, whatever the pipeline's mode: a DDS hop costs tens of µs, so
    /// spinning on it would buy little for a core.
    pub fn run(cfg: &PipelineConfig, stop: &StopToken) -> anyhow::Result<ServiceReport> {
        let r = &cfg.ros2;
        let limits = Limits::default();
        let iox = IceoryxTransport::open(&cfg.prefix, "ros2", cfg.queue_depth)
            .with_context(|| format!("ros2: opening the iceoryx2 ports of {}", cfg.prefix))?;
        let (ros, inputs, outputs) = node::open(r)?;
        let intake = Rc::new(RefCell::new(Intake::new()));
        let mut transport = BridgeTransport::new(iox, inputs, r, limits, intake.clone())?;
        let mut stage = Ros2Stage::new(
            ros,
            outputs,
            intake,
            r,
            &cfg.budgets,
            cfg.actuate.command_timeout_ms,
        );
        let opts = RunOptions::on_events(cfg.wait, cfg.period_ns(), "event").with_limits(limits);
        Ok(crate::runtime::run(
            &mut transport,
            &mut stage,
            &opts,
            stop,
        )?)
    }
}
