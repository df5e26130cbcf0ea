//! A service whose creator was killed half-way (its static config written but never
//! finalized) must not block later runs: the pipeline removes it at start and creates the
//! service afresh, without manual cleanup.

use crate::common;

use std::path::PathBuf;
use std::time::{Duration, SystemTime};

use common::{brief_run, unique_prefix, Proc};

const SERVICE_DIR: &str = "/tmp/iceoryx2/services";

/// The static config file of the service named `name`, while some process holds it open.
fn static_config_of(name: &str) -> Option<(PathBuf, String)> {
    let needle = format!("service_name = \"{name}\"");
    std::fs::read_dir(SERVICE_DIR)
        .ok()?
        .flatten()
        .find_map(|e| {
            let text = std::fs::read_to_string(e.path()).ok()?;
            text.contains(&needle).then(|| (e.path(), text))
        })
}

#[test]
fn a_service_left_in_creation_is_recreated() {
    let prefix = unique_prefix("stuck");
    let service = format!("{prefix}/command");
    let actuate = Proc::start("actuate", &["--prefix", &prefix, "--quiet"]);
    let mut found = None;
    for _ in 0..200 {
        found = static_config_of(&service);
        if found.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(25));
    }
    let (path, text) = found.unwrap_or_else(|| panic!("no static config for {service}"));
    assert!(actuate.stop().success());
    assert!(
        static_config_of(&service).is_none(),
        "clean stop left {service}"
    );

    // What a creator killed before finalizing leaves: a writable file, no owner, no segments.
    std::fs::write(&path, text).expect("write stuck config");
    let file = std::fs::File::options()
        .write(true)
        .open(&path)
        .expect("open");
    file.set_modified(SystemTime::now() - Duration::from_secs(60))
        .expect("age the file");
    drop(file);

    brief_run(&prefix);
    assert!(
        static_config_of(&service).is_none(),
        "run left {service} behind"
    );
}
