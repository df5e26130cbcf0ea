//! The user-behaviour model: demonstrations in, a globally asymptotically stable dynamical
//! system ξ̇ = f̂(ξ) out (paper eq. 1-5; SEDS, Khansari-Zadeh & Billard, IEEE T-RO 2011).
//! Pure, deterministic computation; no IPC.

pub mod adapt;
pub mod demos;
pub mod dtw;
pub mod dtw_bound;
mod error;
pub mod gmm;
pub mod gmr;
pub mod kmeans;
pub mod lanes;
pub mod lbfgs;
pub mod learn;
mod linalg;
pub mod lpv;
mod lpv_refine;
mod lpv_tuning;
pub mod metrics;
pub mod model_file;
pub mod params;
pub mod preprocess;
pub mod rollout;
pub mod seds;
pub mod seds_import;
pub mod simd;

pub use demos::{load_demos, parse_demos, write_demos, DemoSet, Demonstration};
pub use dtw::{dtw_distance, dtw_distance_lanes, DtwLanesScratch, DtwScratch};
pub use dtw_bound::dtw_lower_bounds_lanes;
pub use error::{BehaviorError, LearnConfigError};
pub use gmr::Gmr;
pub use lanes::{Lanes, LANES};
pub use learn::{
    learn, learn_tuned, ComponentChoice, LearnOptions, LearnProgress, LearnStage, Objective,
    DEFAULT_MAX_COMPONENTS,
};
pub use lpv::{learn_lpv, LpvTuning};
pub use metrics::{GridCheck, ModelMetrics};
pub use model_file::{Learner, Model, TrainingReport, MODEL_FORMAT, MODEL_VERSION};
pub use params::{Component, SedsParams, MAX_COMPONENTS};
pub use preprocess::Preprocessing;
pub use rollout::{GoalChange, Rollout, RolloutOptions};
pub use seds::SedsTuning;
