//! The user-behaviour model: demonstrations in, a globally asymptotically stable dynamical
//! system ξ̇ = f̂(ξ) out (paper eq. 1-5; SEDS, Khansari-Zadeh & Billard, IEEE T-RO 2011).
//! Pure, deterministic computation; no IPC.

pub mod dtw;
mod error;
pub mod gmr;
pub mod model_file;
pub mod params;
pub mod rollout;

pub use dtw::{dtw_distance, DtwScratch};
pub use error::BehaviorError;
pub use gmr::{Gmr, MAX_COMPONENTS};
pub use model_file::{Model, Preprocessing, TrainingReport, MODEL_FORMAT, MODEL_VERSION};
pub use params::{Component, SedsParams};
pub use rollout::{GoalChange, Rollout, RolloutOptions};
