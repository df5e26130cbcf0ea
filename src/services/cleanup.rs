//! Resources left behind by crashed runs, and the check that a clean shutdown left none.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use super::ports::Ipc;

/// iceoryx2 warns on stderr when no config file exists; its defaults are what we use.
pub fn quiet() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// Removes the shared memory and state of every node whose process died without cleaning up.
/// Returns how many were removed.
pub fn remove_dead_nodes() -> usize {
    quiet();
    let mut removed = 0;
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            if view.try_remove_stale_resources().is_ok() {
                removed += 1;
            }
        }
        CallbackProgression::Continue
    });
    removed
}

/// Nodes under `prefix/` whose process died and whose resources nobody has removed yet: what a
/// restarted service must clean before it joins (and a test checks it did).
pub fn dead_nodes(prefix: &str) -> Vec<String> {
    quiet();
    let start = format!("{prefix}/");
    let mut out = Vec::new();
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = &state {
            if let Some(d) = view.details() {
                let name = d.name().as_str();
                if name.starts_with(&start) {
                    out.push(name.to_string());
                }
            }
        }
        CallbackProgression::Continue
    });
    out
}

/// Nodes (alive or dead) and services whose names start with `prefix/`: what a pipeline
/// with that prefix still holds. Both are zero after a clean shutdown.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Remaining {
    pub nodes: Vec<String>,
    pub services: Vec<String>,
}

impl Remaining {
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty() && self.services.is_empty()
    }
}

pub fn remaining(prefix: &str) -> Remaining {
    quiet();
    let start = format!("{prefix}/");
    let mut out = Remaining::default();
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        let details = match &state {
            NodeState::Alive(v) => v.details().clone(),
            NodeState::Dead(v) => v.details().clone(),
            _ => None,
        };
        if let Some(d) = details {
            let name = d.name().as_str().to_string();
            if name.starts_with(&start) {
                out.nodes.push(name);
            }
        }
        CallbackProgression::Continue
    });
    let _ = Ipc::list(Config::global_config(), |details| {
        let name = details.static_details.name().as_str().to_string();
        if name.starts_with(&start) {
            out.services.push(name);
        }
        CallbackProgression::Continue
    });
    out
}
