//! The closed-loop study through the real pipeline: the same trials as the in-process study
//! (`shared-intent study`), each run by the four services on iceoryx2 with the operator in
//! the loop ([`super::operator_source`]), measured from the actuator's command log with the
//! same [`TrialMeter`], and set beside the in-process result of the same trial.
//!
//! What is made equal, so that a difference means the pipeline diverged:
//! - the trial (start, target, change of mind, operator seed), the model, predictor, window
//!   and assistance settings;
//! - where p_T starts: `infer.plan_from = robot` (the in-process loop plans from the robot,
//!   which is right once the robot is assisted away from the hand);
//! - the none-of-these-goals gate, which the pipeline does not have: the in-process side runs
//!   with it off ([`DetectorScope::Off`]), and the hindsight peer, which the pipeline does not
//!   run, is refused;
//! - "no assistance" is the pipeline with `assist.alpha_max = 0` (blend passes u through).
//!
//! What differs:
//! - the first sample: the pipeline derives the user's command u from two successive hand
//!   poses, so at the first pose it knows none (u = 0 is observed and blended), where the
//!   in-process loop knows the operator's first command;
//! - the intents blend did not have in time: the first message through each hop pays for its
//!   page faults, so the first intent usually misses blend's age limit and the first command
//!   passes u through; usually, not always, and a loaded host can miss others;
//! - the pipeline's clock: poses are stamped when sent and u is the hand's finite difference
//!   over those stamps, the robot moves each command for the wall-clock time until the next
//!   one arrives, and the operator and infer see the newest robot state published before the
//!   pose. On an idle host each is a fraction of a millimetre a period; on a loaded one
//!   (CI: steal up to 20 %) a period can stretch to several, and a command can arrive after
//!   the next pose was taken.
//!
//! The assistance already acts on the tremor before the operator reacts (0.2 s), so one
//! sample moves the early posterior, and the closed loop carries it on: over the first 5
//! two-bins trials the first sample alone moved effort by up to 7.3 % and time to goal by up
//! to 3 periods, and a reach that misses the 1 cm dwell by a hair needs another submovement
//! (on a loaded CI host, the nominal-clock twin was once 0.76 s from its pipeline trial). The
//! pipeline's figures are therefore set beside two in-process runs: the study's own trial,
//! which shows what these differences cost, and the *twin*, run after the pipeline's trial
//! with its unknown first command, the very steps its log flags as intent-stale and the
//! pipeline's logged clock ([`PipelineTwin`], [`crate::eval::study::Replay`]), which the
//! pipeline must reproduce tightly: what is left is what the log does not record (when each
//! state reached each reader). A trial passes when it matches its twin and reaches the
//! study's verdicts (success, wrong goal); whether its figures are also within [`Tolerance`]
//! of the study's trial is reported, not required, since the closed loop amplifies a
//! one-sample difference without bound.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use glam::DVec3;
use serde::Serialize;

use super::config::{OperatorTrialConfig, PipelineConfig, PlanFrom, SourceKind};
use super::orchestrate;
use crate::eval::operator::{DeviceMapping, OperatorConfig};
use crate::eval::study::{
    in_process_trials, learn_models, meter_settings, Condition, DetectorScope, MeterStep,
    PipelineTwin, StepTiming, StudyOptions, TrialMeter, TrialResult, TrialSetup,
};
use crate::runtime::StopToken;
use shared_intent_core::arm::RobotKind;

/// How closely a pipeline trial must reproduce its twin (required), and follows the study's
/// own trial (reported: `agrees`).
///
/// Time to goal is a threshold crossing (the robot entering the goal radius) where the robot
/// is slowing down, a few cm/s: a millimetre of path moves it by a period or two. The limits
/// are a few periods, about twice the largest differences seen on a loaded 2-core machine;
/// the study's `--pipeline` table reports the differences of every run (BENCHMARKS.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Tolerance {
    /// Against the study's own trial, time to goal, s. Default 0.15 s (7.5 periods at 50 Hz):
    /// the unknown first command alone moved it by up to 3 periods; a first intent that
    /// arrives in time can move it further (see the module's docs).
    pub time_s: f64,
    /// Against the study's own trial, path length and effort, relative (default 10 %: the
    /// operator's unknown first command alone changes a trial's effort by several per cent).
    pub relative: f64,
    /// Against the twin (the same first sample, missed intents and clock), time to goal, s.
    /// Default 0.1 s (5 periods): what is left is when each robot state reached its reader,
    /// which the log does not record, so the twin can differ by a late state or two.
    pub twin_time_s: f64,
    /// Against the twin, path length and effort, relative (default 2 %: the twin replays the
    /// pipeline's own clock, so only a late robot state can move them).
    pub twin_relative: f64,
}

impl Default for Tolerance {
    fn default() -> Self {
        Self {
            time_s: 0.15,
            relative: 0.10,
            twin_time_s: 0.1,
            twin_relative: 0.02,
        }
    }
}

/// Options of the pipeline comparison.
#[derive(Debug, Clone)]
pub struct PipelineStudyOptions {
    /// The study's settings; `trials` is how many of each scene's first trials run.
    pub study: StudyOptions,
    /// The pipeline's settings (prefix, wait mode, queue depth, budgets); the trial, the
    /// method, the start, the log and the assistance are set per trial.
    pub base: PipelineConfig,
    /// Where the command logs and the operators' model files go.
    pub dir: PathBuf,
    /// How the publisher loads each of `study.scenes`: its built-in name or its file.
    pub scene_sources: Vec<String>,
    pub tolerance: Tolerance,
    pub robot: PipelineRobot,
}

/// The robot at the end of the trials' pipelines.
#[derive(Debug, Clone)]
pub enum PipelineRobot {
    /// `actuate` with the point: each trial must reproduce its twin.
    Actuate,
    /// PyBullet's Panda in actuate's place, at the scene's arm site
    /// ([`StudyOptions::place_arms`]), set beside the same trial in process on the Rust Panda
    /// at the same site. Two arms with their own physics and controllers have no twin: the
    /// figures' differences are reported, and what a trial must do is reach the study's
    /// verdicts with an arm that took every command, refused none and kept every joint within
    /// Franka's limits. The trials run without a workspace box, as the in-process study does.
    Pybullet(super::pybullet_robot::PybulletRobot),
}

impl PipelineRobot {
    pub fn name(&self) -> &'static str {
        match self {
            PipelineRobot::Actuate => "point",
            PipelineRobot::Pybullet(_) => "pybullet",
        }
    }
}

/// What PyBullet's arm reported about a trial (its JSON summary).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ArmOutcome {
    pub commands_taken: u64,
    pub commands_refused: u64,
    /// No joint went beyond Franka's position limits at any 1 ms step.
    pub within_limits: bool,
    /// Distance of the hand from the commanded path, m.
    pub tracking_p50_m: f64,
    pub tracking_p99_m: f64,
    /// The most the physics fell behind wall time, ms (a loaded host).
    pub max_lag_ms: f64,
}

impl ArmOutcome {
    fn from_summary(v: &serde_json::Value) -> anyhow::Result<Self> {
        let number = |path: &str| {
            path.split('.')
                .fold(v, |v, k| &v[k])
                .as_f64()
                .with_context(|| format!("panda_robot.py's summary has no number {path}: {v}"))
        };
        Ok(Self {
            commands_taken: number("commands_taken")? as u64,
            commands_refused: number("commands_refused")? as u64,
            within_limits: v["joint_limit_excess"].is_null(),
            tracking_p50_m: number("tracking_error_m.p50").unwrap_or(0.0),
            tracking_p99_m: number("tracking_error_m.p99").unwrap_or(0.0),
            max_lag_ms: number("max_lag_ms")?,
        })
    }

    /// The arm did as told: every command taken, none refused, every joint within its limits.
    pub fn ok(&self) -> bool {
        self.within_limits && self.commands_refused == 0
    }
}

/// One trial run both ways.
#[derive(Debug, Clone, Serialize)]
pub struct TrialPair {
    pub trial: usize,
    /// As the study runs it (on the Rust Panda when the pipeline's robot is PyBullet's).
    pub in_process: Figures,
    /// In process with the pipeline's unknown first command, missed intents and clock
    /// (`None` on PyBullet's arm, which has no twin).
    pub twin: Option<Figures>,
    pub pipeline: Figures,
    /// Fraction of the pipeline's commands that named the goal the operator wanted then
    /// (`None` when the target is not a goal of the set).
    pub prediction_accuracy: Option<f64>,
    /// What PyBullet's arm reported (`None` with actuate).
    pub arm: Option<ArmOutcome>,
    /// Commands the pipeline executed, and those of them that passed the user through
    /// because no fresh intent answered their pose.
    pub commands: u64,
    pub stale_commands: u64,
    /// Poses or commands lost on the way.
    pub lost: u64,
    /// Within [`Tolerance`] of the study's trial: same success and wrong-goal verdicts;
    /// time, path and effort close.
    pub agrees: bool,
    /// Within the (tighter) tolerance of the twin (`None`: no twin).
    pub matches_twin: Option<bool>,
    /// The steps the pipeline passed the user through for want of a fresh intent, which the
    /// twin replayed.
    pub intent_missed: Vec<usize>,
}

impl TrialPair {
    /// What a trial must do: reproduce its twin where it has one, reach the study's
    /// verdicts, and on PyBullet's arm keep to [`ArmOutcome::ok`].
    pub fn ok(&self) -> bool {
        self.matches_twin.unwrap_or(true)
            && self.same_verdicts()
            && self.arm.as_ref().is_none_or(ArmOutcome::ok)
    }

    /// The same success and wrong-goal verdicts as the study's own trial.
    pub fn same_verdicts(&self) -> bool {
        self.in_process.success == self.pipeline.success
            && self.in_process.wrong_goal == self.pipeline.wrong_goal
    }
}

/// A trial's figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Figures {
    pub success: bool,
    pub time_to_goal_s: f64,
    pub path_m: f64,
    pub effort_m: f64,
    pub wrong_goal: bool,
    pub mean_alpha: f64,
}

impl From<&TrialResult> for Figures {
    fn from(r: &TrialResult) -> Self {
        Self {
            success: r.success,
            time_to_goal_s: r.time_to_goal_s,
            path_m: r.path_m,
            effort_m: r.effort_m,
            wrong_goal: r.wrong_goal,
            mean_alpha: r.mean_alpha,
        }
    }
}

/// The trials of one scene and condition.
#[derive(Debug, Clone, Serialize)]
pub struct PairedCondition {
    pub profile: String,
    pub scene: String,
    pub condition: Condition,
    pub trials: Vec<TrialPair>,
}

/// The whole comparison.
#[derive(Debug, Clone, Serialize)]
pub struct PipelineComparison {
    pub seed: u64,
    /// `point` (actuate) or `pybullet`.
    pub robot: &'static str,
    pub tolerance: Tolerance,
    pub results: Vec<PairedCondition>,
}

/// Whether trial `b` reproduces `a`: the same success and wrong-goal verdicts, time to goal
/// within `time_s`, path and effort within `relative`.
pub fn agrees(a: &Figures, b: &Figures, time_s: f64, relative: f64) -> bool {
    // The slack absorbs the rounding of k × period (2.66 − 2.62 is not exactly 0.04).
    const SLACK: f64 = 1e-9;
    let close = |x: f64, y: f64| (x - y).abs() <= relative * x.abs().max(y.abs()).max(1e-9) + SLACK;
    a.success == b.success
        && a.wrong_goal == b.wrong_goal
        && (a.time_to_goal_s - b.time_to_goal_s).abs() <= time_s + SLACK
        && close(a.path_m, b.path_m)
        && close(a.effort_m, b.effort_m)
}

/// One row of the actuator's command log (`actuate.log`).
#[derive(Debug, serde::Deserialize)]
struct LogRow {
    seq: u64,
    stamp_ns: u64,
    received_ns: u64,
    vx: f64,
    vy: f64,
    vz: f64,
    ux: f64,
    uy: f64,
    uz: f64,
    px: f64,
    py: f64,
    pz: f64,
    alpha: f64,
    /// The predicted goal's id (the goal's index in the scene: the publisher numbers them so),
    /// or `ipc_types::NONE`.
    goal_id: i64,
    flags: u32,
    x: f64,
    y: f64,
    z: f64,
}

/// Reads the executed commands of a log, in order, without the safe-stop rows.
fn read_log(path: &Path) -> anyhow::Result<Vec<LogRow>> {
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("opening {}", path.display()))?;
    let mut rows = Vec::new();
    for (i, r) in reader.deserialize::<LogRow>().enumerate() {
        let row: LogRow = r.with_context(|| format!("{}: row {}", path.display(), i + 2))?;
        if row.flags & ipc_types::command_flags::SAFE_STOP == 0 {
            rows.push(row);
        }
    }
    Ok(rows)
}

/// Fraction of the commands that named the goal the operator wanted at their step; `None`
/// without commands or when the target is not a goal of the set.
fn prediction_accuracy(rows: &[LogRow], setup: &TrialSetup) -> Option<f64> {
    setup.target_goal?;
    if rows.is_empty() {
        return None;
    }
    let right = rows
        .iter()
        .filter(|r| setup.goal_at(r.seq as usize).map(|g| g as i64) == Some(r.goal_id))
        .count();
    Some(right as f64 / rows.len() as f64)
}

/// The steps at which blend passed the user through for want of a fresh intent.
fn intent_missed(rows: &[LogRow]) -> Vec<usize> {
    let mut steps: Vec<usize> = rows
        .iter()
        .filter(|r| r.flags & ipc_types::command_flags::INTENT_STALE != 0)
        .map(|r| r.seq as usize)
        .collect();
    steps.sort_unstable();
    steps
}

/// When the pipeline handled each of the trial's `max_steps` steps, by step (the twin's
/// clock, [`crate::eval::study::Replay`]); a row past them is not a step of the trial.
fn step_timing(rows: &[LogRow], max_steps: usize) -> Vec<Option<StepTiming>> {
    let steps = rows
        .iter()
        .map(|r| r.seq as usize + 1)
        .max()
        .unwrap_or(0)
        .min(max_steps);
    let mut timing = vec![None; steps];
    for r in rows {
        if let Some(t) = timing.get_mut(r.seq as usize) {
            *t = Some(StepTiming {
                pose_ns: r.stamp_ns,
                received_ns: r.received_ns,
            });
        }
    }
    timing
}

/// The metrics of a pipeline trial from its command log: u is the user's command as blend
/// derived it, u* the executed command, the robot the arm's logged position.
fn measure_log(
    rows: &[LogRow],
    opts: &StudyOptions,
    profile: &OperatorConfig,
    goals: &[DVec3],
    setup: &TrialSetup,
    condition: Condition,
) -> TrialResult {
    let rate = profile.rate_hz;
    let mut meter = TrialMeter::new(
        &meter_settings(opts, profile),
        goals,
        setup,
        condition != Condition::None,
    );
    for (j, r) in rows.iter().enumerate() {
        let from = DVec3::new(r.x, r.y, r.z);
        let u_star = DVec3::new(r.vx, r.vy, r.vz);
        // Where this command took the arm: the next row's position (the arm moved by it until
        // then), or, after the last, one period on.
        let to = match rows.get(j + 1) {
            Some(n) if n.seq == r.seq + 1 => DVec3::new(n.x, n.y, n.z),
            _ => from + u_star / rate,
        };
        let k = r.seq as usize;
        meter.step(&MeterStep {
            k,
            u: DVec3::new(r.ux, r.uy, r.uz),
            u_star,
            alpha: r.alpha,
            pull: DVec3::new(r.px, r.py, r.pz),
            gate: 1.0,
            from,
            to,
            target: setup.target_at(k),
            best: (r.goal_id >= 0 && r.goal_id != i64::from(ipc_types::NONE))
                .then_some(r.goal_id as usize),
        });
    }
    meter.finish()
}

/// One trial to run through the pipeline: who, where, under what, with which model.
pub struct TrialSpec<'a> {
    pub profile: &'a OperatorConfig,
    /// The scene as `publish.operator.scene` names it (a built-in name or a file).
    pub scene: &'a str,
    pub scene_label: &'a str,
    pub condition: Condition,
    pub trial: usize,
    pub setup: &'a TrialSetup,
    /// The operator's learned model file, which `infer` loads.
    pub model: &'a Path,
    pub log: &'a Path,
}

/// The pipeline's settings for one trial.
pub fn trial_config(opts: &PipelineStudyOptions, t: &TrialSpec) -> anyhow::Result<PipelineConfig> {
    let s = &opts.study;
    let mut cfg = opts.base.clone();
    cfg.prefix = format!(
        "{}_{}_{}_{}_{}",
        opts.base.prefix,
        t.profile
            .name
            .replace(|c: char| !c.is_ascii_alphanumeric(), "_"),
        t.scene_label
            .replace(|c: char| !c.is_ascii_alphanumeric(), "_"),
        t.condition.as_str(),
        t.trial
    );
    cfg.rate_hz = t.profile.rate_hz;
    cfg.publish.source = SourceKind::Operator;
    cfg.publish.operator = OperatorTrialConfig {
        scene: t.scene.to_string(),
        trial: t.trial,
        seed: s.seed,
        change_probability: s.change_probability,
        max_time_s: s.max_time_s,
        operator: t.profile.clone(),
    };
    cfg.publish.poses = 0;
    if cfg.publish.wait_for_readers_s <= 0.0 {
        cfg.publish.wait_for_readers_s = 20.0;
    }
    cfg.actuate.start = t.setup.start.to_array();
    cfg.actuate.log = Some(t.log.to_path_buf());
    cfg.infer.plan_from = PlanFrom::Robot;
    cfg.infer.model = Some(t.model.to_path_buf());
    cfg.infer.predictor = s.predictor.clone();
    cfg.assist = s.assist;
    cfg.infer.method = match t.condition {
        // The predictor runs, but blend never uses it.
        Condition::None => {
            cfg.assist.alpha_max = 0.0;
            s.default_method.as_str().into()
        }
        Condition::Memory | Condition::Sdd | Condition::Spd | Condition::Likelihood => {
            t.condition.as_str().into()
        }
        Condition::Default => {
            cfg.assist = s.default_assist;
            s.default_method.as_str().into()
        }
        Condition::Hindsight => {
            bail!("the pipeline has no hindsight-optimisation blend: compare none, memory, sdd, spd, likelihood or default")
        }
    };
    cfg.validate()
        .context("the trial's pipeline configuration")?;
    Ok(cfg)
}

/// Runs every profile × scene × condition × trial through the pipeline (services from the
/// binary at `exe`) and in process; `progress` is called after each pipeline trial.
pub fn run(
    opts: &PipelineStudyOptions,
    exe: &Path,
    stop: &StopToken,
    progress: &dyn Fn(&str, &str, Condition, usize),
) -> anyhow::Result<PipelineComparison> {
    let pybullet = match &opts.robot {
        PipelineRobot::Actuate => None,
        PipelineRobot::Pybullet(r) => Some(r),
    };
    let mut study = StudyOptions {
        detector_scope: DetectorScope::Off,
        ..opts.study.clone()
    };
    match pybullet {
        None if study.robot != RobotKind::Point => bail!(
            "robot {}: the pipeline's actuate runs the point here (its twin is the point's);              PyBullet's Panda is the arm through the pipeline",
            study.robot.name()
        ),
        None => {}
        // The in-process side runs the Rust Panda at the same sites.
        Some(_) => study.robot = RobotKind::Panda,
    }
    study
        .place_arms()
        .context("placing the arm for each scene")?;
    study.validate().context("study options")?;
    if let Some(c) = study
        .conditions
        .iter()
        .find(|c| **c == Condition::Hindsight)
    {
        bail!(
            "condition {}: the pipeline has no hindsight-optimisation blend",
            c.as_str()
        );
    }
    if let Some(p) = study
        .profiles
        .iter()
        .find(|p| p.mapping != DeviceMapping::Position)
    {
        bail!(
            "operator {}: mapping: the pipeline derives the user's command from the hand's \
             motion, so trials through it need position control",
            p.name
        );
    }
    if study.scenes.len() != opts.scene_sources.len() {
        bail!("every scene needs the name or file the publisher loads it from");
    }
    std::fs::create_dir_all(&opts.dir)
        .with_context(|| format!("creating {}", opts.dir.display()))?;
    let models = learn_models(&study).context("learning the operators' models")?;
    let indices: Vec<usize> = (0..study.trials).collect();
    let ns = study.scenes.len();
    let mut results = Vec::new();
    for (p, profile) in study.profiles.iter().enumerate() {
        for (s, sc) in study.scenes.iter().enumerate() {
            let learned = &models[p * ns + s];
            let model_path = opts
                .dir
                .join(format!("model-{}-{}.json", profile.name, sc.name));
            learned
                .file
                .save(&model_path)
                .with_context(|| format!("writing {}", model_path.display()))?;
            for &condition in &study.conditions {
                let own = in_process_trials(&study, profile, sc, learned, condition, &indices)?;
                let mut trials = Vec::new();
                for (i, (setup, in_process)) in own.iter().enumerate() {
                    if stop.requested() {
                        bail!("stopped");
                    }
                    let log = opts.dir.join(format!(
                        "{}-{}-{}-{i}.csv",
                        profile.name,
                        sc.name,
                        condition.as_str()
                    ));
                    let spec = TrialSpec {
                        profile,
                        scene: &opts.scene_sources[s],
                        scene_label: &sc.name,
                        condition,
                        trial: i,
                        setup,
                        model: &model_path,
                        log: &log,
                    };
                    let mut cfg = trial_config(opts, &spec)?;
                    let what = || {
                        format!(
                            "the pipeline run of {} / {} / {} trial {i}",
                            profile.name,
                            sc.name,
                            condition.as_str()
                        )
                    };
                    let (summary, arm) = match pybullet {
                        None => (
                            orchestrate::run_with(&cfg, exe, stop).with_context(what)?,
                            None,
                        ),
                        Some(robot) => {
                            let site = sc.arm.context("the scene has no arm site")?;
                            cfg.actuate.robot = RobotKind::Panda;
                            cfg.actuate.arm_centre = Some(site.centre);
                            cfg.actuate.arm_yaw = site.yaw;
                            cfg.actuate.workspace = None;
                            let stem = log.with_extension("");
                            let name = stem.file_name().map_or_else(
                                || "robot".into(),
                                |n| n.to_string_lossy().into_owned(),
                            );
                            let running = robot.start(&cfg, &opts.dir, &name).with_context(what)?;
                            let run = orchestrate::run_part(
                                &cfg,
                                exe,
                                stop,
                                orchestrate::Part::ExternalRobot,
                                None,
                            );
                            let arm = running.stop();
                            let (run, arm) = (run.with_context(what)?, arm.with_context(what)?);
                            (run, Some(ArmOutcome::from_summary(&arm)?))
                        }
                    };
                    let rows = read_log(&log)?;
                    let piped = measure_log(&rows, &study, profile, &sc.goals, setup, condition);
                    let missed = intent_missed(&rows);
                    let twin = match pybullet {
                        Some(_) => None,
                        None => {
                            let twin_opts = StudyOptions {
                                pipeline_twin: Some(PipelineTwin {
                                    intent_missed: missed.clone(),
                                    timing: step_timing(
                                        &rows,
                                        (study.max_time_s * profile.rate_hz).ceil() as usize,
                                    ),
                                    command_timeout_ns: cfg.actuate.command_timeout_ms * 1_000_000,
                                }),
                                ..study.clone()
                            };
                            let twin = in_process_trials(
                                &twin_opts,
                                profile,
                                sc,
                                learned,
                                condition,
                                &[i],
                            )?;
                            let Some((_, twin)) = twin.first() else {
                                bail!("the twin of trial {i} did not run");
                            };
                            Some(Figures::from(twin))
                        }
                    };
                    let (a, b) = (Figures::from(in_process), Figures::from(&piped));
                    let tol = &opts.tolerance;
                    let (commands, lost) = match &arm {
                        Some(arm) => (
                            arm.commands_taken + arm.commands_refused,
                            summary.poses_published.saturating_sub(arm.commands_taken),
                        ),
                        None => (summary.commands_received, summary.lost),
                    };
                    trials.push(TrialPair {
                        intent_missed: missed,
                        trial: i,
                        agrees: agrees(&a, &b, tol.time_s, tol.relative),
                        matches_twin: twin
                            .as_ref()
                            .map(|t| agrees(t, &b, tol.twin_time_s, tol.twin_relative)),
                        in_process: a,
                        twin,
                        pipeline: b,
                        prediction_accuracy: prediction_accuracy(&rows, setup),
                        arm,
                        commands,
                        stale_commands: summary.stale_commands,
                        lost,
                    });
                    progress(&profile.name, &sc.name, condition, i);
                }
                results.push(PairedCondition {
                    profile: profile.name.clone(),
                    scene: sc.name.clone(),
                    condition,
                    trials,
                });
            }
        }
    }
    Ok(PipelineComparison {
        seed: study.seed,
        robot: opts.robot.name(),
        tolerance: opts.tolerance,
        results,
    })
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}

impl PairedCondition {
    /// The mean of `f` over the trials, in process and through the pipeline.
    fn means(&self, f: impl Fn(&Figures) -> f64) -> (f64, f64) {
        (
            mean(self.trials.iter().map(|t| f(&t.in_process))),
            mean(self.trials.iter().map(|t| f(&t.pipeline))),
        )
    }

    /// The largest difference of `f` between the pipeline and `of` in one trial (`None` when
    /// no trial has `of`).
    fn max_difference(
        &self,
        of: impl Fn(&TrialPair) -> Option<&Figures>,
        f: impl Fn(&Figures) -> f64,
    ) -> Option<f64> {
        self.trials
            .iter()
            .filter_map(|t| of(t).map(|o| (f(&t.pipeline) - f(o)).abs()))
            .reduce(f64::max)
    }

    pub fn all_agree(&self) -> bool {
        self.trials.iter().all(TrialPair::ok)
    }
}

impl PipelineComparison {
    pub fn all_agree(&self) -> bool {
        self.results.iter().all(|r| r.all_agree())
    }

    /// Compact GitHub markdown: per scene and condition the in-process and pipeline means
    /// over the same trials and their difference; the largest per-trial differences of time
    /// and effort from the study's trial and from the twin; the pipeline's prediction
    /// accuracy; on PyBullet's arm its tracking error and limits; how many trials pass each
    /// check.
    pub fn markdown(&self) -> String {
        use std::fmt::Write;
        let arm = self.robot == "pybullet";
        let mut s = String::new();
        let _ = write!(
            s,
            "| operator | scene | condition | trials | success in / pipe | time to goal s in / pipe (Δ) | path m in / pipe (Δ) | effort m in / pipe (Δ) | wrong-goal in / pipe | max \\|Δt\\| s study / twin | max \\|Δeffort\\| m study / twin | prediction accuracy % | stale cmds |"
        );
        let _ = if arm {
            writeln!(s, " arm tracking mm, mean p50 / worst p99 | joints within limits | agree study / ok |")
        } else {
            writeln!(s, " agree study / twin |")
        };
        let _ = writeln!(
            s,
            "|---|---|---|---:|---|---|---|---|---|---|---|---:|---:|{}",
            if arm { "---|---|---|" } else { "---|" }
        );
        let or_dash = |v: Option<f64>, p: usize| v.map_or("-".into(), |v| format!("{v:.p$}"));
        for r in &self.results {
            let pair = |(a, b): (f64, f64), p: usize| format!("{a:.p$} / {b:.p$} ({:+.p$})", b - a);
            let rate = |(a, b): (f64, f64)| format!("{a:.2} / {b:.2}");
            let stale: u64 = r.trials.iter().map(|t| t.stale_commands).sum();
            let n = r.trials.len();
            let agree = r.trials.iter().filter(|t| t.agrees).count();
            let time = |f: &Figures| f.time_to_goal_s;
            let effort = |f: &Figures| f.effort_m;
            // `mean` is NaN without a trial that has one.
            let accuracy = mean(r.trials.iter().filter_map(|t| t.prediction_accuracy));
            let accuracy = (!accuracy.is_nan()).then_some(100.0 * accuracy);
            let _ = write!(
                s,
                "| {} | {} | {} | {n} | {} | {} | {} | {} | {} | {} / {} | {} / {} | {} | {stale} |",
                r.profile,
                r.scene,
                r.condition.as_str(),
                rate(r.means(|f| f64::from(u8::from(f.success)))),
                pair(r.means(|f| f.time_to_goal_s), 2),
                pair(r.means(|f| f.path_m), 3),
                pair(r.means(|f| f.effort_m), 3),
                rate(r.means(|f| f64::from(u8::from(f.wrong_goal)))),
                or_dash(r.max_difference(|t| Some(&t.in_process), time), 2),
                or_dash(r.max_difference(|t| t.twin.as_ref(), time), 2),
                or_dash(r.max_difference(|t| Some(&t.in_process), effort), 3),
                or_dash(r.max_difference(|t| t.twin.as_ref(), effort), 3),
                or_dash(accuracy, 1),
            );
            let _ = if arm {
                let arms: Vec<&ArmOutcome> =
                    r.trials.iter().filter_map(|t| t.arm.as_ref()).collect();
                let p50 = mean(arms.iter().map(|a| a.tracking_p50_m * 1e3));
                let p99 = arms
                    .iter()
                    .map(|a| a.tracking_p99_m * 1e3)
                    .fold(0.0, f64::max);
                let within = arms.iter().filter(|a| a.within_limits).count();
                let ok = r.trials.iter().filter(|t| t.ok()).count();
                writeln!(
                    s,
                    " {p50:.1} / {p99:.1} | {within}/{n} | {agree}/{n} / {ok}/{n} |"
                )
            } else {
                let twin = r
                    .trials
                    .iter()
                    .filter(|t| t.matches_twin == Some(true))
                    .count();
                writeln!(s, " {agree}/{n} / {twin}/{n} |")
            };
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(seq: u64) -> LogRow {
        LogRow {
            seq,
            stamp_ns: seq * 20,
            received_ns: seq * 20 + 1,
            vx: 0.0,
            vy: 0.0,
            vz: 0.0,
            ux: 0.0,
            uy: 0.0,
            uz: 0.0,
            px: 0.0,
            py: 0.0,
            pz: 0.0,
            alpha: 0.0,
            goal_id: i64::from(ipc_types::NONE),
            flags: 0,
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }
    }

    #[test]
    fn the_twin_clock_has_each_logged_step_and_no_more_than_the_trial() {
        // Step 2's command is missing; a row past the trial's steps is not a step of it.
        let rows = [row(0), row(1), row(3), row(1_000_000)];
        let t = step_timing(&rows, 10);
        assert_eq!(t.len(), 10);
        assert_eq!(t[1].map(|s| s.received_ns), Some(21));
        assert_eq!(t[2], None);
        assert_eq!(t[3].map(|s| s.pose_ns), Some(60));
        assert!(step_timing(&rows[..2], 10).len() == 2);
    }

    fn figures(t: f64) -> Figures {
        Figures {
            success: true,
            time_to_goal_s: t,
            path_m: 0.5,
            effort_m: 0.5,
            wrong_goal: false,
            mean_alpha: 0.3,
        }
    }

    #[test]
    fn agreement_is_within_the_tolerance_and_on_the_verdicts() {
        let (t, r) = (0.1, 0.1);
        let a = figures(2.0);
        assert!(agrees(&a, &figures(2.08), t, r));
        assert!(agrees(&a, &figures(2.1), t, r), "at the limit");
        assert!(!agrees(&a, &figures(2.2), t, r));
        let wrong = Figures {
            wrong_goal: true,
            ..a
        };
        assert!(!agrees(&a, &wrong, t, r));
        let longer = Figures { path_m: 0.6, ..a };
        assert!(!agrees(&a, &longer, t, r));
        assert!(agrees(&a, &longer, t, 0.2));
    }

    #[test]
    fn a_log_is_measured_like_the_loop() {
        // A robot moving straight at 0.1 m/s towards a goal 0.105 m away and stopping 5 mm
        // short of it: within 1 cm once it has gone 0.096 m, after 48 steps, and there for
        // the whole dwell.
        let opts = StudyOptions::default();
        let profile = OperatorConfig::default();
        let setup = TrialSetup {
            start: DVec3::ZERO,
            target: DVec3::new(0.105, 0.0, 0.0),
            target_goal: Some(0),
            changes: Vec::new(),
            operator_seed: 0,
        };
        let rows: Vec<LogRow> = (0..100)
            .map(|k| {
                let v = if k < 50 { 0.1 } else { 0.0 };
                LogRow {
                    stamp_ns: k * 20_000_000,
                    received_ns: k * 20_000_000 + 100_000,
                    vx: v,
                    ux: v,
                    x: (0.1 * k as f64 / 50.0).min(0.1),
                    ..row(k)
                }
            })
            .collect();
        let r = measure_log(
            &rows,
            &opts,
            &profile,
            &[setup.target, DVec3::Y],
            &setup,
            Condition::None,
        );
        assert!(r.success);
        assert!(
            (r.time_to_goal_s - 0.96).abs() < 1e-9,
            "{}",
            r.time_to_goal_s
        );
        assert!((r.path_m - 0.096).abs() < 1e-9, "{}", r.path_m);
        assert!((r.effort_m - 0.096).abs() < 1e-9, "{}", r.effort_m);
        assert!((r.placement_error_m - 0.005).abs() < 1e-9);
    }
}
