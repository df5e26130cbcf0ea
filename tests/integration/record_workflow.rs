//! The documented workflow end to end with the simulated user as the device: `publish`
//! (a series of approaches to changing goals) → `record` → `learn` → `model-check` gives a
//! stable model → `run --model` with it.

use crate::common;

use std::process::{Command, Stdio};
use std::time::Duration;

use common::*;

#[test]
fn publish_record_learn_check_run() {
    let _pipeline = common::pipeline_lock();
    let dir = tmp();
    let prefix = unique_prefix("record");
    let demos = p(dir.path(), "demos.csv");
    // The simulated user turns back at the goal without pausing: every stop ends a segment
    // and returns (which end at a cube, not a goal) are dropped by the goal radius.
    let mut record = Proc::start(
        "record",
        &[
            "--out",
            s(&demos),
            "--prefix",
            &prefix,
            "--rest-time",
            "0",
            "--rest-speed",
            "0.04",
            "--demos",
            "4",
            "--duration",
            "60",
        ],
    );
    // record subscribes within ~50 ms here; 500 ms (10×) before the device starts.
    std::thread::sleep(Duration::from_millis(500));
    let publish = Proc::start(
        "publish",
        &["--prefix", &prefix, "--duration", "55", "--quiet"],
    );
    let status = record.wait(Duration::from_secs(70));
    assert!(status.success(), "record failed: {status}");
    publish.stop();

    let text = std::fs::read_to_string(&demos).expect("record wrote the demonstrations");
    assert!(
        text.starts_with("demo,t,x,y,z,vx,vy,vz"),
        "{}",
        &text[..text.len().min(80)]
    );
    let set = shared_intent::behavior::load_demos(&demos).expect("learn can read them");
    assert_eq!(set.dim, 3);
    assert_eq!(set.demos.len(), 4);
    for d in &set.demos {
        assert!(d.len() >= 30, "demo {} has {} samples", d.index, d.len());
        // Each ends near one of the two bins of the default scene.
        let end = d.positions.last().unwrap();
        let near = [[0.2, 0.0, 0.1], [-0.2, 0.0, 0.1]]
            .iter()
            .map(|g| end.distance(glam::DVec3::from_array(*g)))
            .fold(f64::INFINITY, f64::min);
        assert!(near < 0.05, "demo {} ends {near} m from a bin", d.index);
    }

    let model = p(dir.path(), "model.json");
    let o = Command::new(EXE)
        .args([
            "learn",
            "--unit",
            "m",
            "--k-max",
            "4",
            "--demos",
            s(&demos),
            "--out",
            s(&model),
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "learn: {}",
        String::from_utf8_lossy(&o.stderr)
    );

    let o = Command::new(EXE)
        .args([
            "model-check",
            "--json",
            "--model",
            s(&model),
            "--demos",
            s(&demos),
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "model-check: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let check: serde_json::Value = serde_json::from_slice(&o.stdout).expect("model-check --json");
    let text = check.to_string();
    let eig = check
        .pointer("/max_sym_eig")
        .or_else(|| check.pointer("/metrics/max_sym_eig"))
        .and_then(|v| v.as_f64())
        .unwrap_or_else(|| panic!("no max_sym_eig in {text}"));
    assert!(eig < 0.0, "unstable model: {text}");

    let run_prefix = unique_prefix("record_run");
    let o = Command::new(EXE)
        .args([
            "run",
            "--json",
            "--duration",
            "3",
            "--prefix",
            &run_prefix,
            "--model",
            s(&model),
        ])
        .stderr(Stdio::inherit())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "run --model with the recorded model failed"
    );
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("run --json");
    assert!(
        summary["commands_received"].as_u64().unwrap_or(0) > 50,
        "{summary}"
    );
    assert_eq!(summary["lost"].as_u64(), Some(0), "{summary}");
}

#[test]
fn record_without_a_device_says_so() {
    let dir = tmp();
    let prefix = unique_prefix("record_none");
    let out = p(dir.path(), "none.csv");
    let o = Command::new(EXE)
        .args([
            "record",
            "--out",
            s(&out),
            "--prefix",
            &prefix,
            "--duration",
            "0.5",
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("no demonstration recorded") && e.contains("0 poses"),
        "{e}"
    );
    assert!(
        !out.exists(),
        "nothing may be written without demonstrations"
    );

    let o = Command::new(EXE)
        .args(["record", "--out", s(&out), "--rest-radius", "0"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("rest radius"));
}

#[test]
fn record_refuses_repeated_and_backward_poses() {
    let _pipeline = common::pipeline_lock();
    for (case, says) in [
        ("seq-repeat", "repeats the last one"),
        ("seq-backwards", "is older than the last one"),
    ] {
        let dir = tmp();
        let prefix = unique_prefix("record_seq");
        let out = p(dir.path(), "seq.csv");
        let record = Command::new(EXE)
            .args(["record", "--out", s(&out), "--prefix", &prefix])
            .args(["--duration", "3"])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // record subscribes within ~50 ms here; inject does not wait for readers (--wait 0),
        // so record must be listening first: 300 ms is 6× that.
        std::thread::sleep(Duration::from_millis(300));
        let inject = Command::new(inject_exe())
            .args(["--prefix", &prefix, "--case", case, "--wait", "0"])
            .output()
            .unwrap();
        assert!(inject.status.success(), "{case}: inject failed");
        let o = record.wait_with_output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("invalid poses ignored") && e.contains(says),
            "{case}: {e}"
        );
    }
}
