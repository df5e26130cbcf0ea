//! The ROS 2 bridge against an independent ROS 2 peer: the real infer/blend/actuate services
//! on iceoryx2, `shared-intent ros2` on DDS, and Cyclone DDS from Python
//! (`examples/ros2/cyclone_peer.py`, the DDS of rmw_cyclonedds_cpp, ROS types as IDL structs
//! under their DDS names). No ROS install, no mocks. Needs SHARED_INTENT_PYTHON naming a
//! Python with `cyclonedds==11.0.1` (`.ci/run` installs one); fails under CI without it,
//! skips loudly elsewhere (tests/integration/common/peers.rs).
//!
//! Each test runs on its own DDS domain (and iceoryx2 prefix), so the two never see each
//! other's topics even if run side by side.
#![cfg(feature = "ros2")]

use crate::common;

use std::path::Path;
use std::process::Command;

use common::*;

/// The services of the pipeline without a publisher: the bridge is the input device.
fn pipeline(prefix: &str, model: &Path, rate: &str) -> Vec<Proc> {
    pipeline_reporting(prefix, model, rate, None)
}

/// As [`pipeline`], infer writing its report to `infer_report` when given (what it skipped,
/// for the tests that count intents: it answers the newest pose of an overrun by design).
fn pipeline_reporting(
    prefix: &str,
    model: &Path,
    rate: &str,
    infer_report: Option<&Path>,
) -> Vec<Proc> {
    let common = ["--prefix", prefix, "--rate", rate, "--quiet"];
    let mut infer = [&common[..], &["--model", s(model)]].concat();
    if let Some(r) = infer_report {
        infer.extend(["--report", s(r)]);
    }
    vec![
        Proc::start("actuate", &common),
        Proc::start("blend", &common),
        Proc::start("infer", &infer),
    ]
}

fn bridge(prefix: &str, domain: &str, rate: &str, report: &Path) -> Proc {
    Proc::start(
        "ros2",
        &[
            "--prefix",
            prefix,
            "--rate",
            rate,
            "--domain-id",
            domain,
            "--report",
            s(report),
            "--quiet",
        ],
    )
}

/// Runs the peer in `mode` (Cyclone configured by `cyclone_uri`, else its defaults); its
/// JSON summary.
fn peer_with(
    python: &str,
    mode: &str,
    domain: &str,
    args: &[&str],
    cyclone_uri: Option<&str>,
) -> serde_json::Value {
    let script = format!(
        "{}/examples/ros2/cyclone_peer.py",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut cmd = Command::new(python);
    cmd.arg(script).args([mode, "--domain", domain]).args(args);
    if let Some(uri) = cyclone_uri {
        cmd.env("CYCLONEDDS_URI", uri);
    }
    let out = cmd.output().expect("run the Cyclone DDS peer");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("peer printed no JSON ({e}): {stdout}\n{stderr}"));
    // The peer exits 1 exactly when it reports an error.
    assert_eq!(
        out.status.success(),
        v.get("error").is_none(),
        "peer: {stdout}\n{stderr}"
    );
    v
}

/// Runs the peer in `mode` with Cyclone's defaults; its JSON summary, which must not be an
/// error.
fn peer(python: &str, mode: &str, domain: &str, args: &[&str]) -> serde_json::Value {
    let v = peer_with(python, mode, domain, args, None);
    assert!(v.get("error").is_none(), "{v}");
    v
}

fn u(v: &serde_json::Value, k: &str) -> u64 {
    v[k].as_u64()
        .unwrap_or_else(|| panic!("{k} missing in {v}"))
}

fn issue(report: &serde_json::Value, k: &str) -> u64 {
    report["issues"][k].as_u64().unwrap_or(0)
}

/// Runs the pipeline and the bridge at `rate` on DDS `domain` with the peer in `mode`
/// against them, then stops everything, each process exiting cleanly (the bridge also after
/// bad input). Returns the peer's summary, the bridge's report and infer's.
fn through_the_bridge(
    python: &str,
    name: &str,
    domain: &str,
    rate: &str,
    mode: &str,
    args: &[&str],
) -> (serde_json::Value, serde_json::Value, serde_json::Value) {
    let dir = tmp();
    let model = p(dir.path(), "model.json");
    write_linear_model(&model);
    let report = p(dir.path(), "ros2.json");
    let infer_report = p(dir.path(), "infer.json");
    let prefix = unique_prefix(name);
    let services = pipeline_reporting(&prefix, &model, rate, Some(&infer_report));
    let ros2 = bridge(&prefix, domain, rate, &report);
    let v = peer(python, mode, domain, args);
    assert!(ros2.stop().success(), "the bridge did not exit cleanly");
    for s in services {
        assert!(s.stop().success());
    }
    (v, read_report(&report), read_report(&infer_report))
}

#[test]
fn ros_poses_are_answered_with_stamped_commands_intent_markers_and_diagnostics() {
    let Some(python) = peers::python_with_cyclonedds() else {
        return;
    };
    let domain = (20 + std::process::id() % 100).to_string();
    let (v, r, infer) = through_the_bridge(
        &python,
        "ros2",
        &domain,
        "200",
        "run",
        &["--count", "1000", "--rate", "200"],
    );
    assert_eq!(u(&v, "poses_sent"), 1000);
    // ≥ 99 % of the poses answered, every command echoing the stamp of one of our poses.
    assert!(u(&v, "answered") >= 990, "{v}");
    assert_eq!(u(&v, "foreign_stamps"), 0, "{v}");
    assert_eq!(v["all_finite"], true, "{v}");
    assert_eq!(v["angular_zero"], true, "{v}");
    assert_eq!(v["frames"], serde_json::json!(["world"]), "{v}");
    // The posterior in its documented layout, naming the goal the hand heads for.
    // One per intent infer sent: after an overrun infer answers the newest pose only (the
    // skipped ones get none, and blend passes the user through, counted in infer's report),
    // so under load fewer than the poses; intents and infer's skips together account for
    // 99 % of them.
    let skipped = infer["skipped"].as_u64().unwrap_or(0);
    assert!(u(&v, "intents") + skipped >= 990, "skipped {skipped}: {v}");
    assert_eq!(v["intent_layout_ok"], true, "{v}");
    assert_eq!(v["last_best"], v["target"], "{v}");
    // The markers show the goal the intent of the same pose names, at the goals' places.
    assert!(u(&v, "markers_agree") >= 20, "{v}");
    assert_eq!(u(&v, "markers_disagree"), 0, "{v}");
    assert_eq!(v["marker_goal_positions_ok"], true, "{v}");
    // Diagnostics once a second over the ~8 s run; the median gap within 20 % of a second
    // (the peer samples its readers every ≤ 5 ms, so that margin is 40× its resolution).
    assert!(u(&v, "diagnostics") >= 5, "{v}");
    let gap = v["diagnostics_gap_median_s"].as_f64().unwrap_or(0.0);
    assert!((0.8..=1.2).contains(&gap), "{v}");
    for name in ["bridge", "infer", "blend"] {
        let full = format!("shared_intent: {name}");
        assert!(
            v["diagnostics_names"]
                .as_array()
                .is_some_and(|a| a.iter().any(|n| n == &full)),
            "{v}"
        );
    }
    // The runner's `sent` counts the poses forwarded into the pipeline; the twists published
    // to ROS are the bridge's own figure.
    assert!(r["sent"].as_u64().unwrap_or(0) >= 990, "{r}");
    assert!(r["commands_published"].as_u64().unwrap_or(0) >= 990, "{r}");
    assert_eq!(r["invalid"], 0, "{r}");
}

/// A `PoseArray` of 128 goals (the contract's capacity) goes through: every intent carries
/// 128 probabilities, and the markers show the 128 goals where they are.
#[test]
fn a_goal_set_at_capacity_goes_through_ros() {
    let Some(python) = peers::python_with_cyclonedds() else {
        return;
    };
    let domain = (120 + std::process::id() % 10).to_string();
    let (v, r, _) = through_the_bridge(
        &python,
        "ros2grid",
        &domain,
        "100",
        "run",
        &["--count", "300", "--rate", "100", "--grid"],
    );
    assert!(u(&v, "answered") * 100 >= 300 * 95, "{v}");
    assert_eq!(u(&v, "foreign_stamps"), 0, "{v}");
    // Every command came back; of the intents (1.1 KB each, beside 128-sphere marker arrays)
    // the Python peer's readers keep what they decode in time (173 of 300 here): the layout
    // of every one it got is what this checks.
    assert!(u(&v, "intents") >= 60, "{v}");
    assert_eq!(v["intent_goal_counts"], serde_json::json!([128]), "{v}");
    assert_eq!(v["intent_layout_ok"], true, "{v}");
    assert_eq!(v["marker_goal_positions_ok"], true, "{v}");
    assert_eq!(u(&v, "markers_disagree"), 0, "{v}");
    assert_eq!(issue(&r, "goal_count"), 0, "{r}");
}

#[test]
fn bad_ros_input_is_refused_and_counted_and_a_silent_peer_stops_the_robot() {
    let Some(python) = peers::python_with_cyclonedds() else {
        return;
    };
    let domain = (130 + std::process::id() % 100).to_string();
    let (v, r, _) = through_the_bridge(
        &python,
        "ros2bad",
        &domain,
        "100",
        "bad",
        &["--count", "300", "--rate", "100"],
    );
    // Nothing non-finite reached a command; the good poses were still answered.
    assert_eq!(v["all_finite"], true, "{v}");
    let good = u(&v, "good_sent");
    // Sensor-data QoS is best effort: on a loaded machine DDS may drop a pose; 95 % of the
    // ~100 good ones leaves room for a few such drops, none for refusing good input.
    assert!(u(&v, "answered") * 100 >= good * 95, "{v}");
    // Every command echoes a pose of ours but the stop after the peer went silent.
    assert_eq!(u(&v, "foreign_stamps"), 0, "{v}");
    assert!(u(&v, "safe_stops") >= 1, "{v}");
    let bad = &v["bad_sent"];
    assert!(issue(&r, "not_finite") >= u(bad, "nan"), "{r}");
    assert!(issue(&r, "stamp_past") >= u(bad, "past"), "{r}");
    assert!(issue(&r, "stamp_future") >= u(bad, "future"), "{r}");
    assert!(issue(&r, "stamp_zero") >= u(bad, "zero"), "{r}");
    assert!(issue(&r, "goal_count") >= 1, "{r}");
    // Wrong frames, plus the writer of another type on the hand pose topic.
    assert!(issue(&r, "other") > u(bad, "frame"), "{r}");
    assert!(r["safe_stops"].as_u64().unwrap_or(0) >= 1, "{r}");
}

/// A path of `rows` positions at 50 Hz: rest, an approach to `a`, rest, an approach to `b`,
/// rest — two approaches the segmenter must find.
fn approaches(path: &Path, a: [f64; 3], b: [f64; 3]) {
    let start = [0.0, 0.0, 0.3];
    let mut rows: Vec<[f64; 3]> = vec![start; 20];
    let go = |from: [f64; 3], to: [f64; 3], rows: &mut Vec<[f64; 3]>| {
        for i in 1..=150 {
            let f = i as f64 / 150.0;
            rows.push([0, 1, 2].map(|k| from[k] + (to[k] - from[k]) * f));
        }
    };
    go(start, a, &mut rows);
    rows.extend(vec![a; 40]);
    go(a, b, &mut rows);
    rows.extend(vec![b; 140]);
    let text: String = std::iter::once("x,y,z\n".to_string())
        .chain(rows.iter().map(|p| format!("{},{},{}\n", p[0], p[1], p[2])))
        .collect();
    std::fs::write(path, text).expect("write the path");
}

#[test]
fn an_mcap_recording_of_a_10_s_run_decodes_in_mcap_and_rosbags_and_teaches_learn() {
    let Some(python) = peers::python_with_mcap_readers() else {
        return;
    };
    let _lock = pipeline_lock();
    let dir = tmp();
    let (a, b) = ([0.3, 0.2, 0.1], [-0.3, 0.2, 0.1]);
    let path = p(dir.path(), "path.csv");
    approaches(&path, a, b);
    let goals = p(dir.path(), "goals.csv");
    write_goals(&goals, &[a, b]);
    let mcap = p(dir.path(), "run.mcap");
    let prefix = unique_prefix("mcap");
    let mut log = Proc::start(
        "log",
        &["--mcap", s(&mcap), "--prefix", &prefix, "--duration", "14"],
    );
    // The recorder subscribes within ~50 ms; 500 ms is 10× that.
    std::thread::sleep(std::time::Duration::from_millis(500));
    let run = Command::new(EXE)
        .args(["run", "--prefix", &prefix, "--duration", "10"])
        .args(["--csv", s(&path), "--goal-file", s(&goals)])
        .output()
        .expect("run");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let status = log.wait(std::time::Duration::from_secs(30));
    assert!(status.success(), "log failed: {status}");

    let v = common::python_json(&python, "examples/ros2/read_mcap.py", &[mcap.as_path()]);
    assert_eq!(v["failures"], serde_json::json!([]), "{v}");
    let topics = v["topics"].as_object().expect("topics");
    for (topic, ty, least) in [
        (
            "/shared_intent/hand_pose",
            "geometry_msgs/msg/PoseStamped",
            495,
        ),
        (
            "/shared_intent/command",
            "geometry_msgs/msg/TwistStamped",
            495,
        ),
        (
            "/shared_intent/intent",
            "std_msgs/msg/Float64MultiArray",
            400,
        ),
        ("/shared_intent/goals", "geometry_msgs/msg/PoseArray", 1),
    ] {
        let t = &topics[topic];
        assert_eq!(t["type"], ty, "{v}");
        assert!(u(t, "messages") >= least, "{topic}: {v}");
        assert_eq!(t["decoded"], t["messages"], "every message decodes: {v}");
    }
    for (name, sch) in v["schemas"].as_object().expect("schemas") {
        assert_eq!(sch["encoding"], "ros2msg", "{name}: {v}");
        assert_eq!(sch["parses"], true, "{name}: {v}");
    }
    assert_eq!(v["commands_finite"], true, "{v}");

    let model = p(dir.path(), "model.json");
    let learn = Command::new(EXE)
        .args(["learn", "--demos", s(&mcap), "--out", s(&model)])
        .output()
        .expect("learn");
    let err = String::from_utf8_lossy(&learn.stderr);
    assert!(learn.status.success(), "{err}");
    assert!(
        err.contains("of 2 demos"),
        "both approaches become demonstrations: {err}"
    );
    shared_intent::behavior::Model::load(&model).expect("learn wrote a model that loads");
}

/// Cyclone DDS on the loopback interface only, discovering by unicast to 127.0.0.1 (the
/// interface has no multicast): how a peer on the same host reaches a localhost-only bridge.
const CYCLONE_LOOPBACK: &str = "<CycloneDDS><Domain><General><Interfaces>\
    <NetworkInterface name=\"lo\" multicast=\"false\"/></Interfaces>\
    <AllowMulticast>false</AllowMulticast></General><Discovery>\
    <ParticipantIndex>auto</ParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers>\
    </Discovery></Domain></CycloneDDS>";

#[test]
fn localhost_only_answers_over_loopback_and_is_not_discovered_on_the_network_interface() {
    let Some(python) = peers::python_with_cyclonedds() else {
        return;
    };
    let dir = tmp();
    let model = p(dir.path(), "model.json");
    write_linear_model(&model);
    let report = p(dir.path(), "ros2.json");
    let prefix = unique_prefix("ros2lo");
    let domain = (60 + std::process::id() % 60).to_string();
    let services = pipeline(&prefix, &model, "100");
    let ros2 = Proc::start(
        "ros2",
        &[
            "--prefix",
            &prefix,
            "--rate",
            "100",
            "--domain-id",
            &domain,
            "--localhost-only",
            "--report",
            s(&report),
            "--quiet",
        ],
    );
    let v = peer_with(
        &python,
        "run",
        &domain,
        &["--count", "200", "--rate", "100"],
        Some(CYCLONE_LOOPBACK),
    );
    assert!(v.get("error").is_none(), "{v}");
    assert!(u(&v, "answered") >= 198, "{v}");
    // A peer with Cyclone's defaults talks over the host's network interface (multicast
    // discovery there), as a peer on another host would: it must not find the bridge. Its
    // wait for discovery is 8 s, 4× the ~2 s discovery takes when it works.
    let far = peer_with(
        &python,
        "run",
        &domain,
        &["--count", "10", "--rate", "100", "--discovery", "8"],
        None,
    );
    assert_eq!(far["error"], "the bridge was not discovered", "{far}");
    assert!(ros2.stop().success());
    for s in services {
        assert!(s.stop().success());
    }
}

#[test]
fn a_velocity_device_drives_a_virtual_hand_inside_its_box() {
    let Some(python) = peers::python_with_cyclonedds() else {
        return;
    };
    let dir = tmp();
    let model = p(dir.path(), "model.json");
    write_linear_model(&model);
    let report = p(dir.path(), "ros2.json");
    let prefix = unique_prefix("ros2tw");
    let domain = (180 + std::process::id() % 40).to_string();
    let services = pipeline(&prefix, &model, "100");
    let ros2 = Proc::start(
        "ros2",
        &[
            "--prefix",
            &prefix,
            "--rate",
            "100",
            "--domain-id",
            &domain,
            "--hand-twist",
            "hand_twist",
            "--report",
            s(&report),
            "--quiet",
        ],
    );
    // 3 s of 0.1 m/s along x from the default home (0, 0, 0.3).
    let v = peer(
        &python,
        "twist",
        &domain,
        &["--count", "300", "--rate", "100"],
    );
    assert!(ros2.stop().success());
    for s in services {
        assert!(s.stop().success());
    }
    assert!(u(&v, "answered") * 100 >= u(&v, "twists_sent") * 99, "{v}");
    assert_eq!(u(&v, "foreign_stamps"), 0, "{v}");
    assert_eq!(v["all_finite"], true, "{v}");
    let first = v["hand_first"].as_array().expect("hand markers");
    let last = v["hand_last"].as_array().expect("hand markers");
    let x = |a: &Vec<serde_json::Value>, k: usize| a[k].as_f64().unwrap_or(f64::NAN);
    // The hand moved along +x only, to where the documented integration of the twists'
    // stamps puts it (by stamps, at most 100 ms a step, home after 1 s of silence; the peer
    // computes it from what it sent). Tolerance 1 cm = 100 ms at 0.1 m/s: the last marker
    // (at most 30 Hz) may lag the last twist. Never outside the box.
    let expected = v["expected_x"].as_f64().unwrap_or(f64::NAN);
    assert!(x(first, 0).abs() < 0.01, "{v}");
    assert!((x(last, 0) - expected).abs() < 0.01, "{v}");
    assert!(x(last, 0) <= 1.0, "{v}");
    assert!((x(last, 1) - x(first, 1)).abs() < 1e-9, "{v}");
    assert!((x(last, 2) - 0.3).abs() < 1e-9, "{v}");
}

#[test]
fn a_run_that_hears_no_ros_publisher_says_what_it_waited_for() {
    let _pipeline = pipeline_lock();
    let prefix = unique_prefix("ros2none");
    let domain = (221 + std::process::id() % 10).to_string();
    let out = Command::new(EXE)
        .args(["run", "--ros2", "--localhost-only", "--domain-id", &domain])
        .args([
            "--namespace",
            "/quiet_cell",
            "--prefix",
            &prefix,
            "--duration",
            "1.5",
        ])
        .output()
        .expect("start run --ros2");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    for expected in [
        "no hand input arrived from ROS 2",
        "geometry_msgs/PoseStamped on /quiet_cell/hand_pose",
        "geometry_msgs/PoseArray on /quiet_cell/goals",
        &format!("DDS domain {domain} over this host only"),
    ] {
        assert!(stderr.contains(expected), "{expected:?} missing: {stderr}");
    }
}

/// An obstacle set from ROS (a `MarkerArray` of spheres on the bridge's `obstacles` topic)
/// reaches infer and actuate over iceoryx2 once — the bridge's refreshes of it are not new
/// sets — and the actuator's fixture holds the robot out of the ball the hand's straight path
/// crosses; a CUBE array sent halfway is refused by the bridge, naming the marker, and the
/// set in force stays.
#[test]
fn obstacles_from_ros_reach_infer_and_actuate_and_a_cube_is_refused() {
    let Some(python) = peers::python_with_cyclonedds() else {
        return;
    };
    let Some(readers) = peers::python_with_mcap_readers() else {
        return;
    };
    let dir = tmp();
    let model = p(dir.path(), "model.json");
    write_linear_model(&model);
    let prefix = unique_prefix("ros2obst");
    let domain = (140 + std::process::id() % 40).to_string();
    // The robot starts where the peer's path does (cyclone_peer.py `path`).
    let config = p(dir.path(), "pipeline.toml");
    std::fs::write(
        &config,
        format!("prefix = \"{prefix}\"\nrate_hz = 200\n[actuate]\nstart = [0.02, 0.0, 0.05]\n"),
    )
    .expect("config");
    let reports: Vec<_> = ["infer", "actuate", "ros2"]
        .iter()
        .map(|r| p(dir.path(), &format!("{r}.json")))
        .collect();
    let with = |role: &str, report: &Path| {
        let mut a = vec!["--config", s(&config), "--report", s(report), "--quiet"];
        if role == "infer" {
            a.extend(["--model", s(&model)]);
        }
        Proc::start(role, &a)
    };
    let actuate = with("actuate", &reports[1]);
    let blend = Proc::start("blend", &["--config", s(&config), "--quiet"]);
    let infer = with("infer", &reports[0]);
    // The recorder beside them: the obstacle set the bridge writes is recorded as ROS 2
    // markers, the refused one not at all.
    let mcap = p(dir.path(), "obstacles.mcap");
    let mut log = Proc::start("log", &["--mcap", s(&mcap), "--prefix", &prefix]);
    let ros2 = Proc::start(
        "ros2",
        &[
            "--config",
            s(&config),
            "--domain-id",
            &domain,
            "--report",
            s(&reports[2]),
            "--quiet",
        ],
    );
    // The path runs from (0.02, 0, 0.05) to 80 % of the way to goal 1 at (-0.4, 0.3, 0.2);
    // the ball sits on it at 40 %.
    let v = peer(
        &python,
        "run",
        &domain,
        &[
            "--count",
            "600",
            "--rate",
            "200",
            "--obstacle=-0.14,0.12,0.11,0.04",
            "--bad-obstacles",
        ],
    );
    assert!(ros2.stop().success(), "the bridge did not exit cleanly");
    for s in [infer, blend, actuate] {
        assert!(s.stop().success());
    }
    log.signal(libc::SIGINT);
    assert!(log.wait(std::time::Duration::from_secs(30)).success());
    assert!(u(&v, "answered") >= 590, "{v}");
    let rec = common::python_json(&readers, "examples/ros2/read_mcap.py", &[mcap.as_path()]);
    assert_eq!(rec["failures"], serde_json::json!([]), "{rec}");
    let t = &rec["topics"]["/shared_intent/obstacles"];
    assert_eq!(t["type"], "visualization_msgs/msg/MarkerArray", "{rec}");
    assert_eq!(
        rec["schemas"]["visualization_msgs/msg/MarkerArray"]["parses"], true,
        "{rec}"
    );
    // The peer's ball in every set recorded (the bridge may write it again); the CUBE array
    // never reached the pipeline, so no other set is.
    let sets = rec["obstacle_sets"].as_array().expect("obstacle sets");
    assert!(!sets.is_empty(), "no obstacle set recorded: {rec}");
    assert_eq!(u(t, "messages"), sets.len() as u64, "{rec}");
    for set in sets {
        let spheres = set.as_array().expect("a set");
        assert_eq!(spheres.len(), 1, "{rec}");
        let ball: Vec<f64> = spheres[0]
            .as_array()
            .expect("a sphere")
            .iter()
            .filter_map(|x| x.as_f64())
            .collect();
        assert_eq!(ball.len(), 4, "{rec}");
        for (got, want) in ball.iter().zip([-0.14, 0.12, 0.11, 0.04]) {
            assert!((got - want).abs() < 1e-12, "recorded {ball:?}");
        }
    }
    let [infer, actuate, bridge] = [0, 1, 2].map(|i| read_report(&reports[i]));
    assert_eq!(issue(&infer, "obstacles_changed"), 1, "{infer}");
    assert_eq!(issue(&actuate, "obstacles_changed"), 1, "{actuate}");
    assert!(issue(&bridge, "out_of_range") >= 1, "{bridge}");
    let held = actuate["robot"]["obstacle_held_commands"]
        .as_u64()
        .unwrap_or(0);
    assert!(held > 0, "the fixture never held the robot: {actuate}");
}
