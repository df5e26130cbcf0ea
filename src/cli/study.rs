//! `shared-intent study`: the closed-loop assistance study on the embedded defaults. Every
//! scene × condition × trial runs the simulated operator in the loop with the assistance;
//! prints the table (or JSON) of success, time to goal, path, effort, disagreement and
//! wrong-goal pulls with 95 % intervals over trials, and optionally the figures.
//!
//! With `--pipeline N` the first N trials of each scene and condition also run through the
//! real four-process pipeline on iceoryx2, with the operator in the loop (see
//! [`crate::services::study_pipeline`]); it prints the in-process and pipeline figures of the
//! same trials side by side and fails when a trial disagrees beyond the tolerance (with the
//! study's trial, and with its twin that shares the pipeline's unknown first command).

use std::path::PathBuf;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use crate::eval::operator::{DeviceMapping, OperatorConfig};
use crate::eval::study::{
    run_study, total_trials, Condition, DetectorScope, StudyOptions, STUDY_SCENES,
};
use crate::eval::study_plots::write_study_plots;
use crate::intent::Method;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MappingArg {
    Position,
    Velocity,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DetectorArg {
    /// The none-of-these-goals gate on SDD and SPD only (the peers as published).
    Ours,
    /// On every assisted condition.
    All,
    /// Nowhere (ablation).
    Off,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum HindsightPosteriorArg {
    /// Javdani's own: the max-entropy posterior over the whole path (memory-based).
    Memory,
    Sdd,
    Spd,
}

/// Arguments of `shared-intent study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Trials per scene (every condition runs the same trials).
    #[arg(long, default_value_t = StudyOptions::default().trials as u64,
          value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub trials: u64,
    /// Seed of the trials (starts, targets, changes of mind, operator noise).
    #[arg(long, default_value_t = StudyOptions::default().seed)]
    pub seed: u64,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Write PNG figures (robot paths, metrics with intervals) into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Comma-separated scenes (default: all).
    #[arg(long, value_delimiter = ',',
          value_parser = clap::builder::PossibleValuesParser::new(STUDY_SCENES))]
    pub scenes: Vec<String>,
    /// How the operator's device maps to the robot.
    #[arg(long, value_enum, default_value_t = MappingArg::Position)]
    pub mapping: MappingArg,
    /// Where the none-of-these-goals gate applies.
    #[arg(long, value_enum, default_value_t = DetectorArg::Ours)]
    pub detector: DetectorArg,
    /// The posterior the hindsight-optimisation peer weighs the goals with.
    #[arg(long, value_enum, default_value_t = HindsightPosteriorArg::Memory)]
    pub hindsight_posterior: HindsightPosteriorArg,
    /// The operator's reaction delay, s.
    #[arg(long, default_value_t = OperatorConfig::default().reaction_delay_s)]
    pub reaction_delay: f64,
    /// The operator's tremor, m/s per axis.
    #[arg(long, default_value_t = OperatorConfig::default().tremor)]
    pub tremor: f64,
    /// The operator's slow drift, fraction of its speed per axis.
    #[arg(long, default_value_t = OperatorConfig::default().drift)]
    pub drift: f64,
    /// The fastest the operator moves of its own accord, m/s (default: the speed limit of
    /// the demonstrations the embedded model was learned from).
    #[arg(long, default_value_t = OperatorConfig::default().cruise_speed)]
    pub cruise_speed: f64,
    /// Chance of one change of mind per trial (scenes with goals side by side).
    #[arg(long, default_value_t = StudyOptions::default().change_probability)]
    pub change_probability: f64,
    /// Worker threads.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=64))]
    pub threads: u64,
    /// Comma-separated conditions [default: all; with --pipeline: none,memory,sdd,spd].
    #[arg(long, value_delimiter = ',', value_enum)]
    pub conditions: Vec<ConditionArg>,
    /// Run the first N trials of each scene and condition through the real pipeline (four
    /// processes on iceoryx2, the operator in the loop) and compare them one by one with
    /// the same trials in process [scenes default to two-bins].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=100))]
    pub pipeline: Option<u64>,
    /// With --pipeline: the pipeline configuration (TOML) the trials start from.
    #[arg(long, value_name = "FILE", requires = "pipeline")]
    pub config: Option<PathBuf>,
    /// With --pipeline: service-name prefix of the trials' pipelines [default: from the config].
    #[arg(long, requires = "pipeline")]
    pub prefix: Option<String>,
    /// With --pipeline: keep the actuator's command logs here [default: a temporary directory].
    #[arg(long, value_name = "DIR", requires = "pipeline")]
    pub log_dir: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ConditionArg {
    None,
    Memory,
    Sdd,
    Spd,
    Hindsight,
}

impl From<ConditionArg> for Condition {
    fn from(c: ConditionArg) -> Self {
        match c {
            ConditionArg::None => Condition::None,
            ConditionArg::Memory => Condition::Memory,
            ConditionArg::Sdd => Condition::Sdd,
            ConditionArg::Spd => Condition::Spd,
            ConditionArg::Hindsight => Condition::Hindsight,
        }
    }
}

pub fn run(args: StudyArgs) -> anyhow::Result<()> {
    let defaults = StudyOptions::default();
    let opts = StudyOptions {
        trials: args.trials as usize,
        seed: args.seed,
        scenes: if args.scenes.is_empty() && args.pipeline.is_some() {
            vec!["two-bins".to_string()]
        } else if args.scenes.is_empty() {
            defaults.scenes.clone()
        } else {
            args.scenes.clone()
        },
        conditions: if !args.conditions.is_empty() {
            args.conditions.iter().map(|&c| c.into()).collect()
        } else if args.pipeline.is_some() {
            vec![
                Condition::None,
                Condition::Memory,
                Condition::Sdd,
                Condition::Spd,
            ]
        } else {
            Condition::ALL.to_vec()
        },
        operator: OperatorConfig {
            mapping: match args.mapping {
                MappingArg::Position => DeviceMapping::Position,
                MappingArg::Velocity => DeviceMapping::Velocity,
            },
            reaction_delay_s: args.reaction_delay,
            tremor: args.tremor,
            drift: args.drift,
            cruise_speed: args.cruise_speed,
            ..OperatorConfig::default()
        },
        detector_scope: match args.detector {
            DetectorArg::Ours => DetectorScope::Ours,
            DetectorArg::All => DetectorScope::All,
            DetectorArg::Off => DetectorScope::Off,
        },
        hindsight_predictor: match args.hindsight_posterior {
            HindsightPosteriorArg::Memory => Method::Memory,
            HindsightPosteriorArg::Sdd => Method::Sdd,
            HindsightPosteriorArg::Spd => Method::Spd,
        },
        change_probability: args.change_probability,
        threads: args.threads as usize,
        ..defaults
    };
    opts.validate().context("study options")?;
    if let Some(n) = args.pipeline {
        return run_through_pipeline(&args, opts, n as usize);
    }
    let bar = ProgressBar::new(total_trials(&opts) as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} study [{bar:30}] {pos}/{len} trials {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let started = std::time::Instant::now();
    let report = run_study(&opts, &|| bar.inc(1)).context("running the study")?;
    bar.finish_and_clear();
    if let Some(dir) = &args.plot {
        let files = write_study_plots(dir, &report)
            .with_context(|| format!("writing figures into {}", dir.display()))?;
        eprintln!("wrote {} figures into {}", files.len(), dir.display());
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report.to_json())?);
    } else {
        print!("{}", report.table());
        println!();
        // One line per scene and predictor: its claims, each with the measured value.
        let checks = report.checks();
        let mut lines: Vec<(String, String, Vec<String>)> = Vec::new();
        for c in &checks {
            let (who, claim) = c.claim.split_once(": ").unwrap_or(("", c.claim.as_str()));
            let verdict = if c.met { "met" } else { "NOT met" };
            let item = format!("{claim}: {:.3} {verdict}", c.value);
            match lines.last_mut() {
                Some((scene, w, items)) if *scene == c.scene && w == who => items.push(item),
                _ => lines.push((c.scene.clone(), who.to_string(), vec![item])),
            }
        }
        for (scene, who, items) in lines {
            println!("{scene:<17} {who:<4} {}", items.join("; "));
        }
    }
    eprintln!(
        "{} trials ({} per scene and condition, seed {}) in {:.1} s",
        total_trials(&opts),
        opts.trials,
        opts.seed,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `study --pipeline N`: the first N trials through the pipeline and in process.
fn run_through_pipeline(args: &StudyArgs, opts: StudyOptions, n: usize) -> anyhow::Result<()> {
    use crate::services::study_pipeline::{self, PipelineStudyOptions, Tolerance};
    let stop = crate::runtime::StopToken::on_signals()?;
    let mut base = match &args.config {
        Some(p) => crate::services::PipelineConfig::load(p)?,
        None => crate::services::PipelineConfig::default(),
    };
    if let Some(p) = &args.prefix {
        base.prefix = p.clone();
    }
    /// The command logs' directory when none is asked for, removed at the end.
    struct Scratch(Option<PathBuf>);
    impl Drop for Scratch {
        fn drop(&mut self) {
            if let Some(d) = &self.0 {
                let _ = std::fs::remove_dir_all(d);
            }
        }
    }
    let scratch =
        Scratch(args.log_dir.is_none().then(|| {
            std::env::temp_dir().join(format!("shared-intent-study-{}", std::process::id()))
        }));
    let dir = args
        .log_dir
        .clone()
        .or_else(|| scratch.0.clone())
        .context("no directory for the command logs")?;
    let popts = PipelineStudyOptions {
        study: StudyOptions { trials: n, ..opts },
        base,
        dir,
        tolerance: Tolerance::default(),
    };
    let exe = std::env::current_exe().context("cannot locate the shared-intent binary")?;
    let total = popts.study.scenes.len() * popts.study.conditions.len() * n;
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} study through the pipeline [{bar:30}] {pos}/{len} trials {elapsed} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let started = std::time::Instant::now();
    let cmp = study_pipeline::run(&popts, &exe, &stop, &|scene, c, i| {
        bar.set_message(format!("{scene} {} #{i}", c.as_str()));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&cmp)?);
    } else {
        print!("{}", cmp.markdown());
    }
    let disagreeing: Vec<String> = cmp
        .results
        .iter()
        .flat_map(|r| {
            r.trials.iter().filter(|t| !t.ok()).map(move |t| {
                let what = match (t.agrees, t.matches_twin) {
                    (false, false) => "the study's trial and its twin",
                    (false, true) => "the study's trial",
                    _ => "its twin",
                };
                format!(
                    "{} / {} #{} ({what})",
                    r.scene,
                    r.condition.as_str(),
                    t.trial
                )
            })
        })
        .collect();
    eprintln!(
        "{total} trials through the pipeline (seed {}) in {:.1} s; tolerance against the study's \
         trial: time to goal {} s, path and effort {} %; against its twin (the pipeline's \
         unknown first command): {} s, {} %",
        popts.study.seed,
        started.elapsed().as_secs_f64(),
        cmp.tolerance.time_s,
        cmp.tolerance.relative * 100.0,
        cmp.tolerance.twin_time_s,
        cmp.tolerance.twin_relative * 100.0
    );
    anyhow::ensure!(
        disagreeing.is_empty(),
        "the pipeline disagrees with the in-process study in {} trial(s): {}",
        disagreeing.len(),
        disagreeing.join(", ")
    );
    Ok(())
}
