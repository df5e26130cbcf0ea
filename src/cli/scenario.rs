//! `shared-intent scenario`.

/// Arguments of `shared-intent scenario`.
#[derive(Debug, clap::Args)]
pub struct ScenarioArgs {}

pub fn run(_args: ScenarioArgs) -> anyhow::Result<()> {
    anyhow::bail!("`scenario` is not implemented yet")
}
