//! `shared-intent plot`: pictures of a model and of a run's latency (PNG).

use std::path::PathBuf;

use anyhow::Context;

use crate::behavior::{load_demos, Model};
use crate::plot::latency::plot_latency;
use crate::plot::latency_input::read_latency;
use crate::plot::model::{plot_model, ModelPlotOptions};

/// Arguments of `shared-intent plot`.
#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    #[command(subcommand)]
    pub what: PlotWhat,
}

#[derive(Debug, clap::Subcommand)]
pub enum PlotWhat {
    /// The learned vector field as streamlines, the demonstrations and rollouts from their
    /// starts and from new starts (paper Fig. 3b-c).
    Model(PlotModelArgs),
    /// Latency against percentile for each stage of a run.
    Latency(PlotLatencyArgs),
}

#[derive(Debug, clap::Args)]
pub struct PlotModelArgs {
    /// The model file.
    #[arg(long)]
    pub model: PathBuf,
    /// Demonstrations to draw (the CSV `learn` reads), in the model's length unit; each is
    /// shifted so it ends at the target, as for learning.
    #[arg(long)]
    pub demos: Option<PathBuf>,
    #[arg(long, default_value = "model.png")]
    pub out: PathBuf,
    /// Streamline seeds per axis.
    #[arg(long, default_value_t = 24, value_parser = clap::value_parser!(u16).range(4..=100))]
    pub density: u16,
    /// Title [default: the model file's name].
    #[arg(long)]
    pub title: Option<String>,
}

#[derive(Debug, clap::Args)]
pub struct PlotLatencyArgs {
    /// A report (JSON from `run --json`, `run --report` or a service's `--report`) or an
    /// HdrHistogram interval log (one tag per stage).
    pub report: PathBuf,
    #[arg(long, default_value = "latency.png")]
    pub out: PathBuf,
    /// What one count of an interval log is, in ns (the pipeline records ns).
    #[arg(long, default_value_t = 1.0)]
    pub log_unit_ns: f64,
    /// Title [default: the report file's name].
    #[arg(long)]
    pub title: Option<String>,
}

fn file_name(p: &std::path::Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

pub fn run(args: PlotArgs) -> anyhow::Result<()> {
    match args.what {
        PlotWhat::Model(a) => model(a),
        PlotWhat::Latency(a) => latency(a),
    }
}

fn model(a: PlotModelArgs) -> anyhow::Result<()> {
    let model = Model::load(&a.model).context("loading the model")?;
    let demos = a
        .demos
        .as_deref()
        .map(load_demos)
        .transpose()
        .context("loading the demonstrations")?;
    let opts = ModelPlotOptions {
        density: a.density.into(),
        title: a.title.unwrap_or_else(|| {
            format!(
                "{} — {}-D, {} components",
                file_name(&a.model),
                model.dim(),
                model.params.components.len()
            )
        }),
        ..ModelPlotOptions::default()
    };
    let s = plot_model(&model, demos.as_ref(), &opts, &a.out)?;
    eprintln!(
        "wrote {}: {} streamlines, {} demonstrations, {} rollouts ({} reached the target; farthest end {:.3e} {})",
        a.out.display(),
        s.streamlines,
        s.demos,
        s.rollouts,
        s.converged,
        s.worst_final_distance,
        model.preprocessing.length_unit
    );
    Ok(())
}

fn latency(a: PlotLatencyArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.log_unit_ns.is_finite() && a.log_unit_ns > 0.0,
        "--log-unit-ns must be positive, got {}",
        a.log_unit_ns
    );
    let (source, curves) = read_latency(&a.report, a.log_unit_ns)?;
    let title = a.title.unwrap_or_else(|| file_name(&a.report));
    plot_latency(&curves, source, &title, &a.out)?;
    let names: Vec<&str> = curves.iter().map(|c| c.name.as_str()).collect();
    eprintln!("wrote {}: stages {}", a.out.display(), names.join(", "));
    Ok(())
}
