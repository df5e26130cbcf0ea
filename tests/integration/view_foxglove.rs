//! The Foxglove view (`run --view`) against an independent client: Foxglove's own protocol
//! package from npm (`@foxglove/ws-protocol` over `ws`, in Node) connects during a real run,
//! subscribes to every channel and decodes each message with the schema the server
//! advertised (`tests/peers/foxglove/client.mjs`). Under CI a missing Node or npm package
//! fails the test (tests/integration/common/peers.rs).

use crate::common;

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use common::*;
use serde_json::Value;

/// Frames per second asked of the view in the first test.
const RATE: f64 = 20.0;

/// A `run --json --view` serving on a port of the system's choice; its stderr is echoed and
/// scanned for the address the view serves on.
struct ViewedRun {
    child: Child,
    url: String,
    _lock: std::sync::Arc<PipelineLock>,
}

impl ViewedRun {
    fn start(prefix: &str, duration_s: f64, goals: usize, extra: &[&str]) -> Self {
        let lock = pipeline_lock();
        let mut child = Command::new(EXE)
            .args(["run", "--json", "--view", "--listen", "127.0.0.1:0"])
            .args(["--prefix", prefix, "--goals", &goals.to_string()])
            .arg("--duration")
            .arg(duration_s.to_string())
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start run --view");
        let stderr = child.stderr.take().expect("piped stderr");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                eprintln!("{line}");
                if let Some(at) = line.find("ws://") {
                    let url: String = line[at..]
                        .chars()
                        .take_while(|c| !c.is_whitespace())
                        .collect();
                    let _ = tx.send(url);
                }
            }
        });
        let url = match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(u) => u,
            Err(e) => {
                let _ = child.kill();
                panic!("the view never said where it serves ({e})");
            }
        };
        Self {
            child,
            url,
            _lock: lock,
        }
    }

    /// Waits for the run to end; its `--json` report.
    fn report(self) -> Value {
        let out = self.child.wait_with_output().expect("wait for run");
        json_of(&out)
    }
}

/// Runs the client for `seconds` (pausing its reads as asked); its decoded messages.
fn client(node: &str, script: &Path, url: &str, seconds: f64, pause: Option<(f64, f64)>) -> Value {
    let mut c = Command::new(node);
    c.arg(script).arg(url).arg(seconds.to_string());
    if let Some((at, for_s)) = pause {
        c.arg(at.to_string()).arg(for_s.to_string());
    }
    let out = c
        .stdin(Stdio::null())
        .stderr(Stdio::inherit())
        .output()
        .expect("run the node client");
    assert!(
        out.status.success(),
        "the Foxglove client failed: {}",
        out.status
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "the client's output is not JSON ({e}): {}",
            String::from_utf8_lossy(&out.stdout)
        )
    })
}

fn messages<'a>(got: &'a Value, topic: &str) -> &'a [Value] {
    got["received"][topic]
        .as_array()
        .map_or(&[], |v| v.as_slice())
}

fn meta<'a>(entity: &'a Value, key: &str) -> Option<&'a str> {
    entity["metadata"]
        .as_array()?
        .iter()
        .find(|kv| kv["key"] == key)?["value"]
        .as_str()
}

/// The advertised channels: every one with the schema name and encodings the docs give.
fn check_channels(got: &Value) {
    let adv = got["advertised"].as_array().expect("advertised channels");
    let find = |topic: &str| {
        adv.iter()
            .find(|c| c["topic"] == topic)
            .unwrap_or_else(|| panic!("{topic} not advertised: {adv:?}"))
    };
    for (topic, encoding, schema) in [
        ("/scene", "protobuf", "foxglove.SceneUpdate"),
        ("/field", "protobuf", "foxglove.SceneUpdate"),
        ("/log", "protobuf", "foxglove.Log"),
        ("/intent", "json", "shared_intent.IntentFrame"),
        ("/stats", "json", "shared_intent.ViewStats"),
    ] {
        let c = find(topic);
        assert_eq!(c["encoding"], encoding, "{c}");
        assert_eq!(c["schemaName"], schema, "{c}");
    }
}

/// Each scene frame against the intent of the same frame (paired by the intent's seq):
/// one sphere per goal, the biggest is the intent's best goal, the probabilities sum to 1.
/// Returns how many frames were paired and in how many the best goal was strictly the
/// biggest (not tied).
fn check_spheres(got: &Value, goals: usize) -> (usize, usize) {
    let intents: HashMap<u64, &Value> = messages(got, "/intent")
        .iter()
        .filter_map(|m| Some((m["msg"]["seq"].as_u64()?, &m["msg"])))
        .collect();
    let (mut paired, mut strict) = (0, 0);
    for frame in messages(got, "/scene") {
        let spheres: Vec<(&Value, f64)> = frame["msg"]["entities"]
            .as_array()
            .expect("entities")
            .iter()
            .filter(|e| e["id"].as_str().is_some_and(|id| id.starts_with("goal/")))
            .map(|e| {
                (
                    e,
                    e["spheres"][0]["size"]["x"].as_f64().expect("sphere size"),
                )
            })
            .collect();
        if spheres.is_empty() {
            continue; // a deletion-only update
        }
        assert_eq!(spheres.len(), goals, "one sphere per goal: {frame}");
        let Some(seq) = meta(spheres[0].0, "intent_seq").and_then(|s| s.parse::<u64>().ok()) else {
            continue; // before the first intent
        };
        let Some(intent) = intents.get(&seq) else {
            continue; // the intent message of this frame fell outside the window
        };
        paired += 1;
        let p: Vec<f64> = intent["probabilities"]
            .as_array()
            .expect("probabilities")
            .iter()
            .map(|x| x.as_f64().expect("a number"))
            .collect();
        assert_eq!(p.len(), goals, "{intent}");
        let sum: f64 = p.iter().sum();
        assert!(
            (sum - 1.0).abs() < 1e-6,
            "probabilities sum to {sum}: {intent}"
        );
        let best = intent["best_goal_id"]
            .as_u64()
            .unwrap_or_else(|| panic!("no best goal: {intent}"));
        let size_of = |id: u64| {
            spheres
                .iter()
                .find(|(e, _)| meta(e, "goal_id") == Some(&id.to_string()))
                .map(|(_, s)| *s)
                .unwrap_or_else(|| panic!("no sphere for goal {id}: {frame}"))
        };
        let best_size = size_of(best);
        let max = spheres.iter().map(|(_, s)| *s).fold(f64::MIN, f64::max);
        assert!(
            best_size >= max - 1e-12,
            "goal {best} is the intent's best but its sphere ({best_size}) is not the largest ({max}): {frame}"
        );
        let others = spheres
            .iter()
            .filter(|(e, _)| meta(e, "goal_id") != Some(&best.to_string()))
            .map(|(_, s)| *s)
            .fold(f64::MIN, f64::max);
        strict += usize::from(best_size > others);
    }
    (paired, strict)
}

/// Arrival times (ms) of the frames on `topic` that draw something.
fn frame_times(got: &Value, topic: &str) -> Vec<f64> {
    messages(got, topic)
        .iter()
        .filter(|m| {
            topic != "/scene"
                || m["msg"]["entities"]
                    .as_array()
                    .is_some_and(|e| !e.is_empty())
        })
        .map(|m| m["t"].as_f64().expect("arrival time"))
        .collect()
}

#[test]
fn a_foxglove_client_sees_the_belief_at_the_frame_rate() {
    let Some((node, script)) = peers::node_with_foxglove_client() else {
        return;
    };
    let prefix = unique_prefix("view");
    let goals = 3;
    let run = ViewedRun::start(&prefix, 12.0, goals, &["--view-rate", &RATE.to_string()]);
    let listen = 6.0;
    let got = client(&node, &script, &run.url, listen, None);
    let report = run.report();

    check_channels(&got);
    assert!(
        got["server"].as_str().is_some_and(|s| s.contains(&prefix)),
        "server name: {}",
        got["server"]
    );
    let (paired, strict) = check_spheres(&got, goals);
    // At 20 frames/s over 6 s nearly every frame pairs; the belief settles on a goal, so
    // most frames have a clear winner: the check above was not vacuous.
    assert!(
        paired as f64 >= 0.8 * RATE * listen,
        "{paired} frames paired"
    );
    assert!(
        strict as f64 >= 0.5 * paired as f64,
        "{strict} of {paired} with a clear best"
    );

    for topic in ["/scene", "/intent"] {
        let t = frame_times(&got, topic);
        let rate = (t.len() - 1) as f64 / ((t[t.len() - 1] - t[0]) / 1000.0);
        assert!(
            (rate - RATE).abs() <= 0.15 * RATE,
            "{topic}: {rate:.1} frames/s, asked {RATE}"
        );
    }
    // The model's field: sent on subscribing (and on a change of goal set, which this run
    // has not), not per frame; a grid of arrows around each goal.
    let field = messages(&got, "/field");
    assert_eq!(field.len(), 1, "{} field messages", field.len());
    let entities = field[0]["msg"]["entities"]
        .as_array()
        .expect("field entities");
    assert_eq!(entities.len(), goals, "one arrow grid per goal");
    assert!(entities
        .iter()
        .all(|e| e["arrows"].as_array().is_some_and(|a| a.len() > 40)));
    // Stats once a second, with the pipeline's messages counted.
    let stats = messages(&got, "/stats");
    assert!(
        (listen as usize - 1..=listen as usize + 1).contains(&stats.len()),
        "{} stats messages in {listen} s",
        stats.len()
    );
    let last = &stats[stats.len() - 1]["msg"];
    assert!(last["commands"].as_u64().unwrap_or(0) > 0, "{last}");
    assert!(
        last["command_rate_hz"].as_f64().unwrap_or(0.0) > 0.0,
        "{last}"
    );
    assert!(
        last["latency_us"]["pose_to_command_sent"]["p99"]
            .as_f64()
            .is_some(),
        "{last}"
    );
    assert_eq!(last["clients"], 1, "{last}");

    // The view only read: the pipeline lost nothing.
    assert_eq!(report["lost"], 0, "{report}");
    assert!(
        report["commands_received"].as_u64().unwrap_or(0) > 0,
        "{report}"
    );
}

/// A viewer that stops reading for 5 s while frames of 128 goals pour out at 100 a second
/// (megabytes: more than the socket's buffers hold, so the view's per-client queue fills):
/// the pipeline at 1 kHz loses no command, and when the client reads again the frames it
/// gets are current ones, not a backlog of old ones.
#[test]
fn a_stalled_client_costs_the_pipeline_nothing() {
    let Some((node, script)) = peers::node_with_foxglove_client() else {
        return;
    };
    let prefix = unique_prefix("view_stall");
    let goals = 128;
    let run = ViewedRun::start(
        &prefix,
        14.0,
        goals,
        &[
            "--rate",
            "1000",
            "--view-rate",
            "100",
            "--path-seconds",
            "10",
        ],
    );
    let (pause_at, pause_for) = (1.0, 5.0);
    let got = client(&node, &script, &run.url, 9.0, Some((pause_at, pause_for)));
    let report = run.report();

    assert_eq!(report["lost"], 0, "{report}");
    assert!(
        report["commands_received"].as_u64().unwrap_or(0) > 10_000,
        "{report}"
    );
    // The view went on at its pace while the client stalled: once it reads again, past
    // what the sockets' buffers held from the start of the pause (about a second of frames
    // here), the client gets intents about as far on as the pause lasted, not a backlog.
    let seqs: Vec<(f64, u64)> = messages(&got, "/intent")
        .iter()
        .filter_map(|m| Some((m["t"].as_f64()?, m["msg"]["seq"].as_u64()?)))
        .collect();
    let before = seqs
        .iter()
        .filter(|(t, _)| *t < pause_at * 1000.0)
        .map(|(_, s)| *s)
        .max()
        .expect("intents before the pause");
    let resumed_at = (pause_at + pause_for) * 1000.0;
    let soon_after = seqs
        .iter()
        .filter(|(t, _)| *t > resumed_at)
        .map(|(_, s)| *s)
        .max()
        .expect("intents after the pause");
    // Poses are numbered at 1 kHz: 5 s of pause is about 5000 seqs.
    assert!(
        soon_after > before + 4000,
        "after the pause the client reached seq {soon_after} at most (before it: {before}): a backlog, not current frames"
    );
    let frames = frame_times(&got, "/scene").len();
    assert!(
        (frames as f64) < 0.9 * 100.0 * 9.0,
        "{frames} scene frames in 9 s at 100/s with a 5 s stall: nothing was dropped"
    );
}

/// A foreign device mixing NaN positions into its poses (the fault injector in place of
/// `publish`): the view refuses them as every stage does, and says so on `/log`, where the
/// client decodes the lines with the advertised `foxglove.Log` schema.
#[test]
fn refused_input_shows_on_the_log_channel() {
    let Some((node, script)) = peers::node_with_foxglove_client() else {
        return;
    };
    let prefix = unique_prefix("view_log");
    let mut services: Vec<Proc> = ["actuate", "blend", "infer"]
        .iter()
        .map(|r| Proc::start(r, &["--prefix", &prefix, "--quiet"]))
        .collect();
    let _lock = pipeline_lock();
    let mut view = Command::new(EXE)
        .args(["view", "--prefix", &prefix, "--listen", "127.0.0.1:0"])
        .args(["--duration", "12"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start view");
    let stderr = view.stderr.take().expect("piped stderr");
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            eprintln!("{line}");
            if let Some(at) = line.find("ws://") {
                let url: String = line[at..]
                    .chars()
                    .take_while(|c| !c.is_whitespace())
                    .collect();
                let _ = tx.send(url);
            }
        }
    });
    let url = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("the view's address");
    // The client first (its window opens at its first message, a frame), then the device.
    let listener = std::thread::spawn(move || client(&node, &script, &url, 6.0, None));
    std::thread::sleep(Duration::from_secs(1));
    let inject = Command::new(inject_exe())
        .args([
            "--prefix",
            &prefix,
            "--case",
            "nan-position",
            "--duration",
            "2",
        ])
        .output()
        .expect("run the injector");
    let got = listener.join().expect("the client thread");
    let _ = view.kill();
    let _ = view.wait();
    for s in services.drain(..) {
        s.stop();
    }
    assert!(
        inject.status.success(),
        "{}",
        String::from_utf8_lossy(&inject.stderr)
    );
    let logs = messages(&got, "/log");
    let refused: Vec<&Value> = logs
        .iter()
        .map(|m| &m["msg"])
        .filter(|m| m["message"].as_str().is_some_and(|t| t.contains("refused")))
        .collect();
    assert!(!refused.is_empty(), "no refusal on /log: {logs:?}");
    let line = refused[0];
    assert_eq!(line["level"], "WARNING", "{line}");
    assert!(
        line["name"].as_str().is_some_and(|n| n.contains(&prefix)),
        "{line}"
    );
    assert!(
        line["message"]
            .as_str()
            .is_some_and(|t| t.contains("finite")),
        "the line names what was wrong: {line}"
    );
}

/// `run --robot panda --view`: the scene carries the arm's links (actuate publishes its
/// joints), a line from the base through the joint frames to the end effector, placed as
/// actuate places its arm (`run` passes the placement to the view): every point within the
/// arm's reach of the base, the last at the robot within a few mm.
#[test]
fn the_panda_s_links_are_in_the_scene() {
    let Some((node, script)) = peers::node_with_foxglove_client() else {
        return;
    };
    // The Panda reaches at most this far from its base (0.316 + 0.384 m of upper arms, the
    // offsets and the 0.212 m of flange and tool, rounded up).
    const REACH_M: f64 = 1.2;
    let prefix = unique_prefix("view_arm");
    let run = ViewedRun::start(
        &prefix,
        8.0,
        3,
        &["--robot", "panda", "--view-rate", &RATE.to_string()],
    );
    let got = client(&node, &script, &run.url, 3.0, None);
    let report = run.report();
    assert!(
        report["commands_received"].as_u64().unwrap_or(0) > 0,
        "{report}"
    );
    let xyz = |p: &Value| -> [f64; 3] {
        ["x", "y", "z"].map(|k| p[k].as_f64().unwrap_or_else(|| panic!("{k} of {p}")))
    };
    let dist = |a: [f64; 3], b: [f64; 3]| {
        (0..3)
            .map(|k| (a[k] - b[k]) * (a[k] - b[k]))
            .sum::<f64>()
            .sqrt()
    };
    let mut with_arm = 0;
    let scenes = messages(&got, "/scene");
    for frame in scenes {
        let entities = frame["msg"]["entities"].as_array().expect("entities");
        let find = |id: &str| entities.iter().find(|e| e["id"] == id);
        let (Some(arm), Some(robot)) = (find("arm"), find("robot")) else {
            continue;
        };
        // protobufjs names the fields in camel case.
        assert_eq!(arm["frameId"], "world", "{arm}");
        let points: Vec<[f64; 3]> = arm["lines"][0]["points"]
            .as_array()
            .expect("the arm's line")
            .iter()
            .map(xyz)
            .collect();
        assert_eq!(points.len(), 10, "base, 7 joints, flange, tool: {arm}");
        let base = points[0];
        for &q in &points {
            assert!(
                dist(q, base) <= REACH_M,
                "{q:?} is out of the arm's reach of its base {base:?}"
            );
        }
        let robot = xyz(&robot["cubes"][0]["pose"]["position"]);
        let tip = points[points.len() - 1];
        assert!(
            dist(tip, robot) < 0.005,
            "the arm ends at {tip:?}, the robot is at {robot:?}"
        );
        // A standing arm: the base below the hand, the elbow above it.
        assert!(base[2] < robot[2] && points[4][2] > robot[2], "{points:?}");
        with_arm += 1;
    }
    assert!(
        with_arm as f64 >= 0.8 * RATE * 3.0,
        "{with_arm} of {} scene frames drew the arm",
        scenes.len()
    );
}

/// The watched pipeline's configured obstacles are drawn: `run --view` hands its
/// `[obstacles] spheres` to the view (`--obstacle`), and every frame carries each as a
/// sphere of its diameter at its centre.
#[test]
fn the_configured_obstacles_are_in_the_scene() {
    let Some((node, script)) = peers::node_with_foxglove_client() else {
        return;
    };
    let dir = tmp();
    let config = p(dir.path(), "obstacles.toml");
    // Above the workspace the simulated user moves in, so it changes nothing of the run.
    std::fs::write(
        &config,
        "[obstacles]\nspheres = [{ center = [0.05, -0.1, 0.6], radius = 0.03 }]\n",
    )
    .expect("config");
    let prefix = unique_prefix("view_obst");
    let run = ViewedRun::start(
        &prefix,
        8.0,
        3,
        &["--config", s(&config), "--view-rate", &RATE.to_string()],
    );
    let got = client(&node, &script, &run.url, 3.0, None);
    let report = run.report();
    assert!(
        report["commands_received"].as_u64().unwrap_or(0) > 0,
        "{report}"
    );
    let scenes = messages(&got, "/scene");
    let mut drawn = 0;
    for frame in scenes {
        let entities = frame["msg"]["entities"].as_array().expect("entities");
        let Some(o) = entities.iter().find(|e| e["id"] == "obstacle/0") else {
            continue;
        };
        let sphere = &o["spheres"][0];
        let at = &sphere["pose"]["position"];
        let c = ["x", "y", "z"].map(|k| at[k].as_f64().unwrap_or(f64::NAN));
        assert_eq!(c, [0.05, -0.1, 0.6], "{o}");
        assert_eq!(sphere["size"]["x"].as_f64(), Some(0.06), "{o}");
        assert_eq!(meta(o, "radius"), Some("0.0300"), "{o}");
        assert!(entities.iter().all(|e| e["id"] != "obstacle/1"));
        drawn += 1;
    }
    assert!(
        drawn as f64 >= 0.8 * RATE * 3.0,
        "{drawn} of {} frames drew the obstacle",
        scenes.len()
    );
}
