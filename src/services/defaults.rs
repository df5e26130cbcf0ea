//! The embedded defaults that let every service run with no arguments: the default model,
//! the default scene and the simulated user.

use anyhow::bail;

use super::config::PipelineConfig;
use super::source::PoseSource;
use crate::behavior::Model;

/// The default model (3-D, metres), embedded in the binary.
pub fn model() -> anyhow::Result<Model> {
    bail!("no default model in this build yet; give --model FILE")
}

/// The goals of the default scene with `n` goals.
pub fn scene_goals(_n: usize) -> anyhow::Result<Vec<[f64; 3]>> {
    bail!("no default scene in this build yet; give --goals FILE")
}

/// The simulated user on the default scene.
pub fn simulated_user(_cfg: &PipelineConfig) -> anyhow::Result<Box<dyn PoseSource>> {
    bail!("no simulated user in this build yet; use --source csv")
}
