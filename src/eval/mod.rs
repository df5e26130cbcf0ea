//! Offline evaluation of goal predictors: scenarios, simulated users, metrics, plots. Never IPC.

pub mod data;
mod error;
pub mod evaluate;
pub mod hindsight;
pub mod lasa;
pub mod metrics;
pub mod model_fit;
pub mod operator;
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
