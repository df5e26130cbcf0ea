//! The closed-loop assistance study: does the assistance get the operator to its goal faster
//! and with less effort, and how often does it pull the robot where the operator did not
//! want it?
//!
//! Each trial runs the loop the pipeline runs, in process and at 50 Hz: the simulated
//! [`Operator`] looks at the robot (with its reaction delay) and emits the device command u;
//! the predictor sees the observation (robot position, u); the planner p_T = f̂(ξ − G*) and
//! the arbitration give u*; the robot integrates u*. The same pure functions as the
//! pipeline's `infer` and `blend` steps are used (`build_predictor`, `plan`, `blend`), so the
//! numbers describe the shipped arbitration. One difference: the pipeline plans from the
//! hand pose, the study from the robot's position, which is where the robot must go from
//! (the two coincide without assistance; the pipeline comparison is left for later).
//!
//! Conditions: no assistance; the memory-based predictor with Dragan & Srinivasa's policy
//! blending (α from the confidence); SDD and SPD with the same blend; Javdani's hindsight
//! optimisation ([`super::hindsight`]). Our conditions (SDD, SPD) arbitrate through the
//! "none of these goals" gate ([`super::unknown_goal`]); the peers run as published unless
//! asked otherwise ([`DetectorScope`]).
//!
//! Every condition sees the same trials (start, target, change of mind, operator seed), so
//! differences between conditions are not differences in luck.

use std::sync::Arc;

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::hindsight::{expected_action, hindsight_blend};
use super::operator::{Operator, OperatorConfig};
use super::scenario::user_params;
use super::unknown_goal::{UnknownGoalConfig, UnknownGoalDetector};
use crate::assist::{blend, clamp_speed, plan, AssistConfig};
use crate::behavior::{Gmr, Model};
use crate::intent::{build_predictor, Method, Observation, Posterior, PredictorConfig, Window};

/// The default behaviour model (learned from the two-bins demonstrations), the one every
/// service embeds; the study assists with it.
const DEFAULT_MODEL_JSON: &str = include_str!("../../data/default/model.json");

/// The scenes of the study, in report order.
pub const STUDY_SCENES: [&str; 5] = [
    "two-bins",
    "collinear",
    "unintended-right",
    "table-4",
    "unknown-goal",
];

/// Why the study cannot run.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    #[error("unknown scene {0:?} (expected one of two-bins, collinear, unintended-right, table-4, unknown-goal)")]
    UnknownScene(String),
    #[error("the embedded default model: {0}")]
    Model(#[from] crate::behavior::BehaviorError),
    #[error("{0}")]
    Operator(#[from] super::operator::OperatorConfigError),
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
    /// Hindsight optimisation (Javdani et al.).
    Hindsight,
}

impl Condition {
    pub const ALL: [Condition; 5] = [
        Condition::None,
        Condition::Memory,
        Condition::Sdd,
        Condition::Spd,
        Condition::Hindsight,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Condition::None => "none",
            Condition::Memory => "memory",
            Condition::Sdd => "sdd",
            Condition::Spd => "spd",
            Condition::Hindsight => "hindsight",
        }
    }

    /// Ours: the conditions with the paper's predictors.
    pub fn is_ours(self) -> bool {
        matches!(self, Condition::Sdd | Condition::Spd)
    }
}

/// Which conditions arbitrate through the none-of-these-goals gate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DetectorScope {
    /// SDD and SPD only; the peers as published.
    Ours,
    /// Every assisted condition.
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
    pub scenes: Vec<String>,
    pub conditions: Vec<Condition>,
    pub operator: OperatorConfig,
    pub assist: AssistConfig,
    pub predictor: PredictorConfig,
    pub detector: UnknownGoalConfig,
    pub detector_scope: DetectorScope,
    /// Javdani's posterior: its own (memory-based) by default, or one of ours.
    pub hindsight_predictor: Method,
    /// The robot is at a goal when within this distance of it, m.
    pub goal_radius: f64,
    /// A trial that has not reached its goal by then fails, s.
    pub max_time_s: f64,
    /// Chance that the operator changes its mind once, in the scenes with goals side by side.
    pub change_probability: f64,
    /// A pull against the operator (before it reaches its goal) counts as a wrong-goal pull
    /// when it lasts longer than this, s.
    pub push_against_s: f64,
    /// Robot paths kept per scene and condition, for the plots.
    pub keep_paths: usize,
    /// The first sample's command is not known to the assistance (observed and blended as
    /// zero), as in the pipeline, which derives u from two successive hand poses and has only
    /// one at the first. Off in the study: there the loop knows u from the start.
    pub first_command_unknown: bool,
    /// Worker threads (scenes × conditions are spread over them).
    pub threads: usize,
}

impl Default for StudyOptions {
    fn default() -> Self {
        Self {
            trials: 200,
            seed: 1,
            scenes: STUDY_SCENES.iter().map(|s| s.to_string()).collect(),
            conditions: Condition::ALL.to_vec(),
            operator: OperatorConfig::default(),
            assist: AssistConfig::default(),
            predictor: PredictorConfig::default(),
            detector: UnknownGoalConfig::default(),
            detector_scope: DetectorScope::Ours,
            hindsight_predictor: Method::Memory,
            goal_radius: 0.03,
            max_time_s: 15.0,
            change_probability: 0.25,
            push_against_s: 0.3,
            keep_paths: 8,
            first_command_unknown: false,
            threads: 2,
        }
    }
}

impl StudyOptions {
    pub fn validate(&self) -> Result<(), StudyError> {
        self.operator.validate()?;
        self.assist.validate()?;
        self.predictor.validate()?;
        let bad = |s: String| Err(StudyError::Invalid(s));
        if self.trials == 0 {
            return bad("trials must be at least 1".into());
        }
        for s in &self.scenes {
            if !STUDY_SCENES.contains(&s.as_str()) {
                return Err(StudyError::UnknownScene(s.clone()));
            }
        }
        if self.conditions.is_empty() {
            return bad("no condition to run".into());
        }
        let pos = |v: f64| v.is_finite() && v > 0.0;
        if !pos(self.goal_radius) {
            return bad(format!(
                "goal radius must be positive, got {}",
                self.goal_radius
            ));
        }
        if !pos(self.max_time_s) || self.max_time_s > 600.0 {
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
        let d = &self.detector;
        if !(pos(d.time_s) && d.min_speed >= 0.0 && d.angle_on >= 0.0 && d.angle_off > d.angle_on) {
            return bad(format!("detector settings out of range: {d:?}"));
        }
        Ok(())
    }
}

/// How a scene picks a trial's target.
#[derive(Debug, Clone, Copy, PartialEq)]
enum TargetRule {
    /// Always this goal of the set.
    Fixed(usize),
    /// Uniformly among the goals; the operator may change its mind to another one.
    Random,
    /// A point outside the goal set, at least this far from every goal.
    Unknown { clearance: f64 },
}

/// A scene: the goal set the assistance knows, where trials start, and what the operator
/// wants.
#[derive(Debug, Clone)]
pub struct Scene {
    pub name: String,
    pub goals: Vec<DVec3>,
    starts: Vec<DVec3>,
    jitter: f64,
    rule: TargetRule,
}

fn v(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}

/// One of [`STUDY_SCENES`]. The first three are the paper's scenes (as `scenario` builds
/// them), `table-4` is the pipeline's 4-goal scene, `unknown-goal` the two bins with the
/// operator heading elsewhere on the table.
pub fn scene(name: &str) -> Result<Scene, StudyError> {
    let cubes: Vec<DVec3> = [0.05, 0.15, 0.25, 0.35]
        .iter()
        .flat_map(|&x| [v(x, -0.45, 0.02), v(x, -0.3, 0.02)])
        .collect();
    let bins = vec![v(0.2, 0.0, 0.1), v(-0.2, 0.0, 0.1)];
    let s = |goals, starts, jitter, rule| Scene {
        name: name.to_string(),
        goals,
        starts,
        jitter,
        rule,
    };
    Ok(match name {
        "two-bins" => s(bins, cubes, 0.02, TargetRule::Random),
        "collinear" => s(
            vec![v(0.0, -0.15, 0.05), v(0.0, 0.3, 0.05)],
            vec![v(0.0, -0.55, 0.05)],
            0.01,
            TargetRule::Fixed(0),
        ),
        "unintended-right" => s(
            vec![v(0.0, 0.0, 0.05), v(0.3, -0.05, 0.05)],
            vec![v(0.0, -0.5, 0.05)],
            0.01,
            TargetRule::Fixed(0),
        ),
        "table-4" => s(
            (0..4).map(|i| v(0.3 - 0.2 * i as f64, 0.0, 0.1)).collect(),
            (0..4)
                .flat_map(|i| {
                    let x = -0.3 + 0.2 * i as f64;
                    [v(x, -0.5, 0.02), v(x, -0.35, 0.02)]
                })
                .collect(),
            0.03,
            TargetRule::Random,
        ),
        "unknown-goal" => s(bins, cubes, 0.02, TargetRule::Unknown { clearance: 0.15 }),
        other => return Err(StudyError::UnknownScene(other.to_string())),
    })
}

/// What one trial is, fixed before any condition runs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialSetup {
    pub start: DVec3,
    /// The first target, and the index of the goal it is (`None`: not in the goal set).
    pub target: DVec3,
    pub target_goal: Option<usize>,
    /// (step, new target, its goal index): the change of mind.
    pub change: Option<(usize, DVec3, usize)>,
    pub operator_seed: u64,
}

impl TrialSetup {
    /// The target the operator wants at the end.
    pub fn final_target(&self) -> DVec3 {
        self.change.map_or(self.target, |c| c.1)
    }
}

fn mix(a: u64, b: u64) -> u64 {
    // SplitMix64 finaliser: nearby (seed, index) pairs give unrelated streams.
    let mut z = a ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The `i`-th trial of `scene` for `seed`, identical for every condition.
pub fn trial_setup(scene: &Scene, i: usize, seed: u64, change_probability: f64) -> TrialSetup {
    let scene_id = STUDY_SCENES
        .iter()
        .position(|s| *s == scene.name)
        .unwrap_or(99) as u64;
    let mut rng = ChaCha8Rng::seed_from_u64(mix(mix(seed, scene_id), i as u64));
    let j = scene.jitter;
    let base = scene.starts[i % scene.starts.len()];
    let start = base
        + DVec3::new(
            rng.gen_range(-j..=j),
            rng.gen_range(-j..=j),
            rng.gen_range(-j..=j) * 0.5,
        );
    let n = scene.goals.len();
    let (target, target_goal, change) = match scene.rule {
        TargetRule::Fixed(g) => (scene.goals[g], Some(g), None),
        TargetRule::Random => {
            let g = rng.gen_range(0..n);
            let change = (n > 1 && rng.gen_bool(change_probability)).then(|| {
                let step = rng.gen_range(30..=60);
                let other = (g + rng.gen_range(1..n)) % n;
                (step, scene.goals[other], other)
            });
            (scene.goals[g], Some(g), change)
        }
        TargetRule::Unknown { clearance } => {
            let mut p = DVec3::ZERO;
            for _ in 0..1000 {
                p = v(rng.gen_range(-0.35..0.35), rng.gen_range(-0.2..0.1), 0.1);
                if scene.goals.iter().all(|g| g.distance(p) >= clearance) {
                    break;
                }
            }
            (p, None, None)
        }
    };
    TrialSetup {
        start,
        target,
        target_goal,
        change,
        operator_seed: rng.gen(),
    }
}

/// What one trial measured.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialResult {
    /// The robot reached the operator's final target within the time limit.
    pub success: bool,
    /// Time until the robot first came within the goal radius of the final target (after
    /// the change of mind, if any), s; the time limit when it never did.
    pub time_to_goal_s: f64,
    /// Robot path until then, m.
    pub path_length_m: f64,
    /// ∫‖u‖dt until then, m (what the operator's hand did).
    pub effort: f64,
    /// Mean angle between u and u* over moving samples until then, rad.
    pub disagreement_rad: f64,
    /// The robot came within the goal radius of a goal the operator did not want then, or
    /// the assistance pulled against the operator's command for longer than the limit.
    pub wrong_goal: bool,
    /// Longest run of assistance pulling against the operator, s.
    pub longest_push_against_s: f64,
    /// Mean α over the samples until the goal.
    pub mean_alpha: f64,
    /// Fraction of assisted samples in which the none-of-these-goals gate was below 1/2.
    pub handed_back: f64,
    /// The robot path (kept for the first trials only).
    pub path: Option<Vec<DVec3>>,
}

/// The world shared by every trial: the operator's own behaviour, the model that assists.
pub struct StudyContext {
    pub own: Arc<Gmr>,
    pub model: Arc<Gmr>,
}

impl StudyContext {
    /// The operator moves by the scenario's user behaviour; the assistance uses the embedded
    /// default model, learned from that user's demonstrations.
    pub fn embedded() -> Result<Self, StudyError> {
        let model = Model::from_json(
            DEFAULT_MODEL_JSON,
            std::path::Path::new("data/default/model.json"),
        )?;
        Ok(Self {
            own: Arc::new(Gmr::new(&user_params())?),
            model: Arc::new(model.gmr().clone()),
        })
    }
}

/// A condition's machinery, built once and reused trial after trial.
struct Arbiter {
    condition: Condition,
    predictor: Option<Box<dyn crate::intent::GoalPredictor>>,
    window: Window,
    posterior: Posterior,
    detector: Option<UnknownGoalDetector>,
}

impl Arbiter {
    fn new(condition: Condition, ctx: &StudyContext, opts: &StudyOptions) -> Self {
        let method = match condition {
            Condition::None => None,
            Condition::Memory => Some(Method::Memory),
            Condition::Sdd => Some(Method::Sdd),
            Condition::Spd => Some(Method::Spd),
            Condition::Hindsight => Some(opts.hindsight_predictor),
        };
        let gated = match opts.detector_scope {
            DetectorScope::Off => false,
            DetectorScope::Ours => condition.is_ours(),
            DetectorScope::All => condition != Condition::None,
        };
        Self {
            condition,
            predictor: method.map(|m| build_predictor(m, &opts.predictor, ctx.model.clone())),
            window: Window::new(opts.predictor.window),
            posterior: Posterior::default(),
            detector: gated.then(|| UnknownGoalDetector::new(opts.detector)),
        }
    }
}

/// Runs one trial of `scene` under the arbiter's condition.
fn run_trial(
    ctx: &StudyContext,
    opts: &StudyOptions,
    scene: &Scene,
    setup: &TrialSetup,
    arb: &mut Arbiter,
    keep_path: bool,
) -> TrialResult {
    let cfg = OperatorConfig {
        seed: setup.operator_seed,
        ..opts.operator
    };
    let dt = 1.0 / cfg.rate_hz;
    let mut op = Operator::new(ctx.own.clone(), setup.start, setup.target, cfg);
    if let Some((step, t, _)) = setup.change {
        op = op.change_mind_at(step, t);
    }
    let goals = &scene.goals;
    if let Some(p) = arb.predictor.as_mut() {
        p.set_goals(goals);
        p.reset();
    }
    arb.window.clear();
    if let Some(d) = arb.detector.as_mut() {
        d.reset();
    }
    let max_steps = (opts.max_time_s * cfg.rate_hz).ceil() as usize;
    let mut meter = TrialMeter::new(opts, cfg.rate_hz, goals, setup, arb.predictor.is_some());
    let mut path = keep_path.then(|| Vec::with_capacity(max_steps.min(2000) + 1));
    let mut x = setup.start;
    if let Some(p) = path.as_mut() {
        p.push(x);
    }
    for k in 0..max_steps {
        let out = op.step(x);
        if out.done {
            break;
        }
        let u = if opts.first_command_unknown && k == 0 {
            DVec3::ZERO
        } else {
            out.command
        };
        // u* and the direction the assistance pulls in.
        let (u_star, alpha, pull, gate) = match arb.predictor.as_mut() {
            None => (
                clamp_speed(u, opts.assist.speed_limit),
                0.0,
                DVec3::ZERO,
                1.0,
            ),
            Some(pred) => {
                arb.window.push(Observation {
                    seq: k as u64 + 1,
                    time: k as f64 * dt,
                    position: x,
                    velocity: u,
                });
                pred.step(&arb.window, &mut arb.posterior);
                let gate = match arb.detector.as_mut() {
                    Some(d) => d.update(&ctx.model, goals, x, u, dt),
                    None => 1.0,
                };
                if arb.condition == Condition::Hindsight {
                    let a = expected_action(&ctx.model, x, goals, &arb.posterior, &opts.assist);
                    let b = hindsight_blend(&opts.assist, u, a, opts.assist.alpha_max * gate);
                    (b.velocity, b.alpha, a, gate)
                } else {
                    match arb.posterior.best.filter(|&b| b < goals.len()) {
                        Some(best) => {
                            let p = plan(&ctx.model, x, goals[best], &opts.assist);
                            let gated = AssistConfig {
                                alpha_max: opts.assist.alpha_max * gate,
                                ..opts.assist
                            };
                            let b = blend(&gated, u, p, arb.posterior.confidence);
                            (b.velocity, b.alpha, p, gate)
                        }
                        None => (
                            clamp_speed(u, opts.assist.speed_limit),
                            0.0,
                            DVec3::ZERO,
                            gate,
                        ),
                    }
                }
            }
        };
        let next = x + u_star * dt;
        meter.step(&MeterStep {
            k,
            u,
            u_star,
            alpha,
            pull,
            gate,
            from: x,
            to: next,
            target: out.target,
        });
        x = next;
        if let Some(p) = path.as_mut() {
            p.push(x);
        }
    }
    TrialResult {
        path,
        ..meter.finish()
    }
}

/// What one step of a trial did, as the metrics need it: the same for the in-process loop
/// and for a trial read back from the pipeline's command log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeterStep {
    /// The sample (pose seq).
    pub k: usize,
    /// The operator's command u and the executed u*.
    pub u: DVec3,
    pub u_star: DVec3,
    pub alpha: f64,
    /// The direction the assistance pulls in (p_T, or the hindsight action).
    pub pull: DVec3,
    /// The none-of-these-goals gate (1: not handing back).
    pub gate: f64,
    /// The robot before and after the step.
    pub from: DVec3,
    pub to: DVec3,
    /// The goal the operator wants in this step.
    pub target: DVec3,
}

/// The metrics of one trial, accumulated step by step (see [`TrialResult`] for their
/// definitions). One place computes them, so the in-process and pipeline trials are
/// measured alike.
#[derive(Debug, Clone)]
pub struct TrialMeter {
    dt: f64,
    goal_radius: f64,
    max_time_s: f64,
    push_limit: usize,
    change_step: usize,
    final_target: DVec3,
    goals: Vec<DVec3>,
    assisted_condition: bool,
    length: f64,
    effort: f64,
    angle_sum: f64,
    angle_n: usize,
    alpha_sum: f64,
    assisted: usize,
    handed: usize,
    arrived: Option<usize>,
    wrong_goal: bool,
    run: usize,
    longest: usize,
    max_steps: usize,
}

impl TrialMeter {
    /// For `setup` in a scene with `goals`, sampled at `rate_hz`; `assisted_condition`: a
    /// predictor runs (the hand-back fraction is counted over its samples).
    pub fn new(
        opts: &StudyOptions,
        rate_hz: f64,
        goals: &[DVec3],
        setup: &TrialSetup,
        assisted_condition: bool,
    ) -> Self {
        Self {
            dt: 1.0 / rate_hz,
            goal_radius: opts.goal_radius,
            max_time_s: opts.max_time_s,
            push_limit: (opts.push_against_s * rate_hz).round() as usize,
            change_step: setup.change.map_or(0, |c| c.0),
            final_target: setup.final_target(),
            goals: goals.to_vec(),
            assisted_condition,
            length: 0.0,
            effort: 0.0,
            angle_sum: 0.0,
            angle_n: 0,
            alpha_sum: 0.0,
            assisted: 0,
            handed: 0,
            arrived: None,
            wrong_goal: false,
            run: 0,
            longest: 0,
            max_steps: (opts.max_time_s * rate_hz).ceil() as usize,
        }
    }

    /// The goal the operator wants at sample `k` of `setup`.
    pub fn target_at(setup: &TrialSetup, k: usize) -> DVec3 {
        match setup.change {
            Some((at, t, _)) if k >= at => t,
            _ => setup.target,
        }
    }

    pub fn step(&mut self, s: &MeterStep) {
        const MOVING: f64 = 0.01;
        let dt = self.dt;
        let (u, u_star) = (s.u, s.u_star);
        let before = self.arrived.is_none();
        if before {
            self.effort += u.length() * dt;
            self.alpha_sum += s.alpha;
            if self.assisted_condition {
                self.assisted += 1;
                if s.gate < 0.5 {
                    self.handed += 1;
                }
            }
            if u.length() > MOVING && u_star.length() > MOVING {
                // atan2 rather than acos: exact for equal vectors, accurate for small angles.
                self.angle_sum += u.cross(u_star).length().atan2(u.dot(u_star));
                self.angle_n += 1;
            }
        }
        // Pulling against the operator: a noticeable assistance (α|p| above the moving
        // threshold) more than 90° from a moving command, on the way to the goal.
        let against = before
            && u.length() > MOVING
            && s.alpha * s.pull.length() > MOVING
            && s.pull.dot(u) < 0.0;
        self.run = if against { self.run + 1 } else { 0 };
        self.longest = self.longest.max(self.run);
        if self.push_limit > 0 && self.run > self.push_limit {
            self.wrong_goal = true;
        }
        if before {
            self.length += s.to.distance(s.from);
        }
        for g in &self.goals {
            if g.distance(s.target) > 1e-9 && g.distance(s.to) <= self.goal_radius {
                self.wrong_goal = true;
            }
        }
        if before
            && s.k + 1 >= self.change_step
            && s.to.distance(self.final_target) <= self.goal_radius
        {
            self.arrived = Some(s.k + 1);
        }
    }

    /// The trial's figures (no path: the caller keeps it if it wants).
    pub fn finish(&self) -> TrialResult {
        let dt = self.dt;
        let steps = self.arrived.unwrap_or(self.max_steps).max(1);
        TrialResult {
            success: self.arrived.is_some(),
            time_to_goal_s: self.arrived.map_or(self.max_time_s, |k| k as f64 * dt),
            path_length_m: self.length,
            effort: self.effort,
            disagreement_rad: if self.angle_n > 0 {
                self.angle_sum / self.angle_n as f64
            } else {
                0.0
            },
            wrong_goal: self.wrong_goal,
            longest_push_against_s: self.longest as f64 * dt,
            mean_alpha: self.alpha_sum / steps as f64,
            handed_back: if self.assisted > 0 {
                self.handed as f64 / self.assisted as f64
            } else {
                0.0
            },
            path: None,
        }
    }
}

/// Runs trials `indices` of `scene_name` under `condition` in process, exactly as
/// [`run_study`] does (for comparing them one by one with the same trials run elsewhere,
/// e.g. through the pipeline).
pub fn in_process_trials(
    opts: &StudyOptions,
    scene_name: &str,
    condition: Condition,
    indices: &[usize],
) -> Result<Vec<(TrialSetup, TrialResult)>, StudyError> {
    opts.validate()?;
    let ctx = StudyContext::embedded()?;
    let sc = scene(scene_name)?;
    opts.predictor.validate_for_goals(sc.goals.len())?;
    let mut arb = Arbiter::new(condition, &ctx, opts);
    Ok(indices
        .iter()
        .map(|&i| {
            let setup = trial_setup(&sc, i, opts.seed, opts.change_probability);
            let r = run_trial(&ctx, opts, &sc, &setup, &mut arb, true);
            (setup, r)
        })
        .collect())
}

/// A figure over trials with its 95 % confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
    /// Trials it was computed over.
    pub n: usize,
}

/// Two-sided 97.5 % quantiles of Student's t for 1..=30 degrees of freedom.
const T975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

impl Interval {
    /// Mean ± t·s/√n (Student's t; a single value is its own interval).
    pub fn of_mean(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return Self {
                mean: f64::NAN,
                lo: f64::NAN,
                hi: f64::NAN,
                n,
            };
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return Self {
                mean,
                lo: mean,
                hi: mean,
                n,
            };
        }
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let t = T975.get(n - 2).copied().unwrap_or(1.96);
        let h = t * (var / n as f64).sqrt();
        Self {
            mean,
            lo: mean - h,
            hi: mean + h,
            n,
        }
    }

    /// A proportion with Wilson's score interval (sensible at 0 and 1, unlike mean ± 1.96 s).
    pub fn of_rate(hits: usize, n: usize) -> Self {
        if n == 0 {
            return Self {
                mean: f64::NAN,
                lo: f64::NAN,
                hi: f64::NAN,
                n,
            };
        }
        let z: f64 = 1.96;
        let nf = n as f64;
        let p = hits as f64 / nf;
        let d = 1.0 + z * z / nf;
        let c = (p + z * z / (2.0 * nf)) / d;
        let h = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / d;
        Self {
            mean: p,
            lo: (c - h).max(0.0),
            hi: (c + h).min(1.0),
            n,
        }
    }
}

/// The figures of one condition in one scene.
#[derive(Debug, Clone, Serialize)]
pub struct ConditionReport {
    pub success_rate: Interval,
    /// Over the successful trials.
    pub time_to_goal_s: Interval,
    pub path_length_m: Interval,
    pub effort: Interval,
    pub disagreement_rad: Interval,
    pub wrong_goal_rate: Interval,
    pub mean_alpha: Interval,
    /// Fraction of assisted samples the none-of-these-goals gate handed control back in.
    pub handed_back: Interval,
    pub trials: usize,
    #[serde(skip)]
    pub paths: Vec<Vec<DVec3>>,
}

impl ConditionReport {
    fn from_trials(results: &[TrialResult]) -> Self {
        let ok: Vec<&TrialResult> = results.iter().filter(|r| r.success).collect();
        let of = |f: &dyn Fn(&TrialResult) -> f64, set: &[&TrialResult]| {
            Interval::of_mean(&set.iter().map(|r| f(r)).collect::<Vec<_>>())
        };
        let all: Vec<&TrialResult> = results.iter().collect();
        Self {
            success_rate: Interval::of_rate(ok.len(), results.len()),
            time_to_goal_s: of(&|r| r.time_to_goal_s, &ok),
            path_length_m: of(&|r| r.path_length_m, &ok),
            effort: of(&|r| r.effort, &ok),
            disagreement_rad: of(&|r| r.disagreement_rad, &all),
            wrong_goal_rate: Interval::of_rate(
                results.iter().filter(|r| r.wrong_goal).count(),
                results.len(),
            ),
            mean_alpha: of(&|r| r.mean_alpha, &all),
            handed_back: of(&|r| r.handed_back, &all),
            trials: results.len(),
            paths: results.iter().filter_map(|r| r.path.clone()).collect(),
        }
    }
}

/// One scene's results.
#[derive(Debug, Clone, Serialize)]
pub struct SceneReport {
    pub name: String,
    #[serde(skip)]
    pub goals: Vec<DVec3>,
    /// The final target of each kept path, in order.
    #[serde(skip)]
    pub targets: Vec<DVec3>,
    pub conditions: Vec<(Condition, ConditionReport)>,
}

impl SceneReport {
    pub fn condition(&self, c: Condition) -> Option<&ConditionReport> {
        self.conditions
            .iter()
            .find(|(k, _)| *k == c)
            .map(|(_, r)| r)
    }
}

/// The whole study.
#[derive(Debug, Clone)]
pub struct StudyReport {
    pub scenes: Vec<SceneReport>,
    pub trials: usize,
    pub seed: u64,
    pub detector_scope: DetectorScope,
    pub hindsight_predictor: Method,
}

/// Runs every scene × condition × trial. `progress` is called once per finished trial
/// (from worker threads).
pub fn run_study(
    opts: &StudyOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<StudyReport, StudyError> {
    opts.validate()?;
    let ctx = StudyContext::embedded()?;
    let scenes: Vec<Scene> = opts
        .scenes
        .iter()
        .map(|s| scene(s))
        .collect::<Result<_, _>>()?;
    for s in &scenes {
        opts.predictor.validate_for_goals(s.goals.len())?;
    }
    let setups: Vec<Vec<TrialSetup>> = scenes
        .iter()
        .map(|s| {
            (0..opts.trials)
                .map(|i| trial_setup(s, i, opts.seed, opts.change_probability))
                .collect()
        })
        .collect();
    // One job per (scene, condition); jobs go to threads round-robin by cost.
    let jobs: Vec<(usize, Condition)> = (0..scenes.len())
        .flat_map(|s| opts.conditions.iter().map(move |&c| (s, c)))
        .collect();
    let threads = opts.threads.clamp(1, jobs.len().max(1));
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Option<ConditionReport>>> =
        std::sync::Mutex::new(vec![None; jobs.len()]);
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(&(s, c)) = jobs.get(j) else { break };
                let mut arb = Arbiter::new(c, &ctx, opts);
                let trials: Vec<TrialResult> = setups[s]
                    .iter()
                    .enumerate()
                    .map(|(i, setup)| {
                        let r =
                            run_trial(&ctx, opts, &scenes[s], setup, &mut arb, i < opts.keep_paths);
                        progress();
                        r
                    })
                    .collect();
                let report = ConditionReport::from_trials(&trials);
                if let Ok(mut all) = results.lock() {
                    all[j] = Some(report);
                }
            });
        }
    });
    let mut results = results
        .into_inner()
        .map_err(|_| StudyError::Invalid("a worker thread panicked".into()))?;
    let mut out = Vec::new();
    for (s, sc) in scenes.iter().enumerate() {
        let mut conditions = Vec::new();
        for (j, &(js, c)) in jobs.iter().enumerate() {
            if js == s {
                let r = results[j]
                    .take()
                    .ok_or_else(|| StudyError::Invalid("a worker thread panicked".into()))?;
                conditions.push((c, r));
            }
        }
        out.push(SceneReport {
            name: sc.name.clone(),
            goals: sc.goals.clone(),
            targets: setups[s]
                .iter()
                .take(opts.keep_paths)
                .map(|t| t.final_target())
                .collect(),
            conditions,
        });
    }
    Ok(StudyReport {
        scenes: out,
        trials: opts.trials,
        seed: opts.seed,
        detector_scope: opts.detector_scope,
        hindsight_predictor: opts.hindsight_predictor,
    })
}

/// Total trials `run_study` runs (for a progress bar).
pub fn total_trials(opts: &StudyOptions) -> usize {
    opts.trials * opts.scenes.len() * opts.conditions.len()
}

impl StudyReport {
    /// `{"scenes": {SCENE: {"conditions": {COND: {...}}}}, ...}`; each figure is
    /// `{"mean", "lo", "hi", "n"}` (95 % interval over trials).
    pub fn to_json(&self) -> serde_json::Value {
        let mut scenes = serde_json::Map::new();
        for s in &self.scenes {
            let mut conds = serde_json::Map::new();
            for (c, r) in &s.conditions {
                conds.insert(
                    c.as_str().to_string(),
                    serde_json::to_value(r).unwrap_or(serde_json::Value::Null),
                );
            }
            let mut scene = serde_json::Map::new();
            scene.insert("conditions".into(), serde_json::Value::Object(conds));
            scene.insert(
                "goals".into(),
                serde_json::to_value(s.goals.iter().map(|g| g.to_array()).collect::<Vec<_>>())
                    .unwrap_or(serde_json::Value::Null),
            );
            scenes.insert(s.name.clone(), serde_json::Value::Object(scene));
        }
        serde_json::json!({
            "scenes": scenes,
            "trials": self.trials,
            "seed": self.seed,
            "detector_scope": self.detector_scope,
            "hindsight_predictor": self.hindsight_predictor,
            "checks": self.checks().iter().map(|c| serde_json::json!({
                "scene": c.scene, "claim": c.claim, "value": c.value, "met": c.met
            })).collect::<Vec<_>>(),
        })
    }

    /// The study's claims, evaluated on the measured means (see the "done when").
    pub fn checks(&self) -> Vec<Check> {
        let mut out = Vec::new();
        for s in &self.scenes {
            let none = s.condition(Condition::None);
            let memory = s.condition(Condition::Memory);
            for c in [Condition::Sdd, Condition::Spd] {
                let (Some(r), Some(n)) = (s.condition(c), none) else {
                    continue;
                };
                let name = c.as_str();
                if s.name == "unknown-goal" {
                    out.push(Check::new(
                        &s.name,
                        format!("{name}: success >= 0.95"),
                        r.success_rate.mean,
                        r.success_rate.mean >= 0.95,
                    ));
                    let ratio = r.time_to_goal_s.mean / n.time_to_goal_s.mean;
                    out.push(Check::new(
                        &s.name,
                        format!("{name}: time / none <= 1.1"),
                        ratio,
                        ratio <= 1.1,
                    ));
                    continue;
                }
                let t = r.time_to_goal_s.mean / n.time_to_goal_s.mean;
                out.push(Check::new(
                    &s.name,
                    format!("{name}: time / none <= 0.85"),
                    t,
                    t <= 0.85,
                ));
                let e = r.effort.mean / n.effort.mean;
                out.push(Check::new(
                    &s.name,
                    format!("{name}: effort / none <= 0.85"),
                    e,
                    e <= 0.85,
                ));
                out.push(Check::new(
                    &s.name,
                    format!("{name}: success >= none"),
                    r.success_rate.mean - n.success_rate.mean,
                    r.success_rate.mean >= n.success_rate.mean,
                ));
                let w = r.wrong_goal_rate.mean;
                out.push(Check::new(
                    &s.name,
                    format!("{name}: wrong-goal <= 0.05"),
                    w,
                    w <= 0.05,
                ));
                if let Some(m) = memory {
                    out.push(Check::new(
                        &s.name,
                        format!("{name}: wrong-goal < memory (or both 0)"),
                        w - m.wrong_goal_rate.mean,
                        w < m.wrong_goal_rate.mean || (w == 0.0 && m.wrong_goal_rate.mean == 0.0),
                    ));
                }
            }
        }
        out
    }

    /// The table as printed by `shared-intent study`.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<17} {:<9} {:>17} {:>17} {:>15} {:>15} {:>15} {:>17} {:>6} {:>6}",
            "scene",
            "condition",
            "success",
            "time to goal s",
            "path m",
            "effort m",
            "disagree rad",
            "wrong-goal",
            "alpha",
            "handbk"
        );
        let ci = |i: &Interval, p: usize| {
            if i.mean.is_nan() {
                "-".to_string()
            } else {
                format!("{:.p$} [{:.p$},{:.p$}]", i.mean, i.lo, i.hi, p = p)
            }
        };
        for sc in &self.scenes {
            for (c, r) in &sc.conditions {
                let _ = writeln!(
                    s,
                    "{:<17} {:<9} {:>17} {:>17} {:>15} {:>15} {:>15} {:>17} {:>6.2} {:>6.2}",
                    sc.name,
                    c.as_str(),
                    ci(&r.success_rate, 2),
                    ci(&r.time_to_goal_s, 2),
                    ci(&r.path_length_m, 2),
                    ci(&r.effort, 2),
                    ci(&r.disagreement_rad, 2),
                    ci(&r.wrong_goal_rate, 2),
                    r.mean_alpha.mean,
                    r.handed_back.mean,
                );
            }
        }
        s
    }
}

/// One claim of the study and whether the measurement meets it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    pub scene: String,
    pub claim: String,
    pub value: f64,
    pub met: bool,
}

impl Check {
    fn new(scene: &str, claim: String, value: f64, met: bool) -> Self {
        Self {
            scene: scene.to_string(),
            claim,
            value,
            met,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_and_setups_are_reproducible() {
        for name in STUDY_SCENES {
            let s = scene(name).unwrap_or_else(|e| panic!("{e}"));
            let a = trial_setup(&s, 3, 7, 0.5);
            assert_eq!(a, trial_setup(&s, 3, 7, 0.5));
            assert_ne!(a.operator_seed, trial_setup(&s, 3, 8, 0.5).operator_seed);
            if name == "unknown-goal" {
                assert!(a.target_goal.is_none());
                assert!(s.goals.iter().all(|g| g.distance(a.target) >= 0.15));
            }
        }
        assert!(scene("kitchen").is_err());
    }

    #[test]
    fn intervals() {
        let r = Interval::of_rate(0, 10);
        assert_eq!(r.mean, 0.0);
        assert!(r.lo == 0.0 && r.hi > 0.2 && r.hi < 0.35);
        let m = Interval::of_mean(&[1.0, 2.0, 3.0]);
        assert!((m.mean - 2.0).abs() < 1e-12);
        assert!((m.hi - 2.0 - 4.303 / 3f64.sqrt()).abs() < 1e-9);
        assert!(Interval::of_mean(&[]).mean.is_nan());
    }

    /// A short study: unassisted trials succeed, and assistance in a known scene is on.
    #[test]
    fn small_study_runs_and_assistance_acts() {
        let opts = StudyOptions {
            trials: 3,
            scenes: vec!["two-bins".into(), "unknown-goal".into()],
            conditions: vec![Condition::None, Condition::Sdd, Condition::Hindsight],
            ..StudyOptions::default()
        };
        let count = std::sync::atomic::AtomicUsize::new(0);
        let rep = run_study(&opts, &|| {
            count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        })
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(count.into_inner(), total_trials(&opts));
        let bins = &rep.scenes[0];
        let none = bins.condition(Condition::None).unwrap_or_else(|| panic!());
        assert_eq!(none.success_rate.mean, 1.0);
        assert_eq!(none.mean_alpha.mean, 0.0);
        let sdd = bins.condition(Condition::Sdd).unwrap_or_else(|| panic!());
        assert!(sdd.mean_alpha.mean > 0.05, "{}", sdd.mean_alpha.mean);
        // For a target outside the goal set the gate hands control back; never without
        // assistance.
        let unknown = &rep.scenes[1];
        let gated = unknown
            .condition(Condition::Sdd)
            .unwrap_or_else(|| panic!());
        assert!(gated.handed_back.mean > 0.1, "{}", gated.handed_back.mean);
        assert_eq!(gated.success_rate.mean, 1.0);
        let none = unknown
            .condition(Condition::None)
            .unwrap_or_else(|| panic!());
        assert_eq!(none.handed_back.mean, 0.0);
        let json = rep.to_json();
        assert!(json["scenes"]["unknown-goal"]["conditions"]["hindsight"]["trials"].is_u64());
        // Same seed, same numbers.
        let again = run_study(&opts, &|| {}).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(again.to_json(), json);
        assert!(rep.table().contains("unknown-goal"));
    }
}
