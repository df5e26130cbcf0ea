//! The ROS 2 bridge: ROS 2 devices, robots and tools talk to the pipeline over DDS, with no
//! ROS installation (`ros2-client` over RustDDS, pure Rust). The app's cargo feature `ros2`
//! switches the DDS part (this crate's feature `dds`) in; [`config`] (the `[ros2]` TOML
//! section, plain data) always builds, so one config file works in every build.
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
//! How DDS samples enter the runner, and why: through a [`Transport`](shared_intent_runtime::Transport)
//! ([`transport::BridgeTransport`]) that serves the hand-pose and goal inputs from the DDS
//! readers and everything else from iceoryx2. So the ROS input gets what every input gets
//! from the runner — the contract's validation, sequence and latency accounting, deadlines,
//! waiting — with no receive loop here, and a pose wakes the stage through the DDS readers'
//! poll as fast as an iceoryx2 event would. The alternative, a stage polling DDS from its
//! `process` step, would add up to a polling period to every pose. The outputs to ROS are the
//! stage's own writers, since none of them is one of the pipeline's five messages.
//!
//! Files: [`msgs`] (the ROS types, Jazzy layouts), [`time`] (ROS time ↔ CLOCK_MONOTONIC),
//! [`convert`] (messages ↔ contract, and the refusals), [`markers`], [`diagnostics`] (pure
//! builders), [`pairing`] (each intent with its command), [`node`] (the DDS node, QoS),
//! [`transport`], [`stage`]. What the app adds on top (its `ros2` module): launching the
//! stage from the pipeline config, `run --ros2`'s supervision, and MCAP recordings as
//! rosbag2 writes them.

pub mod config;
pub mod pairing;

#[cfg(feature = "dds")]
pub mod convert;
#[cfg(feature = "dds")]
pub mod diagnostics;
#[cfg(feature = "dds")]
pub mod markers;
#[cfg(feature = "dds")]
pub mod msgs;
#[cfg(feature = "dds")]
pub mod node;
#[cfg(feature = "dds")]
pub mod stage;
#[cfg(feature = "dds")]
pub mod time;
#[cfg(feature = "dds")]
pub mod transport;

pub use config::Ros2Config;
/// The DDS stack the bridge speaks, at its pinned version (the app's MCAP recorder encodes
/// the same messages in CDR with it).
#[cfg(feature = "dds")]
pub use ros2_client;
