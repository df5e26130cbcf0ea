//! `shared-intent infer`.

/// Arguments of `shared-intent infer`.
#[derive(Debug, clap::Args)]
pub struct InferArgs {}

pub fn run(_args: InferArgs) -> anyhow::Result<()> {
    anyhow::bail!("`infer` is not implemented yet")
}
