//! `shared-intent blend`.

/// Arguments of `shared-intent blend`.
#[derive(Debug, clap::Args)]
pub struct BlendArgs {}

pub fn run(_args: BlendArgs) -> anyhow::Result<()> {
    anyhow::bail!("`blend` is not implemented yet")
}
