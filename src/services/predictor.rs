//! The one place the infer service gets its predictor from, by name.

use std::sync::Arc;

use anyhow::Context;

use super::config::InferConfig;
use crate::behavior::Gmr;
use crate::intent::{build_predictor, GoalPredictor, Method};

/// The wire code written to `Intent::method` ([`ipc_types::method_codes`]).
pub fn method_code(method: Method) -> u32 {
    use ipc_types::method_codes as code;
    match method {
        Method::Sdd => code::SDD,
        Method::Spd => code::SPD,
        Method::Amnesic => code::AMNESIC,
        Method::Memory => code::MEMORY,
        Method::Fusion => code::FUSION,
        Method::Likelihood => code::LIKELIHOOD,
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
