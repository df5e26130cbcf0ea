//! shared-intent-core: the pure layers of shared-intent.
//!
//! [`behavior`] learns and evaluates the user-behaviour model (SEDS, GMR f̂), [`intent`]
//! infers the goal the user is heading for (SDD, SPD and baselines), [`assist`] plans
//! p_T and blends it into the user's command; [`table`] is the one CSV reader, with
//! file/line/column errors, that the demonstration loader and the evaluation's loaders share. Everything here is deterministic
//! computation without a process or a clock, so a Rust user can embed the predictor in
//! their own node; the `shared-intent` application crate adds the iceoryx2 pipeline,
//! the CLI and the plots on top.

pub mod assist;
pub mod behavior;
pub mod intent;
pub mod table;
