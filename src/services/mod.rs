//! The stages of the pipeline and the supervision of `run`.
//!
//! Each service is a [`crate::runtime::Stage`] around a pure step
//! ([`infer_step::InferStep`], [`blend_step::BlendStep`], [`robot::Robot`]); the runner in
//! [`crate::runtime`] owns the loop, so no file here receives from a port. [`launch`] runs a
//! stage as a process on iceoryx2; [`orchestrate`] starts the four as `run`. The contract
//! (messages, names, validation) lives in the `ipc_types` crate.

pub mod actuate;
pub mod adaptation;
pub mod blend;
pub mod blend_step;
pub mod bridge;
pub mod bridge_config;
pub mod config;
pub mod defaults;
pub mod goal_input;
pub mod infer;
pub mod infer_step;
pub mod launch;
pub mod memory;
pub mod monitor;
pub mod obstacle_input;
pub mod operator_source;
pub mod orchestrate;
pub mod predictor;
pub mod publish;
pub mod pybullet_robot;
pub mod record;
#[cfg(feature = "zenoh")]
pub mod remote;
pub mod robot;
pub mod robot_report;
pub mod sim_source;
pub mod source;
pub mod study_pipeline;
pub mod supervisor;
#[cfg(feature = "view")]
pub mod view;

pub use config::{PipelineConfig, WaitMode};

#[cfg(test)]
mod tests {
    #[test]
    fn max_goals_agree_across_layers() {
        assert_eq!(crate::intent::MAX_GOALS, ipc_types::MAX_GOALS);
    }
}
