//! `monitor` against a real running pipeline, and without one.

use crate::common;

use std::process::Command;
use std::time::Duration;

use common::*;

#[test]
fn monitor_shows_a_running_pipeline() {
    let _pipeline = common::pipeline_lock();
    let dir = tmp();
    let model = p(dir.path(), "model.json");
    write_linear_model(&model);
    let prefix = unique_prefix("monitor");
    let mut run = Proc::start(
        "run",
        &["--prefix", &prefix, "--duration", "8", "--model", s(&model)],
    );
    let once = Command::new(EXE)
        .args(["monitor", "--once", "--duration", "20", "--width", "100"])
        .args(["--prefix", &prefix])
        .output()
        .unwrap();
    // A timed session ends by itself and prints its last frame with the message rate.
    let timed = Command::new(EXE)
        .args(["monitor", "--duration", "1.5", "--prefix", &prefix])
        .output()
        .unwrap();
    // The pipeline ends by itself before anything is judged, so a failure leaves no
    // processes behind.
    let run_status = run.wait(Duration::from_secs(30));

    let out = String::from_utf8_lossy(&once.stdout);
    assert!(
        once.status.success(),
        "{}",
        String::from_utf8_lossy(&once.stderr)
    );
    assert!(out.contains(&format!("prefix {prefix}")), "{out}");
    // One bar per goal of the default two-goal scene, the confidence, α and latencies.
    let bars = out
        .lines()
        .filter(|l| l.contains("··") || l.contains('█'))
        .count();
    assert_eq!(bars, 2, "{out}");
    assert!(
        out.contains("(-0.200, 0.000, 0.100)"),
        "goal positions from PREFIX/goals: {out}"
    );
    assert!(out.contains("confidence") && out.contains("α "), "{out}");
    let lat = out
        .lines()
        .find(|l| l.contains("pose → command sent"))
        .unwrap();
    assert!(!lat.contains("no samples"), "{out}");

    assert!(
        timed.status.success(),
        "{}",
        String::from_utf8_lossy(&timed.stderr)
    );
    let out = String::from_utf8_lossy(&timed.stdout);
    assert!(out.contains("intents") && out.contains("/s)"), "{out}");
    assert!(run_status.success());
}

#[test]
fn monitor_without_a_pipeline() {
    let prefix = unique_prefix("monitor_none");
    let o = Command::new(EXE)
        .args(["monitor", "--duration", "0.5", "--prefix", &prefix])
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout)
        .contains(&format!("waiting for intents on {prefix}/intent")));
    let o = Command::new(EXE)
        .args([
            "monitor",
            "--once",
            "--duration",
            "0.5",
            "--prefix",
            &prefix,
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("is a pipeline with prefix"));
}
