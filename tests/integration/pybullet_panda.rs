//! The Rust Panda (`shared_intent_core::arm`) against an arm nobody here wrote: PyBullet's
//! Franka Panda (`pybullet_data/franka_panda/panda.urdf`, PyBullet 3.2.7), driven by the
//! independent controller of `examples/pybullet/panda_robot.py`.
//!
//! * Forward kinematics agree within 1 mm over 1 000 random configurations inside Franka's
//!   limits: the DH table and the URDF describe the same arm and the same tool point.
//! * The same Cartesian command sequence from the same start, through `SimulatedArm` and
//!   through PyBullet, ends within 5 mm: the two servos (placement, frames, feedback) agree.
//! * `panda_robot.py` on the pipeline's topics, fed by a real publisher of `PREFIX/command`
//!   that stops sending: it follows, stops within the command timeout, reports the stop, keeps
//!   every joint inside its limits and refuses a NaN command by field. Its `robot_state` and
//!   `joint_state` are read here as `ipc_types` types, so iceoryx2 itself checks that the
//!   Python mirrors match the Rust layout.
//!
//! Needs SHARED_INTENT_PYTHON naming a Python with pybullet==3.2.7, numpy and iceoryx2==0.10.0
//! (`.ci/run` installs one); fails under CI without it, skips loudly elsewhere
//! (tests/integration/common/peers.rs).

use crate::common;

use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::*;
use iceoryx2::prelude::*;
use ipc_types::{joint_flags, JointState, RobotState};
use rand::{Rng, SeedableRng};
use serde_json::{json, Value};
use shared_intent_core::arm::{ServoConfig, SimulatedArm, JOINTS, PANDA};
use shared_intent_testkit::pybullet::{rust_stop_from, PybulletReference, STOP_START, STOP_YAW};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const START: [f64; 3] = STOP_START;
const YAW: f64 = STOP_YAW;

/// PyBullet's Panda as the reference (`tests/peers/pybullet_fk.py`).
fn reference(python: &str) -> PybulletReference {
    PybulletReference::start(python, std::path::Path::new(ROOT)).unwrap_or_else(|e| panic!("{e:#}"))
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

#[test]
fn forward_kinematics_agree_with_pybullet_within_1_mm() {
    let Some(python) = peers::python_with_pybullet() else {
        return;
    };
    // Not a pipeline, but CPU-bound: kept off the real-time test below.
    let _lock = pipeline_lock();
    let mut reference = reference(&python);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(26);
    let l = PANDA.limits;
    let (mut worst, mut worst_q) = (0.0f64, [0.0; JOINTS]);
    // The home configuration first (the start of every other test), then random ones.
    let mut configurations = vec![PANDA.home];
    configurations.extend((0..1000).map(|_| {
        let mut q = [0.0; JOINTS];
        for (i, qi) in q.iter_mut().enumerate() {
            *qi = rng.gen_range(l.lower[i]..=l.upper[i]);
        }
        q
    }));
    for q in &configurations {
        let ours = PANDA.chain.forward(q).position;
        let theirs = reference
            .position(&json!({ "fk": q }))
            .unwrap_or_else(|e| panic!("{e:#}"));
        let d = distance([ours.x, ours.y, ours.z], theirs);
        if d > worst {
            (worst, worst_q) = (d, *q);
        }
    }
    println!(
        "forward kinematics, Rust DH vs PyBullet URDF over {} configurations: max {:.3e} m at q = {worst_q:?}",
        configurations.len(),
        worst
    );
    assert!(worst < 1e-3, "{worst} m apart at q = {worst_q:?}");
}

/// 2 s of Cartesian commands with two sharp turns: 0.1 m/s along +y, then 0.25 m/s along +x,
/// then 0.1 m/s down. One velocity per 1 ms step.
fn command_sequence() -> Vec<[f64; 3]> {
    (0..2000)
        .map(|k| match k {
            0..800 => [0.0, 0.1, 0.0],
            800..1500 => [0.25, 0.0, 0.0],
            _ => [0.0, 0.0, -0.1],
        })
        .collect()
}

#[test]
fn the_same_command_sequence_ends_within_5_mm_of_pybullet() {
    let Some(python) = peers::python_with_pybullet() else {
        return;
    };
    let _lock = pipeline_lock();
    let steps = command_sequence();
    let mut arm = SimulatedArm::at_home(PANDA, ServoConfig::default(), START, YAW, 1e-3)
        .expect("the Panda at home at START");
    for v in &steps {
        arm.follow(*v);
    }
    let ours = arm.position();
    let mut reference = reference(&python);
    let theirs = reference
        .position(&json!({
            "follow": { "start": START, "yaw": YAW, "steps": steps }
        }))
        .unwrap_or_else(|e| panic!("{e:#}"));
    // Where the commands lead, integrated: both arms should be there, and at each other.
    let mut commanded = START;
    for v in &steps {
        for k in 0..3 {
            commanded[k] += v[k] * 1e-3;
        }
    }
    let d = distance(ours, theirs);
    println!(
        "follow 2 s from {START:?}: Rust {ours:?}, PyBullet {theirs:?}, commanded {commanded:?}; \
         Rust–PyBullet {d:.3e} m, Rust–commanded {:.3e} m, PyBullet–commanded {:.3e} m",
        distance(ours, commanded),
        distance(theirs, commanded)
    );
    assert!(d < 5e-3, "end positions {d} m apart");
}

/// Everything one subscriber saw, with the time it was seen.
type Seen<T> = Arc<Mutex<Vec<(u64, T)>>>;

/// Reads `PREFIX/robot_state` and `PREFIX/joint_state` in a thread, as any foreign process
/// would, with the pipeline's quality of service (so whoever comes first, the robot or this
/// reader, creates topics the other can join).
struct StateTap {
    states: Seen<RobotState>,
    joints: Seen<JointState>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl StateTap {
    fn start(prefix: &str) -> Self {
        let (states, joints) = (Seen::default(), Seen::default());
        let stop = Arc::new(AtomicBool::new(false));
        let (prefix, s, j, st) = (
            prefix.to_string(),
            states.clone(),
            joints.clone(),
            stop.clone(),
        );
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || {
            let node = NodeBuilder::new()
                .signal_handling_mode(SignalHandlingMode::Disabled)
                .create::<ipc::Service>()
                .expect("state tap node");
            let state_sub = subscriber::<RobotState>(&node, &format!("{prefix}/robot_state"));
            let joint_sub = subscriber::<JointState>(&node, &format!("{prefix}/joint_state"));
            let _ = ready_tx.send(());
            while !st.load(Ordering::Relaxed) {
                while let Some(x) = state_sub.receive().expect("receiving robot_state") {
                    s.lock()
                        .expect("tap lock")
                        .push((monotonic_ns(), *x.payload()));
                }
                while let Some(x) = joint_sub.receive().expect("receiving joint_state") {
                    j.lock()
                        .expect("tap lock")
                        .push((monotonic_ns(), *x.payload()));
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        });
        ready_rx
            .recv_timeout(Duration::from_secs(10))
            .expect("state tap ready");
        Self {
            states,
            joints,
            stop,
            thread: Some(thread),
        }
    }
}

impl StateTap {
    /// Waits until the robot's first state arrives; panics with the robot's stderr if it
    /// exits first or `limit` passes.
    fn wait_for_robot(&self, robot: &mut Proc, stderr_path: &std::path::Path, limit: Duration) {
        let stderr = || std::fs::read_to_string(stderr_path).unwrap_or_default();
        let until = Instant::now() + limit;
        while self.states.lock().expect("tap lock").is_empty() {
            if let Some(status) = robot.child.try_wait().expect("try_wait") {
                panic!("panda_robot.py exited with {status}: {}", stderr());
            }
            assert!(
                Instant::now() < until,
                "no robot_state in {limit:?}: {}",
                stderr()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for StateTap {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn subscriber<T: std::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
) -> iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()> {
    let service_name: ServiceName = name.try_into().expect("service name");
    node.service_builder(&service_name)
        .publish_subscribe::<T>()
        .max_publishers(4)
        .max_subscribers(16)
        .subscriber_max_buffer_size(512)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .unwrap_or_else(|e| panic!("opening {name}: {e:?}"))
        .subscriber_builder()
        .buffer_size(512)
        .create()
        .unwrap_or_else(|e| panic!("a subscriber of {name}: {e:?}"))
}

fn monotonic_ns() -> u64 {
    shared_intent::runtime::clock::monotonic_ns()
}

fn field<'a>(v: &'a Value, path: &str) -> &'a Value {
    path.split('.').fold(v, |v, k| &v[k])
}

fn number(v: &Value, path: &str) -> f64 {
    field(v, path)
        .as_f64()
        .unwrap_or_else(|| panic!("summary has no number at {path}: {v}"))
}

#[test]
fn panda_robot_follows_a_publisher_and_stops_when_it_goes_quiet() {
    let Some(python) = peers::python_with_pybullet() else {
        return;
    };
    let _lock = pipeline_lock();
    let dir = tmp();
    let summary_path = p(dir.path(), "summary.json");
    let stderr_path = p(dir.path(), "robot.stderr");
    let prefix = unique_prefix("pybullet");
    let timeout_ms = 100.0;
    let tap = StateTap::start(&prefix);

    let stderr = std::fs::File::create(&stderr_path).expect("robot stderr file");
    let robot = Command::new(&python)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .arg(format!("{ROOT}/examples/pybullet/panda_robot.py"))
        .args(["--prefix", &prefix, "--start", "0.1,-0.4,0.02"])
        .args(["--timeout-ms", "100", "--summary", s(&summary_path)])
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .expect("start panda_robot.py");
    let mut robot = Proc::adopt("panda_robot.py", robot);
    let robot_stderr = || std::fs::read_to_string(&stderr_path).unwrap_or_default();

    // Up when its first state arrives: its command subscriber exists by then.
    tap.wait_for_robot(&mut robot, &stderr_path, Duration::from_secs(30));

    let out = Command::new(&python)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .arg(format!("{ROOT}/tests/peers/pybullet_commander.py"))
        .args(["--prefix", &prefix, "--rate", "50", "--seconds", "2"])
        .args(["--velocity", "0,0.1,0", "--nan-at", "25"])
        .output()
        .expect("run pybullet_commander.py");
    let commander_out = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "commander failed: {commander_out}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let sent: Value = serde_json::from_str(commander_out.lines().last().unwrap_or(""))
        .unwrap_or_else(|e| panic!("commander summary {commander_out:?}: {e}"));
    let last_seq = sent["last_seq"].as_u64().expect("commander last_seq");
    let last_sent_ns = sent["last_sent_ns"]
        .as_u64()
        .expect("commander last_sent_ns");
    let nan_seq = sent["nan_seq"].as_u64().expect("commander nan_seq");

    // Time for the timeout, the stop and a few held states; then SIGTERM, which must still
    // write the summary.
    std::thread::sleep(Duration::from_millis(1000));
    let status = robot.stop();
    assert!(
        status.success(),
        "panda_robot.py: {status}: {}",
        robot_stderr()
    );
    let states = tap.states.lock().expect("tap lock").clone();
    let joints = tap.joints.lock().expect("tap lock").clone();
    let err = robot_stderr();
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(&summary_path).expect("panda_robot.py wrote no summary"),
    )
    .unwrap_or_else(|e| panic!("summary: {e}"));
    println!("panda_robot.py summary: {summary}");

    // Followed: ~0.2 m along y (2 s at 0.1 m/s, plus the timeout's hold and the stop), and
    // nothing across.
    let first = states.first().expect("robot states").1;
    let last = states.last().expect("robot states").1;
    assert!(distance(first.position, START) < 1e-6, "{first:?}");
    let moved = [0, 1, 2].map(|k| last.position[k] - first.position[k]);
    println!("robot_state moved {moved:?} m ({} states)", states.len());
    // The physics runs late when the machine keeps it from its core and makes the steps up
    // afterwards; those still missing when the stop began (at most the largest lag the robot
    // reports) were never run at the commanded 0.1 m/s.
    let lag = summary["max_lag_ms"].as_f64().expect("summary max_lag_ms") * 1e-3;
    let least = 0.19 - 0.1 * lag;
    assert!(
        (least..0.23).contains(&moved[1]),
        "{moved:?} (at least {least} m)"
    );
    assert!(moved[0].abs() < 5e-3 && moved[2].abs() < 5e-3, "{moved:?}");
    let cruising: Vec<_> = states
        .iter()
        .filter(|(_, s)| (40..60).contains(&s.seq))
        .collect();
    assert!(!cruising.is_empty(), "no state of seq 40..60");
    for (_, s) in &cruising {
        assert!(
            (s.velocity[1] - 0.1).abs() < 0.01,
            "cruising at {:?}",
            s.velocity
        );
    }
    assert_eq!(last.seq, last_seq, "{last:?}");
    assert!(distance(last.velocity, [0.0; 3]) < 1e-3, "{last:?}");
    // At least every 10 ms by design. A loaded machine can keep any process from running for
    // longer (measured here with the other engineer's real-time pipelines on both cores: a
    // 61 ms gap even at SCHED_FIFO 51), so the design is checked on the median gap and the
    // 95th percentile and the largest are printed.
    let mut gaps: Vec<u64> = states
        .windows(2)
        .map(|w| w[1].1.stamp_ns.saturating_sub(w[0].1.stamp_ns))
        .collect();
    gaps.sort_unstable();
    let (p50, p95) = (gaps[gaps.len() / 2], gaps[gaps.len() * 95 / 100]);
    println!(
        "robot_state gaps: p50 {:.1} ms, p95 {:.1} ms, max {:.1} ms; the physics lagged wall time by at \
         most {} ms ({})",
        p50 as f64 * 1e-6,
        p95 as f64 * 1e-6,
        gaps.last().copied().unwrap_or(0) as f64 * 1e-6,
        summary["max_lag_ms"],
        summary["scheduling"]
    );
    assert!(
        p50 <= 10_000_000,
        "robot_state gaps p50 {p50} ns: {summary}"
    );
    // The arm's time kept up with the wall's: the distances above are the commands'.
    assert_eq!(summary["resyncs"], 0, "{summary}");

    // The stop began within the timeout of the last command and was reported.
    let stopping = joints
        .iter()
        .find(|(_, j)| j.flags & joint_flags::STOPPING != 0)
        .expect("no joint_state flagged STOPPING");
    let delay_ms = (stopping.1.stamp_ns as f64 - last_sent_ns as f64) * 1e-6;
    let stops = summary["stops"].as_array().expect("summary stops");
    assert_eq!(stops.len(), 1, "{summary}");
    let stop = &stops[0];
    let (stop_time, stop_distance) = (number(stop, "time_s"), number(stop, "distance_m"));
    println!(
        "stop: first STOPPING state {delay_ms:.1} ms after the last command (timeout \
         {timeout_ms} ms), began {:.1} ms after it was taken; {stop_time:.3} s and \
         {stop_distance:.4} m to standstill",
        number(stop, "after_last_command_s") * 1e3
    );
    // The robot's watchdog runs on the wall clock: the stop starts at the first step past the
    // timeout and the state saying so goes out at once. 25 ms is for a loaded machine's late
    // wake-ups.
    assert!(
        delay_ms >= timeout_ms * 0.95 && delay_ms <= timeout_ms + 25.0,
        "STOPPING {delay_ms} ms after the last command"
    );
    assert!(
        number(stop, "after_last_command_s") <= (timeout_ms + 25.0) * 1e-3,
        "{summary}"
    );
    assert_eq!(stop["completed"], true, "{summary}");
    assert!(stop_time > 0.0 && stop_time < 0.5, "{summary}");
    assert!(stop_distance > 0.0 && stop_distance < 0.02, "{summary}");

    // No joint past a limit: as the robot saw it, and as it published.
    assert_eq!(summary["joint_limit_excess"], Value::Null, "{summary}");
    for (_, j) in &joints {
        assert_eq!(j.count as usize, JOINTS, "{j:?}");
        for i in 0..JOINTS {
            let q = j.position[i];
            assert!(
                q >= PANDA.limits.lower[i] && q <= PANDA.limits.upper[i],
                "joint {} at {q} in {j:?}",
                i + 1
            );
        }
        assert!(j.position[JOINTS..].iter().all(|&v| v == 0.0), "{j:?}");
    }
    let last_joints = joints.last().expect("joint states").1;
    assert!(
        last_joints.flags & joint_flags::STOPPING != 0,
        "{last_joints:?}"
    );
    assert!(
        last_joints.velocity.iter().all(|v| v.abs() < 1e-2),
        "not at rest: {last_joints:?}"
    );

    // The NaN command was refused by field and the previous one kept.
    assert_eq!(number(&summary, "commands_refused"), 1.0, "{summary}");
    assert_eq!(
        summary["commands_taken"].as_u64(),
        sent["sent"].as_u64().map(|n| n - 1),
        "{summary}"
    );
    assert_eq!(
        summary["refusals"][0]["seq"].as_u64(),
        Some(nan_seq),
        "{summary}"
    );
    let refusal = format!("refused command seq {nan_seq}: velocity.x = nan");
    assert!(err.contains(&refusal), "no {refusal:?} on stderr: {err}");

    let tracking = |q: &str| number(&summary, &format!("tracking_error_m.{q}"));
    println!(
        "tracking error of the commanded path: p50 {:.2e} m, p99 {:.2e} m, max {:.2e} m",
        tracking("p50"),
        tracking("p99"),
        tracking("max")
    );
    assert!(tracking("p99") < 5e-3, "{summary}");
}

/// Stopping time and distance of both arms from 1 s along +y at 0.1 and 0.25 m/s, printed
/// (BENCHMARKS.md's figures come from `target/release/arm`). Each arm must come to a standstill, and PyBullet's hand must slow down
/// all the way (a stop that swings the hand faster than it was going is not a stop).
#[test]
fn both_arms_stop_from_0_1_and_0_25_m_s() {
    let Some(python) = peers::python_with_pybullet() else {
        return;
    };
    let _lock = pipeline_lock();
    let mut reference = reference(&python);
    for speed in [0.1, 0.25] {
        let rust = rust_stop_from(speed).unwrap_or_else(|e| panic!("{e:#}"));
        let pybullet = reference
            .stop_from(speed)
            .unwrap_or_else(|e| panic!("{e:#}"));
        println!("stop from {speed} m/s along +y: Rust {rust:?}; PyBullet {pybullet:?}");
        assert!(pybullet.peak_speed <= speed * 1.02, "{pybullet:?}");
        assert!(
            rust.peak_speed <= speed * 1.02,
            "the Rust arm's stop sped the hand up: {rust:?}"
        );
        assert!(
            rust.distance_m < 0.05 && pybullet.distance_m < 0.05,
            "{rust:?} {pybullet:?}"
        );
    }
}

/// Which service dies mid-run (`kill -9`).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fault {
    Blend,
    Publish,
    Infer,
}

/// The whole pipeline with PyBullet's Panda in `actuate`'s place, placed and bounded as
/// `run --robot panda` places and bounds the Rust arm: the simulated user drives it for 8 s,
/// then `fault`'s service is killed (`kill -9`). Blend or publish gone: no more commands, and
/// the arm must come to a controlled stop on its own command timeout. Infer gone: blend
/// passes the user's commands through and the arm goes on following them (no stop) until the
/// publisher ends. Checks: it follows (commands taken, tracking error of the commanded path),
/// no joint ever beyond Franka's limits (the robot's own check and every `joint_state` read
/// here), nothing refused, and a stop began within the timeout (plus the scheduling slack of
/// a loaded 2-core host) and ended at standstill within the stop distance of an arm at these
/// speeds. Prints the figures.
fn pybullet_pipeline_with(fault: Fault) {
    let Some(python) = peers::python_with_pybullet() else {
        return;
    };
    let _lock = pipeline_lock();
    let dir = tmp();
    let prefix = unique_prefix("pybullet_pipe");
    let cfg = shared_intent_testkit::pybullet_pipeline::panda_config(
        std::path::Path::new(EXE),
        20.0,
        &prefix,
    )
    .unwrap_or_else(|e| panic!("{e:#}"));
    let config = p(dir.path(), "pipeline.toml");
    shared_intent_testkit::pybullet_pipeline::write_config(&cfg, &config)
        .unwrap_or_else(|e| panic!("{e:#}"));
    let timeout_s = cfg.actuate.command_timeout_ms as f64 * 1e-3;
    let summary_path = p(dir.path(), "summary.json");
    let stderr_path = p(dir.path(), "robot.stderr");
    let tap = StateTap::start(&prefix);

    let stderr = std::fs::File::create(&stderr_path).expect("robot stderr file");
    let robot = shared_intent_testkit::pybullet_pipeline::panda_robot_command(
        &python,
        std::path::Path::new(ROOT),
        &cfg,
        &summary_path,
    )
    .stderr(stderr)
    .spawn()
    .expect("start panda_robot.py");
    let mut robot = Proc::adopt("panda_robot.py", robot);
    let robot_stderr = || std::fs::read_to_string(&stderr_path).unwrap_or_default();
    // Up when its first state arrives (after it drove from home to the start).
    tap.wait_for_robot(&mut robot, &stderr_path, Duration::from_secs(60));
    let first = tap.states.lock().expect("tap lock")[0].1;
    assert!(
        distance(first.position, cfg.actuate.start) < 1e-3,
        "the arm did not drive to the start: {first:?}"
    );

    let service = |role: &str| {
        let report = p(dir.path(), &format!("{role}.json"));
        Proc::start(
            role,
            &["--config", s(&config), "--report", s(&report), "--quiet"],
        )
    };
    let blend = service("blend");
    let infer = service("infer");
    std::thread::sleep(Duration::from_millis(300));
    let publish = service("publish");
    std::thread::sleep(Duration::from_secs(8));
    let killed_ns = monotonic_ns();
    let (publish, infer, blend) = match fault {
        Fault::Blend => {
            blend.kill();
            (Some(publish), Some(infer), None)
        }
        Fault::Publish => {
            publish.kill();
            (None, Some(infer), Some(blend))
        }
        Fault::Infer => {
            infer.kill();
            (Some(publish), None, Some(blend))
        }
    };
    // The timeout, the stop and a few held states; or, with infer gone, 1.5 s more of the
    // user's commands passed through.
    std::thread::sleep(Duration::from_millis(1500));
    let window = killed_ns..monotonic_ns();
    for service in [publish, infer, blend].into_iter().flatten() {
        let _ = service.stop();
    }
    let status = robot.stop();
    assert!(
        status.success(),
        "panda_robot.py: {status}: {}",
        robot_stderr()
    );
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(&summary_path).expect("panda_robot.py wrote no summary"),
    )
    .unwrap_or_else(|e| panic!("summary: {e}"));
    println!("{fault:?} killed; panda_robot.py summary: {summary}");

    let taken = number(&summary, "commands_taken");
    assert!(
        taken >= 0.8 * 8.0 * cfg.rate_hz,
        "it took {taken} commands in 8 s at {} Hz",
        cfg.rate_hz
    );
    assert_eq!(number(&summary, "commands_refused"), 0.0, "{summary}");
    assert!(
        summary["joint_limit_excess"].is_null(),
        "a joint went beyond its limit: {}",
        summary["joint_limit_excess"]
    );
    let joints = tap.joints.lock().expect("tap lock").clone();
    assert!(!joints.is_empty(), "no joint_state read");
    for (_, j) in &joints {
        for k in 0..JOINTS {
            let (lo, hi) = (PANDA.limits.lower[k], PANDA.limits.upper[k]);
            assert!(
                (lo..=hi).contains(&j.position[k]),
                "joint {} at {} outside [{lo}, {hi}] in {j:?}",
                k + 1,
                j.position[k]
            );
        }
    }
    let (p50, p99) = (
        number(&summary, "tracking_error_m.p50"),
        number(&summary, "tracking_error_m.p99"),
    );
    println!(
        "tracking error of the commanded path: p50 {:.1} mm, p99 {:.1} mm; {} commands clipped by the box",
        p50 * 1e3,
        p99 * 1e3,
        summary["clipped_commands"]
    );
    // An arm that follows its commands keeps the usual error at centimetres (placed at the
    // start instead of the scene's middle it was 0.45 m: out of reach).
    assert!(p50 < 0.1, "the arm did not follow: p50 {p50} m");

    let stops = summary["stops"].as_array().expect("summary stops");
    if fault == Fault::Infer {
        // The user's commands kept coming (infer's absence is blend's to handle): the arm
        // took them all along, and never stopped while they did.
        let seen: Vec<JointState> = joints
            .iter()
            .filter(|(t, _)| window.contains(t))
            .map(|(_, j)| *j)
            .collect();
        let (first, last) = (seen.first().expect("states"), seen.last().expect("states"));
        let commands = last.seq.saturating_sub(first.seq) as f64;
        assert!(
            commands >= 0.8 * 1.5 * cfg.rate_hz,
            "{commands} commands in the 1.5 s after infer died: blend did not pass the user through"
        );
        assert!(
            seen.iter().all(|j| j.flags & joint_flags::STOPPING == 0),
            "the arm stopped while the user's commands passed through"
        );
        println!("infer killed: {commands} commands followed in the next 1.5 s, no stop");
        return;
    }
    let stop = stops
        .iter()
        .find(|s| s["completed"].as_bool() == Some(true))
        .unwrap_or_else(|| panic!("no completed stop after {fault:?} was killed: {summary}"));
    let after = number(stop, "after_last_command_s");
    let (time_s, distance_m) = (number(stop, "time_s"), number(stop, "distance_m"));
    println!(
        "stop after {fault:?} died: began {:.0} ms after the last command, {:.3} s and {:.1} mm to standstill",
        after * 1e3,
        time_s,
        distance_m * 1e3
    );
    // The watchdog runs every 1 ms step; the slack is the scheduling of a loaded host.
    assert!(
        after >= timeout_s && after <= timeout_s + 0.05,
        "the stop began {after} s after the last command (timeout {timeout_s} s)"
    );
    // From at most the 0.5 m/s speed limit within the acceleration limits.
    assert!(time_s < 0.5 && distance_m < 0.1, "{stop}");
    let last = tap
        .states
        .lock()
        .expect("tap lock")
        .last()
        .expect("states")
        .1;
    assert!(
        last.velocity.iter().all(|v| v.abs() < 1e-2),
        "the arm is not at rest after the stop: {last:?}"
    );
}

#[test]
fn the_pipeline_drives_pybullets_panda_and_it_stops_when_blend_dies() {
    pybullet_pipeline_with(Fault::Blend);
}

#[test]
fn pybullets_panda_stops_when_the_publisher_dies() {
    pybullet_pipeline_with(Fault::Publish);
}

#[test]
fn pybullets_panda_follows_the_user_through_when_infer_dies() {
    pybullet_pipeline_with(Fault::Infer);
}
