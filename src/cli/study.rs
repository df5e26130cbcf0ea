//! `shared-intent study`: the closed-loop assistance study on the embedded defaults. For
//! every operator profile and scene the operator's unassisted demonstrations are recorded
//! and its model learned; then every condition runs the same trials with that operator in
//! the loop. Prints the table (or JSON) of success, time to goal (and its ratio to the same
//! trial unassisted), effort (likewise), submovements, path, placement error and wrong-goal
//! pulls with 95 % intervals over trials, the claims checked, and optionally the figures.
//!
//! With `--pipeline N` the first N trials of each profile, scene and condition also run
//! through the real four-process pipeline on iceoryx2, with the operator in the loop (see
//! [`crate::services::study_pipeline`]); it prints the in-process and pipeline figures of the
//! same trials side by side, and fails when a trial does not reproduce its twin (the trial
//! run in process with the pipeline's unknown first command and the intents its log shows
//! missed) or reaches other verdicts than the study's trial. With `--robot pybullet`
//! PyBullet's Panda takes actuate's place and each trial is set beside the same trial in
//! process on the Rust Panda (no twin: two arms' physics differ); a trial fails on other
//! verdicts, a refused command or a joint beyond its limits.

use std::path::PathBuf;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use crate::eval::operator::{DeviceMapping, OperatorConfig, PROFILES};
use crate::eval::study::{
    run_study, total_trials, Condition, DetectorScope, Scene, StudyOptions, StudyReport,
    KNOWN_GOAL_SCENES, STUDY_SCENES,
};
use crate::eval::study_plots::write_study_plots;
use crate::intent::Method;
use shared_intent_core::arm::RobotKind;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MappingArg {
    Position,
    Velocity,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum DetectorArg {
    /// The none-of-these-goals gate on SDD, SPD and likelihood only (the peers as published).
    Ours,
    /// On every assisted condition but `default` (which runs as `run` does).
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
    Likelihood,
}

/// Arguments of `shared-intent study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// Trials per profile and scene (every condition runs the same trials).
    #[arg(long, default_value_t = StudyOptions::default().trials as u64,
          value_parser = clap::value_parser!(u64).range(1..=100_000))]
    pub trials: u64,
    /// Seed of the trials (starts, targets, changes of mind, operator noise).
    #[arg(long, default_value_t = StudyOptions::default().seed)]
    pub seed: u64,
    /// Print one JSON object on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Print, per profile, the obstacle scenes' verdicts as one Markdown table instead of the
    /// full table: collisions with the fixture (every condition) and without it (the same
    /// trials rerun with --no-fixture, none and default), and the default's success and
    /// wrong-goal rate beside the same scenes without the obstacles (which --scene must name).
    #[arg(long, conflicts_with_all = ["json", "pipeline", "no_fixture"])]
    pub obstacle_table: bool,
    /// Measure online adaptation instead: per profile, the `default` assistance's prediction
    /// accuracy, effort and time after 0, 1, 2, 3, 4, 6, 8 and 10 approaches learned online
    /// from the embedded default model, beside the model learned offline from 8
    /// demonstrations [scenes default to two-bins, collinear, unintended-right, table-4].
    #[arg(long, conflicts_with_all = ["obstacle_table", "pipeline", "plot", "conditions"])]
    pub adapt: bool,
    /// With --adapt: practice streams per profile and scene (each its own practice reaches
    /// and offline demonstrations); the difference at 10 approaches is shown with its 95 %
    /// interval over them [default: 8]
    #[arg(long, requires = "adapt", value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub repeats: Option<u32>,
    /// With --adapt: the condition the operator's practice reaches run under. `default`
    /// (what `run --adapt` does: the user practises with the assistance of the model of the
    /// moment); `none` is the control that shows what learning from assisted motion changes
    /// (the same practice reaches unassisted, as an offline recording would be).
    #[arg(long, requires = "adapt", value_enum, default_value_t = ConditionArg::Default)]
    pub practice: ConditionArg,
    /// Write PNG figures (robot paths, metrics with intervals) into this directory.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Operator profiles, comma-separated: built-in names (expert, novice, degraded) or TOML
    /// files (copy config/operators/novice.toml) [default: the three built-in ones].
    #[arg(long = "operator", value_delimiter = ',', value_name = "NAME|FILE")]
    pub operators: Vec<String>,
    /// Scenes, comma-separated: built-in names (two-bins, collinear, unintended-right,
    /// table-4, unknown-goal; the goal-rich grid-8, grid-16, grid-32, grid-64, grid-128,
    /// shelf-32, random-32; with a ball in the way collinear-obstacle, two-bins-obstacle,
    /// table-4-obstacle) or TOML scene files [default: the first five].
    #[arg(
        long = "scene",
        alias = "scenes",
        value_delimiter = ',',
        value_name = "NAME|FILE"
    )]
    pub scenes: Vec<String>,
    /// Override every profile's device mapping.
    #[arg(long, value_enum)]
    pub mapping: Option<MappingArg>,
    /// Where the none-of-these-goals gate applies.
    #[arg(long, value_enum, default_value_t = DetectorArg::Ours)]
    pub detector: DetectorArg,
    /// The posterior the hindsight-optimisation peer weighs the goals with.
    #[arg(long, value_enum, default_value_t = HindsightPosteriorArg::Memory)]
    pub hindsight_posterior: HindsightPosteriorArg,
    /// Chance of one change of mind per trial (scenes with random targets).
    #[arg(long, default_value_t = StudyOptions::default().change_probability)]
    pub change_probability: f64,
    /// Unassisted demonstrations recorded per profile and scene to learn its model from.
    #[arg(long, default_value_t = StudyOptions::default().demos as u64,
          value_parser = clap::value_parser!(u64).range(2..=200))]
    pub demos: u64,
    /// Worker threads.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=64))]
    pub threads: u64,
    /// Let the robot enter the scenes' obstacles: only the plan and the operator go round
    /// them (the ablation of the fixture; the pipeline's `[obstacles] fixture = false`).
    #[arg(long)]
    pub no_fixture: bool,
    /// Comma-separated conditions [default: all; with --pipeline: none,memory,sdd,spd,likelihood,default].
    #[arg(long, value_delimiter = ',', value_enum)]
    pub conditions: Vec<ConditionArg>,
    /// Run the first N trials of each profile, scene and condition through the real
    /// pipeline (four processes on iceoryx2, the operator in the loop) and compare them one
    /// by one with the same trials in process [scenes default to two-bins, operators to
    /// novice].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..=100))]
    pub pipeline: Option<u64>,
    /// With --pipeline: the pipeline configuration (TOML) the trials start from.
    #[arg(long, value_name = "FILE", requires = "pipeline")]
    pub config: Option<PathBuf>,
    /// With --pipeline: service-name prefix of the trials' pipelines [default: from the config].
    #[arg(long, requires = "pipeline")]
    pub prefix: Option<String>,
    /// With --pipeline: keep the actuator's command logs and the models here [default: a
    /// temporary directory].
    #[arg(long, value_name = "DIR", requires = "pipeline")]
    pub log_dir: Option<PathBuf>,
    /// The robot the operator steers: `panda` runs every trial on the Franka Panda within
    /// its joint limits (in process), `pybullet` (with --pipeline) PyBullet's Panda in
    /// actuate's place, each trial beside the same one in process on the Rust Panda.
    #[arg(long, value_enum, default_value_t = StudyRobotArg::Point)]
    pub robot: StudyRobotArg,
    /// With --robot pybullet: the Python with pybullet==3.2.7, numpy and iceoryx2==0.10.0
    /// [default: $SHARED_INTENT_PYTHON, else python3].
    #[arg(long, value_name = "PYTHON")]
    pub python: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum StudyRobotArg {
    /// A point that follows every command exactly.
    Point,
    /// The Franka Panda (Rust kinematics, Franka's limits), at each scene's arm site.
    Panda,
    /// PyBullet's Panda (examples/pybullet/panda_robot.py) in actuate's place: --pipeline only.
    Pybullet,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ConditionArg {
    None,
    Memory,
    Sdd,
    Spd,
    Likelihood,
    Hindsight,
    /// What `run` does on its defaults (predictor and arbitration).
    Default,
}

impl From<ConditionArg> for Condition {
    fn from(c: ConditionArg) -> Self {
        match c {
            ConditionArg::None => Condition::None,
            ConditionArg::Memory => Condition::Memory,
            ConditionArg::Sdd => Condition::Sdd,
            ConditionArg::Spd => Condition::Spd,
            ConditionArg::Likelihood => Condition::Likelihood,
            ConditionArg::Hindsight => Condition::Hindsight,
            ConditionArg::Default => Condition::Default,
        }
    }
}

/// The names or files of the scenes to run, as given (or the defaults).
fn scene_sources(args: &StudyArgs) -> Vec<String> {
    if !args.scenes.is_empty() {
        args.scenes.clone()
    } else if args.pipeline.is_some() {
        vec!["two-bins".to_string()]
    } else if args.adapt {
        KNOWN_GOAL_SCENES.iter().map(|s| s.to_string()).collect()
    } else {
        STUDY_SCENES.iter().map(|s| s.to_string()).collect()
    }
}

pub fn run(args: StudyArgs) -> anyhow::Result<()> {
    let defaults = StudyOptions::default();
    let operators: Vec<String> = if !args.operators.is_empty() {
        args.operators.clone()
    } else if args.pipeline.is_some() {
        vec!["novice".into()]
    } else {
        PROFILES.iter().map(|s| s.to_string()).collect()
    };
    let mut profiles = Vec::new();
    for o in &operators {
        let mut p = OperatorConfig::load(o).with_context(|| format!("--operator {o}"))?;
        if let Some(m) = args.mapping {
            p.mapping = match m {
                MappingArg::Position => DeviceMapping::Position,
                MappingArg::Velocity => DeviceMapping::Velocity,
            };
        }
        profiles.push(p);
    }
    let sources = scene_sources(&args);
    let rate = profiles.first().map_or(50.0, |p| p.rate_hz);
    let scenes = sources
        .iter()
        .map(|s| Scene::load(s, rate).with_context(|| format!("--scene {s}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut opts = StudyOptions {
        trials: args.trials as usize,
        seed: args.seed,
        profiles,
        scenes,
        conditions: if !args.conditions.is_empty() {
            args.conditions.iter().map(|&c| c.into()).collect()
        } else if args.pipeline.is_some() {
            vec![
                Condition::None,
                Condition::Memory,
                Condition::Sdd,
                Condition::Spd,
                Condition::Likelihood,
                Condition::Default,
            ]
        } else {
            Condition::ALL.to_vec()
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
            HindsightPosteriorArg::Likelihood => Method::Likelihood,
        },
        change_probability: args.change_probability,
        demos: args.demos as usize,
        threads: args.threads as usize,
        fixture: !args.no_fixture,
        robot: match args.robot {
            StudyRobotArg::Point => RobotKind::Point,
            // PyBullet's arm is set beside the Rust one.
            StudyRobotArg::Panda | StudyRobotArg::Pybullet => RobotKind::Panda,
        },
        ..defaults
    };
    opts.place_arms()
        .context("placing the arm for each scene")?;
    opts.validate().context("study options")?;
    if let Some(n) = args.pipeline {
        if let Some(s) = opts.scenes.iter().find(|s| !s.obstacles.is_empty()) {
            anyhow::bail!(
                "--scene {}: a scene with obstacles runs in process only; its pipeline twin \
                 does not yet replay the actuator's fixture",
                s.name
            );
        }
        anyhow::ensure!(
            args.robot != StudyRobotArg::Panda,
            "--robot panda runs in process only; through the pipeline the arm is PyBullet's \
             (--robot pybullet) or actuate's point (--robot point)"
        );
        return run_through_pipeline(&args, opts, sources, n as usize);
    }
    anyhow::ensure!(
        args.robot != StudyRobotArg::Pybullet,
        "--robot pybullet needs --pipeline N: PyBullet's Panda runs as a process in actuate's place"
    );
    if args.adapt {
        return super::study_adapt::run(&opts, args.repeats, args.practice.into(), args.json);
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
    if args.obstacle_table {
        return print_obstacle_table(&opts, &report);
    }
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
        print!("{}", report.checks_text());
    }
    eprintln!(
        "{} trials ({} per profile, scene and condition, seed {}) in {:.1} s",
        total_trials(&opts),
        opts.trials,
        opts.seed,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `study --pipeline N`: the first N trials through the pipeline and in process.
fn run_through_pipeline(
    args: &StudyArgs,
    opts: StudyOptions,
    scene_sources: Vec<String>,
    n: usize,
) -> anyhow::Result<()> {
    use crate::services::pybullet_robot::PybulletRobot;
    use crate::services::study_pipeline::{self, PipelineRobot, PipelineStudyOptions, Tolerance};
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
        scene_sources,
        tolerance: Tolerance::default(),
        robot: match args.robot {
            StudyRobotArg::Pybullet => {
                let python = args
                    .python
                    .clone()
                    .or_else(|| std::env::var_os("SHARED_INTENT_PYTHON").map(PathBuf::from))
                    .unwrap_or_else(|| "python3".into());
                PipelineRobot::Pybullet(PybulletRobot::from_source_tree(python))
            }
            StudyRobotArg::Point | StudyRobotArg::Panda => PipelineRobot::Actuate,
        },
    };
    let exe = std::env::current_exe().context("cannot locate the shared-intent binary")?;
    let total =
        popts.study.profiles.len() * popts.study.scenes.len() * popts.study.conditions.len() * n;
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} study through the pipeline [{bar:30}] {pos}/{len} trials {elapsed} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    let started = std::time::Instant::now();
    let cmp = study_pipeline::run(&popts, &exe, &stop, &|profile, scene, c, i| {
        bar.set_message(format!("{profile} {scene} {} #{i}", c.as_str()));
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
                let what = match (t.matches_twin, t.same_verdicts()) {
                    (Some(false), false) => "its twin, and the study's verdicts",
                    (Some(false), true) => "its twin",
                    (_, false) => "the study's verdicts",
                    (_, true) => "the arm's limits or refused commands",
                };
                format!(
                    "{} / {} / {} #{} ({what})",
                    r.profile,
                    r.scene,
                    r.condition.as_str(),
                    t.trial
                )
            })
        })
        .collect();
    eprintln!(
        "{total} trials through the pipeline (seed {}) in {:.1} s; tolerance against the study's \
         trial (reported): time to goal {} s, path and effort {} %; against its twin (the \
         pipeline's unknown first command, missed intents and clock, required): {} s, {} %",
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

/// `study --obstacle-table`: the obstacle scenes' verdicts per profile (see the flag's help).
fn print_obstacle_table(opts: &StudyOptions, held: &StudyReport) -> anyhow::Result<()> {
    let obstacle_scenes: Vec<Scene> = opts
        .scenes
        .iter()
        .filter(|s| !s.obstacles.is_empty())
        .cloned()
        .collect();
    anyhow::ensure!(
        !obstacle_scenes.is_empty(),
        "--obstacle-table: none of the --scene scenes has obstacles"
    );
    for s in &obstacle_scenes {
        anyhow::ensure!(
            opts.scenes
                .iter()
                .any(|b| b.name == s.trials_of && b.obstacles.is_empty()),
            "--obstacle-table: --scene {} needs its scene without the obstacles, {}, beside it",
            s.name,
            s.trials_of
        );
    }
    let free_opts = StudyOptions {
        scenes: obstacle_scenes,
        conditions: vec![Condition::None, Condition::Default],
        fixture: false,
        ..opts.clone()
    };
    let free = run_study(&free_opts, &|| {}).context("running the study without the fixture")?;
    println!(
        "| profile | trials per scene and condition | collisions with the fixture (every condition) | collisions without it: none / default | default success with / without the ball | default wrong-goal with / without | largest success drop, wrong-goal rise | within 3 points |"
    );
    println!("|---|---:|---:|---|---|---|---|---|");
    for (p, pf) in held.profiles.iter().zip(&free.profiles) {
        let with: Vec<_> = p.scenes.iter().filter(|s| s.obstacles > 0).collect();
        let collisions: usize = with
            .iter()
            .flat_map(|s| s.conditions.iter().map(|(_, r)| r.collisions))
            .sum();
        let free_of = |c: Condition| -> usize {
            pf.scenes
                .iter()
                .filter_map(|s| s.condition(c))
                .map(|r| r.collisions)
                .sum()
        };
        let (mut s_with, mut s_without, mut w_with, mut w_without) = (0.0, 0.0, 0.0, 0.0);
        let (mut drop, mut rise) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for s in &with {
            let base = p
                .scenes
                .iter()
                .find(|b| b.name == s.trials_of && b.obstacles == 0);
            let (Some(d), Some(b)) = (
                s.condition(Condition::Default),
                base.and_then(|b| b.condition(Condition::Default)),
            ) else {
                anyhow::bail!("--obstacle-table needs the default condition");
            };
            s_with += d.success_rate.mean;
            s_without += b.success_rate.mean;
            w_with += d.wrong_goal_rate.mean;
            w_without += b.wrong_goal_rate.mean;
            drop = drop.max(b.success_rate.mean - d.success_rate.mean);
            rise = rise.max(d.wrong_goal_rate.mean - b.wrong_goal_rate.mean);
        }
        let n = with.len() as f64;
        let met = collisions == 0 && drop <= 0.03 + 1e-12 && rise <= 0.03 + 1e-12;
        println!(
            "| {} | {} | {collisions} | {} / {} | {:.3} / {:.3} | {:.3} / {:.3} | {:+.3}, {:+.3} | {} |",
            p.name,
            held.trials,
            free_of(Condition::None),
            free_of(Condition::Default),
            s_with / n,
            s_without / n,
            w_with / n,
            w_without / n,
            drop,
            rise,
            if met { "yes" } else { "no" }
        );
    }
    Ok(())
}
