//! Goal prediction: which of the candidate goals Ω is the user heading for, from the latest N
//! observations (paper eq. 6-10) or, for the baselines, from the current point or the whole
//! path. Pure; a step allocates nothing once a predictor is built and its goals are set.

pub mod amnesic;
pub mod config;
mod error;
pub mod fusion;
mod goal_slots;
pub mod likelihood;
pub mod memory_based;
pub mod method;
mod mirror;
pub mod posterior;
mod registry;
pub mod sdd;
pub mod spd;
mod vmf;
pub mod window;

use glam::DVec3;

pub use config::{
    LikelihoodConfig, MemoryConfig, MemoryCost, PredictorConfig, SddConfig, SpdConfig,
};
pub use error::IntentError;
pub use method::{Method, DEFAULT_METHOD};
pub use registry::build_predictor;
pub use window::{Observation, Window};

/// Most goals a scene may hold. Equal to `ipc_types::MAX_GOALS`, which this crate cannot
/// see (the contract pulls in iceoryx2); the application crate asserts the two agree.
pub const MAX_GOALS: usize = 128;

/// A posterior over the goals, with the costs it came from and the confidence of eq. 10.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Posterior {
    /// Number of goals; entries past it are zero.
    pub count: usize,
    /// P(G | ζ) per goal, summing to one over `count`.
    pub probabilities: [f64; MAX_GOALS],
    /// The cost C_G each probability was derived from (method-specific units).
    pub costs: [f64; MAX_GOALS],
    /// Index of the most probable goal, `None` when there is nothing to predict yet.
    pub best: Option<usize>,
    /// c(G*) = P(G*) − max_{G≠G*} P(G) (eq. 10), in [0, 1].
    pub confidence: f64,
}

impl Default for Posterior {
    fn default() -> Self {
        Self {
            count: 0,
            probabilities: [0.0; MAX_GOALS],
            costs: [0.0; MAX_GOALS],
            best: None,
            confidence: 0.0,
        }
    }
}

/// The one interface every goal predictor implements; adding a predictor is its file, its
/// `mod` line and one line of the registry (`registry.rs`; docs/adding-a-predictor.md).
pub trait GoalPredictor: Send {
    /// Stable short name used in configs, CLIs and reports ("sdd", "spd", "amnesic", "memory").
    fn name(&self) -> &'static str;

    /// Sets the candidate goals (at most [`MAX_GOALS`]); may allocate, and resets memory.
    fn set_goals(&mut self, goals: &[DVec3]);

    /// Forgets everything about the current trajectory (a new approach begins).
    fn reset(&mut self);

    /// Called once per new observation, after it was pushed to `window`; writes the posterior.
    /// Must not allocate.
    fn step(&mut self, window: &Window, out: &mut Posterior);

    /// Scores the goals against the model's field modulated round `obstacles`
    /// ([`crate::assist::Obstacles::modulate`], the field the planner follows): people walk
    /// round obstacles too, and a reach curving round one should not count against its goal.
    /// Resets memory. Predictors that do not read the field (amnesic, memory) ignore it.
    fn set_obstacles(&mut self, obstacles: &crate::assist::Obstacles) {
        let _ = obstacles;
    }
}
