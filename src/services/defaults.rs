//! The embedded defaults that let every service run with no arguments: the default model,
//! the default scene and the simulated user.

use anyhow::bail;

use super::config::PipelineConfig;
use super::sim_source::{self, SimSource};
use super::source::PoseSource;
use crate::behavior::Model;

/// The default model (3-D, metres), embedded in the binary.
pub fn model() -> anyhow::Result<Model> {
    bail!("no default model in this build yet; give --model FILE")
}

/// The goals of the default scene with `n` goals.
pub fn scene_goals(n: usize) -> anyhow::Result<Vec<[f64; 3]>> {
    if n == 0 || n > ipc_types::MAX_GOALS {
        bail!("a scene has 1..={} goals, not {n}", ipc_types::MAX_GOALS);
    }
    Ok(sim_source::scene_goals(n))
}

/// The simulated user on the configured scene (a goal file, or the generated scene).
pub fn simulated_user(cfg: &PipelineConfig) -> anyhow::Result<Box<dyn PoseSource>> {
    let goals = match &cfg.publish.goals {
        Some(p) => super::source::load_points(p)?,
        None => scene_goals(cfg.publish.goal_count)?,
    };
    Ok(Box::new(SimSource::new(
        goals,
        cfg.rate_hz,
        cfg.publish.seed,
    )?))
}
