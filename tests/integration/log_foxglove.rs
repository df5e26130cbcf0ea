//! `log --mcap` records the live view's Foxglove channels beside the ROS 2 ones, checked by
//! an independent reader: the Python `mcap` package with Google's `protobuf` decoding each
//! Foxglove message with the FileDescriptorSet the file carries
//! (`tests/peers/foxglove_mcap.py`). A real pipeline (`run --robot panda`) is recorded, so
//! the arm's links are in the scene too. Under CI a missing peer fails the test.

use crate::common;

use std::collections::HashMap;
use std::process::Command;
use std::time::Duration;

use common::*;
use serde_json::Value;

/// Frames per second asked of the recording.
const RATE: f64 = 20.0;
/// Seconds the pipeline runs.
const SECONDS: f64 = 5.0;
/// The Panda reaches at most this far from its base (0.316 + 0.384 m of upper arms, the
/// offsets and the 0.212 m of flange and tool, rounded up).
const REACH_M: f64 = 1.2;

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}")))
        .collect()
}

fn dist(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f64>()
        .sqrt()
}

/// The effective `[actuate]` of `run --robot panda --goals 3`: where actuate puts its arm.
fn arm_placement(prefix: &str) -> (Vec<f64>, f64) {
    let out = Command::new(EXE)
        .args(["run", "--robot", "panda", "--goals", "3", "--print-config"])
        .args(["--prefix", prefix])
        .output()
        .expect("run --print-config");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let doc: toml_edit::DocumentMut = text.parse().expect("the config is TOML");
    let actuate = &doc["actuate"];
    let centre: Vec<f64> = actuate["arm_centre"]
        .as_array()
        .expect("run sets arm_centre for the Panda in the simulated scene")
        .iter()
        .map(|v| v.as_float().expect("a number"))
        .collect();
    let yaw = actuate["arm_yaw"].as_float().expect("arm_yaw");
    (centre, yaw)
}

#[test]
fn a_recording_carries_the_live_view_s_channels() {
    let Some(python) = peers::python_with_mcap_protobuf() else {
        return;
    };
    let dir = tmp();
    let mcap = p(dir.path(), "run.mcap");
    let prefix = unique_prefix("log_foxglove");
    let (centre, yaw) = arm_placement(&prefix);
    let centre_arg = format!("{},{},{}", centre[0], centre[1], centre[2]);
    let yaw_arg = format!("--arm-yaw={yaw}");
    let mut log = Proc::start(
        "log",
        &[
            "--mcap",
            s(&mcap),
            "--prefix",
            &prefix,
            "--duration",
            "60",
            "--view-rate",
            &RATE.to_string(),
            "--arm-centre",
            &centre_arg,
            &yaw_arg,
        ],
    );
    // The recorder subscribes within ~50 ms; 500 ms is 10× that.
    std::thread::sleep(Duration::from_millis(500));
    let run = Command::new(EXE)
        .args(["run", "--json", "--prefix", &prefix, "--goals", "3"])
        .args(["--robot", "panda", "--duration", &SECONDS.to_string()])
        .output()
        .expect("run");
    let report = json_of(&run);
    log.signal(libc::SIGINT);
    let status = log.wait(Duration::from_secs(30));
    assert!(status.success(), "log failed: {status}");

    let got = common::python_json(&python, "tests/peers/foxglove_mcap.py", &[mcap.as_path()]);

    // The channels: the Foxglove ones with the live view's schemas, beside the ROS 2 ones.
    let channels = got["channels"].as_array().expect("channels");
    for (topic, encoding, schema, schema_encoding) in [
        ("/scene", "protobuf", "foxglove.SceneUpdate", "protobuf"),
        ("/field", "protobuf", "foxglove.SceneUpdate", "protobuf"),
        ("/log", "protobuf", "foxglove.Log", "protobuf"),
        ("/intent", "json", "shared_intent.IntentFrame", "jsonschema"),
        ("/stats", "json", "shared_intent.ViewStats", "jsonschema"),
        (
            "/shared_intent/hand_pose",
            "cdr",
            "geometry_msgs/msg/PoseStamped",
            "ros2msg",
        ),
        (
            "/shared_intent/command",
            "cdr",
            "geometry_msgs/msg/TwistStamped",
            "ros2msg",
        ),
    ] {
        let c = channels
            .iter()
            .find(|c| c["topic"] == topic)
            .unwrap_or_else(|| panic!("no channel {topic}: {channels:?}"));
        assert_eq!(c["message_encoding"], encoding, "{c}");
        assert_eq!(c["schema_name"], schema, "{c}");
        assert_eq!(c["schema_encoding"], schema_encoding, "{c}");
    }

    // Every scene frame decoded (the reader fails on one that does not); as many as the
    // frame rate gives over the run, in the pipeline's time.
    let scenes = got["scene"].as_array().expect("scene frames");
    assert_eq!(
        scenes.len() as u64,
        got["counts"]["/scene"].as_u64().unwrap_or(0),
        "every /scene message decoded"
    );
    let expected = RATE * SECONDS;
    assert!(
        (scenes.len() as f64 - expected).abs() <= 0.15 * expected,
        "{} scene frames over {SECONDS} s at {RATE}/s",
        scenes.len()
    );
    // Stamped with the pipeline's times: the frames are RATE apart in log time (the stamps
    // of the commands they were drawn at), not as fast as the recorder wrote them.
    let times: Vec<u64> = scenes
        .iter()
        .map(|f| f["log_time"].as_u64().expect("log time"))
        .collect();
    let span_s = (times[times.len() - 1] - times[0]) as f64 * 1e-9;
    assert!(
        (span_s - SECONDS).abs() < 0.5,
        "the frames span {span_s:.2} s of a {SECONDS} s run"
    );
    let ros_poses = got["counts"]["/shared_intent/hand_pose"]
        .as_u64()
        .unwrap_or(0);
    assert_eq!(
        ros_poses,
        report["poses_published"].as_u64().expect("poses_published"),
        "the ROS 2 channels are recorded as before"
    );

    // Each frame against the intent frame of the same stamp.
    let intents: HashMap<u64, &Value> = got["intent"]
        .as_array()
        .expect("intents")
        .iter()
        .map(|m| (m["log_time"].as_u64().expect("log time"), m))
        .collect();
    let (mut paired, mut strict, mut with_arm) = (0, 0, 0);
    for f in scenes {
        let goals = f["goals"].as_array().expect("goals");
        if goals.is_empty() {
            continue;
        }
        assert_eq!(goals.len(), 3, "one sphere per goal: {f}");
        assert!(goals.iter().all(|g| g["frame_id"] == "world"), "{f}");
        let t = f["log_time"].as_u64().expect("log time");
        if goals[0]["intent_seq"].is_null() {
            // Before the first intent: the frame has goals to draw but no posterior to plot.
            continue;
        }
        let intent = intents
            .get(&t)
            .unwrap_or_else(|| panic!("no /intent at the scene's stamp {t}"));
        assert_eq!(goals[0]["intent_seq"], intent["seq"], "{f} vs {intent}");
        let p = f64s(&intent["probabilities"]);
        assert_eq!(p.len(), 3, "{intent}");
        let sum: f64 = p.iter().sum();
        assert!(
            (sum - 1.0).abs() < 1e-6,
            "probabilities sum to {sum}: {intent}"
        );
        let best = intent["best_goal_id"]
            .as_u64()
            .unwrap_or_else(|| panic!("no best goal: {intent}"));
        let size = |g: &Value| g["size"].as_f64().expect("size");
        let best_size = goals
            .iter()
            .find(|g| g["id"] == best)
            .map(size)
            .unwrap_or_else(|| panic!("no sphere for goal {best}: {f}"));
        let others = goals
            .iter()
            .filter(|g| g["id"] != best)
            .map(size)
            .fold(f64::MIN, f64::max);
        assert!(
            best_size >= others - 1e-12,
            "goal {best} is the intent's best but its sphere ({best_size}) is not the largest ({others}): {f}"
        );
        paired += 1;
        strict += usize::from(best_size > others);

        // The arm: a line from its base through the joints to the end effector, which is
        // where the robot is (both from actuate, the line by forward kinematics placed from
        // the configuration, the robot as actuate reports it).
        if let (Some(arm), Some(robot)) = (f["arm"].as_array(), f["robot"].as_array()) {
            let pts: Vec<Vec<f64>> = arm.iter().map(f64s).collect();
            let robot = f64s(&Value::Array(robot.clone()));
            assert_eq!(pts.len(), 10, "base, 7 joints, flange, end effector: {f}");
            let base = &pts[0];
            for q in &pts {
                assert!(
                    dist(q, base) <= REACH_M,
                    "{q:?} is out of the arm's reach of {base:?}"
                );
            }
            let tip = &pts[pts.len() - 1];
            assert!(
                dist(tip, &robot) < 0.005,
                "the arm ends at {tip:?}, the robot is at {robot:?}"
            );
            with_arm += 1;
        }
    }
    assert!(paired as f64 >= 0.8 * expected, "{paired} frames paired");
    assert!(
        strict as f64 >= 0.5 * paired as f64,
        "{strict} of {paired} with a clear best"
    );
    assert!(
        with_arm as f64 >= 0.8 * paired as f64,
        "{with_arm} frames with the arm"
    );

    // The field once (one goal set), one arrow grid per goal.
    let field = got["field"].as_array().expect("field");
    assert_eq!(field.len(), 1, "{field:?}");
    let grids = field[0]["entities"].as_array().expect("entities");
    assert_eq!(grids.len(), 3, "{grids:?}");
    assert!(grids.iter().all(|g| g["arrows"].as_u64().unwrap_or(0) > 40));

    // Stats once a second of the run; the counts against the run's own.
    let stats = got["stats"].as_array().expect("stats");
    assert!(
        (SECONDS as usize - 1..=SECONDS as usize + 1).contains(&stats.len()),
        "{} stats messages over {SECONDS} s",
        stats.len()
    );
    let last = &stats[stats.len() - 1];
    let commands = last["commands"].as_u64().unwrap_or(0);
    let published = report["poses_published"].as_u64().unwrap_or(0);
    assert!(
        commands > 0 && commands <= published,
        "{commands} commands seen, {published} poses published: {last}"
    );
    let rate = last["command_rate_hz"].as_f64().unwrap_or(0.0);
    let run_rate = published as f64 / SECONDS;
    // The last stats are at most a second before the last command, and the recorder saw
    // every command the run's actuate received (it subscribed before the run started).
    let received = report["commands_received"].as_u64().unwrap_or(0);
    assert!(
        commands as f64 >= received as f64 - 1.5 * run_rate,
        "{commands} commands counted by the last stats, {received} received by actuate: {last}"
    );
    assert!(
        (rate - run_rate).abs() <= 0.2 * run_rate,
        "{rate} commands/s recorded, {run_rate} run: {last}"
    );
    assert!(
        last["latency_us"]["pose_to_command_sent"]["p99"]
            .as_f64()
            .is_some(),
        "{last}"
    );
    assert!(
        last.get("clients").is_none(),
        "a recording has no clients: {last}"
    );
    // The log: the goal set arrived.
    let logs = got["log"].as_array().expect("log lines");
    assert!(
        logs.iter().any(|l| l["message"]
            .as_str()
            .is_some_and(|m| m.contains("goal set"))),
        "{logs:?}"
    );
}
