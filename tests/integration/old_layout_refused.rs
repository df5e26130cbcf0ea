//! A peer written to the first contract (16 goals: `shared_intent::GoalSet`, 464 bytes) is
//! refused, never misread, whichever side opens the topic first: the goal set and the
//! intent name their capacity in their type name (`shared_intent::GoalSet[128]`), which
//! iceoryx2 compares with size and alignment when a port opens. The old peer is the official
//! iceoryx2 Python binding with the old ctypes struct (`tests/peers/sixteen_goal_client.py`).
//! Needs SHARED_INTENT_PYTHON naming a Python with `iceoryx2==0.10.0` (`.ci/run` installs
//! one); fails under CI without it, skips loudly elsewhere (tests/integration/common/peers.rs).

use crate::common;

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

use common::*;

fn script() -> String {
    format!(
        "{}/tests/peers/sixteen_goal_client.py",
        env!("CARGO_MANIFEST_DIR")
    )
}

#[test]
fn a_sixteen_goal_peer_joining_the_pipeline_is_refused() {
    let Some(python) = peers::python_with_iceoryx2() else {
        return;
    };
    let prefix = unique_prefix("old_layout_join");
    // infer creates PREFIX/goals with the 128-goal layout.
    let infer = Proc::start("infer", &["--prefix", &prefix, "--quiet"]);
    std::thread::sleep(Duration::from_millis(800));
    let out = Command::new(&python)
        .args([&script(), "--prefix", &prefix, "open"])
        .output()
        .unwrap_or_else(|e| panic!("cannot start {python}: {e}"));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "the old layout was not refused: {stdout}\n{stderr}"
    );
    let verdict: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("no JSON verdict ({e}): {stdout}\n{stderr}"));
    assert_eq!(verdict["refused"], true, "{verdict}");
    // What the binding raises: the type check, not some other failure.
    let error = verdict["error"].as_str().unwrap_or_default();
    assert!(error.contains("IncompatibleTypes"), "{error}");
    assert!(infer.stop().success(), "infer did not stop cleanly");
}

#[test]
fn the_pipeline_refuses_a_topic_a_sixteen_goal_peer_created_naming_the_layout() {
    let Some(python) = peers::python_with_iceoryx2() else {
        return;
    };
    let prefix = unique_prefix("old_layout_hold");
    let mut peer = Command::new(&python)
        .args([&script(), "--prefix", &prefix, "hold", "--seconds", "30"])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {python}: {e}"));
    let mut line = String::new();
    if let Some(out) = peer.stdout.take() {
        let _ = BufReader::new(out).read_line(&mut line);
    }
    assert_eq!(
        line.trim(),
        "holding",
        "the old peer did not create its topic"
    );
    let mut peer = Proc::adopt("sixteen-goal peer", peer);
    let out = Command::new(EXE)
        .args(["infer", "--prefix", &prefix, "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start infer: {e}"));
    let mut infer = Proc::adopt("infer", out);
    let status = infer.wait(Duration::from_secs(20));
    let mut stderr = String::new();
    if let Some(mut e) = infer.child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut stderr);
    }
    assert!(
        !status.success(),
        "infer joined the 16-goal topic: {stderr}"
    );
    for needed in [
        &format!("{prefix}/goals") as &str,
        "another payload layout",
        "shared_intent::GoalSet[128]",
        "3600 bytes",
        "16 goals",
    ] {
        assert!(stderr.contains(needed), "no {needed:?} in: {stderr}");
    }
    peer.signal(libc::SIGTERM);
    let _ = peer.wait(Duration::from_secs(10));
}
