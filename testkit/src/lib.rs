//! Test support for shared-intent: tools that play foreign or hostile processes against a
//! running pipeline. Kept out of the product library, which ships no fault injector; the
//! `shared-intent-inject` binary runs [`inject`] from the command line.

pub mod alloc_count;
pub mod fault_proxy;
pub mod inject;
pub mod pipeline_lock;
pub mod pybullet;
pub mod pybullet_pipeline;
pub mod reaches;
