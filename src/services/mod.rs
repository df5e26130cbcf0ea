//! The imperative shell: iceoryx2 ports, wait strategies, latency budgets, shutdown.
//!
//! Thin by design: each service moves messages from its ports into a pure step
//! ([`infer_step::InferStep`], [`blend_step::BlendStep`], [`actuate::Arm`]) and the result
//! out again. The contract (messages, names, validation) lives in the `ipc_types` crate.

pub mod actuate;
pub mod bad_input;
pub mod blend;
pub mod blend_step;
pub mod cleanup;
pub mod clock;
pub mod config;
pub mod defaults;
pub mod goal_input;
pub mod hdr_log;
pub mod infer;
pub mod infer_step;
pub mod inject;
pub mod latency;
pub mod memory;
pub mod orchestrate;
pub mod ports;
pub mod predictor;
pub mod publish;
pub mod report;
pub mod ring;
pub mod scheduling;
pub mod shutdown;
pub mod sim_source;
pub mod source;
pub mod stuck_services;
pub mod wait;

pub use config::{PipelineConfig, WaitMode};

#[cfg(test)]
mod tests {
    #[test]
    fn max_goals_agree_across_layers() {
        assert_eq!(crate::intent::MAX_GOALS, ipc_types::MAX_GOALS);
    }
}
