//! `shared-intent infer`: goal inference as a service.

use std::path::PathBuf;

use anyhow::Context;

use super::pipeline_args::ServiceArgs;
use crate::runtime::StopToken;
use crate::services::infer::InferStage;
use crate::services::launch;

/// Arguments of `shared-intent infer`.
#[derive(Debug, clap::Args)]
pub struct InferArgs {
    #[command(flatten)]
    pub service: ServiceArgs,
    /// Model file [default: the embedded default model].
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Predictor [default: likelihood, the one the closed-loop study chose].
    #[arg(long, value_parser = super::pipeline_args::method_parser())]
    pub method: Option<String>,
    /// Window length N.
    #[arg(long, value_name = "N")]
    pub window: Option<usize>,
}

pub fn run(args: InferArgs) -> anyhow::Result<()> {
    let stop = StopToken::on_signals()?;
    let mut cfg = args.service.pipeline.load()?;
    if let Some(m) = &args.model {
        cfg.infer.model = Some(m.clone());
    }
    if let Some(m) = &args.method {
        cfg.infer.method = m.clone();
    }
    if let Some(n) = args.window {
        cfg.infer.predictor.window = n;
    }
    cfg.validate().context("invalid pipeline configuration")?;
    let report = launch::on_iceoryx(&cfg, &mut InferStage::from_config(&cfg)?, &stop)?;
    args.service.finish(&report)
}
