//! The application's integration tests, one module per area, in one test binary.
//!
//! One binary because each test binary links the whole application (iceoryx2, DDS, Zenoh):
//! 51 of them made linking most of a release build of the tests. The modules still run as
//! they did apart: a test that starts services holds the pipeline lock ([`common`]), and
//! the counting allocator below counts only a thread that asks ([`allocations_in`]), so the
//! allocation tests share the binary with everything else.
//!
//! Run one area with `cargo test --release --all-features --test integration AREA::`.
//!
//! [`allocations_in`]: shared_intent_testkit::alloc_count::allocations_in

use shared_intent_testkit::alloc_count::ThreadCounting;

#[global_allocator]
static GLOBAL: ThreadCounting = ThreadCounting;

mod behavior_cli;
mod behavior_demos;
mod behavior_gmr;
mod behavior_learn;
mod behavior_model_file;
mod c_header;
mod common;
mod eval_cli;
mod eval_default_scene;
mod eval_lasa;
mod eval_scenarios;
mod fault_kill;
mod hardening_goals;
mod hardening_pose;
mod hardening_rogue;
mod hardening_seq;
mod import_seds;
mod infer_restart_foreign_goals;
mod intent_alloc;
mod intent_props;
mod isolation;
mod lasa_shared;
mod left_behind;
#[cfg(all(feature = "ros2", feature = "view"))]
mod log_foxglove;
mod lpv;
mod metrics_hand;
mod monitor_cli;
mod old_layout_refused;
mod pipeline_adapt;
mod pipeline_alloc;
mod pipeline_default;
mod pipeline_degradation;
mod pipeline_foreign;
mod pipeline_foreign_qos;
mod pipeline_lock;
mod pipeline_run;
mod pipeline_stuck_service;
mod plot_cli;
mod pybullet_panda;
mod readme_commands;
mod record_workflow;
mod reference_numpy;
mod reliability_files;
mod reliability_props;
mod ros2;
mod scheduling_fallback;
mod study_alloc;
mod study_cli;
mod study_pipeline;
mod study_record;
#[cfg(feature = "view")]
mod view_foxglove;
#[cfg(feature = "zenoh")]
mod zenoh;
