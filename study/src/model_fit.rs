//! The behaviour model the scenarios' predictors use: learned (SEDS) from the simulated
//! user's demonstrations, as the paper learns it from the user's, so the predictors never see
//! the user's own DS.

use super::data::Trajectory;
use super::EvalError;
use crate::behavior::demos::forward_differences;
use crate::behavior::{learn, DemoSet, Demonstration, LearnOptions, Model};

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

/// Learns a stable model from `demos` (each ending at its goal) with `opts` (the scenarios':
/// `ScenarioOptions::learn_options`).
pub fn fit_model(
    demos: &[Trajectory],
    dim: usize,
    opts: &LearnOptions,
) -> Result<Model, EvalError> {
    let set = demo_set(demos, dim);
    Ok(learn(&set, opts, &mut |_| {})?)
}
