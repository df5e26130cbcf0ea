//! A foreign process that only knows docs/interfaces.md — the Python client over the official
//! iceoryx2 binding with ctypes structures — publishes hand poses and goals into the real
//! infer/blend/actuate services and reads the commands back. Needs SHARED_INTENT_PYTHON naming a
//! Python with `iceoryx2==0.10.0` (`.ci/run` installs one); fails under CI without it, skips
//! loudly elsewhere (tests/integration/common/peers.rs).

use crate::common;

use std::process::Command;
use std::time::Duration;

use common::*;

#[test]
fn python_client_publishes_poses_and_reads_commands() {
    run_client(&[], &[], 2, true);
}

/// The same with a goal set at the contract's capacity: a 16 × 8 grid at 5 cm on a table,
/// the client heading for one in the middle.
#[test]
fn python_client_with_128_goals() {
    let goals: Vec<String> = (0..ipc_types::MAX_GOALS)
        .map(|i| {
            let (col, row) = ((i % 16) as f64, (i / 16) as f64);
            format!("{:.3},{:.3},0.1", -0.375 + 0.05 * col, 0.2 + 0.05 * row)
        })
        .collect();
    // Whether the assistance acts among 128 goals 5 cm apart is the clutter study's question
    // (BENCHMARKS.md), not this one's: here the layout is.
    run_client(
        &goals,
        &["--target", "72"],
        ipc_types::MAX_GOALS as u64,
        false,
    );
}

/// Obstacles from a foreign process: the Python client publishes a ball on
/// `PREFIX/obstacles` right on its hand's straight path to the goal (none in any config);
/// infer and actuate take it over real shared memory, and the robot state the client reads
/// back never enters the ball (at most a step into its 2 cm margin). The control, the same
/// run with actuate's fixture off, does drive the robot into the ball: the ball is in the way.
#[test]
fn obstacles_from_a_python_peer_keep_the_robot_out() {
    let Some(python) = peers::python_with_iceoryx2() else {
        return;
    };
    let held = closest_to_the_ball(&python, true);
    assert!(
        held > 0.02 - 0.005,
        "with the fixture the robot came {held} m from the ball's surface"
    );
    let free = closest_to_the_ball(&python, false);
    assert!(
        free < 0.0,
        "without the fixture the robot still kept {free} m off the ball: the ball is not in the way"
    );
}

/// The robot's closest approach to the ball's surface in one run of the client (m).
fn closest_to_the_ball(python: &str, fixture: bool) -> f64 {
    let root = env!("CARGO_MANIFEST_DIR");
    let dir = tmp();
    let model = p(dir.path(), "model.json");
    write_linear_model(&model);
    let prefix = unique_prefix("pyobst");
    // The robot starts where the hand does, so it moves along the hand's path.
    let config = p(dir.path(), "pipeline.toml");
    std::fs::write(
        &config,
        format!(
            "prefix = \"{prefix}\"\nrate_hz = 100\n[actuate]\nstart = [0.0, -0.5, 0.1]\n\
             [obstacles]\nfixture = {fixture}\n"
        ),
    )
    .expect("config");
    let common = ["--config", s(&config), "--quiet"];
    let actuate = Proc::start("actuate", &common);
    let blend = Proc::start("blend", &common);
    let infer = Proc::start("infer", &[&common[..], &["--model", s(&model)]].concat());
    std::thread::sleep(Duration::from_millis(500));
    // The hand goes from (0, -0.5, 0.1) to goal 0 at (-0.2, 0, 0); the ball sits halfway.
    let out = Command::new(python)
        .arg(format!("{root}/examples/python/client.py"))
        .args([
            "--prefix",
            &prefix,
            "--count",
            "150",
            "--rate",
            "100",
            "--quiet",
            "--obstacle=-0.1,-0.25,0.05,0.04",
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
    assert_eq!(summary["commands_for_our_poses"], 150, "{summary}");
    for s in [infer, blend, actuate] {
        assert!(s.stop().success());
    }
    summary["closest_to_obstacle_surface_m"]
        .as_f64()
        .unwrap_or_else(|| panic!("no closest approach in {summary}"))
}

fn run_client(goal_args: &[String], target: &[&str], goal_count: u64, expect_assisted: bool) {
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
        // `--goal=X` since a negative X would read as an option.
        .args(goal_args.iter().map(|g| format!("--goal={g}")))
        .args(target)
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
    if expect_assisted {
        assert!(summary["assisted"].as_u64().unwrap_or(0) > 0, "{summary}");
    }
    // The intents answered the client's own goal set, all of it, as distributions.
    assert!(
        summary["intents_on_our_goals"].as_u64().unwrap_or(0) >= 100,
        "{summary}"
    );
    assert_eq!(
        summary["intent_goal_counts"],
        serde_json::json!([goal_count]),
        "{summary}"
    );
    let sum_error = summary["worst_probability_sum_error"]
        .as_f64()
        .unwrap_or(f64::NAN);
    assert!(sum_error < 1e-9, "{summary}");
    for s in [infer, blend, actuate] {
        assert!(s.stop().success());
    }
}
