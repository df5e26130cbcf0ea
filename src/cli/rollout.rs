//! `shared-intent rollout`.

/// Arguments of `shared-intent rollout`.
#[derive(Debug, clap::Args)]
pub struct RolloutArgs {}

pub fn run(_args: RolloutArgs) -> anyhow::Result<()> {
    anyhow::bail!("`rollout` is not implemented yet")
}
