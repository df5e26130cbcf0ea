//! `shared-intent model-check`.

/// Arguments of `shared-intent model-check`.
#[derive(Debug, clap::Args)]
pub struct ModelCheckArgs {}

pub fn run(_args: ModelCheckArgs) -> anyhow::Result<()> {
    anyhow::bail!("`model-check` is not implemented yet")
}
