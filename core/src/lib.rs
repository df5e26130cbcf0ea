//! shared-intent-core: the pure layers of shared-intent.
//!
//! [`behavior`] learns and evaluates the user-behaviour model (SEDS, GMR f̂), [`intent`]
//! infers the goal the user is heading for (SDD, SPD and baselines), [`assist`] plans
//! p_T and blends it into the user's command; [`table`] is the one CSV reader, with
//! file/line/column errors, that the demonstration loader and the evaluation's loaders share. Everything here is deterministic
//! computation without a process or a clock, so a Rust user can embed the predictor in
//! their own node; the `shared-intent` application crate adds the iceoryx2 pipeline,
//! the CLI and the plots on top.
//!
//! # Example
//!
//! Load a model (here the one this crate ships, learned from the default scene's
//! demonstrations, in metres), give the predictor the candidate goals, push what the user's
//! hand does, and read the posterior over the goals and the planned velocity p_T:
//!
//! ```
//! use std::path::Path;
//! use std::sync::Arc;
//!
//! use glam::DVec3;
//! use shared_intent_core::assist::{plan, AssistConfig};
//! use shared_intent_core::behavior::Model;
//! use shared_intent_core::intent::{build_predictor, Method, Observation, Posterior,
//!     PredictorConfig, Window};
//!
//! let model = Model::from_json(shared_intent_core::DEFAULT_MODEL_JSON, Path::new("model.json"))?;
//! let gmr = Arc::new(model.gmr().clone());
//!
//! // Settings are checked before anything is built.
//! let config = PredictorConfig::default();
//! config.validate()?;
//! let mut predictor = build_predictor(Method::Sdd, &config, gmr.clone());
//! let goals = [DVec3::new(0.2, 0.0, 0.1), DVec3::new(-0.2, 0.0, 0.1)];
//! predictor.set_goals(&goals);
//!
//! // A user who approaches the first goal the way the model says this user does.
//! let mut window = Window::try_new(config.window)?;
//! let mut posterior = Posterior::default();
//! let (dt, mut position) = (0.02, DVec3::new(0.0, -0.25, 0.0));
//! for seq in 0..30 {
//!     let velocity = gmr.velocity_towards(position, goals[0]);
//!     window.push(Observation { seq, time: seq as f64 * dt, position, velocity });
//!     predictor.step(&window, &mut posterior); // allocation-free
//!     position += velocity * dt;
//! }
//! assert_eq!(posterior.best, Some(0));
//! assert!(posterior.probabilities[0] > posterior.probabilities[1]);
//! assert!((0.0..=1.0).contains(&posterior.confidence));
//!
//! // The assistance: p_T = f̂(ξ_T − P_G*), bounded by the speed limit.
//! let assist = AssistConfig::default();
//! let p_t = plan(&gmr, position, goals[0], &assist);
//! assert!(p_t.is_finite() && p_t.length() <= assist.speed_limit);
//! assert!(p_t.dot(goals[0] - position) > 0.0, "p_T heads for the goal");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod arm;
pub mod assist;
pub mod behavior;
pub mod intent;
pub mod table;

/// A small model file this crate ships (5 components, 3-D, metres; learned from the
/// `shared-intent` default scene's demonstrations), so that the example above and a first
/// embedding need no file of their own. Load it with [`behavior::Model::from_json`].
pub const DEFAULT_MODEL_JSON: &str = include_str!("../data/model.json");
