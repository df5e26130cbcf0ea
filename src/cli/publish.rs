//! `shared-intent publish`: the input device of the pipeline.

use std::path::PathBuf;

use anyhow::Context;

use super::pipeline_args::ServiceArgs;
use crate::runtime::StopToken;
use crate::services::config::SourceKind;
use crate::services::publish::PublishStage;
use crate::services::{defaults, launch, source};

/// Arguments of `shared-intent publish`.
#[derive(Debug, clap::Args)]
pub struct PublishArgs {
    #[command(flatten)]
    pub service: ServiceArgs,
    /// Where poses come from [default: sim].
    #[arg(long, value_enum)]
    pub source: Option<SourceKind>,
    /// CSV file of positions to replay (x,y[,z] in metres, one row per period).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Goal file (x,y[,z] per goal, metres) [default: the default scene].
    #[arg(long, value_name = "FILE")]
    pub goals: Option<PathBuf>,
    /// Number of goals of the generated scene (without --goals).
    #[arg(long, value_name = "N")]
    pub goal_count: Option<usize>,
    /// Poses to publish (0: until the source ends or Ctrl-C).
    #[arg(long, value_name = "N")]
    pub poses: Option<u64>,
    /// Publish for this many seconds (sets --poses from the rate).
    #[arg(long, value_name = "S", conflicts_with = "poses")]
    pub duration: Option<f64>,
    /// Seed of the simulated user's noise.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Before the first pose, wait up to S seconds for infer, blend and actuate to connect.
    #[arg(long, value_name = "S")]
    pub wait_for_readers: Option<f64>,
}

pub fn run(args: PublishArgs) -> anyhow::Result<()> {
    let stop = StopToken::on_signals()?;
    let mut cfg = args.service.pipeline.load()?;
    let p = &mut cfg.publish;
    if let Some(s) = args.source {
        p.source = s;
    }
    if let Some(c) = &args.csv {
        p.csv = Some(c.clone());
        if args.source.is_none() {
            p.source = SourceKind::Csv;
        }
    }
    if let Some(g) = &args.goals {
        p.goals = Some(g.clone());
    }
    if let Some(n) = args.goal_count {
        p.goal_count = n;
    }
    if let Some(n) = args.poses {
        p.poses = n;
    }
    if let Some(d) = args.duration {
        anyhow::ensure!(d.is_finite() && d > 0.0, "--duration must be positive");
        p.poses = (d * cfg.rate_hz).round().max(1.0) as u64;
    }
    if let Some(s) = args.seed {
        p.seed = s;
    }
    if let Some(w) = args.wait_for_readers {
        p.wait_for_readers_s = w;
    }
    cfg.validate().context("invalid pipeline configuration")?;
    let mut src: Box<dyn source::PoseSource> = match cfg.publish.source {
        SourceKind::Csv => {
            let path = cfg
                .publish
                .csv
                .clone()
                .context("--source csv needs --csv FILE")?;
            let rows = source::load_points(&path)?;
            let goals = match &cfg.publish.goals {
                Some(g) => source::load_points(g)?,
                None => defaults::scene_goals(cfg.publish.goal_count)?,
            };
            Box::new(source::CsvSource::new(rows, goals))
        }
        SourceKind::Sim => defaults::simulated_user(&cfg)?,
        SourceKind::Operator => Box::new(
            crate::services::operator_source::OperatorSource::from_config(&cfg)
                .context("the operator source (publish.operator)")?,
        ),
    };
    let mut stage = PublishStage::new(&cfg, src.as_mut());
    let report = launch::source_on_iceoryx(&cfg, &mut stage, &stop)?;
    args.service.finish(&report)
}
