//! The paper's scenarios, generated with the simulated user: `two-bins` (Fig. 4: cubes
//! picked into two bins, each approach with and without a change of goal at step 40),
//! `collinear` (Fig. 8a: two goals collinear with the start) and `unintended-right` (Fig. 8c:
//! an unintended goal to the right of the intended one, passed on the way).
//!
//! The simulated user moves by a behaviour of its own ([`user_params`]): it sweeps in a
//! curve towards a goal from afar and comes straight in near it, as a hand carrying a cube
//! to a bin does. Each scenario also records that user's demonstrations and the behaviour
//! model the predictors use, learned from them. Units: metres, seconds; a table-top scene.

use std::sync::Arc;

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::data::{Goal, GoalSet, Trajectory};
use super::model_fit::fit_model;
use super::sim_user::{SimUserConfig, SimulatedUser};
use super::EvalError;
use crate::behavior::{Component, ComponentChoice, Gmr, LearnOptions, Model, SedsParams};

/// Names accepted by [`build_scenario`].
pub const SCENARIOS: [&str; 3] = ["two-bins", "collinear", "unintended-right"];

/// The paper's change of goal happens at the 40th motion step.
pub const CHANGE_STEP: usize = 40;

/// Options of a generated scenario.
#[derive(Debug, Clone)]
pub struct ScenarioOptions {
    /// Seeds the noise and the jitter of the starts; the same seed gives the same files.
    pub seed: u64,
    pub user: SimUserConfig,
    /// Demonstrations recorded for learning (the paper's Fig. 3b shows ten).
    pub demos: usize,
    /// Largest K the BIC search of learning tries.
    pub max_components: usize,
    /// Moving-average window applied to the demonstrations before learning (1 = none).
    pub smoothing: usize,
}

impl ScenarioOptions {
    /// The learning options scenarios use; with them, `demos.csv` of a scenario learns
    /// exactly its `model.json` again (learning is deterministic for a given seed).
    pub fn learn_options(&self) -> LearnOptions {
        let mut opts = LearnOptions {
            components: ComponentChoice::Auto {
                max: self.max_components.max(1),
            },
            seed: self.seed,
            ..LearnOptions::default()
        };
        opts.preprocessing.length_unit = "m".into();
        opts.preprocessing.smoothing_window = self.smoothing.max(1);
        opts
    }
}

impl Default for ScenarioOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            user: SimUserConfig::default(),
            demos: 24,
            max_components: 5,
            smoothing: 1,
        }
    }
}

/// A generated scenario: what `eval` needs, and where it came from.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub name: String,
    pub goals: GoalSet,
    pub trajectories: Vec<Trajectory>,
    /// The simulated user's demonstrations (approaches ending at a goal), for learning.
    pub demos: Vec<Trajectory>,
    /// The simulated user's own behaviour (the ground truth the learned model approximates).
    pub user: SedsParams,
    /// The behaviour model the predictors use, learned from `demos`.
    pub model: Model,
}

/// The simulated user's own dynamics, in coordinates relative to the goal: a broad component
/// in front of the goal that rotates the approach (a sweeping curve), and a narrow one at the
/// goal that comes straight in. Both contract (A + Aᵀ ≺ 0), so the DS is stable.
pub fn user_params() -> SedsParams {
    let gain = 3.0;
    let a = |w: f64| vec![-gain, -gain * w, 0.0, gain * w, -gain, 0.0, 0.0, 0.0, -gain];
    let diag = |s: f64| vec![s * s, 0.0, 0.0, 0.0, s * s, 0.0, 0.0, 0.0, s * s];
    SedsParams {
        dim: 3,
        components: vec![
            Component {
                prior: 0.6,
                mu_x: vec![0.0, -0.45, 0.0],
                sigma_x: diag(0.25),
                a: a(1.0),
            },
            Component {
                prior: 0.4,
                mu_x: vec![0.0, 0.0, 0.0],
                sigma_x: diag(0.1),
                a: a(0.0),
            },
        ],
    }
}

fn goal(id: &str, x: f64, y: f64, z: f64) -> Goal {
    Goal {
        id: id.into(),
        position: DVec3::new(x, y, z),
    }
}

/// Builds one of [`SCENARIOS`].
pub fn build_scenario(name: &str, opts: &ScenarioOptions) -> Result<Scenario, EvalError> {
    let user = user_params();
    let own = Arc::new(Gmr::new(&user)?);
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut seed = opts.seed.wrapping_mul(1000);
    let mut sim = |start: DVec3, goals: &GoalSet, g: usize| {
        seed += 1;
        let cfg = SimUserConfig { seed, ..opts.user };
        SimulatedUser::new(own.clone(), goals.positions(), start, g, cfg)
    };
    let jitter =
        |rng: &mut ChaCha8Rng, s: f64| DVec3::new(rng.gen_range(-s..s), rng.gen_range(-s..s), 0.0);
    let (goals, trajectories) = match name {
        "two-bins" => {
            // Blue bin (Goal 1) on the right, red bin (Goal 2) on the left, 0.4 m apart;
            // cubes on the table 0.3-0.45 m in front, on the blue bin's side, to be carried
            // to the red bin: the user's sweep first rises towards the bins' line, near the
            // blue bin, then turns to the red one.
            let goals = GoalSet {
                dim: 3,
                goals: vec![goal("blue", 0.2, 0.0, 0.1), goal("red", -0.2, 0.0, 0.1)],
            };
            let mut trs = Vec::new();
            for (k, (x, y)) in [0.05, 0.15, 0.25, 0.35]
                .iter()
                .flat_map(|&x| [(x, -0.45), (x, -0.3)])
                .enumerate()
            {
                let start = DVec3::new(x, y, 0.02) + jitter(&mut rng, 0.02);
                trs.push(sim(start, &goals, 1).record(&format!("cube{k}-red")));
                trs.push(
                    sim(start, &goals, 1)
                        .change_goal_at(CHANGE_STEP, 0)
                        .record(&format!("cube{k}-red-to-blue")),
                );
            }
            (goals, trs)
        }
        "collinear" => {
            // Start, Goal 1 and Goal 2 on one line; the user approaches the nearer Goal 1.
            let goals = GoalSet {
                dim: 3,
                goals: vec![
                    goal("goal1", 0.0, -0.15, 0.05),
                    goal("goal2", 0.0, 0.3, 0.05),
                ],
            };
            let trs = (0..6)
                .map(|k| {
                    let start = DVec3::new(0.0, -0.55, 0.05) + jitter(&mut rng, 0.01);
                    sim(start, &goals, 0).record(&format!("approach{k}"))
                })
                .collect();
            (goals, trs)
        }
        "unintended-right" => {
            // Goal 2 lies to the right of Goal 1, along the user's initial heading and just
            // beside its sweeping path to Goal 1.
            let goals = GoalSet {
                dim: 3,
                goals: vec![
                    goal("goal1", 0.0, 0.0, 0.05),
                    goal("goal2", 0.3, -0.05, 0.05),
                ],
            };
            let trs = (0..6)
                .map(|k| {
                    let start = DVec3::new(0.0, -0.5, 0.05) + jitter(&mut rng, 0.01);
                    sim(start, &goals, 0).record(&format!("approach{k}"))
                })
                .collect();
            (goals, trs)
        }
        other => return Err(EvalError::UnknownScenario(other.to_string())),
    };
    let demos = demonstrations(&own, opts, &mut rng);
    let model = fit_model(&demos, 3, &opts.learn_options())?;
    Ok(Scenario {
        name: name.to_string(),
        goals,
        trajectories,
        demos,
        user,
        model,
    })
}

/// `opts.demos` approaches of the simulated user (the paper's Fig. 3b shows ten) from starts spread over
/// the table in front of a goal, each ending at its goal; the goal is placed at the origin
/// here since the behaviour model is learned relative to the goal anyway. A demonstrator
/// completes the placement, so demonstrations end within 2 mm of the goal.
pub fn demonstrations(
    own: &Arc<Gmr>,
    opts: &ScenarioOptions,
    rng: &mut ChaCha8Rng,
) -> Vec<Trajectory> {
    (0..opts.demos as u64)
        .map(|k| {
            let start = DVec3::new(
                rng.gen_range(-0.35..0.35),
                rng.gen_range(-0.65..-0.35),
                rng.gen_range(-0.1..0.0),
            );
            let cfg = SimUserConfig {
                seed: opts.seed.wrapping_mul(7919).wrapping_add(k),
                tolerance: 0.002,
                ..opts.user
            };
            SimulatedUser::new(own.clone(), vec![DVec3::ZERO], start, 0, cfg).record(&k.to_string())
        })
        .collect()
}

/// Writes demonstrations in the behaviour layer's format (`demo,t,x,y,z,vx,vy,vz`, velocities
/// by forward difference), the file `shared-intent learn` reads.
pub fn write_demos_csv(path: &std::path::Path, demos: &[Trajectory]) -> Result<(), EvalError> {
    let file = std::fs::File::create(path).map_err(|source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    crate::behavior::write_demos(
        &super::model_fit::demo_set(demos, 3),
        std::io::BufWriter::new(file),
    )?;
    Ok(())
}
