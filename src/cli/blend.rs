//! `shared-intent blend`: the shared-control blend as a service.

use super::pipeline_args::ServiceArgs;
use crate::runtime::StopToken;
use crate::services::blend::BlendStage;
use crate::services::launch;

/// Arguments of `shared-intent blend`.
#[derive(Debug, clap::Args)]
pub struct BlendArgs {
    #[command(flatten)]
    pub service: ServiceArgs,
    /// Pass the user through when no intent for a pose arrives within this age, µs.
    #[arg(long, value_name = "US")]
    pub max_intent_age_us: Option<u64>,
}

pub fn run(args: BlendArgs) -> anyhow::Result<()> {
    let stop = StopToken::on_signals()?;
    let mut cfg = args.service.pipeline.load()?;
    if let Some(a) = args.max_intent_age_us {
        cfg.blend.max_intent_age_us = a;
    }
    cfg.validate()?;
    let report = launch::on_iceoryx(&cfg, &mut BlendStage::new(&cfg), &stop)?;
    args.service.finish(&report)
}
