//! The one place the infer service gets its predictor from, by name.

use std::sync::Arc;

use anyhow::Context;

use super::config::InferConfig;
use crate::behavior::Gmr;
use crate::intent::{build_predictor, GoalPredictor, Method};

/// The wire code written to `Intent::method` ([`ipc_types::method_codes`]): the registry's.
pub fn method_code(method: Method) -> u32 {
    method.wire_code()
}

// The registry's codes are the contract's: the core crate cannot see `ipc_types`, so the app,
// which links both, holds them equal at compile time.
const _: () = {
    use ipc_types::method_codes as code;
    assert!(Method::Sdd.wire_code() == code::SDD);
    assert!(Method::Spd.wire_code() == code::SPD);
    assert!(Method::Amnesic.wire_code() == code::AMNESIC);
    assert!(Method::Memory.wire_code() == code::MEMORY);
    assert!(Method::Fusion.wire_code() == code::FUSION);
    assert!(Method::Likelihood.wire_code() == code::LIKELIHOOD);
};

/// Builds the configured predictor with its buffers preallocated, and its method code.
pub fn build(cfg: &InferConfig, gmr: Arc<Gmr>) -> anyhow::Result<(Box<dyn GoalPredictor>, u32)> {
    let method: Method = cfg.method.parse().context("infer.method")?;
    cfg.predictor.validate().context("infer.predictor")?;
    Ok((
        build_predictor(method, &cfg.predictor, gmr),
        method_code(method),
    ))
}
