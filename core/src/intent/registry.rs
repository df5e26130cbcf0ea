//! The one place that maps a [`Method`] to its predictor; adding a predictor is one file and
//! one line here.

use std::sync::Arc;

use super::{
    amnesic::Amnesic, fusion::Fusion, likelihood::Likelihood, memory_based::MemoryBased, sdd::Sdd,
    spd::Spd, GoalPredictor, Method, PredictorConfig,
};
use crate::behavior::Gmr;

/// Builds a predictor with its buffers preallocated. `cfg` should have been validated
/// (`PredictorConfig::validate`); the baselines ignore `gmr`. Call `set_goals` before `step`.
pub fn build_predictor(
    method: Method,
    cfg: &PredictorConfig,
    gmr: Arc<Gmr>,
) -> Box<dyn GoalPredictor> {
    match method {
        Method::Amnesic => Box::new(Amnesic::new(cfg)),
        Method::Memory => Box::new(MemoryBased::new(cfg)),
        Method::Spd => Box::new(Spd::new(cfg, gmr)),
        Method::Sdd => Box::new(Sdd::new(cfg, gmr)),
        Method::Fusion => Box::new(Fusion::new(cfg, gmr)),
        Method::Likelihood => Box::new(Likelihood::new(cfg, gmr)),
    }
}
