//! Assistance: the planner p_T = f̂(ξ_T − P_G*) and the blend u* = (1 − α)u_T + α p_T
//! (paper eq. 11, 12), and the arbitration that sets α step by step. Pure and
//! allocation-free.

mod arbitration;
mod blend;
mod config;
mod obstacles;

pub use arbitration::{goal_clearances, Arbitrated, Arbitration, Prediction};
pub use blend::{blend, clamp_speed, plan, plan_around, Blend};
pub use config::{ArbitrationKind, AssistConfig, AssistConfigError, MAX_SPEED_LIMIT};
pub use obstacles::{
    ObstacleError, Obstacles, Sphere, DEFAULT_APPROACH_GAIN, DEFAULT_MARGIN_M, MAX_OBSTACLES,
};
