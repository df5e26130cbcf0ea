//! The app's side of the ROS 2 bridge (`shared-intent ros2`, `run --ros2`, `log`): the
//! bridge itself — transport, stage, messages, conversions — is the crate
//! `shared-intent-ros2` (`bridges/ros2/`), re-exported here as [`bridge`]; this module
//! launches its stage from the pipeline's config ([`run`]), supervises `run --ros2`
//! ([`pipeline`]), and records and reads MCAP files as rosbag2 writes them ([`mcap`];
//! `mcap_foxglove` with the `view` feature too: the live view's Foxglove channels in the
//! same recording, which need the view's painter, an app part). Behind the cargo feature
//! `ros2`, so the main job builds without DDS; only [`config`] (the `[ros2]` TOML section,
//! plain data, from the bridge crate) is always compiled, so one config file works in every
//! build.
//!
//! Why the MCAP log is here and not in the bridge crate, as ARCHITECTURE.md's "one crate per
//! bridge (ros2-client, MCAP)" has it: the recorder writes the live view's Foxglove channels
//! beside the ROS topics (drawn by the view's painter) and reads demonstrations back through
//! `record`'s segmenter, and both of those are app layers above the bridge. The recorder
//! uses the bridge crate's messages and conversions, so the DDS layouts stay in one place.

pub use shared_intent_ros2::config;
#[cfg(feature = "ros2")]
pub use shared_intent_ros2::{self as bridge, msgs, time};

#[cfg(feature = "ros2")]
pub mod mcap;
#[cfg(all(feature = "ros2", feature = "view"))]
pub mod mcap_foxglove;
#[cfg(feature = "ros2")]
pub mod pipeline;

#[cfg(feature = "ros2")]
pub use launch::run;

#[cfg(feature = "ros2")]
mod launch {
    use std::cell::RefCell;
    use std::rc::Rc;

    use anyhow::Context;
    use ipc_types::Limits;

    use crate::runtime::iceoryx::IceoryxTransport;
    use crate::runtime::report::ServiceReport;
    use crate::runtime::{RunOptions, StopToken};
    use crate::services::PipelineConfig;
    use shared_intent_ros2::node;
    use shared_intent_ros2::stage::{Ros2Stage, StageBudgets};
    use shared_intent_ros2::transport::{BridgeTransport, Intake};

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
            &stage_budgets(&cfg.budgets),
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

    /// The two spans of the pipeline's budgets the bridge's diagnostics judge.
    fn stage_budgets(b: &crate::services::config::Budgets) -> StageBudgets {
        StageBudgets {
            pose_to_intent: crate::runtime::config::Budget {
                value_us: b.pose_to_infer.value_us + b.inference.value_us,
                percentile: b.inference.percentile,
            },
            end_to_end: b.end_to_end,
        }
    }
}
