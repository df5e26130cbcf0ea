//! The two-host pipeline over Zenoh, on one machine: the "hosts" are two pipeline prefixes
//! (every iceoryx2 service and node name lives under its prefix, so the two share no shared
//! memory and meet only over Zenoh on loopback TCP). Real processes, real iceoryx2, real
//! Zenoh; the independent peer is the official Python binding (eclipse-zenoh), and network
//! faults come from the testkit's TCP fault proxy (this kernel has no netem).
//!
//! Both sides run on this machine's one CLOCK_MONOTONIC, which lets the test compare the
//! robot's log with its own clock (stall and resume instants); the pipeline does not rely on
//! it — the robot judges freshness on arrival (see `runtime::link_clock`).

use crate::common;

use std::net::{SocketAddr, TcpListener};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::*;
use ipc_types::command_flags;
use shared_intent::runtime::clock::monotonic_ns;
use shared_intent_testkit::fault_proxy::FaultProxy;

const TIMEOUT_MS: u64 = 100;
/// The bounds, the claims under test. Margins: the actuator's deadline fires
/// TIMEOUT_MS after the last command (a few ms after the last pose's arrival); the 50 ms
/// beyond it is the slack for scheduling on a loaded 2-core machine. Recovery is dominated by
/// the predictor's window filling again (tens of ms at 100 Hz); 1 s is the bound.
const STOP_BOUND_NS: u64 = 150_000_000;
const RECOVERY_BOUND_NS: u64 = 1_000_000_000;

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

/// One row of the actuator's command log.
#[derive(Debug, Clone, Copy)]
struct Row {
    seq: u64,
    stamp_ns: u64,
    received_ns: u64,
    velocity: [f64; 3],
    alpha: f64,
    flags: u32,
}

fn read_rows(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            // The last line may be half-written while the actuator runs.
            if f.len() < 18 {
                return None;
            }
            Some(Row {
                seq: f[0].parse().ok()?,
                stamp_ns: f[1].parse().ok()?,
                received_ns: f[2].parse().ok()?,
                velocity: [f[3].parse().ok()?, f[4].parse().ok()?, f[5].parse().ok()?],
                alpha: f[12].parse().ok()?,
                flags: f[14].parse().ok()?,
            })
        })
        .collect()
}

fn is_stop(r: &Row) -> bool {
    r.flags & command_flags::SAFE_STOP != 0
}

/// Waits (at most `within`) until the log satisfies `ok`.
fn wait_for_log(path: &Path, within: Duration, what: &str, ok: impl Fn(&[Row]) -> bool) {
    let until = Instant::now() + within;
    while !ok(&read_rows(path)) {
        assert!(Instant::now() < until, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// The robot side (`run --side robot`: bridge, infer, blend, actuate) listening on `port`.
struct Robot {
    dir: tempfile::TempDir,
    proc: Option<Proc>,
}

impl Robot {
    fn start(name: &str, port: u16, rate_hz: u32) -> Self {
        Self::start_with(
            name,
            &format!("listen = [\"tcp/127.0.0.1:{port}\"]\n"),
            rate_hz,
        )
    }

    /// `bridge`: the lines of its `[bridge]` section besides `side`.
    fn start_with(name: &str, bridge: &str, rate_hz: u32) -> Self {
        let dir = tmp();
        let cfg = p(dir.path(), "robot.toml");
        std::fs::write(
            &cfg,
            format!(
                "prefix = \"{}\"\nrate_hz = {rate_hz}\n[actuate]\ncommand_timeout_ms = {TIMEOUT_MS}\nlog = \"{}\"\n[bridge]\nside = \"robot\"\n{bridge}",
                unique_prefix(&format!("{name}_robot")),
                s(&p(dir.path(), "commands.csv"))
            ),
        )
        .unwrap();
        let _lock = pipeline_lock();
        let err = std::fs::File::create(p(dir.path(), "robot.err")).unwrap();
        let out = std::fs::File::create(p(dir.path(), "robot.out")).unwrap();
        let child = Command::new(EXE)
            .args([
                "run",
                "--side",
                "robot",
                "--config",
                s(&cfg),
                "--duration",
                "120",
            ])
            .stdout(out)
            .stderr(err)
            .spawn()
            .expect("start the robot side");
        let proc = Proc::adopt("robot side", child);
        Self {
            dir,
            proc: Some(proc),
        }
    }

    fn log(&self) -> std::path::PathBuf {
        p(self.dir.path(), "commands.csv")
    }

    /// The robot side's summary (its stdout), complete once it stopped.
    fn summary(&self) -> String {
        std::fs::read_to_string(p(self.dir.path(), "robot.out")).unwrap_or_default()
    }

    /// What the robot side wrote to stderr so far.
    fn stderr(&self) -> String {
        std::fs::read_to_string(p(self.dir.path(), "robot.err")).unwrap_or_default()
    }

    fn stop(&mut self) {
        if let Some(pr) = self.proc.take() {
            let status = pr.stop();
            assert!(status.success(), "the robot side failed: {status}");
        }
    }
}

/// The operator side as two processes (the publisher and its bridge) under its own prefix,
/// so the bridge alone can be killed and restarted.
struct Operator {
    cfg: std::path::PathBuf,
    dir: tempfile::TempDir,
    /// The bridge's stderr goes to a file (else the test's stderr), for [`Operator::zid`].
    bridge_log: bool,
    publish: Option<Proc>,
    bridge: Option<Proc>,
}

impl Operator {
    fn start(name: &str, connect: SocketAddr, rate_hz: u32) -> Self {
        Self::start_with(name, &format!("connect = [\"tcp/{connect}\"]\n"), rate_hz)
    }

    fn start_with(name: &str, bridge: &str, rate_hz: u32) -> Self {
        Self::start_logged(name, bridge, rate_hz, false)
    }

    /// As `start_with`; with `bridge_log`, the bridge's stderr goes to a file (see
    /// [`Operator::zid`]).
    fn start_logged(name: &str, bridge: &str, rate_hz: u32, bridge_log: bool) -> Self {
        let dir = tmp();
        let cfg = p(dir.path(), "operator.toml");
        std::fs::write(
            &cfg,
            format!(
                "prefix = \"{}\"\nrate_hz = {rate_hz}\n[bridge]\nside = \"operator\"\n{bridge}",
                unique_prefix(&format!("{name}_op")),
            ),
        )
        .unwrap();
        let mut op = Self {
            cfg,
            dir,
            bridge_log,
            publish: None,
            bridge: None,
        };
        op.start_bridge();
        op.publish = Some(Proc::start("publish", &["--config", s(&op.cfg), "--quiet"]));
        op
    }

    fn start_bridge(&mut self) {
        if !self.bridge_log {
            self.bridge = Some(Proc::start(
                "bridge",
                &["--config", s(&self.cfg), "--quiet"],
            ));
            return;
        }
        let err = std::fs::File::create(p(self.dir.path(), "bridge.err")).unwrap();
        let child = Command::new(EXE)
            .args(["bridge", "--config", s(&self.cfg), "--quiet"])
            .stdout(Stdio::null())
            .stderr(err)
            .spawn()
            .expect("start the operator's bridge");
        self.bridge = Some(Proc::adopt("bridge", child));
    }

    /// The Zenoh id its bridge logs when its session is open (`start_logged` with
    /// `bridge_log`); waits for it at most 30 s.
    fn zid(&self) -> String {
        let until = Instant::now() + Duration::from_secs(30);
        loop {
            let err = std::fs::read_to_string(p(self.dir.path(), "bridge.err")).unwrap_or_default();
            let zid = err
                .lines()
                .find_map(|l| Some(l.split_once("Zenoh id ")?.1.split_once(')')?.0.to_string()));
            if let Some(z) = zid {
                return z;
            }
            assert!(
                Instant::now() < until,
                "no Zenoh id in the operator bridge's log:\n{err}"
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn kill_bridge(&mut self) {
        if let Some(b) = self.bridge.take() {
            b.kill();
        }
    }

    fn stop(&mut self) {
        for pr in [self.publish.take(), self.bridge.take()]
            .into_iter()
            .flatten()
        {
            pr.stop();
        }
    }
}

/// The figures of one link failure, from the robot's command log.
#[derive(Debug)]
struct Outage {
    /// From the last pose's arrival (its command's stamp) to the safe stop.
    stop_after_last_pose_ns: u64,
    /// From `returned_ns` to the first assisted command after the stop.
    recovery_ns: u64,
    /// Commands executed after the stop.
    executed_after: usize,
    last_seq_before: u64,
    first_seq_after: u64,
}

fn outage(rows: &[Row], failed_at_ns: u64, returned_ns: impl Fn(&Row) -> u64) -> Outage {
    let stop = rows
        .iter()
        .position(|r| is_stop(r) && r.received_ns > failed_at_ns)
        .expect("a safe stop after the link failed");
    let last = rows[..stop]
        .iter()
        .rev()
        .find(|r| !is_stop(r))
        .expect("commands before the failure");
    let after: Vec<&Row> = rows[stop + 1..].iter().filter(|r| !is_stop(r)).collect();
    let first = after.first().expect("commands after the link returned");
    let assisted = after
        .iter()
        .find(|r| r.flags & command_flags::ASSISTED != 0)
        .expect("assisted commands after the link returned");
    Outage {
        stop_after_last_pose_ns: rows[stop].received_ns - last.stamp_ns,
        recovery_ns: assisted.received_ns.saturating_sub(returned_ns(first)),
        executed_after: after.len(),
        last_seq_before: last.seq,
        first_seq_after: first.seq,
    }
}

/// What must hold of every executed command: finite, α in range, and not older than the
/// timeout when executed (its stamp is the pose's arrival on the robot's clock).
fn check_every_command(rows: &[Row]) {
    for r in rows {
        assert!(
            r.velocity.iter().all(|v| v.is_finite()) && r.alpha.is_finite(),
            "non-finite command {r:?}"
        );
        if !is_stop(r) {
            let age = r.received_ns.saturating_sub(r.stamp_ns);
            assert!(
                age <= TIMEOUT_MS * 1_000_000,
                "seq {} executed {:.1} ms after its pose arrived",
                r.seq,
                age as f64 * 1e-6
            );
        }
    }
}

fn commands_after(rows: &[Row], t: u64) -> usize {
    rows.iter()
        .filter(|r| !is_stop(r) && r.received_ns > t)
        .count()
}

#[test]
fn killing_the_operator_bridge_stops_the_robot_safely_and_a_new_one_resumes_it() {
    let _lock = pipeline_lock();
    let port = free_port();
    let mut robot = Robot::start("kill", port, 100);
    let mut op = Operator::start("kill", ([127, 0, 0, 1], port).into(), 100);
    let log = robot.log();
    wait_for_log(
        &log,
        Duration::from_secs(60),
        "commands on the robot side",
        |r| {
            r.iter()
                .filter(|r| r.flags & command_flags::ASSISTED != 0)
                .count()
                > 50
        },
    );
    let killed_at = monotonic_ns();
    op.kill_bridge();
    // The log is buffered, so the stop is checked after the run; 1 s is ten timeouts.
    std::thread::sleep(Duration::from_secs(1));
    op.start_bridge();
    wait_for_log(
        &log,
        Duration::from_secs(30),
        "assistance after the restart",
        |r| {
            r.iter()
                .filter(|r| r.received_ns > killed_at && r.flags & command_flags::ASSISTED != 0)
                .count()
                > 50
        },
    );
    op.stop();
    robot.stop();
    let rows = read_rows(&log);
    check_every_command(&rows);
    // The link returned when the first pose after the stop arrived.
    let o = outage(&rows, killed_at, |first| first.stamp_ns);
    println!(
        "operator bridge killed: safe stop {:.1} ms after the last pose (seq {}), assistance {:.1} ms after the first pose of the new bridge (seq {}); {} commands after",
        o.stop_after_last_pose_ns as f64 * 1e-6,
        o.last_seq_before,
        o.recovery_ns as f64 * 1e-6,
        o.first_seq_after,
        o.executed_after
    );
    assert!(o.stop_after_last_pose_ns <= STOP_BOUND_NS, "{o:?}");
    assert!(o.recovery_ns <= RECOVERY_BOUND_NS, "{o:?}");
}

#[test]
fn a_stalled_link_stops_the_robot_safely_and_the_stale_burst_is_never_executed() {
    const RATE: u64 = 100;
    const STALL: Duration = Duration::from_secs(2);
    let _lock = pipeline_lock();
    let port = free_port();
    let mut robot = Robot::start("stall", port, RATE as u32);
    let proxy =
        FaultProxy::start("127.0.0.1:0", ([127, 0, 0, 1], port).into()).expect("the fault proxy");
    let mut op = Operator::start("stall", proxy.addr(), RATE as u32);
    let log = robot.log();
    wait_for_log(
        &log,
        Duration::from_secs(60),
        "commands on the robot side",
        |r| {
            r.iter()
                .filter(|r| r.flags & command_flags::ASSISTED != 0)
                .count()
                > 50
        },
    );
    let stalled_at = monotonic_ns();
    proxy.faults.stall();
    std::thread::sleep(STALL);
    let resumed_at = monotonic_ns();
    proxy.faults.resume();
    wait_for_log(
        &log,
        Duration::from_secs(30),
        "commands after the stall",
        |r| commands_after(r, resumed_at) > 100,
    );
    op.stop();
    robot.stop();
    let rows = read_rows(&log);
    check_every_command(&rows);
    let o = outage(&rows, stalled_at, |_| resumed_at);
    // The poses captured during the stall reach the robot in one burst when it ends; only
    // those younger than the timeout may be executed: nothing from the stall's first
    // (STALL − TIMEOUT) seconds, give or take 5 poses of scheduling.
    let stale_until = o.last_seq_before + (STALL.as_millis() as u64 - TIMEOUT_MS) * RATE / 1000 - 5;
    println!(
        "2 s stall: safe stop {:.1} ms after the last pose (seq {}), first pose executed after it seq {} (stale until about seq {stale_until}), assistance {:.1} ms after the link resumed; {} commands after",
        o.stop_after_last_pose_ns as f64 * 1e-6,
        o.last_seq_before,
        o.first_seq_after,
        o.recovery_ns as f64 * 1e-6,
        o.executed_after
    );
    assert!(o.stop_after_last_pose_ns <= STOP_BOUND_NS, "{o:?}");
    assert!(
        o.first_seq_after >= stale_until,
        "a stale pose of the stall was executed: {o:?}"
    );
    assert!(o.recovery_ns <= RECOVERY_BOUND_NS, "{o:?}");
}

#[test]
fn a_python_zenoh_operator_gets_a_command_for_99_percent_of_1000_poses() {
    let Some(py) = peers::python_with_zenoh() else {
        return;
    };
    let _lock = pipeline_lock();
    let port = free_port();
    let mut robot = Robot::start("python", port, 200);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/python/zenoh_operator.py");
    let out = Command::new(&py)
        .arg(&script)
        .args([
            "--connect",
            &format!("tcp/127.0.0.1:{port}"),
            "--poses",
            "1000",
            "--rate",
            "200",
            "--json",
        ])
        .stdin(Stdio::null())
        .stderr(Stdio::inherit())
        .output()
        .expect("run the Python operator");
    robot.stop();
    assert!(
        out.status.success(),
        "the Python operator failed: {}",
        out.status
    );
    let r = json_of(&out);
    println!("Python operator: {r}");
    let first = r["first_seq"].as_u64().unwrap();
    let last = r["last_seq"].as_u64().unwrap();
    let answered = r["answered"].as_u64().unwrap();
    assert_eq!(last - first + 1, 1000);
    // On the robot side: the actuator executed a command for ≥ 99 % of the counted poses.
    let rows = read_rows(&robot.log());
    check_every_command(&rows);
    let executed: std::collections::BTreeSet<u64> = rows
        .iter()
        .filter(|r| !is_stop(r) && (first..=last).contains(&r.seq))
        .map(|r| r.seq)
        .collect();
    println!(
        "robot side executed {} of 1000, the operator read {answered} back",
        executed.len()
    );
    assert!(executed.len() >= 990, "{} of 1000 executed", executed.len());
    // What the operator read back decodes to sensible values.
    assert!(answered >= 990, "{answered} of 1000 came back");
    assert_eq!(r["finite"], true);
    assert_eq!(r["goal_ids_known"], true);
    assert_eq!(r["alpha_in_range"], true);
    assert!(r["bad"].as_array().is_some_and(|b| b.is_empty()), "{r}");
    // One intent per pose infer inferred on: on overrun (a loaded host) it observes every
    // queued pose and infers on the newest only, by design, counting the rest as skipped.
    let summary = robot.summary();
    // The run's summary line: "commands received N, lost N, …, skipped by infer N, …".
    let skipped = summary
        .split(", ")
        .find_map(|f| f.strip_prefix("skipped by infer ")?.parse::<u64>().ok())
        .unwrap_or_else(|| panic!("no infer skip count in the robot side's summary: {summary}"));
    let intents = r["intents"].as_u64().unwrap();
    assert!(
        intents + skipped >= 990,
        "{intents} intents, {skipped} poses skipped on overrun: {r}"
    );
    // The user's velocity the robot computed is the Python hand's own, within 1 %, for all but
    // 1 % of the poses captured at least a quarter period after the one before (a burst gets a
    // floored time step by design and is counted apart; the sender keeps its poses half a
    // period apart even when woken late, so a loaded host stretches its schedule instead of
    // bursting: one CI run saw 202 bursts before it did); at most a fifth may be bursts. Not
    // exactly the hand's: the robot side puts the sender's stamps on its clock by a base
    // (offset + best one-way delay) that steps when a faster message arrives (while the link
    // settles) or a window of its minimum rolls over, and a pose whose interval holds a step
    // has its finite difference scaled by step / interval (here up to 27 % on a pose or two
    // right after the warm-up, about 1 % where a window rolls over, bit for bit the rest).
    // Differencing arrival times instead would miss on most poses.
    let checked = r["user_velocity_checked"].as_u64().unwrap();
    assert!(checked >= 800, "{r}");
    let within = r["user_velocity_within_1_percent"].as_u64().unwrap();
    assert!(100 * within >= 99 * checked, "{r}");
    // The hand heads for goal 0 (id 10): by the end every command blended with an intent
    // names it and assists, give or take 10 %. A command whose intent came late (a loaded
    // host) passes the hand through unassisted by design and is flagged INTENT_STALE, so it
    // is left out; at least 30 of the last 100 must still have had their intent.
    let with_intent = r["last_100_with_intent"].as_u64().unwrap();
    assert!(
        with_intent >= 30,
        "{with_intent} of the last 100 had an intent: {r}"
    );
    let enough = (with_intent * 9).div_ceil(10);
    assert!(
        r["last_100_predict_target"].as_u64().unwrap() >= enough,
        "{r}"
    );
    assert!(r["last_100_assisted"].as_u64().unwrap() >= enough, "{r}");
    // The latencies since capture include the hop from the operator's host: the robot side
    // budgets it ([bridge] link_budget_us) rather than flagging the network as a miss.
    assert!(
        summary.contains("pose_to_infer and end_to_end span the link from the operator's host: their budgets include 5000 µs"),
        "{summary}"
    );
    let row = |stage: &str| {
        summary
            .lines()
            .find(|l| {
                let mut words = l.split_whitespace();
                words.next() == Some(stage)
                    && words.next().is_some_and(|n| n.parse::<u64>().is_ok())
            })
            .unwrap_or_else(|| panic!("no {stage} row: {summary}"))
            .to_string()
    };
    assert!(row("end_to_end").contains("5250 @p99"), "{summary}");
    assert!(row("pose_to_infer").contains("5100 @p99"), "{summary}");
    assert!(row("inference").contains(" 100 @p99"), "{summary}");
}

/// The test's certificates, made with `openssl`: an authority, the robot (the listener, named
/// for 127.0.0.1), the operator, a "monitor" the authority signed under another name, and an
/// intruder calling itself "operator" under an authority of its own.
fn make_certificates(dir: &Path) -> Option<()> {
    let probe = Command::new("openssl")
        .arg("version")
        .stdin(Stdio::null())
        .output()
        .map_err(|e| format!("cannot run openssl: {e}"))
        .and_then(|o| {
            o.status
                .success()
                .then_some(())
                .ok_or("openssl version failed".into())
        });
    peers::require_peer(
        "openssl",
        "install openssl (`apt-get install openssl`)",
        probe,
    )?;
    let run = |args: &[String]| {
        let o = Command::new("openssl")
            .args(args)
            .current_dir(dir)
            .stdin(Stdio::null())
            .output()
            .expect("run openssl");
        assert!(
            o.status.success(),
            "openssl {args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let words = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
    std::fs::write(
        dir.join("leaf.cnf"),
        "subjectAltName=IP:127.0.0.1,DNS:localhost\nextendedKeyUsage=serverAuth,clientAuth\nbasicConstraints=CA:FALSE\n",
    )
    .unwrap();
    let ec = "-newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
    for ca in ["ca", "rogue_ca"] {
        run(&words(&format!(
            "req -x509 {ec} -keyout {ca}.key -out {ca}.pem -days 2 -subj /CN={ca}"
        )));
    }
    for (name, cn, ca) in [
        ("robot", "robot", "ca"),
        ("operator", "operator", "ca"),
        ("monitor", "monitor", "ca"),
        ("intruder", "operator", "rogue_ca"),
    ] {
        run(&words(&format!(
            "req {ec} -keyout {name}.key -out {name}.csr -subj /CN={cn}"
        )));
        run(&words(&format!(
            "x509 -req -in {name}.csr -CA {ca}.pem -CAkey {ca}.key -CAcreateserial -out {name}.pem -days 2 -extfile leaf.cnf"
        )));
    }
    Some(())
}

fn tls_section(dir: &Path, name: &str, ca: &str) -> String {
    format!(
        "[bridge.tls]\nca = \"{}\"\ncert = \"{}\"\nkey = \"{}\"\n",
        s(&dir.join(format!("{ca}.pem"))),
        s(&dir.join(format!("{name}.pem"))),
        s(&dir.join(format!("{name}.key")))
    )
}

#[test]
fn with_tls_and_access_control_only_the_operator_gets_poses_through() {
    let certs = tmp();
    if make_certificates(certs.path()).is_none() {
        return;
    }
    let _lock = pipeline_lock();
    let port = free_port();
    let endpoint = format!("\"tls/127.0.0.1:{port}\"");
    let robot = Robot::start_with(
        "tls",
        &format!(
            "listen = [{endpoint}]\noperators = [\"operator\"]\n{}",
            tls_section(certs.path(), "robot", "ca")
        ),
        100,
    );
    let log = robot.log();
    let peer = |name: &str, ca: &str| {
        Operator::start_logged(
            &format!("tls_{name}"),
            &format!(
                "connect = [{endpoint}]\n{}",
                tls_section(certs.path(), name, ca)
            ),
            100,
            true,
        )
    };
    // The operator, with its certificate, drives the robot.
    let mut op = peer("operator", "ca");
    let operator_zid = op.zid();
    wait_for_log(
        &log,
        Duration::from_secs(60),
        "the operator's commands",
        |r| {
            r.iter()
                .filter(|r| r.flags & command_flags::ASSISTED != 0)
                .count()
                > 50
        },
    );
    op.stop();
    let operator_gone = monotonic_ns();
    // Ten timeouts: the operator's last poses are through (the log is checked after the run).
    std::thread::sleep(Duration::from_secs(1));
    let quiet_from = monotonic_ns();
    // An intruder without a valid certificate (its own authority), then a peer the
    // authority signed but under another name: each publishes poses for 4 s.
    let mut zids = Vec::new();
    for (name, ca) in [("intruder", "rogue_ca"), ("monitor", "ca")] {
        let mut p = peer(name, ca);
        std::thread::sleep(Duration::from_secs(4));
        zids.push(p.zid());
        p.stop();
    }
    let monitor_zid = &zids[1];
    let mut robot = robot;
    let err = robot.stderr();
    robot.stop();
    let rows = read_rows(&log);
    check_every_command(&rows);
    let leaked = commands_after(&rows, quiet_from);
    println!(
        "TLS + access control: {} commands for the operator, {leaked} for the intruder and the wrongly named peer",
        rows.iter().filter(|r| !is_stop(r) && r.received_ns < operator_gone).count()
    );
    assert_eq!(
        leaked, 0,
        "a pose of a peer without the operator's certificate got through"
    );
    // The robot side said whom the operator rule refused: the monitor, once (not once per
    // pose: it published 400), by certificate name, Zenoh id and address, and why.
    let refused: Vec<&str> = err.lines().filter(|l| l.contains("refused peer")).collect();
    println!("the robot side's refusals:\n{}", refused.join("\n"));
    assert_eq!(
        refused.len(),
        1,
        "the wrongly named peer was not logged exactly once:\n{err}"
    );
    for part in [
        "\"monitor\"",
        monitor_zid.as_str(),
        "tls/127.0.0.1:",
        "not among [bridge] operators",
    ] {
        assert!(refused[0].contains(part), "{part} missing: {}", refused[0]);
    }
    assert!(
        !err.lines()
            .any(|l| l.contains("refused") && l.contains(&operator_zid)),
        "the operator was logged as refused:\n{err}"
    );
    // The intruder never got past the handshake: that is logged too (rate-limited, without
    // its address, which Zenoh does not give the application).
    let handshakes: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("refused a TLS connection, its handshake failed"))
        .collect();
    println!(
        "the robot side's refused handshakes:\n{}",
        handshakes.join("\n")
    );
    let handshakes = handshakes.len();
    assert!(
        (1..=2).contains(&handshakes),
        "{handshakes} lines about the intruder's refused handshakes:\n{err}"
    );
}
