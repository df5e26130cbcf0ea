//! `shared-intent scenario`: generates one of the paper's scenarios as files `eval` reads.

use std::path::PathBuf;

use anyhow::Context;

use crate::eval::{build_scenario, write_goals, write_trajectories, ScenarioOptions, SCENARIOS};

/// Arguments of `shared-intent scenario`.
#[derive(Debug, clap::Args)]
pub struct ScenarioArgs {
    /// Scenario name: two-bins, collinear or unintended-right.
    #[arg(value_parser = clap::builder::PossibleValuesParser::new(SCENARIOS))]
    pub name: String,
    /// Directory to write goals.csv, traj.csv, demos.csv and model.json into (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Seed of the simulated user's noise and the starts' jitter.
    #[arg(long, default_value_t = ScenarioOptions::default().seed)]
    pub seed: u64,
    /// Demonstrations the behaviour model is learned from.
    #[arg(long, default_value_t = ScenarioOptions::default().demos)]
    pub demos: usize,
    /// Largest number of mixture components the BIC search tries.
    #[arg(long, default_value_t = ScenarioOptions::default().max_components)]
    pub max_components: usize,
    /// Moving-average window applied to the demonstrations before learning.
    #[arg(long, default_value_t = ScenarioOptions::default().smoothing)]
    pub smoothing: usize,
}

pub fn run(args: ScenarioArgs) -> anyhow::Result<()> {
    if args.demos < 1 {
        anyhow::bail!("--demos must be at least 1");
    }
    let opts = ScenarioOptions {
        seed: args.seed,
        demos: args.demos,
        max_components: args.max_components,
        smoothing: args.smoothing,
        ..Default::default()
    };
    let sc = build_scenario(&args.name, &opts)
        .with_context(|| format!("building scenario {}", args.name))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    write_goals(&args.out.join("goals.csv"), &sc.goals)?;
    write_trajectories(&args.out.join("traj.csv"), &sc.trajectories, &sc.goals)?;
    crate::eval::scenario::write_demos_csv(&args.out.join("demos.csv"), &sc.demos)?;
    let model_path = args.out.join("model.json");
    sc.model
        .save(&model_path)
        .with_context(|| format!("writing {}", model_path.display()))?;
    eprintln!(
        "{}: {} goals, {} trajectories ({} samples), {} demonstrations -> {}",
        sc.name,
        sc.goals.goals.len(),
        sc.trajectories.len(),
        sc.trajectories.iter().map(|t| t.len()).sum::<usize>(),
        sc.demos.len(),
        args.out.display()
    );
    Ok(())
}
