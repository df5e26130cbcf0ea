//! The one place the infer service gets its predictor from, by name.

use std::sync::Arc;

use anyhow::Context;

use super::config::InferConfig;
use crate::behavior::Gmr;
use crate::intent::{build_predictor, GoalPredictor, Method, PredictorConfig};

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

/// A predictor with what the infer step must agree with: the window length it was built
/// for and its wire code. The one road from the config to [`super::infer_step::InferStep`],
/// so the step's window and the predictor's caches can never be sized differently.
pub struct BuiltPredictor {
    pub predictor: Box<dyn GoalPredictor>,
    /// N, the observations of the window (`PredictorConfig::window`).
    pub window: usize,
    /// What the step writes to `Intent::method`.
    pub method_code: u32,
}

impl BuiltPredictor {
    /// `method` on `cfg` (validated by the caller), its buffers preallocated.
    pub fn new(method: Method, cfg: &PredictorConfig, gmr: Arc<Gmr>) -> Self {
        Self {
            predictor: build_predictor(method, cfg, gmr),
            window: cfg.window,
            method_code: method_code(method),
        }
    }
}

/// Builds the configured predictor with its buffers preallocated.
pub fn build(cfg: &InferConfig, gmr: Arc<Gmr>) -> anyhow::Result<BuiltPredictor> {
    let method: Method = cfg.method.parse().context("infer.method")?;
    cfg.predictor.validate().context("infer.predictor")?;
    Ok(BuiltPredictor::new(method, &cfg.predictor, gmr))
}
