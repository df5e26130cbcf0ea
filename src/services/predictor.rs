//! The one place the infer service gets its predictor from, by name.

use std::sync::Arc;

use anyhow::bail;

use super::config::InferConfig;
use crate::behavior::Gmr;
use crate::intent::GoalPredictor;

/// The code written to `Intent::method` for a predictor name (documented in docs/ipc.md).
pub fn method_code(name: &str) -> Option<u32> {
    match name {
        "sdd" => Some(0),
        "spd" => Some(1),
        "amnesic" => Some(2),
        "memory" => Some(3),
        _ => None,
    }
}

/// Builds the configured predictor with its buffers preallocated, and its method code.
pub fn build(cfg: &InferConfig, _gmr: Arc<Gmr>) -> anyhow::Result<(Box<dyn GoalPredictor>, u32)> {
    let Some(_code) = method_code(&cfg.method) else {
        bail!(
            "unknown method {:?} (expected sdd, spd, amnesic or memory)",
            cfg.method
        );
    };
    bail!("the goal predictors are not part of this build yet (intent layer pending)")
}
