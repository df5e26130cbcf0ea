//! The paper's workflow, per operator profile and scene: record the operator's unassisted
//! demonstrations (other seeds than the trials'), learn its behaviour model with the default
//! learner (SEDS), and let the assistance plan with that model. The model is the operator's
//! own style — the average of its curved minimum-jerk reaches — not its every reach.

use std::sync::Arc;

use glam::DVec3;

use super::meter::TrialMeter;
use super::scene::{mix, trial_setup, Scene, TrialSetup};
use super::trial::{meter_settings, trial_operator, ObstacleGuard};
use super::{StudyError, StudyOptions};
use crate::behavior::{learn, ComponentChoice, Gmr, LearnOptions, Model};
use crate::data::Trajectory;
use crate::model_fit::demo_set;
use crate::operator::OperatorConfig;

/// Salt of the demonstrations' seeds: never the trials' streams.
const DEMO_SALT: u64 = 0xD340_5EED;

/// Below this speed (m/s) at the start of a recording the operator has not begun to move
/// (its reaction time): those samples are cut, as `record` cuts a rest.
const MOVING: f64 = 0.01;

/// The behaviour model of one operator in one scene, and what it was learned from.
#[derive(Debug, Clone)]
pub struct LearnedModel {
    pub model: Arc<Gmr>,
    /// The model file's content (for a pipeline that loads it).
    pub file: Model,
    pub demos: usize,
    pub components: usize,
}

/// The `i`-th demonstration's setup: a trial of the scene (its own seed stream) heading for
/// one of the known goals in turn, without a change of mind.
fn demo_setup(scene: &Scene, i: usize, seed: u64) -> TrialSetup {
    reach_setup(scene, i, mix(seed, DEMO_SALT))
}

/// The `i`-th reach of a stream seeded `stream`: a trial of the scene heading for one of the
/// known goals in turn, without a change of mind (demonstrations, and the approaches online
/// adaptation learns from).
pub(super) fn reach_setup(scene: &Scene, i: usize, stream: u64) -> TrialSetup {
    let mut s = trial_setup(scene, i, stream, 0.0);
    let g = i % scene.goals.len();
    s.target = scene.goals[g];
    s.target_goal = Some(g);
    s.changes.clear();
    s
}

/// Records `opts.demos` unassisted approaches of `profile` in `scene`: the robot path from
/// the first motion until the operator arrives (the success dwell begins).
pub fn record_demonstrations(
    opts: &StudyOptions,
    profile: &OperatorConfig,
    scene: &Scene,
) -> Vec<Trajectory> {
    let dt = 1.0 / profile.rate_hz;
    let max_steps = (opts.max_time_s * profile.rate_hz).ceil() as usize;
    (0..opts.demos)
        .filter_map(|i| {
            let setup = demo_setup(scene, i, opts.seed);
            let mut op = trial_operator(profile, &setup, &scene.obstacles);
            // Unassisted, on a robot that holds its command out of the obstacles as the
            // trials' does.
            let mut guard = ObstacleGuard::new(&scene.obstacles, opts.fixture);
            let mut meter =
                TrialMeter::new(&meter_settings(opts, profile), &scene.goals, &setup, false);
            let mut x = setup.start;
            let mut path = vec![x];
            for k in 0..max_steps {
                let out = op.step(x);
                let u = crate::assist::clamp_speed(out.command, opts.assist.speed_limit);
                let next = x + guard.command(x, u) * dt;
                meter.step(&super::meter::MeterStep {
                    k,
                    u: out.command,
                    u_star: out.command,
                    alpha: 0.0,
                    pull: DVec3::ZERO,
                    gate: 1.0,
                    from: x,
                    to: next,
                    target: out.target,
                    best: None,
                });
                x = next;
                path.push(x);
                if meter.succeeded() {
                    break;
                }
            }
            let r = meter.finish();
            if !r.success {
                return None;
            }
            let end = (r.time_to_goal_s / dt).round() as usize + 1;
            let first = path
                .windows(2)
                .position(|w| w[1].distance(w[0]) / dt > MOVING)
                .unwrap_or(0);
            let positions: Vec<DVec3> = path[first..end.min(path.len())].to_vec();
            if positions.len() < 10 {
                return None;
            }
            let g = setup.target_goal.unwrap_or(0);
            Some(Trajectory {
                id: format!("demo-{i}"),
                times: (0..positions.len()).map(|k| k as f64 * dt).collect(),
                goals: vec![g; positions.len()],
                positions,
            })
        })
        .collect()
}

/// Learns the operator's model in `scene` from its demonstrations.
pub fn learn_operator_model(
    opts: &StudyOptions,
    profile: &OperatorConfig,
    scene: &Scene,
) -> Result<LearnedModel, StudyError> {
    let demos = record_demonstrations(opts, profile, scene);
    if demos.len() < 2 {
        return Err(StudyError::Invalid(format!(
            "operator {} reached its goal in only {} of {} demonstrations in scene {}: \
             nothing to learn its behaviour from",
            profile.name,
            demos.len(),
            opts.demos,
            scene.name
        )));
    }
    let mut learn_opts = LearnOptions {
        components: ComponentChoice::Auto {
            max: opts.max_components,
        },
        seed: opts.seed,
        ..LearnOptions::default()
    };
    learn_opts.preprocessing.length_unit = "m".into();
    let model = learn(&demo_set(&demos, 3), &learn_opts, &mut |_| {}).map_err(|e| {
        StudyError::Invalid(format!(
            "learning operator {}'s model in scene {}: {e}",
            profile.name, scene.name
        ))
    })?;
    let gmr = model.gmr().clone();
    Ok(LearnedModel {
        components: gmr.components(),
        model: Arc::new(gmr),
        file: model,
        demos: demos.len(),
    })
}
