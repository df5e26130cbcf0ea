//! A foreign process that creates the pipeline's topics first, on iceoryx2's defaults (a
//! subscriber buffer of 2, two publishers), must not stop the pipeline from running: the
//! services join the topics as they are and say so.

use crate::common;

use common::*;
use iceoryx2::prelude::*;
use ipc_types::{HandPose, Intent, ServiceNames, Topic};

#[test]
fn topics_created_by_a_foreign_process_on_defaults_are_joined() {
    let _pipeline = common::pipeline_lock();
    let prefix = unique_prefix("foreign_qos");
    let names = ServiceNames::new(&prefix).expect("prefix");
    let node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .expect("node");
    let open = |topic: Topic| names.of(topic).as_str().try_into().expect("service name");
    let intent_name: ServiceName = open(Topic::Intent);
    let _intents = node
        .service_builder(&intent_name)
        .publish_subscribe::<Intent>()
        .open_or_create()
        .expect("foreign intent topic");
    let pose_name: ServiceName = open(Topic::HandPose);
    let _pose_events = node
        .service_builder(&pose_name)
        .event()
        .open_or_create()
        .expect("foreign hand_pose event service");
    let _poses = node
        .service_builder(&pose_name)
        .publish_subscribe::<HandPose>()
        .open_or_create()
        .expect("foreign hand_pose topic");

    let out = std::process::Command::new(EXE)
        .args(["run", "--prefix", &prefix, "--duration", "1", "--json"])
        .output()
        .expect("start run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "run failed: {stderr}");
    assert!(
        stderr.contains("created by another process with smaller limits"),
        "no warning: {stderr}"
    );
    let report: serde_json::Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {stderr}"));
    assert!(
        report["commands_received"].as_u64().unwrap_or(0) > 0,
        "{report}"
    );
}
