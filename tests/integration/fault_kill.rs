//! Faults with real processes: `kill -9` of each service in turn during a run. The others keep
//! running and stay safe, the restarted service rejoins the running pipeline and it recovers
//! within a second, the dead node is cleaned; after a crash of everything a fresh run works.
//! With the Franka Panda as actuate's robot: blend or the publisher killed → a controlled
//! stop beginning within the command timeout (its time and distance to standstill printed),
//! infer killed → the user's commands followed; never a joint state beyond a limit.

use crate::common;

use std::time::Duration;

use common::tap::CommandTap;
use common::*;
use ipc_types::{command_flags, Command};
use shared_intent::runtime::clock::monotonic_ns;

const RATE_HZ: u64 = 100;
const PERIOD_NS: u64 = 1_000_000_000 / RATE_HZ;
const TIMEOUT_MS: u64 = 100;
/// The bounds, the claims under test: safe stop within two periods of the timeout,
/// recovery within 1 s. Margins, measured on the 2-core CI machine with the pipeline lock
/// held (no other pipeline running), run as root (SCHED_FIFO services):
/// * safe stop: 108–109 ms after the last command. The actuator notices the timeout on its
///   next 10 ms tick, so 100–110 ms is inherent; the bound's second period is the slack for
///   scheduling, 10 ms, about ten times the wake-up delay of a SCHED_FIFO service here.
/// * recovery: 12–30 ms after the restart (process start, iceoryx2 join, first command);
///   the 1 s bound is over 30× that.
const STOP_BOUND_NS: u64 = TIMEOUT_MS * 1_000_000 + 2 * PERIOD_NS;
const RECOVERY_BOUND_NS: u64 = 1_000_000_000;
/// Commands expected in a stretch of `ms` milliseconds at RATE_HZ, with a margin of 2×: a
/// stretch fails only if the pipeline stalled for half of it.
fn at_least_half_of(ms: u64) -> usize {
    (ms * RATE_HZ / 1000 / 2) as usize
}

/// The four services under one prefix, the actuator logging every command it executes.
struct Rig {
    dir: tempfile::TempDir,
    prefix: String,
    actuator_runs: usize,
    /// `actuate --robot`: "point" or "panda".
    robot: &'static str,
}

impl Rig {
    fn new(name: &str) -> Self {
        Self {
            dir: tmp(),
            prefix: unique_prefix(name),
            actuator_runs: 0,
            robot: "point",
        }
    }

    /// The same rig with the Franka Panda as the actuator's robot (its report kept).
    fn with_panda(name: &str) -> Self {
        Self {
            robot: "panda",
            ..Self::new(name)
        }
    }

    fn report_path(&self, run: usize) -> std::path::PathBuf {
        p(self.dir.path(), &format!("actuate{run}.json"))
    }

    fn start(&mut self, role: &str) -> Proc {
        let rate = RATE_HZ.to_string();
        let mut args = vec!["--prefix", &self.prefix, "--rate", &rate, "--quiet"];
        let (log, report);
        let timeout = TIMEOUT_MS.to_string();
        if role == "actuate" {
            self.actuator_runs += 1;
            log = self.log_path(self.actuator_runs);
            report = self.report_path(self.actuator_runs);
            args.extend(["--command-timeout-ms", &timeout, "--log", s(&log)]);
            args.extend(["--robot", self.robot, "--report", s(&report)]);
        }
        Proc::start(role, &args)
    }

    fn log_path(&self, run: usize) -> std::path::PathBuf {
        p(self.dir.path(), &format!("commands{run}.csv"))
    }

    /// All four, downstream first so no pose is published into nothing.
    fn start_all(&mut self) -> [Proc; 4] {
        let actuate = self.start("actuate");
        let blend = self.start("blend");
        let infer = self.start("infer");
        std::thread::sleep(Duration::from_millis(300));
        let publish = self.start("publish");
        [publish, infer, blend, actuate]
    }

    fn dead_nodes(&self) -> Vec<String> {
        dead_nodes(&self.prefix)
    }
}

/// Waits up to `limit` for `pred` on the commands received after `since_ns`; returns the
/// receive time of the first that satisfies it.
fn first_after(
    tap: &CommandTap,
    since_ns: u64,
    limit: Duration,
    pred: impl Fn(&Command) -> bool,
) -> Option<u64> {
    let until = monotonic_ns() + limit.as_nanos() as u64;
    loop {
        if let Some((t, _)) = tap.after(since_ns).into_iter().find(|(_, c)| pred(c)) {
            return Some(t);
        }
        if monotonic_ns() > until {
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Every command the arm executed is finite and within the assistance speed limit.
fn assert_safe(rows: &[(u64, u32, i64, [f64; 3])]) {
    let limit = shared_intent::assist::AssistConfig::default().speed_limit;
    for r in rows {
        assert!(
            r.3.iter().all(|v| v.is_finite()),
            "non-finite command {r:?}"
        );
        let speed = r.3.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(
            speed <= limit + 1e-9,
            "command above the speed limit: {r:?}"
        );
    }
}

/// The commands received between the last one before the stop and the safe stop row: the
/// actuator must hold within two periods of its timeout after commands stop.
fn assert_stopped_in_time(log: &[(u64, u32, i64, [f64; 3])], received_ns: &[u64]) {
    let stop = log
        .iter()
        .position(|r| r.1 & command_flags::SAFE_STOP != 0)
        .expect("a safe-stop row in the command log");
    assert!(stop > 0, "safe stop before any command");
    assert_eq!(log[stop].3, [0.0; 3]);
    let gap = received_ns[stop] - received_ns[stop - 1];
    eprintln!(
        "safe stop {:.1} ms after the last command",
        gap as f64 * 1e-6
    );
    assert!(
        gap <= STOP_BOUND_NS,
        "safe stop {:.1} ms after the last command (bound {:.1} ms)",
        gap as f64 * 1e-6,
        STOP_BOUND_NS as f64 * 1e-6
    );
}

/// The receive time column of the actuator's log.
fn received_column(path: &std::path::Path) -> Vec<u64> {
    std::fs::read_to_string(path)
        .expect("command log")
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .nth(2)
                .and_then(|v| v.parse().ok())
                .expect("received_ns")
        })
        .collect()
}

/// Within a second of the restart; the figure is printed (`-- --nocapture`) for the record.
fn assert_recovered(rig: &Rig, restarted_ns: u64, back_ns: u64) {
    let ms = (back_ns - restarted_ns) as f64 * 1e-6;
    eprintln!("{}: recovered {ms:.0} ms after the restart", rig.prefix);
    assert!(
        back_ns - restarted_ns <= RECOVERY_BOUND_NS,
        "recovered {ms:.0} ms after the restart"
    );
}

fn kill9(proc: Proc) -> u64 {
    proc.signal(libc::SIGKILL);
    let mut proc = proc;
    proc.wait(Duration::from_secs(10));
    monotonic_ns()
}

#[test]
fn infer_killed_blend_passes_the_user_through_and_a_restart_recovers() {
    let mut rig = Rig::new("kill_infer");
    let [publish, infer, blend, actuate] = rig.start_all();
    let tap = CommandTap::start(&rig.prefix);
    let t0 = monotonic_ns();
    first_after(&tap, t0, Duration::from_secs(10), |c| {
        c.flags & command_flags::INTENT_STALE == 0
    })
    .expect("intent-based commands before the kill");

    let killed = kill9(infer);
    // Without intents: the user passes through, flagged stale, and nothing stops. The first
    // 100 ms are left out (intents still in flight); 400 ms at 100 Hz is 40 commands.
    std::thread::sleep(Duration::from_millis(500));
    let during = tap.after(killed + 100_000_000);
    assert!(
        during.len() >= at_least_half_of(400),
        "{} commands while infer was dead",
        during.len()
    );
    for (_, c) in &during {
        assert_eq!(c.flags, command_flags::INTENT_STALE, "{c:?}");
        assert_eq!(
            c.velocity, c.user_velocity,
            "not the user's own motion: {c:?}"
        );
    }

    let restarted = monotonic_ns();
    let infer = rig.start("infer");
    let back = first_after(&tap, restarted, Duration::from_secs(5), |c| {
        c.flags & command_flags::INTENT_STALE == 0
    })
    .expect("intents again after the restart");
    assert_recovered(&rig, restarted, back);
    assert!(rig.dead_nodes().is_empty(), "dead: {:?}", rig.dead_nodes());

    for proc in [publish, infer, blend] {
        assert!(proc.stop().success());
    }
    assert!(actuate.stop().success());
    let log = read_log(&rig.log_path(1));
    assert_safe(&log);
    // One command per pose throughout, in order: the kill cost the arm nothing.
    let moving: Vec<_> = log
        .iter()
        .filter(|r| r.1 & command_flags::SAFE_STOP == 0)
        .collect();
    for w in moving.windows(2) {
        assert_eq!(w[1].0, w[0].0 + 1, "gap or reorder at {w:?}");
    }
}

#[test]
fn blend_killed_the_arm_holds_and_a_restart_recovers() {
    let mut rig = Rig::new("kill_blend");
    let [publish, infer, blend, actuate] = rig.start_all();
    let tap = CommandTap::start(&rig.prefix);
    first_after(&tap, monotonic_ns(), Duration::from_secs(10), |_| true)
        .expect("commands before the kill");
    std::thread::sleep(Duration::from_millis(300));

    kill9(blend);
    std::thread::sleep(Duration::from_millis(400));
    let restarted = monotonic_ns();
    let blend = rig.start("blend");
    let back = first_after(&tap, restarted, Duration::from_secs(5), |_| true)
        .expect("commands again after the restart");
    assert_recovered(&rig, restarted, back);
    std::thread::sleep(Duration::from_millis(300));
    assert!(rig.dead_nodes().is_empty(), "dead: {:?}", rig.dead_nodes());

    for proc in [publish, infer, blend, actuate] {
        assert!(proc.stop().success());
    }
    let path = rig.log_path(1);
    let log = read_log(&path);
    assert_safe(&log);
    assert_stopped_in_time(&log, &received_column(&path));
    let stop = log
        .iter()
        .position(|r| r.1 & command_flags::SAFE_STOP != 0)
        .expect("safe stop");
    assert!(
        log[stop + 1..].len() > 10,
        "the arm did not move again after the restart"
    );
}

#[test]
fn publish_killed_the_arm_holds_and_a_restarted_device_is_followed_again() {
    let mut rig = Rig::new("kill_publish");
    let [publish, infer, blend, actuate] = rig.start_all();
    let tap = CommandTap::start(&rig.prefix);
    first_after(&tap, monotonic_ns(), Duration::from_secs(10), |c| {
        c.flags & command_flags::INTENT_STALE == 0
    })
    .expect("commands before the kill");

    kill9(publish);
    std::thread::sleep(Duration::from_millis(400));
    let restarted = monotonic_ns();
    // The device comes back counting from zero: a restarted writer, not stale input.
    let publish = rig.start("publish");
    let back = first_after(&tap, restarted, Duration::from_secs(5), |c| {
        c.flags & command_flags::INTENT_STALE == 0
    })
    .expect("intent-based commands again after the restart");
    assert_recovered(&rig, restarted, back);
    assert!(rig.dead_nodes().is_empty(), "dead: {:?}", rig.dead_nodes());

    for proc in [publish, infer, blend, actuate] {
        assert!(proc.stop().success());
    }
    let path = rig.log_path(1);
    let log = read_log(&path);
    assert_safe(&log);
    assert_stopped_in_time(&log, &received_column(&path));
}

#[test]
fn actuate_killed_the_others_keep_running_and_a_new_arm_joins() {
    let mut rig = Rig::new("kill_actuate");
    let [publish, infer, blend, actuate] = rig.start_all();
    let tap = CommandTap::start(&rig.prefix);
    first_after(&tap, monotonic_ns(), Duration::from_secs(10), |_| true)
        .expect("commands before the kill");

    let killed = kill9(actuate);
    std::thread::sleep(Duration::from_millis(400));
    // Upstream does not notice a missing reader: 400 ms at 100 Hz is 40 commands.
    let during = tap.after(killed);
    assert!(
        during.len() >= at_least_half_of(400),
        "{} commands after the kill",
        during.len()
    );
    assert!(during
        .iter()
        .any(|(_, c)| c.flags & command_flags::INTENT_STALE == 0));

    let restarted = monotonic_ns();
    let actuate = rig.start("actuate");
    std::thread::sleep(Duration::from_millis(1000));
    assert!(rig.dead_nodes().is_empty(), "dead: {:?}", rig.dead_nodes());
    for proc in [publish, infer, blend, actuate] {
        assert!(proc.stop().success());
    }
    let path = rig.log_path(2);
    let log = read_log(&path);
    assert_safe(&log);
    let received = received_column(&path);
    let first = *received.first().expect("the new arm executed commands");
    assert_recovered(&rig, restarted, first);
}

#[test]
fn after_everything_crashed_a_fresh_run_needs_no_manual_cleanup() {
    let mut rig = Rig::new("kill_all");
    let procs = rig.start_all();
    let tap = CommandTap::start(&rig.prefix);
    first_after(&tap, monotonic_ns(), Duration::from_secs(10), |_| true)
        .expect("commands before the crash");
    drop(tap);
    for proc in procs {
        kill9(proc);
    }
    assert!(!rig.dead_nodes().is_empty(), "the crash left no dead node?");

    brief_run(&rig.prefix);
    let left = left_behind(&rig.prefix);
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// The Panda's figures in the actuator's report, after a run with stops expected or not
/// (`None`: either; a stop at the end depends on how fast the services were stopped):
/// no joint state ever beyond a limit, and every stop a controlled one an arm can do (from
/// at most the speed limit, within the joint acceleration limits: well under 0.5 s and
/// 0.1 m); printed.
fn assert_panda_report(rig: &Rig, stops_expected: Option<bool>) {
    let report = read_report(&rig.report_path(1));
    let robot = &report["robot"];
    assert_eq!(robot["robot"], "panda", "{report}");
    assert_eq!(
        robot["limit_violations"], 0,
        "a joint beyond its limits: {robot}"
    );
    let stops = robot["stops"].as_array().expect("stops in the report");
    for st in stops {
        let (t, d) = (
            st["time_s"].as_f64().expect("time_s"),
            st["distance_m"].as_f64().expect("distance_m"),
        );
        eprintln!(
            "panda stop from {} m/s: {t:.3} s and {:.1} mm to standstill",
            st["speed"],
            d * 1e3
        );
        assert!(t > 0.0 && t < 0.5 && d < 0.1, "not a controlled stop: {st}");
    }
    if let Some(expected) = stops_expected {
        assert_eq!(
            !stops.is_empty(),
            expected,
            "stops {stops:?} (expected some: {expected})"
        );
    }
}

/// The Panda rig with `victim` (0: publish, 2: blend, as `start_all` orders them) killed
/// once intent-based commands flow: the arm must come to a controlled stop within the
/// command timeout, and no joint beyond a limit.
fn panda_killed_stops_in_time(name: &str, victim: usize) {
    let mut rig = Rig::with_panda(name);
    let mut procs: Vec<Proc> = rig.start_all().into();
    let tap = CommandTap::start(&rig.prefix);
    first_after(&tap, monotonic_ns(), Duration::from_secs(10), |c| {
        c.flags & command_flags::INTENT_STALE == 0
    })
    .expect("commands before the kill");
    std::thread::sleep(Duration::from_millis(500));
    kill9(procs.remove(victim));
    // The timeout, the stop, and the held arm.
    std::thread::sleep(Duration::from_millis(800));
    for proc in procs {
        assert!(proc.stop().success());
    }
    let path = rig.log_path(1);
    let log = read_log(&path);
    assert_safe(&log);
    assert_stopped_in_time(&log, &received_column(&path));
    assert_panda_report(&rig, Some(true));
}

#[test]
fn panda_blend_killed_a_controlled_stop_begins_within_the_timeout() {
    panda_killed_stops_in_time("kill_blend_panda", 2);
}

#[test]
fn panda_publish_killed_a_controlled_stop_begins_within_the_timeout() {
    panda_killed_stops_in_time("kill_publish_panda", 0);
}

#[test]
fn panda_infer_killed_the_user_passes_through_within_the_limits() {
    let mut rig = Rig::with_panda("kill_infer_panda");
    let [publish, infer, blend, actuate] = rig.start_all();
    let tap = CommandTap::start(&rig.prefix);
    first_after(&tap, monotonic_ns(), Duration::from_secs(10), |c| {
        c.flags & command_flags::INTENT_STALE == 0
    })
    .expect("intent-based commands before the kill");
    let killed = kill9(infer);
    std::thread::sleep(Duration::from_millis(500));
    // Without intents the user passes through and nothing stops.
    let during = tap.after(killed + 100_000_000);
    assert!(
        during.len() >= at_least_half_of(400),
        "{} commands while infer was dead",
        during.len()
    );
    let until = monotonic_ns();
    for proc in [publish, blend, actuate] {
        assert!(proc.stop().success());
    }
    let path = rig.log_path(1);
    let (log, received) = (read_log(&path), received_column(&path));
    assert_safe(&log);
    // The only stop may be the one after publish was stopped at the end.
    for (r, t) in log.iter().zip(&received) {
        assert!(
            r.1 & command_flags::SAFE_STOP == 0 || *t >= until,
            "a safe stop while the user's commands kept arriving: {r:?}"
        );
    }
    assert_panda_report(&rig, None);
}
