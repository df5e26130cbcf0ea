//! `shared-intent run`.

/// Arguments of `shared-intent run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {}

pub fn run(_args: RunArgs) -> anyhow::Result<()> {
    anyhow::bail!("`run` is not implemented yet")
}
