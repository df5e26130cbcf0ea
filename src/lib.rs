//! shared-intent: shared-control teleoperation with user-behaviour-aware intent inference.
//!
//! Layers, each depending only on those above it: [`behavior`] (the learned dynamical
//! system), [`intent`] (goal predictors), [`assist`] (planner and blend), [`eval`] (offline
//! evaluation), [`services`] (the iceoryx2 shell), [`cli`].

pub mod assist;
pub mod behavior;
pub mod cli;
pub mod eval;
pub mod intent;
pub mod plot;
pub mod services;
pub mod workflow;
