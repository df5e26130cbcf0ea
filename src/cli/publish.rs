//! `shared-intent publish`.

/// Arguments of `shared-intent publish`.
#[derive(Debug, clap::Args)]
pub struct PublishArgs {}

pub fn run(_args: PublishArgs) -> anyhow::Result<()> {
    anyhow::bail!("`publish` is not implemented yet")
}
