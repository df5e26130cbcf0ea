//! `shared-intent learn`.

/// Arguments of `shared-intent learn`.
#[derive(Debug, clap::Args)]
pub struct LearnArgs {}

pub fn run(_args: LearnArgs) -> anyhow::Result<()> {
    anyhow::bail!("`learn` is not implemented yet")
}
