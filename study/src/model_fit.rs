//! The behaviour model the scenarios' predictors use: learned (SEDS) from the simulated
//! user's demonstrations, as the paper learns it from the user's, so the predictors never see
//! the user's own DS.

use super::data::Trajectory;
use super::scenario::ScenarioOptions;
use super::EvalError;
use crate::behavior::demos::forward_differences;
use crate::behavior::{learn, ComponentChoice, DemoSet, Demonstration, LearnOptions, Model};

/// Demonstrations in the form learning takes (velocities by forward difference, zero at the
/// end, as SEDS computes them).
pub fn demo_set(demos: &[Trajectory], dim: usize) -> DemoSet {
    DemoSet {
        dim,
        demos: demos
            .iter()
            .enumerate()
            .map(|(k, d)| Demonstration {
                index: k,
                times: d.times.clone(),
                positions: d.positions.clone(),
                velocities: forward_differences(&d.times, &d.positions),
            })
            .collect(),
        warnings: Vec::new(),
    }
}

/// Learns a stable model from `demos` (each ending at its goal): K by BIC, MSE objective.
pub fn fit_model(
    demos: &[Trajectory],
    dim: usize,
    scenario: &ScenarioOptions,
) -> Result<Model, EvalError> {
    let set = demo_set(demos, dim);
    Ok(learn(&set, &learn_options(scenario), &mut |_| {})?)
}

/// The learning options scenarios use; with them, `demos.csv` of a scenario learns exactly
/// its `model.json` again (learning is deterministic for a given seed).
pub fn learn_options(scenario: &ScenarioOptions) -> LearnOptions {
    let mut opts = LearnOptions {
        components: ComponentChoice::Auto {
            max: scenario.max_components.max(1),
        },
        seed: scenario.seed,
        ..LearnOptions::default()
    };
    opts.preprocessing.length_unit = "m".into();
    opts.preprocessing.smoothing_window = scenario.smoothing.max(1);
    opts
}
