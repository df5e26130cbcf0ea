//! `shared-intent actuate`: a simulated arm executing the commands.

use std::path::PathBuf;

use super::pipeline_args::ServiceArgs;
use crate::runtime::StopToken;
use crate::services::actuate::ActuateStage;
use crate::services::launch;

/// Arguments of `shared-intent actuate`.
#[derive(Debug, clap::Args)]
pub struct ActuateArgs {
    #[command(flatten)]
    pub service: ServiceArgs,
    /// Log every executed command (and safe stop) to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Write the end-to-end latency as an HdrHistogram interval log (V2, 1 s intervals).
    #[arg(long, value_name = "FILE")]
    pub hdr_log: Option<PathBuf>,
    /// Stop safely when no command arrived for this long, ms.
    #[arg(long, value_name = "MS")]
    pub command_timeout_ms: Option<u64>,
}

pub fn run(args: ActuateArgs) -> anyhow::Result<()> {
    let stop = StopToken::on_signals()?;
    let mut cfg = args.service.pipeline.load()?;
    if let Some(l) = &args.log {
        cfg.actuate.log = Some(l.clone());
    }
    if let Some(h) = &args.hdr_log {
        cfg.actuate.hdr_log = Some(h.clone());
    }
    if let Some(t) = args.command_timeout_ms {
        cfg.actuate.command_timeout_ms = t;
    }
    cfg.validate()?;
    let mut stage = ActuateStage::new(&cfg)?;
    let report = launch::on_iceoryx(&cfg, &mut stage, &stop)?;
    args.service.finish(&report)
}
