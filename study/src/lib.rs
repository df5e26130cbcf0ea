//! The study crate (`shared-intent-study`): offline evaluation of goal predictors (scenarios,
//! simulated users, metrics), the closed-loop study with its human-like operators and
//! scenes, and the pictures (evaluation and study plots, model fields, latency curves).
//! Never IPC: it builds on the core crate, and reads the pipeline's messages only to replay a
//! logged run ([`study::Replay`]) with the runtime's reading of their stamps.
//!
//! Its own crate so that the product (the `shared-intent` app) is not the study: the app
//! links it for `eval`, `study` and `plot`, and re-exports it as `shared_intent::eval`.

// `crate::behavior::…` and the like inside this crate, as in the core crate.
use shared_intent_core::{assist, behavior, intent};

pub mod data;
mod error;
pub mod evaluate;
pub mod hindsight;
pub mod lasa;
pub mod metrics;
pub mod model_fit;
pub mod operator;
pub mod plot;
pub mod plots;
pub mod scenario;
pub mod sim_user;
pub mod speed;
pub mod study;
pub mod study_plots;
pub mod unknown_goal;

pub use data::{
    load_goals, load_trajectories, write_goals, write_trajectories, Goal, GoalSet, Trajectory,
};
pub use error::EvalError;
pub use evaluate::{evaluate, to_json, EvalOptions, Evaluation, MethodReport};
pub use scenario::{build_scenario, Scenario, ScenarioOptions, SCENARIOS};
pub use sim_user::{Replay, SimUserConfig, SimulatedUser, UserInput, UserSample};

#[cfg(test)]
mod test_models;
