//! The one place the infer service gets its predictor from, by name.

use std::sync::Arc;

use anyhow::Context;

use super::config::InferConfig;
use crate::behavior::Gmr;
use crate::intent::{build_predictor, GoalPredictor, Method};

/// The code written to `Intent::method` (documented in README.md ("Connect your own process"); never renumber).
pub fn method_code(method: Method) -> u32 {
    match method {
        Method::Sdd => 0,
        Method::Spd => 1,
        Method::Amnesic => 2,
        Method::Memory => 3,
    }
}

/// Builds the configured predictor with its buffers preallocated, and its method code.
pub fn build(cfg: &InferConfig, gmr: Arc<Gmr>) -> anyhow::Result<(Box<dyn GoalPredictor>, u32)> {
    let method: Method = cfg.method.parse().context("infer.method")?;
    cfg.predictor.validate().context("infer.predictor")?;
    Ok((
        build_predictor(method, &cfg.predictor, gmr),
        method_code(method),
    ))
}
