//! One trial in process: the loop the pipeline runs, at the operator's rate. The
//! [`Operator`] looks at the robot (with its reaction delay) and emits the device command u;
//! the predictor sees the observation (robot position, u); the planner p_T = f̂(ξ − G*) and
//! the arbitration give u*; the robot integrates u*. The same pure functions as the
//! pipeline's `infer` and `blend` steps are used (`build_predictor`, `plan`,
//! [`Arbitration`]), so the numbers describe the shipped assistance.

use std::sync::Arc;

use glam::DVec3;

use super::meter::{MeterSettings, MeterStep, TrialMeter, TrialResult};
use super::replay::Replay;
use super::scene::ArmSite;
use super::scene::{Scene, TrialSetup};
use super::{Condition, DetectorScope, StudyOptions};
use crate::assist::{
    clamp_speed, goal_clearances, plan_around, Arbitration, Obstacles, Prediction,
};
use crate::behavior::Gmr;
use crate::hindsight::{expected_action, hindsight_blend};
use crate::intent::{build_predictor, GoalPredictor, Method, Observation, Posterior, Window};
use crate::operator::{Operator, OperatorConfig};
use crate::unknown_goal::UnknownGoalDetector;

/// A condition's machinery, built once and reused trial after trial.
pub struct Arbiter {
    condition: Condition,
    predictor: Option<Box<dyn GoalPredictor>>,
    window: Window,
    posterior: Posterior,
    detector: Option<UnknownGoalDetector>,
    /// Its settings are the paper's for the peers, the default's for `default`.
    arbitration: Arbitration,
}

impl Arbiter {
    pub fn new(condition: Condition, model: &Arc<Gmr>, opts: &StudyOptions) -> Self {
        let method = match condition {
            Condition::None => None,
            Condition::Memory => Some(Method::Memory),
            Condition::Sdd => Some(Method::Sdd),
            Condition::Spd => Some(Method::Spd),
            Condition::Likelihood => Some(Method::Likelihood),
            Condition::Hindsight => Some(opts.hindsight_predictor),
            Condition::Default => Some(opts.default_method),
        };
        let gated = match opts.detector_scope {
            DetectorScope::Off => false,
            DetectorScope::Ours => condition.is_ours(),
            DetectorScope::All => !matches!(condition, Condition::None | Condition::Default),
        };
        let assist = if condition == Condition::Default {
            opts.default_assist
        } else {
            opts.assist
        };
        Self {
            condition,
            predictor: method.map(|m| build_predictor(m, &opts.predictor, model.clone())),
            window: Window::new(opts.predictor.window),
            posterior: Posterior::default(),
            detector: gated.then(|| UnknownGoalDetector::new(opts.detector)),
            arbitration: Arbitration::new(assist),
        }
    }
}

/// The settings of a trial's metrics for this operator.
pub fn meter_settings(opts: &StudyOptions, op: &OperatorConfig) -> MeterSettings {
    MeterSettings {
        rate_hz: op.rate_hz,
        radius: op.settle_radius(),
        dwell_s: op.dwell_s,
        max_time_s: opts.max_time_s,
        push_against_s: opts.push_against_s,
    }
}

/// The operator of `setup` with profile `profile`, steering round `obstacles`.
pub fn trial_operator(
    profile: &OperatorConfig,
    setup: &TrialSetup,
    obstacles: &Obstacles,
) -> Operator {
    let cfg = OperatorConfig {
        seed: setup.operator_seed,
        ..profile.clone()
    };
    let mut op = Operator::new(setup.start, setup.target, cfg).with_obstacles(*obstacles);
    for &(step, t, _) in &setup.changes {
        op = op.change_mind_at(step, t);
    }
    op
}

/// Runs one trial of `scene` under the arbiter's condition, the assistance planning with
/// `model`.
pub fn run_trial(
    model: &Gmr,
    opts: &StudyOptions,
    profile: &OperatorConfig,
    scene: &Scene,
    setup: &TrialSetup,
    arb: &mut Arbiter,
    keep_path: bool,
) -> TrialResult {
    run_trial_observed(
        model,
        opts,
        profile,
        scene,
        setup,
        arb,
        keep_path,
        &mut |_| {},
    )
}

/// What the predictor observed at one step: the pipeline's infer sees the same (the
/// position it plans from and the user's command u), and online adaptation learns from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observed {
    pub time: f64,
    pub position: DVec3,
    pub velocity: DVec3,
}

/// [`run_trial`], handing every step's observation to `observe` (in every condition).
#[allow(clippy::too_many_arguments)]
pub fn run_trial_observed(
    model: &Gmr,
    opts: &StudyOptions,
    profile: &OperatorConfig,
    scene: &Scene,
    setup: &TrialSetup,
    arb: &mut Arbiter,
    keep_path: bool,
    observe: &mut dyn FnMut(Observed),
) -> TrialResult {
    let dt = 1.0 / profile.rate_hz;
    let obstacles = &scene.obstacles;
    let mut op = trial_operator(profile, setup, obstacles);
    let mut guard = ObstacleGuard::new(obstacles, opts.fixture);
    let goals = &scene.goals;
    let mut clearances = vec![f64::INFINITY; goals.len()];
    goal_clearances(goals, &mut clearances);
    if let Some(p) = arb.predictor.as_mut() {
        p.set_goals(goals);
        p.set_obstacles(&scene.obstacles);
        p.reset();
    }
    arb.window.clear();
    arb.arbitration.reset();
    if let Some(d) = arb.detector.as_mut() {
        d.reset();
    }
    let max_steps = (opts.max_time_s * profile.rate_hz).ceil() as usize;
    let mut meter = TrialMeter::new(
        &meter_settings(opts, profile),
        goals,
        setup,
        arb.predictor.is_some(),
    );
    let mut path = keep_path.then(|| Vec::with_capacity(max_steps.min(2000) + 1));
    let mut x = setup.start;
    if let Some(p) = path.as_mut() {
        p.push(x);
    }
    // `StudyOptions::place_arms` chose a site from which the arm reaches every start of
    // the scene, and `validate` refuses a study on an arm without one.
    let site = scene.arm.unwrap_or_else(|| ArmSite::middle_of(scene));
    let mut arm =
        shared_intent_core::arm::arm_for(opts.robot, x.to_array(), Some(site.centre), site.yaw)
            .expect("the arm reaches the scene's starts (StudyOptions::place_arms)");
    let arm_steps = arm
        .as_ref()
        .map_or(0, |a| (dt / a.dt()).round().max(1.0) as usize);
    let assist = *arb.arbitration.config();
    let limit = assist.speed_limit;
    let twin = opts.pipeline_twin.as_ref();
    // A twin runs on the pipeline's clock (the study's arm is refused with --pipeline).
    let mut replay = twin.map(|t| Replay::new(t, x, dt, limit));
    for k in 0..max_steps {
        // Where the operator, and the planner, see the robot.
        let seen = replay.as_mut().map_or(x, |r| r.seen(k, x));
        let out = op.step(seen);
        // The pipeline derives u from two successive hand poses: at the first it knows none.
        let u = match replay.as_ref() {
            Some(_) if k == 0 => DVec3::ZERO,
            Some(r) => r.user_command(k, out.command),
            None => out.command,
        };
        let time = replay.as_ref().map_or(k as f64 * dt, |r| r.time(k));
        observe(Observed {
            time,
            position: seen,
            velocity: u,
        });
        // u* and the direction the assistance pulls in.
        let (u_star, alpha, pull, gate) = match arb.predictor.as_mut() {
            None => (clamp_speed(u, limit), 0.0, DVec3::ZERO, 1.0),
            Some(pred) => {
                arb.window.push(Observation {
                    seq: k as u64 + 1,
                    time,
                    position: seen,
                    velocity: u,
                });
                pred.step(&arb.window, &mut arb.posterior);
                let detector_gate = match arb.detector.as_mut() {
                    Some(d) => d.update(model, goals, x, u, dt),
                    None => 1.0,
                };
                if twin.is_some_and(|t| t.intent_missed_at(k)) {
                    // Blend had no fresh intent for this pose: u passes through and the
                    // arbitration sees no intent.
                    (clamp_speed(u, limit), 0.0, DVec3::ZERO, detector_gate)
                } else if arb.condition == Condition::Hindsight {
                    let a = expected_action(model, seen, goals, &arb.posterior, &assist);
                    let a = clamp_speed(obstacles.modulate(seen, a), limit);
                    let b = hindsight_blend(&assist, u, a, assist.alpha_max * detector_gate);
                    (b.velocity, b.alpha, a, detector_gate)
                } else {
                    let best = arb.posterior.best.filter(|&b| b < goals.len());
                    let p = match best {
                        Some(best) => plan_around(model, seen, goals[best], &assist, obstacles),
                        None => DVec3::ZERO,
                    };
                    let clearance = best.map_or(f64::INFINITY, |b| clearances[b]);
                    let a = arb.arbitration.step_gated(
                        u,
                        p,
                        Prediction::new(arb.posterior.confidence, clearance),
                        dt,
                        detector_gate,
                    );
                    (
                        a.velocity,
                        a.alpha,
                        a.plan,
                        detector_gate.min(arb.arbitration.gate()),
                    )
                }
            }
        };
        let u_star = guard.command(x, u_star);
        let next = match (replay.as_mut(), arm.as_mut()) {
            (Some(r), _) => r.execute(k, x, u_star),
            (None, None) => x + u_star * dt,
            (None, Some(a)) => {
                for _ in 0..arm_steps {
                    a.follow(u_star.to_array());
                }
                DVec3::from_array(a.position())
            }
        };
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
            best: arb
                .predictor
                .as_ref()
                .and(arb.posterior.best)
                .filter(|&b| b < goals.len()),
        });
        guard.moved_to(next);
        x = next;
        if let Some(p) = path.as_mut() {
            p.push(x);
        }
        if meter.succeeded() {
            break;
        }
    }
    TrialResult {
        path,
        collided: guard.collided,
        fixture_holds: guard.holds,
        ..meter.finish()
    }
}

/// The robot's side of a scene's obstacles in a trial: the virtual fixture on the executed
/// command (`Obstacles::fixture`, as the pipeline's actuator applies it) and the count of
/// what happened — commands it held back, and whether the robot ever entered a sphere.
pub struct ObstacleGuard<'a> {
    obstacles: &'a Obstacles,
    fixture: bool,
    /// Steps whose command the fixture changed.
    pub holds: usize,
    /// The robot was inside a sphere (not merely its margin) at some step.
    pub collided: bool,
}

impl<'a> ObstacleGuard<'a> {
    pub fn new(obstacles: &'a Obstacles, fixture: bool) -> Self {
        Self {
            obstacles,
            fixture,
            holds: 0,
            collided: false,
        }
    }

    /// The command `u_star` at `position` as the robot may execute it.
    pub fn command(&mut self, position: DVec3, u_star: DVec3) -> DVec3 {
        if !self.fixture || self.obstacles.is_empty() {
            return u_star;
        }
        let (v, held) = self.obstacles.fixture(position, u_star);
        self.holds += usize::from(held.is_some());
        v
    }

    /// Where the robot went.
    pub fn moved_to(&mut self, position: DVec3) {
        self.collided |= self.obstacles.inside(position).is_some();
    }
}
