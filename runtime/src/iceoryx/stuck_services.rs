//! Services whose creator died half-way through creating them.
//!
//! iceoryx2 writes a service's static config file, sets up the rest, and only then marks the
//! file finalized (read-only). A creator killed in between (`kill -9`, or a sibling's failure
//! making `run` stop everyone) leaves a writable file that belongs to no node, so
//! `try_cleanup_dead_nodes` never removes it and every later open fails with
//! `HangsInCreation`, forever: a restart would need manual cleanup. A creation takes
//! milliseconds; a file still unfinalized long after the configured creation timeout has no
//! live creator, and removing it lets the next open create the service afresh.

use std::os::unix::fs::PermissionsExt;
use std::path::PathBuf;
use std::time::{Duration, SystemTime};

use iceoryx2::prelude::*;

/// How much older than iceoryx2's creation timeout an unfinalized file must be before it
/// counts as abandoned.
const GRACE: Duration = Duration::from_secs(2);

/// Removes abandoned static service files of services named `prefix/…`; returns the paths
/// removed. A static config file names its service in its text, which is how a file of
/// another pipeline or program is told apart and left alone.
pub fn remove_services_stuck_in_creation(prefix: &str) -> Vec<PathBuf> {
    let ours = format!("{prefix}/");
    let config = Config::global_config();
    let global = &config.global;
    let dir = PathBuf::from(global.service_dir().to_string());
    let prefix = global.prefix.to_string();
    let suffix = global.service.static_config_storage_suffix.to_string();
    let max_age = global.creation_timeout + GRACE;
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Vec::new();
    };
    let now = SystemTime::now();
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !(name.starts_with(&prefix) && name.ends_with(&suffix)) {
            continue;
        }
        let Ok(meta) = entry.metadata() else { continue };
        let unfinalized = meta.permissions().mode() & 0o200 != 0;
        let age = meta
            .modified()
            .ok()
            .and_then(|m| now.duration_since(m).ok())
            .unwrap_or_default();
        if !(unfinalized && age > max_age) {
            continue;
        }
        let names_ours = std::fs::read(entry.path())
            .map(|b| String::from_utf8_lossy(&b).contains(&ours))
            .unwrap_or(false);
        if names_ours && std::fs::remove_file(entry.path()).is_ok() {
            removed.push(entry.path());
        }
    }
    removed
}
