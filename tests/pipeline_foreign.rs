//! A foreign process that only knows docs/interfaces.md — the Python client over the official
//! iceoryx2 binding with ctypes structures — publishes hand poses and goals into the real
//! infer/blend/actuate services and reads the commands back. Needs SHARED_INTENT_PYTHON naming a
//! Python with `iceoryx2==0.10.0` (`.ci/run` installs one); fails under CI without it, skips
//! loudly elsewhere (tests/common/peers.rs).

mod common;

use std::process::Command;
use std::time::Duration;

use common::*;

#[test]
fn python_client_publishes_poses_and_reads_commands() {
    let Some(python) = peers::python_with_iceoryx2() else {
        return;
    };
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tmp();
    let model = p(dir.path(), "model.json");
    write_linear_model(&model);
    let prefix = unique_prefix("python");
    let common = ["--prefix", &prefix, "--rate", "100"];
    let actuate = Proc::start("actuate", &[&common[..], &["--quiet"]].concat());
    let blend = Proc::start("blend", &[&common[..], &["--quiet"]].concat());
    let infer = Proc::start(
        "infer",
        &[&common[..], &["--model", s(&model), "--quiet"]].concat(),
    );
    // The services are up and subscribed within ~50 ms here; the client counts a command for
    // each of its poses, so they must be listening first: 500 ms is 10× that.
    std::thread::sleep(Duration::from_millis(500));
    let out = Command::new(python)
        .arg(format!("{root}/examples/python/client.py"))
        .args([
            "--prefix", &prefix, "--count", "150", "--rate", "100", "--quiet",
        ])
        .output()
        .expect("python client");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "client failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap_or("")).expect("JSON summary");
    assert_eq!(summary["poses_sent"], 150);
    assert_eq!(summary["commands_for_our_poses"], 150, "{summary}");
    assert!(summary["assisted"].as_u64().unwrap_or(0) > 0, "{summary}");
    for s in [infer, blend, actuate] {
        assert!(s.stop().success());
    }
}
