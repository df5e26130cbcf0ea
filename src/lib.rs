//! shared-intent: shared-control teleoperation with user-behaviour-aware intent inference.
//!
//! Layers, each depending only on those above it: [`behavior`] (the learned dynamical
//! system), [`intent`] (goal predictors), [`assist`] (planner and blend), [`eval`] (offline
//! evaluation), [`services`] (the iceoryx2 shell), [`cli`].
//!
//! Two modules beyond the architecture's table, both pure: [`plot`] renders pictures
//! (model fields, latency curves) for the cli and eval layers, kept apart so that the
//! plotting dependency stays out of the computational layers; [`workflow`] holds the logic of
//! `record` and `monitor` (segmenting poses into demonstrations, the monitor's text frame)
//! so it is testable without IPC, while the cli files own their iceoryx2 ports.

pub mod assist;
pub mod behavior;
pub mod cli;
pub mod eval;
pub mod intent;
pub mod plot;
pub mod runtime;
pub mod services;
pub mod workflow;
