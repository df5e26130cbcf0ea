//! `shared-intent eval`: runs goal predictors offline on recorded trajectories and reports
//! accuracy, lag after changes of goal and time per step (the contract for scripts).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;

use crate::behavior::Model;
use crate::eval::{evaluate, load_goals, load_trajectories, to_json, EvalOptions, Evaluation};
use crate::intent::{Method, PredictorConfig};

/// Arguments of `shared-intent eval`.
#[derive(Debug, clap::Args)]
pub struct EvalArgs {
    /// The behaviour model (JSON model file).
    #[arg(long)]
    pub model: PathBuf,
    /// GOALS.csv: id,x,y[,z].
    #[arg(long)]
    pub goals: PathBuf,
    /// TRAJ.csv: traj,t,x,y[,z],goal.
    #[arg(long)]
    pub trajectories: PathBuf,
    /// Window length N (overrides the config file).
    #[arg(long)]
    pub window: Option<usize>,
    /// Comma-separated methods to compare [default: every one, `run`'s default among them].
    #[arg(long, value_delimiter = ',', value_parser = super::pipeline_args::method_parser())]
    pub methods: Vec<String>,
    /// Predictor config (TOML, the fields of PredictorConfig).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write PNG figures (accuracy, lag, per-trajectory posteriors) into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

pub fn run(args: EvalArgs) -> anyhow::Result<()> {
    let methods = if args.methods.is_empty() {
        Method::ALL.to_vec()
    } else {
        Method::parse_list(&args.methods.join(",")).context("--methods")?
    };
    let mut config = match &args.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            toml::from_str::<PredictorConfig>(&text)
                .with_context(|| format!("{}: invalid predictor config", p.display()))?
        }
        None => PredictorConfig::default(),
    };
    if let Some(n) = args.window {
        config.window = n;
    }
    config.validate().context("predictor config")?;
    let model = Model::load(&args.model).context("loading the model")?;
    let goals = load_goals(&args.goals)?;
    if model.dim() != goals.dim {
        anyhow::bail!(
            "dimension mismatch: model {} is {}-D but goals {} are {}-D",
            args.model.display(),
            model.dim(),
            args.goals.display(),
            goals.dim
        );
    }
    let trajectories = load_trajectories(&args.trajectories, &goals)?;
    let opts = EvalOptions {
        methods,
        config,
        keep_series: args.plot.is_some(),
    };
    let result = evaluate(Arc::new(model.gmr().clone()), &goals, &trajectories, &opts)?;
    if !result.short_trajectories.is_empty() {
        eprintln!(
            "note: {} trajectories are shorter than the window N = {} and have no scored samples: {}",
            result.short_trajectories.len(),
            result.window,
            result.short_trajectories.join(", ")
        );
    }
    if let Some(dir) = &args.plot {
        crate::eval::plots::write_all(dir, &goals, &trajectories, &result)
            .with_context(|| format!("writing plots into {}", dir.display()))?;
    }
    if args.json {
        println!("{}", to_json(&result));
    } else {
        print_table(&result);
    }
    Ok(())
}

fn fmt_opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

fn print_table(e: &Evaluation) {
    println!(
        "{} samples, window N = {} (accuracy over samples from the N-th of each trajectory on; \
         lag mean/median/max over the changes followed, lag cens counting a change never \
         followed as the steps left)",
        e.samples, e.window
    );
    println!(
        "{:<8} {:>9} {:>9} {:>9} {:>9} {:>6} {:>6} {:>9} {:>10} {:>10}",
        "method",
        "accuracy",
        "scored",
        "lag mean",
        "lag med",
        "max",
        "never",
        "lag cens",
        "step µs",
        "p99 µs"
    );
    for r in &e.methods {
        println!(
            "{:<8} {:>9} {:>9} {:>9} {:>9} {:>6} {:>6} {:>9} {:>10.2} {:>10.2}",
            r.method.to_string(),
            fmt_opt(r.accuracy, 3),
            r.scored,
            fmt_opt(r.lag.mean, 1),
            fmt_opt(r.lag.median, 1),
            r.lag.max.map_or_else(|| "-".into(), |m| m.to_string()),
            format!("{}/{}", r.lag.never, r.lag.changes),
            fmt_opt(r.lag.mean_censored, 1),
            r.step_us.mean,
            r.step_us.p99
        );
    }
}
