//! The embedded defaults that let every service run with no arguments: the default model
//! (learned from the two-bins scene's demonstrations, `data/default/`), the default scene
//! and the simulated user.

use std::path::Path;

use anyhow::{bail, Context};

use super::config::PipelineConfig;
use super::sim_source::{self, SimSource};
use super::source::PoseSource;
use crate::behavior::Model;

const MODEL_JSON: &str = include_str!("../../data/default/model.json");
const GOALS_CSV: &str = include_str!("../../data/default/goals.csv");

/// The default model (3-D, metres), embedded in the binary.
pub fn model() -> anyhow::Result<Model> {
    Model::from_json(MODEL_JSON, Path::new("data/default/model.json"))
        .context("the embedded default model")
}

/// The goals of the default scene with `n` goals.
pub fn scene_goals(n: usize) -> anyhow::Result<Vec<[f64; 3]>> {
    if n == 0 || n > ipc_types::MAX_GOALS {
        bail!("a scene has 1..={} goals, not {n}", ipc_types::MAX_GOALS);
    }
    if n == 2 {
        // The two-bins scene of the default model.
        return super::source::parse_points(GOALS_CSV, Path::new("data/default/goals.csv"));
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_defaults_load() {
        let m = model().unwrap();
        assert_eq!(m.dim(), 3);
        assert_eq!(scene_goals(2).unwrap(), sim_source::scene_goals(2));
        assert_eq!(scene_goals(5).unwrap().len(), 5);
        assert_eq!(
            scene_goals(ipc_types::MAX_GOALS).unwrap().len(),
            ipc_types::MAX_GOALS
        );
        assert!(scene_goals(0).is_err() && scene_goals(ipc_types::MAX_GOALS + 1).is_err());
    }
}
