//! Resources left behind by crashed runs, and the check that a clean shutdown left none.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;

use super::Ipc;

/// iceoryx2 warns on stderr when no config file exists; its defaults are what we use.
pub fn quiet() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// What [`leftovers_of`] removed.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Removed {
    pub dead_nodes: Vec<String>,
    pub stuck_services: Vec<std::path::PathBuf>,
}

/// Removes what crashed processes of this pipeline left: the resources of dead nodes named
/// `prefix/…` and this prefix's services stuck in creation (see [`super::stuck_services`]).
/// Nothing of another prefix or another program is touched. Each removal is logged on
/// stderr with `role`, so a restart says what it cleaned.
pub fn leftovers_of(prefix: &str, role: &str) -> Removed {
    quiet();
    let start = format!("{prefix}/");
    let mut removed = Removed::default();
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state {
            let name = view
                .details()
                .as_ref()
                .map(|d| d.name().as_str().to_string());
            if let Some(name) = name.filter(|n| n.starts_with(&start)) {
                if view.try_remove_stale_resources().is_ok() {
                    removed.dead_nodes.push(name);
                }
            }
        }
        CallbackProgression::Continue
    });
    removed.stuck_services = super::stuck_services::remove_services_stuck_in_creation(prefix);
    for n in &removed.dead_nodes {
        eprintln!("{role}: removed the resources of dead node {n}");
    }
    for p in &removed.stuck_services {
        eprintln!(
            "{role}: removed service file {} (its creator died half-way)",
            p.display()
        );
    }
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
