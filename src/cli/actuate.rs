//! `shared-intent actuate`.

/// Arguments of `shared-intent actuate`.
#[derive(Debug, clap::Args)]
pub struct ActuateArgs {}

pub fn run(_args: ActuateArgs) -> anyhow::Result<()> {
    anyhow::bail!("`actuate` is not implemented yet")
}
