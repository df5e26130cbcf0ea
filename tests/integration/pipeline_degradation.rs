//! Safe degradation with real processes: the blender passes the user through when the
//! intents stop, the actuator stops (zero velocity, flag safe stop) when the commands stop.

use crate::common;

use std::time::Duration;

use common::*;
use iceoryx2::prelude::*;
use ipc_types::{command_flags, RobotState, ServiceNames, Topic};

/// The latest robot state on `prefix`, read as any foreign process would.
fn latest_state(prefix: &str, wait: Duration) -> Option<RobotState> {
    let node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .ok()?;
    let name = ServiceNames::new(prefix).ok()?.of(Topic::RobotState);
    let service = node
        .service_builder(&name.as_str().try_into().ok()?)
        .publish_subscribe::<RobotState>()
        .open_or_create()
        .map_err(|e| eprintln!("cannot open {name}: {e:?}"))
        .ok()?;
    let sub = service.subscriber_builder().create().ok()?;
    let until = std::time::Instant::now() + wait;
    let mut last = None;
    while std::time::Instant::now() < until {
        loop {
            match sub.receive() {
                Ok(Some(s)) => last = Some(*s.payload()),
                Ok(None) => break,
                Err(e) => panic!("receiving robot state: {e:?}"),
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    last
}

#[test]
fn actuator_stops_safely_when_commands_stop() {
    let dir = tmp();
    let prefix = unique_prefix("safestop");
    let poses = p(dir.path(), "poses.csv");
    let goals = p(dir.path(), "goals.csv");
    let log = p(dir.path(), "log.csv");
    let report = p(dir.path(), "actuate.json");
    write_path(
        &poses,
        [0.0; 3],
        [0.3, 0.0, 0.0],
        [0.3, 0.0, 0.0],
        0,
        5000,
        0.0005,
    );
    write_goals(&goals, &[[0.3, 0.0, 0.0], [-0.3, 0.0, 0.0]]);
    let common = ["--prefix", &prefix, "--rate", "100"];
    let actuate = Proc::start(
        "actuate",
        &[
            &common[..],
            &[
                "--command-timeout-ms",
                "100",
                "--log",
                s(&log),
                "--report",
                s(&report),
                "--quiet",
            ],
        ]
        .concat(),
    );
    let blend = Proc::start("blend", &[&common[..], &["--quiet"]].concat());
    std::thread::sleep(Duration::from_millis(300));
    let publish = Proc::start(
        "publish",
        &[
            &common[..],
            &["--csv", s(&poses), "--goals", s(&goals), "--quiet"],
        ]
        .concat(),
    );
    // Timing margins (2-core CI machine, pipeline lock held): the services are joined and
    // commands flow within ~50 ms of the publisher's start, so 1.5 s is 30×; a 200 ms look
    // sees ~20 robot states at 100 Hz and needs one.
    std::thread::sleep(Duration::from_millis(1500));
    // The arm moves while commands flow.
    let moving = latest_state(&prefix, Duration::from_millis(200)).expect("robot state");
    assert!(moving.velocity[0] > 0.0, "arm should move: {moving:?}");
    blend.kill(); // commands stop without warning
                  // The safe stop comes 100–110 ms after the last command (timeout 100 ms, 10 ms ticks;
                  // fault_kill.rs measures it): 600 ms is over 5× that.
    std::thread::sleep(Duration::from_millis(600));
    let held = latest_state(&prefix, Duration::from_millis(300)).expect("robot state");
    assert_eq!(held.velocity, [0.0; 3], "arm must hold after the timeout");
    publish.kill();
    assert!(actuate.stop().success());
    let rows = read_log(&log);
    let stop = rows
        .iter()
        .position(|r| r.1 & command_flags::SAFE_STOP != 0)
        .expect("a safe-stop row in the command log");
    assert_eq!(rows[stop].3, [0.0; 3]);
    assert!(stop > 50, "commands were executed before the stop");
    let r = read_report(&report);
    assert_eq!(r["safe_stops"], 1);
    // The killed blend and publisher left their nodes behind; the next service to start
    // removes what is left, and once it stops nothing of the pipeline remains.
    let next = Proc::start("actuate", &["--prefix", &prefix, "--quiet"]);
    std::thread::sleep(Duration::from_millis(300));
    assert!(next.stop().success());
    let left = left_behind(&prefix);
    assert!(left.is_empty(), "left behind after a crash: {left:?}");
}

#[test]
fn blender_passes_the_user_through_when_intents_stop() {
    let dir = tmp();
    let prefix = unique_prefix("passthrough");
    let poses = p(dir.path(), "poses.csv");
    let goals = p(dir.path(), "goals.csv");
    let model = p(dir.path(), "model.json");
    let log = p(dir.path(), "log.csv");
    write_path(
        &poses,
        [0.0, -0.3, 0.0],
        [0.3, 0.0, 0.0],
        [0.3, 0.0, 0.0],
        0,
        5000,
        0.001,
    );
    write_goals(&goals, &[[0.3, 0.0, 0.0], [-0.3, 0.0, 0.0]]);
    write_linear_model(&model);
    let common = ["--prefix", &prefix, "--rate", "100"];
    let actuate = Proc::start(
        "actuate",
        &[&common[..], &["--log", s(&log), "--quiet"]].concat(),
    );
    let blend = Proc::start("blend", &[&common[..], &["--quiet"]].concat());
    let infer = Proc::start(
        "infer",
        &[&common[..], &["--model", s(&model), "--quiet"]].concat(),
    );
    std::thread::sleep(Duration::from_millis(400));
    let publish = Proc::start(
        "publish",
        &[
            &common[..],
            &["--csv", s(&poses), "--goals", s(&goals), "--quiet"],
        ]
        .concat(),
    );
    // 1.5 s of each phase at 100 Hz is ~150 commands (less the ~50 ms start-up); the
    // checks below need 50 of each, a margin of about 3×.
    std::thread::sleep(Duration::from_millis(1500));
    infer.kill(); // intents stop without warning
    std::thread::sleep(Duration::from_millis(1500));
    publish.kill();
    std::thread::sleep(Duration::from_millis(100));
    assert!(blend.stop().success());
    assert!(actuate.stop().success());
    let rows: Vec<_> = read_log(&log)
        .into_iter()
        .filter(|r| r.1 & command_flags::SAFE_STOP == 0)
        .collect();
    assert!(rows.len() > 200, "{} commands", rows.len());
    // With the intents: assisted commands naming goal 0.
    let assisted = rows
        .iter()
        .filter(|r| r.1 & command_flags::ASSISTED != 0 && r.2 == 0)
        .count();
    assert!(
        assisted > 50,
        "{assisted} assisted commands before infer was killed"
    );
    // After infer died: the user passes through, flagged stale, no goal.
    let tail = &rows[rows.len() - 50..];
    for r in tail {
        assert_eq!(r.1, command_flags::INTENT_STALE, "{r:?}");
        assert_eq!(r.2, i64::from(u32::MAX), "{r:?}");
    }
    // Every pose seq got a command, in order, though infer died mid-run.
    for w in rows.windows(2) {
        assert_eq!(w[1].0, w[0].0 + 1, "gap or reorder at {:?}", w);
    }
}
