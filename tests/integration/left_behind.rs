//! The check every pipeline test ends with, "nothing left behind", must be able to fail: it
//! sees the nodes and services of a live pipeline, sees them gone once they are dropped, and
//! reports an error (rather than "nothing") when iceoryx2's lists cannot be read.

use crate::common;

use common::*;
use iceoryx2::prelude::*;
use ipc_types::{HandPose, ServiceNames, Topic};

#[test]
fn a_live_node_and_service_are_seen_and_gone_after_drop() {
    let prefix = unique_prefix("left_behind");
    assert_eq!(left_behind(&prefix), Vec::<String>::new());
    let names = ServiceNames::new(&prefix).expect("prefix");
    let node_name: NodeName = format!("{prefix}/probe")
        .as_str()
        .try_into()
        .expect("node name");
    let node = NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .expect("node");
    let service_name: ServiceName = names
        .of(Topic::HandPose)
        .as_str()
        .try_into()
        .expect("service name");
    let service = node
        .service_builder(&service_name)
        .publish_subscribe::<HandPose>()
        .open_or_create()
        .expect("service");
    let seen = left_behind(&prefix);
    assert!(
        seen.iter().any(|s| s.starts_with("node ")),
        "the live node was not seen: {seen:?}"
    );
    assert!(
        seen.iter().any(|s| s.starts_with("service ")),
        "the live service was not seen: {seen:?}"
    );
    drop(service);
    drop(node);
    assert_eq!(left_behind(&prefix), Vec::<String>::new());
}

#[test]
fn an_unreadable_list_is_an_error_not_an_empty_list() {
    // A root path that is a regular file: neither the node nor the service list can be read.
    set_log_level_from_env_or(LogLevel::Error);
    let file = tempfile::NamedTempFile::new().expect("temp file");
    let mut config = Config::global_config().clone();
    let root = file.path().to_str().expect("utf-8").to_string() + "/";
    config
        .global
        .set_root_path(&Path::new(root.as_bytes()).expect("iceoryx2 path"));
    let listed = left_behind_in(&config, "anything");
    assert!(
        listed.is_err(),
        "listing under a file succeeded: {listed:?}"
    );
}
