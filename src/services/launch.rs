//! Running a stage as a service process on iceoryx2: settle the scheduling, open the
//! transport (after the explicit cleanup of this prefix's leftovers), hand both to the runner.

use anyhow::Context;

use super::config::PipelineConfig;
use crate::runtime::iceoryx::IceoryxTransport;
use crate::runtime::report::ServiceReport;
use crate::runtime::scheduling::{settle, stage_depth};
use crate::runtime::{run, run_source, RunOptions, Source, Stage, StopToken};

/// Runs `stage` on the pipeline `cfg.prefix` until `stop`; returns its report.
pub fn on_iceoryx<S: Stage>(
    cfg: &PipelineConfig,
    stage: &mut S,
    stop: &StopToken,
) -> anyhow::Result<ServiceReport> {
    let (mut transport, opts) = open_service(cfg, stage)?;
    Ok(run(&mut transport, stage, &opts, stop)?)
}

/// [`on_iceoryx`] for a source (publish).
pub fn source_on_iceoryx<S: Source>(
    cfg: &PipelineConfig,
    source: &mut S,
    stop: &StopToken,
) -> anyhow::Result<ServiceReport> {
    let (mut transport, opts) = open_service(cfg, source)?;
    Ok(run_source(&mut transport, source, &opts, stop)?)
}

/// Settles the scheduling of a service process and opens its transport.
fn open_service<S: Stage>(
    cfg: &PipelineConfig,
    stage: &S,
) -> anyhow::Result<(IceoryxTransport, RunOptions)> {
    let role = stage.role();
    let depth = stage_depth(&stage.inputs());
    let scheduling = settle(cfg.wait, cfg.realtime_priority, role, depth);
    let transport = IceoryxTransport::open(&cfg.prefix, role, cfg.queue_depth)
        .with_context(|| format!("{role}: opening the iceoryx2 ports of {}", cfg.prefix))?;
    Ok((transport, RunOptions::settled(&scheduling, cfg.period_ns())))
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
