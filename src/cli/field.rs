//! `shared-intent field`.

/// Arguments of `shared-intent field`.
#[derive(Debug, clap::Args)]
pub struct FieldArgs {}

pub fn run(_args: FieldArgs) -> anyhow::Result<()> {
    anyhow::bail!("`field` is not implemented yet")
}
