//! Running a stage as a service process on iceoryx2: settle the scheduling, open the
//! transport (after the explicit cleanup of this prefix's leftovers), hand both to the runner.

use anyhow::Context;

use super::config::PipelineConfig;
use crate::runtime::iceoryx::IceoryxTransport;
use crate::runtime::report::ServiceReport;
use crate::runtime::scheduling::{settle, stage_depth};
use crate::runtime::{run, RunOptions, Stage, StopToken};

/// Runs `stage` on the pipeline `cfg.prefix` until `stop`; returns its report.
pub fn on_iceoryx<S: Stage>(
    cfg: &PipelineConfig,
    stage: &mut S,
    stop: &StopToken,
) -> anyhow::Result<ServiceReport> {
    let role = stage.role();
    let depth = stage_depth(&stage.inputs());
    let scheduling = settle(cfg.wait, cfg.realtime_priority, role, depth);
    let mut transport = IceoryxTransport::open(&cfg.prefix, role, cfg.queue_depth)
        .with_context(|| format!("{role}: opening the iceoryx2 ports of {}", cfg.prefix))?;
    let opts = RunOptions::settled(&scheduling, cfg.period_ns());
    Ok(run(&mut transport, stage, &opts, stop)?)
}

/// Runs a tool's stage (record, monitor) on the pipeline `prefix`: events, no real-time
/// priority, the default queue depth; a tool watches a pipeline and must not compete with it.
pub fn tool_on_iceoryx<S: Stage>(
    prefix: &str,
    stage: &mut S,
    stop: &StopToken,
) -> anyhow::Result<ServiceReport> {
    let role = stage.role();
    let defaults = PipelineConfig::default();
    let mut transport = IceoryxTransport::open(prefix, role, defaults.queue_depth)
        .with_context(|| format!("{role}: opening the iceoryx2 ports of {prefix}"))?;
    let opts = RunOptions::on_events(defaults.wait, defaults.period_ns(), "event");
    Ok(run(&mut transport, stage, &opts, stop)?)
}
