//! The closed-loop assistance study: does the assistance get a human-like operator to its
//! goal faster and with less effort, and how often does it pull the robot where the operator
//! did not want it?
//!
//! For each operator profile ([`crate::operator`]: expert, novice, degraded, or a file)
//! and scene ([`scene`]): the operator's unassisted demonstrations are recorded and its
//! behaviour model learned from them ([`demos`]); then every condition runs the same trials
//! (start, target, changes of mind, operator seed), so differences between conditions are
//! not differences in luck ([`trial`]); the figures are measured alike everywhere
//! ([`meter`]) and reported with 95 % intervals, paired with the same trial unassisted
//! ([`report`]).
//!
//! Conditions: no assistance; the memory-based predictor with Dragan & Srinivasa's policy
//! blending (α from the confidence); SDD, SPD and the likelihood predictor with the same
//! blend and the "none of these goals" gate ([`super::unknown_goal`]); Javdani's hindsight
//! optimisation ([`super::hindsight`]); and `default`: exactly what `run` does on its
//! defaults ([`crate::intent::DEFAULT_METHOD`] and [`crate::assist::AssistConfig`]'s default
//! arbitration).

pub mod adaptation;
mod demos;
mod meter;
mod placement;
mod replay;
mod report;
mod scene;
mod trial;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use serde::Serialize;

pub use demos::{learn_operator_model, record_demonstrations, LearnedModel};
pub use meter::{MeterSettings, MeterStep, TrialMeter, TrialResult};
pub use placement::{check_site, must_reach, search_site};
pub use replay::{Replay, StepTiming};
pub use report::{
    Check, ConditionReport, Interval, ProfileReport, SceneReport, StudyReport, KNOWN_GOAL_SCENES,
};
pub use scene::ArmSite;
pub use scene::{
    mix, scene, trial_setup, Scene, TargetRule, TrialSetup, CLUTTER_SCENES, OBSTACLE_SCENES,
    STUDY_SCENES, TRAINING_SCENES,
};
pub use trial::{
    meter_settings, run_trial, run_trial_observed, trial_operator, Arbiter, Observed, ObstacleGuard,
};

use super::operator::{OperatorConfig, OperatorConfigError, PROFILES};
use super::unknown_goal::UnknownGoalConfig;
use crate::assist::AssistConfig;
use crate::intent::{Method, PredictorConfig, DEFAULT_METHOD};

/// Why the study cannot run.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("unknown scene {0:?} (expected one of two-bins, collinear, unintended-right, table-4, unknown-goal, or a .toml scene file)")]
    UnknownScene(String),
    #[error("scene file {file}: {reason}")]
    SceneFile { file: String, reason: String },
    #[error("the embedded default model: {0}")]
    Model(#[from] crate::behavior::BehaviorError),
    #[error("{0}")]
    Operator(#[from] OperatorConfigError),
    #[error("{0}")]
    Assist(#[from] crate::assist::AssistConfigError),
    #[error("{0}")]
    Predictor(#[from] crate::intent::IntentError),
    #[error("invalid study option: {0}")]
    Invalid(String),
}

/// An assistance condition.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Condition {
    /// u* = u.
    None,
    /// Memory-based prediction + policy blending (Dragan & Srinivasa).
    Memory,
    /// SDD + policy blending + the none-of-these-goals gate.
    Sdd,
    /// SPD + policy blending + the none-of-these-goals gate.
    Spd,
    /// The likelihood predictor + policy blending + the none-of-these-goals gate.
    Likelihood,
    /// Hindsight optimisation (Javdani et al.).
    Hindsight,
    /// What `run` does on its defaults: its predictor and its arbitration.
    Default,
}

impl Condition {
    pub const ALL: [Condition; 7] = [
        Condition::None,
        Condition::Memory,
        Condition::Sdd,
        Condition::Spd,
        Condition::Likelihood,
        Condition::Hindsight,
        Condition::Default,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Condition::None => "none",
            Condition::Memory => "memory",
            Condition::Sdd => "sdd",
            Condition::Spd => "spd",
            Condition::Likelihood => "likelihood",
            Condition::Hindsight => "hindsight",
            Condition::Default => "default",
        }
    }

    /// Ours: the conditions with the project's predictors and the paper's blend.
    pub fn is_ours(self) -> bool {
        matches!(
            self,
            Condition::Sdd | Condition::Spd | Condition::Likelihood
        )
    }
}

/// Which conditions arbitrate through the none-of-these-goals gate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DetectorScope {
    /// SDD, SPD and likelihood only; the peers as published, `default` as `run` does.
    Ours,
    /// Every assisted condition but `default`.
    All,
    /// None (the ablation).
    Off,
}

/// Options of the study.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    /// Trials per scene (every condition runs the same trials).
    pub trials: usize,
    pub seed: u64,
    /// The operators, in report order.
    pub profiles: Vec<OperatorConfig>,
    pub scenes: Vec<Scene>,
    pub conditions: Vec<Condition>,
    /// The paper's arbitration, for the peer conditions (memory, sdd, spd, likelihood,
    /// hindsight).
    pub assist: AssistConfig,
    /// The `default` condition's arbitration and predictor: `run`'s unless a search says
    /// otherwise.
    pub default_assist: AssistConfig,
    pub default_method: Method,
    pub predictor: PredictorConfig,
    pub detector: UnknownGoalConfig,
    pub detector_scope: DetectorScope,
    /// Javdani's posterior: its own (memory-based) by default, or one of ours.
    pub hindsight_predictor: Method,
    /// A trial that has not reached its goal by then fails, s.
    pub max_time_s: f64,
    /// Chance that the operator changes its mind once, in the scenes with random targets.
    pub change_probability: f64,
    /// A pull against the operator (before it reaches its goal) counts as a wrong-goal pull
    /// when it lasts longer than this, s.
    pub push_against_s: f64,
    /// Robot paths kept per scene and condition, for the plots.
    pub keep_paths: usize,
    /// Replay what a pipeline run of the trial saw instead of what the loop knows (the
    /// *twin* of a pipeline trial, [`PipelineTwin`]). `None` in the study.
    pub pipeline_twin: Option<PipelineTwin>,
    /// The robot the operator steers: the point (every u* followed exactly) or the Panda
    /// within its limits, stepped at 1 kHz between the operator's samples. Demonstrations
    /// are recorded on the point either way: they are the operator's style, not the arm's.
    pub robot: shared_intent_core::arm::RobotKind,
    /// Worker threads.
    pub threads: usize,
    /// Unassisted demonstrations recorded per operator and scene for its model.
    pub demos: usize,
    /// Largest K the BIC search of learning tries.
    pub max_components: usize,
    /// Hold the robot's command out of the scenes' obstacles (the pipeline's
    /// `[obstacles] fixture`); off, only the plan and the operator go round them.
    pub fixture: bool,
}

/// What the pipeline does differently from the in-process loop, so that a trial run in
/// process with it (the twin) must reproduce the pipeline's run: its unknown first command,
/// the intents blend did not have in time, and its clock ([`Replay`]).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct PipelineTwin {
    /// Steps at which blend had no fresh intent for the pose and passed the user's command
    /// through without an arbitration step (the intent-stale flag of the actuator's log). The
    /// first step usually is one (the first message through each hop pays for its page
    /// faults), but not always, and a loaded host can miss others: the twin replays the
    /// steps the pipeline logged instead of assuming them. Sorted.
    pub intent_missed: Vec<usize>,
    /// When the pipeline handled each step (by step; `None` where its log has no command).
    /// Empty: the nominal period throughout.
    pub timing: Vec<Option<StepTiming>>,
    /// The actuator's command timeout, ns: the longest a command moves the robot, and the
    /// longest its state is moved on by the readers.
    pub command_timeout_ns: u64,
}

impl PipelineTwin {
    /// Whether the pipeline passed the user through at step `k`.
    pub fn intent_missed_at(&self, k: usize) -> bool {
        self.intent_missed.binary_search(&k).is_ok()
    }
}

impl Default for StudyOptions {
    fn default() -> Self {
        Self {
            trials: 100,
            seed: 1,
            profiles: PROFILES
                .iter()
                .filter_map(|p| OperatorConfig::builtin(p).ok())
                .collect(),
            scenes: STUDY_SCENES.iter().filter_map(|s| scene(s).ok()).collect(),
            conditions: Condition::ALL.to_vec(),
            assist: AssistConfig::paper(),
            default_assist: AssistConfig::default(),
            default_method: DEFAULT_METHOD,
            predictor: PredictorConfig::default(),
            detector: UnknownGoalConfig::default(),
            detector_scope: DetectorScope::Ours,
            hindsight_predictor: Method::Memory,
            max_time_s: 20.0,
            change_probability: 0.25,
            push_against_s: 0.3,
            keep_paths: 8,
            pipeline_twin: None,
            robot: shared_intent_core::arm::RobotKind::Point,
            threads: 2,
            demos: 12,
            max_components: 5,
            fixture: true,
        }
    }
}

impl StudyOptions {
    /// Gives every scene a site for the arm (`robot = panda`; nothing for the point): the
    /// scene file's, checked, or the first the search finds ([`search_site`]). Refuses a scene
    /// the arm cannot reach all of, by name, before any trial runs.
    pub fn place_arms(&mut self) -> Result<(), StudyError> {
        if self.robot == shared_intent_core::arm::RobotKind::Point {
            return Ok(());
        }
        // One scene's search takes seconds (each site is driven to every point at 1 kHz).
        let sites = parallel(self.scenes.len(), self.threads, |i| {
            let scene = &self.scenes[i];
            match scene.arm {
                Some(site) => check_site(self.robot, scene, &site).map(|()| site),
                None => search_site(self.robot, scene),
            }
        });
        if sites.len() != self.scenes.len() {
            return Err(StudyError::Invalid("a worker thread panicked".into()));
        }
        for (scene, site) in self.scenes.iter_mut().zip(sites) {
            scene.arm = Some(site?);
        }
        Ok(())
    }

    pub fn validate(&self) -> Result<(), StudyError> {
        for p in &self.profiles {
            p.validate()?;
        }
        self.assist.validate()?;
        self.default_assist.validate()?;
        self.predictor.validate()?;
        let bad = |s: String| Err(StudyError::Invalid(s));
        if self.robot != shared_intent_core::arm::RobotKind::Point {
            if let Some(sc) = self.scenes.iter().find(|s| s.arm.is_none()) {
                return bad(format!(
                    "scene {}: no site for the arm (StudyOptions::place_arms finds one)",
                    sc.name
                ));
            }
        }
        if self.trials == 0 {
            return bad("trials must be at least 1".into());
        }
        if self.profiles.is_empty() {
            return bad("no operator profile to run".into());
        }
        if self.scenes.is_empty() {
            return bad("no scene to run".into());
        }
        for (i, p) in self.profiles.iter().enumerate() {
            if self.profiles[..i].iter().any(|q| q.name == p.name) {
                return bad(format!("two operator profiles are named {:?}", p.name));
            }
        }
        for (i, s) in self.scenes.iter().enumerate() {
            if self.scenes[..i].iter().any(|q| q.name == s.name) {
                return bad(format!("two scenes are named {:?}", s.name));
            }
            self.predictor.validate_for_goals(s.goals.len())?;
        }
        if self.conditions.is_empty() {
            return bad("no condition to run".into());
        }
        if !(self.max_time_s.is_finite() && self.max_time_s > 0.0 && self.max_time_s <= 600.0) {
            return bad(format!(
                "max time must be in (0, 600] s, got {}",
                self.max_time_s
            ));
        }
        if !(0.0..=1.0).contains(&self.change_probability) {
            return bad(format!(
                "change probability must be in [0, 1], got {}",
                self.change_probability
            ));
        }
        if !(self.push_against_s.is_finite() && self.push_against_s >= 0.0) {
            return bad(format!(
                "push-against time must be non-negative, got {}",
                self.push_against_s
            ));
        }
        if !(2..=200).contains(&self.demos) {
            return bad(format!("demos must be in 2..=200, got {}", self.demos));
        }
        if !(1..=15).contains(&self.max_components) {
            return bad(format!(
                "max components must be in 1..=15, got {}",
                self.max_components
            ));
        }
        let d = &self.detector;
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !(pos(d.time_s) && d.min_speed >= 0.0 && d.angle_on >= 0.0 && d.angle_off > d.angle_on) {
            return bad(format!("detector settings out of range: {d:?}"));
        }
        Ok(())
    }
}

/// Runs `f` on jobs `0..n` over `threads` workers, results in job order.
fn parallel<T: Send>(n: usize, threads: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<T>>> = Mutex::new((0..n).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, n.max(1)) {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::Relaxed);
                if j >= n {
                    break;
                }
                let r = f(j);
                if let Ok(mut all) = out.lock() {
                    all[j] = Some(r);
                }
            });
        }
    });
    out.into_inner()
        .map(|v| v.into_iter().flatten().collect())
        .unwrap_or_default()
}

/// The learned model of every (profile, scene), in that order.
pub fn learn_models(opts: &StudyOptions) -> Result<Vec<LearnedModel>, StudyError> {
    let ns = opts.scenes.len();
    let models = parallel(opts.profiles.len() * ns, opts.threads, |j| {
        learn_operator_model(opts, &opts.profiles[j / ns], &opts.scenes[j % ns])
    });
    if models.len() != opts.profiles.len() * ns {
        return Err(StudyError::Invalid("a worker thread panicked".into()));
    }
    models.into_iter().collect()
}

/// Runs every profile × scene × condition × trial. `progress` is called once per finished
/// trial (from worker threads).
pub fn run_study(
    opts: &StudyOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<StudyReport, StudyError> {
    opts.validate()?;
    let models = learn_models(opts)?;
    run_study_with(opts, &models, progress)
}

/// [`run_study`] with the models already learned (a search reuses them across settings).
pub fn run_study_with(
    opts: &StudyOptions,
    models: &[LearnedModel],
    progress: &(dyn Fn() + Sync),
) -> Result<StudyReport, StudyError> {
    opts.validate()?;
    let (np, ns, nc) = (
        opts.profiles.len(),
        opts.scenes.len(),
        opts.conditions.len(),
    );
    if models.len() != np * ns {
        return Err(StudyError::Invalid(format!(
            "{} models for {np} profiles × {ns} scenes",
            models.len()
        )));
    }
    let setups: Vec<Vec<TrialSetup>> = opts
        .scenes
        .iter()
        .map(|s| {
            (0..opts.trials)
                .map(|i| trial_setup(s, i, opts.seed, opts.change_probability))
                .collect()
        })
        .collect();
    let results = parallel(np * ns * nc, opts.threads, |j| {
        let (p, s, c) = (j / (ns * nc), (j / nc) % ns, j % nc);
        let model = &models[p * ns + s].model;
        let mut arb = Arbiter::new(opts.conditions[c], model, opts);
        setups[s]
            .iter()
            .enumerate()
            .map(|(i, setup)| {
                let r = run_trial(
                    model,
                    opts,
                    &opts.profiles[p],
                    &opts.scenes[s],
                    setup,
                    &mut arb,
                    i < opts.keep_paths,
                );
                progress();
                r
            })
            .collect::<Vec<TrialResult>>()
    });
    if results.len() != np * ns * nc {
        return Err(StudyError::Invalid("a worker thread panicked".into()));
    }
    let none_at = opts.conditions.iter().position(|&c| c == Condition::None);
    let mut profiles = Vec::new();
    for (p, profile) in opts.profiles.iter().enumerate() {
        let mut scenes = Vec::new();
        for (s, sc) in opts.scenes.iter().enumerate() {
            let base = (p * ns + s) * nc;
            let none = none_at.map(|c| results[base + c].as_slice());
            let conditions = opts
                .conditions
                .iter()
                .enumerate()
                .map(|(c, &cond)| (cond, ConditionReport::from_trials(&results[base + c], none)))
                .collect();
            let m = &models[p * ns + s];
            scenes.push(SceneReport {
                name: sc.name.clone(),
                known_goal: sc.known_goal,
                obstacles: sc.obstacles.spheres().len(),
                trials_of: sc.trials_of.clone(),
                fixture: opts.fixture,
                model_components: m.components,
                model_demos: m.demos,
                arm_site: (opts.robot != shared_intent_core::arm::RobotKind::Point)
                    .then_some(sc.arm)
                    .flatten(),
                goals: sc.goals.clone(),
                targets: setups[s]
                    .iter()
                    .take(opts.keep_paths)
                    .map(|t| t.final_target())
                    .collect(),
                conditions,
            });
        }
        profiles.push(ProfileReport {
            name: profile.name.clone(),
            scenes,
        });
    }
    Ok(StudyReport {
        profiles,
        trials: opts.trials,
        seed: opts.seed,
        detector_scope: opts.detector_scope,
        hindsight_predictor: opts.hindsight_predictor,
        default_method: opts.default_method,
        default_arbitration: opts.default_assist.arbitration.as_str(),
        robot: opts.robot.name(),
    })
}

/// Total trials `run_study` runs (for a progress bar).
pub fn total_trials(opts: &StudyOptions) -> usize {
    opts.trials * opts.profiles.len() * opts.scenes.len() * opts.conditions.len()
}

/// Runs trials `indices` of `scene` under `condition` for `profile` in process, exactly as
/// [`run_study`] does, with the operator's model learned as there (for comparing them one
/// by one with the same trials run elsewhere, e.g. through the pipeline).
pub fn in_process_trials(
    opts: &StudyOptions,
    profile: &OperatorConfig,
    sc: &Scene,
    model: &LearnedModel,
    condition: Condition,
    indices: &[usize],
) -> Result<Vec<(TrialSetup, TrialResult)>, StudyError> {
    opts.validate()?;
    let mut arb = Arbiter::new(condition, &model.model, opts);
    Ok(indices
        .iter()
        .map(|&i| {
            let setup = trial_setup(sc, i, opts.seed, opts.change_probability);
            let r = run_trial(&model.model, opts, profile, sc, &setup, &mut arb, true);
            (setup, r)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A short study: unassisted trials succeed, assistance in a known scene is on, the
    /// gate hands back for an unknown target, and the same seed gives the same numbers.
    #[test]
    fn small_study_runs_and_assistance_acts() {
        let opts = StudyOptions {
            trials: 3,
            profiles: vec![OperatorConfig::builtin("novice").unwrap_or_else(|e| panic!("{e}"))],
            scenes: vec![
                scene("two-bins").unwrap_or_else(|e| panic!("{e}")),
                scene("unknown-goal").unwrap_or_else(|e| panic!("{e}")),
            ],
            conditions: vec![
                Condition::None,
                Condition::Sdd,
                Condition::Hindsight,
                Condition::Default,
            ],
            demos: 6,
            ..StudyOptions::default()
        };
        let count = AtomicUsize::new(0);
        let rep = run_study(&opts, &|| {
            count.fetch_add(1, Ordering::Relaxed);
        })
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(count.into_inner(), total_trials(&opts));
        let bins = &rep.profiles[0].scenes[0];
        assert!(bins.model_demos >= 2 && bins.model_components >= 1);
        let none = bins.condition(Condition::None).unwrap_or_else(|| panic!());
        assert_eq!(none.success_rate.mean, 1.0);
        assert_eq!(none.mean_alpha.mean, 0.0);
        let d = bins
            .condition(Condition::Default)
            .unwrap_or_else(|| panic!());
        assert!(d.mean_alpha.mean > 0.05, "{}", d.mean_alpha.mean);
        assert!(d.time_ratio.n > 0);
        let unknown = &rep.profiles[0].scenes[1];
        let gated = unknown
            .condition(Condition::Sdd)
            .unwrap_or_else(|| panic!());
        assert!(gated.handed_back.mean > 0.1, "{}", gated.handed_back.mean);
        let json = rep.to_json();
        assert!(
            json["profiles"]["novice"]["scenes"]["unknown-goal"]["conditions"]["hindsight"]
                ["trials"]
                .is_u64()
        );
        assert!(
            json["profiles"]["novice"]["scenes"]["two-bins"]["conditions"]["default"]["effort_m"]
                ["mean"]
                .is_f64()
        );
        let again = run_study(&opts, &|| {}).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(again.to_json(), json);
        assert!(rep.table().contains("unknown-goal"));
    }

    /// The degraded device (random directions, held commands) drives the robot into the
    /// ball without the fixture and never with it, in every condition; the figures say so.
    #[test]
    fn the_fixture_keeps_every_condition_out_of_the_obstacle() {
        let opts = |fixture| StudyOptions {
            trials: 12,
            profiles: vec![OperatorConfig::builtin("degraded").unwrap_or_else(|e| panic!("{e}"))],
            scenes: vec![scene("collinear-obstacle").unwrap_or_else(|e| panic!("{e}"))],
            conditions: vec![Condition::None, Condition::Default],
            demos: 6,
            fixture,
            ..StudyOptions::default()
        };
        let held = run_study(&opts(true), &|| {}).unwrap_or_else(|e| panic!("{e}"));
        let free = run_study(&opts(false), &|| {}).unwrap_or_else(|e| panic!("{e}"));
        let count = |r: &StudyReport| -> (usize, f64) {
            r.profiles[0].scenes[0]
                .conditions
                .iter()
                .fold((0, 0.0), |(c, h), (_, x)| {
                    (c + x.collisions, h + x.fixture_holds.mean)
                })
        };
        let (with, holds) = count(&held);
        let (without, no_holds) = count(&free);
        assert_eq!(with, 0, "the fixture let the robot in");
        assert!(holds > 0.0, "the fixture never acted");
        assert!(
            without > 0,
            "without the fixture nothing came near: a vacuous scene"
        );
        assert_eq!(no_holds, 0.0);
        let check = held
            .checks()
            .into_iter()
            .find(|c| c.claim.starts_with("collisions"))
            .unwrap_or_else(|| panic!("no collision check"));
        assert!(check.met && check.value == 0.0);
        let json = held.to_json();
        let scene = &json["profiles"]["degraded"]["scenes"]["collinear-obstacle"];
        assert_eq!(scene["obstacles"], 1);
        assert_eq!(scene["conditions"]["none"]["collisions"], 0);
        assert!(held.table().contains(" coll "));
    }
}
