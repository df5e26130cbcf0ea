//! The behaviour model the scenarios' predictors use.
//!
//! Learning (SEDS) is not on this branch yet, so for now the model is the simulated user's
//! own DS, recorded as such in the model's training report; scenarios switch to a model
//! learned from their demonstrations once the learning API is merged.

use super::data::Trajectory;
use super::EvalError;
use crate::behavior::{Model, Preprocessing, SedsParams, TrainingReport};

/// A stable model for the demonstrations `demos` of a user whose own DS is `user`.
pub fn fit_model(demos: &[Trajectory], user: &SedsParams) -> Result<Model, EvalError> {
    let report = TrainingReport {
        objective: "none: the simulated user's own DS (learning not available)".into(),
        components: user.components.len(),
        max_sym_eig: user.max_sym_eig(),
        samples: demos.iter().map(Trajectory::len).sum(),
        demos: demos.len(),
        ..Default::default()
    };
    let pre = Preprocessing {
        length_unit: "m".into(),
        ..Default::default()
    };
    Ok(Model::new(user.clone(), pre, report)?)
}
