//! `shared-intent run` on its embedded defaults: the default model, the two-bins scene, the
//! simulated user changing its mind, 50 Hz. It finishes by itself and the prediction follows.

use crate::common;

use std::process::Command;

use common::*;

#[test]
fn default_run_follows_the_change_of_mind() {
    let _pipeline = common::pipeline_lock();
    let prefix = unique_prefix("default");
    let out = Command::new(EXE)
        .args(["run", "--json", "--duration", "6", "--prefix", &prefix])
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    assert_eq!(j["poses_published"], 300);
    assert_eq!(j["commands_received"], 300);
    assert_eq!(j["lost"], 0);
    assert_eq!(j["out_of_order"], 0);
    assert_eq!(j["rate_hz"], 50.0);
    let p = &j["prediction"];
    let switches = p["switches"].as_array().expect("switches");
    assert!(!switches.is_empty(), "the user changed its mind: {p}");
    assert!(
        switches[0]["followed_at_seq"].as_u64().is_some(),
        "the prediction followed the first change of mind: {p}"
    );
    assert!(p["accuracy"].as_f64().unwrap_or(0.0) > 0.6, "{p}");
    let left = left_behind(&prefix);
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn services_refuse_bad_configuration_with_a_clear_error() {
    let dir = tmp();
    let cfg = p(dir.path(), "bad.toml");
    std::fs::write(&cfg, "rate_hz = 50.0\n[wait]\nmode = \"sleepy\"\n").expect("write");
    for role in ["run", "publish", "infer", "blend", "actuate"] {
        let out = Command::new(EXE)
            .args([role, "--config", s(&cfg)])
            .output()
            .expect("start");
        assert!(!out.status.success(), "{role} accepted a bad config");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains("bad.toml") && err.contains("line 3"),
            "{role}: {err}"
        );
    }
    let out = Command::new(EXE)
        .args(["infer", "--method", "psychic"])
        .output()
        .expect("start");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("psychic"));
    let out = Command::new(EXE)
        .args(["publish", "--csv", "/nonexistent/poses.csv"])
        .output()
        .expect("start");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/poses.csv"));
}
