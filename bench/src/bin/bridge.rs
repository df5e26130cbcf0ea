//! The two-host bridge over Zenoh, on loopback: what it adds to the latency, and what link
//! faults do to the prediction and the safe stop (feature `zenoh`).
//!
//! Each run starts a robot side (`shared-intent run --side robot`: bridge, infer, blend,
//! actuate, logging every executed command) and an operator bridge under two prefixes; this
//! process is the operator's device on the operator's iceoryx2 (it publishes the goal set
//! and hand poses, and reads the commands that come back), so it knows every pose's capture
//! time. Both sides are on this machine's one CLOCK_MONOTONIC, so "pose on A → command on
//! B" is the actuator's receive time minus the capture time (between two hosts it would need
//! the offset estimate the bridge logs), and "and back" is the command's arrival here.
//!
//! Beside each rate, in the same run: a bare Zenoh round trip (two sessions on loopback
//! TCP, one echoing every 80-byte sample back) at the same rate, with the bridge's QoS.
//!
//! Faults come from the testkit's TCP relay between the two bridges: added delay, then a
//! stall of the link. The hand goes to goal 0, then turns to goal 1; accuracy is the share
//! of commands naming the goal the hand was heading for when its pose was captured.
//!
//!     cargo run --release -p shared-intent-bench --features zenoh --bin bridge

use std::collections::BTreeMap;
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{bail, Context};
use clap::Parser;
use ipc_types::{command_flags, Command, GoalSet, HandPose, Topic};
use shared_intent::runtime::clock::{monotonic_ns, sleep_until_ns};
use shared_intent::runtime::iceoryx::ports::Ports;
use shared_intent_bench::cpu::{load_average, steal_percent, steal_ticks};
use shared_intent_bench::stats::{Lat, Pct};
use shared_intent_testkit::fault_proxy::FaultProxy;
use zenoh::Wait;

#[derive(Debug, Parser)]
struct Args {
    /// The shared-intent binary (built with --features zenoh) [default: next to this one].
    #[arg(long)]
    exe: Option<PathBuf>,
    /// Seconds of measured poses per rate.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    /// Pose rates of the latency table, Hz.
    #[arg(long, value_delimiter = ',', default_values_t = [50.0, 200.0, 1000.0])]
    rates: Vec<f64>,
    /// Added one-way delays of the fault table, ms.
    #[arg(long, value_delimiter = ',', default_values_t = [0u64, 5, 20, 50])]
    delays_ms: Vec<u64>,
    /// Length of the stall in each fault run, s.
    #[arg(long, default_value_t = 2.0)]
    stall_s: f64,
    /// Pose rate of the fault runs, Hz.
    #[arg(long, default_value_t = 100.0)]
    fault_rate: f64,
}

const GOALS: [[f64; 3]; 2] = [[0.2, 0.0, 0.1], [-0.2, 0.0, 0.1]];
const START: [f64; 3] = [0.0, 0.3, 0.1];
const SPEED: f64 = 0.05;
const TIMEOUT_MS: u64 = 100;

fn free_port() -> anyhow::Result<u16> {
    Ok(TcpListener::bind("127.0.0.1:0")?.local_addr()?.port())
}

fn unique(name: &str) -> String {
    format!(
        "si_bench_{name}_{}_{}",
        std::process::id(),
        monotonic_ns() % 1_000_000_000
    )
}

/// A child process killed (by its own pid) when dropped.
struct Kid(Child, &'static str);

impl Kid {
    fn start(what: &'static str, exe: &Path, args: &[&str], log: &Path) -> anyhow::Result<Self> {
        let err = std::fs::File::create(log)?;
        let c = Process::new(exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(err)
            .spawn()
            .with_context(|| format!("cannot start {what}"))?;
        Ok(Self(c, what))
    }

    /// SIGTERM and a drained exit (SIGKILL after 20 s).
    fn stop(mut self) -> anyhow::Result<()> {
        // SAFETY: signalling our own child.
        unsafe { libc::kill(self.0.id() as i32, libc::SIGTERM) };
        for _ in 0..2000 {
            if let Some(s) = self.0.try_wait()? {
                if !s.success() {
                    bail!("{} exited with {s}", self.1);
                }
                return Ok(());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        bail!("{} did not stop", self.1)
    }
}

impl Drop for Kid {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// A robot side and an operator bridge, the operator's connect going through `via` (a
/// proxy port) or straight to the robot.
struct Rig {
    dir: PathBuf,
    robot: Option<Kid>,
    bridge: Option<Kid>,
    op_prefix: String,
}

impl Rig {
    fn start(
        exe: &Path,
        dir: &Path,
        rate: f64,
        via: Option<u16>,
        robot_port: u16,
    ) -> anyhow::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let log = dir.join("commands.csv");
        let robot_cfg = dir.join("robot.toml");
        std::fs::write(
            &robot_cfg,
            format!(
                "prefix = \"{}\"\nrate_hz = {rate}\n[actuate]\ncommand_timeout_ms = {TIMEOUT_MS}\nlog = \"{}\"\n[bridge]\nside = \"robot\"\nlisten = [\"tcp/127.0.0.1:{robot_port}\"]\n",
                unique("robot"),
                log.display()
            ),
        )?;
        let op_prefix = unique("op");
        let op_cfg = dir.join("operator.toml");
        std::fs::write(
            &op_cfg,
            format!(
                "prefix = \"{op_prefix}\"\nrate_hz = {rate}\n[bridge]\nside = \"operator\"\nconnect = [\"tcp/127.0.0.1:{}\"]\n",
                via.unwrap_or(robot_port)
            ),
        )?;
        let s = |p: &Path| p.display().to_string();
        let robot = Kid::start(
            "robot side",
            exe,
            &[
                "run",
                "--side",
                "robot",
                "--config",
                &s(&robot_cfg),
                "--duration",
                "600",
            ],
            &dir.join("robot.err"),
        )?;
        let bridge = Kid::start(
            "operator bridge",
            exe,
            &["bridge", "--config", &s(&op_cfg), "--quiet"],
            &dir.join("bridge.err"),
        )?;
        Ok(Self {
            dir: dir.to_path_buf(),
            robot: Some(robot),
            bridge: Some(bridge),
            op_prefix,
        })
    }

    fn stop(mut self) -> anyhow::Result<Vec<Row>> {
        if let Some(b) = self.bridge.take() {
            b.stop()?;
        }
        if let Some(r) = self.robot.take() {
            r.stop()?;
        }
        read_rows(&self.dir.join("commands.csv"))
    }
}

/// One row of the actuator's command log.
#[derive(Debug, Clone, Copy)]
struct Row {
    seq: u64,
    stamp_ns: u64,
    received_ns: u64,
    goal_id: i64,
    flags: u32,
}

fn read_rows(path: &Path) -> anyhow::Result<Vec<Row>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut rows = Vec::new();
    for (i, l) in text.lines().enumerate().skip(1) {
        let f: Vec<&str> = l.split(',').collect();
        let bad = || anyhow::anyhow!("{}, line {}: not a command row", path.display(), i + 1);
        if f.len() < 18 {
            return Err(bad());
        }
        rows.push(Row {
            seq: f[0].parse().map_err(|_| bad())?,
            stamp_ns: f[1].parse().map_err(|_| bad())?,
            received_ns: f[2].parse().map_err(|_| bad())?,
            goal_id: f[13].parse().map_err(|_| bad())?,
            flags: f[14].parse().map_err(|_| bad())?,
        });
    }
    Ok(rows)
}

/// The commands coming back on the operator's iceoryx2, with their arrival times.
struct Returns {
    seen: Arc<Mutex<BTreeMap<u64, u64>>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Returns {
    fn start(prefix: &str) -> anyhow::Result<Self> {
        let seen = Arc::new(Mutex::new(BTreeMap::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (p, s, st) = (prefix.to_string(), seen.clone(), stop.clone());
        let (tx, rx) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || {
            let run = || -> anyhow::Result<()> {
                let ports = Ports::new(&p, "bench_returns", 512)?;
                let sub = ports.subscriber::<Command>(Topic::Command, true)?;
                let _ = tx.send(Ok(()));
                while !st.load(Ordering::Relaxed) {
                    sub.wait_event(Duration::from_millis(10))?;
                    while let Some(c) = sub.receive()? {
                        let t = monotonic_ns();
                        if let Ok(mut m) = s.lock() {
                            m.entry(c.seq).or_insert(t);
                        }
                    }
                }
                Ok(())
            };
            if let Err(e) = run() {
                let _ = tx.send(Err(e));
            }
        });
        rx.recv_timeout(Duration::from_secs(10))
            .context("the returns reader did not start")??;
        Ok(Self {
            seen,
            stop,
            thread: Some(thread),
        })
    }

    fn snapshot(&self) -> BTreeMap<u64, u64> {
        self.seen.lock().map(|m| m.clone()).unwrap_or_default()
    }
}

impl Drop for Returns {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The operator's device: the goal set and poses on the operator's iceoryx2.
struct Device {
    /// The node the ports belong to, kept alive with them.
    _ports: Ports,
    poses: shared_intent::runtime::iceoryx::ports::Out<HandPose>,
    goals: shared_intent::runtime::iceoryx::ports::Out<GoalSet>,
    set: GoalSet,
    seq: u64,
    position: [f64; 3],
    last_ns: u64,
    /// Capture time and the goal index headed for, by seq.
    captured: BTreeMap<u64, (u64, usize)>,
}

impl Device {
    fn open(prefix: &str) -> anyhow::Result<Self> {
        let ports = Ports::new(prefix, "bench_device", 512)?;
        let poses = ports.publisher::<HandPose>(Topic::HandPose)?;
        let goals = ports.publisher::<GoalSet>(Topic::Goals)?;
        let set = GoalSet::from_positions(1, &GOALS).context("the goal set")?;
        Ok(Self {
            _ports: ports,
            poses,
            goals,
            set,
            seq: 0,
            position: START,
            last_ns: monotonic_ns(),
            captured: BTreeMap::new(),
        })
    }

    /// Waits for the operator bridge to subscribe, then announces the goal set.
    fn connect(&mut self) -> anyhow::Result<()> {
        let until = monotonic_ns() + 30_000_000_000;
        loop {
            self.poses.update_connections()?;
            self.goals.update_connections()?;
            if self.poses.subscribers() > 0 && self.goals.subscribers() > 0 {
                break;
            }
            if monotonic_ns() > until {
                bail!("the operator bridge did not subscribe within 30 s");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.goals.send(self.set)?;
        Ok(())
    }

    /// One pose heading for goal `target`, moving at SPEED since the last one.
    fn pose(&mut self, target: usize) -> anyhow::Result<()> {
        let now = monotonic_ns();
        let dt = (now - self.last_ns) as f64 * 1e-9;
        let g = GOALS[target];
        let d: Vec<f64> = (0..3).map(|i| g[i] - self.position[i]).collect();
        let n = d.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-9);
        for (p, di) in self.position.iter_mut().zip(&d) {
            *p += SPEED * dt * di / n;
        }
        self.last_ns = now;
        self.poses.send(HandPose {
            seq: self.seq,
            stamp_ns: now,
            position: self.position,
            ..HandPose::default()
        })?;
        self.captured.insert(self.seq, (now, target));
        self.seq += 1;
        Ok(())
    }

    /// Poses at `rate` for `n` poses, heading for `target(i)`; `during(i)` runs before each.
    fn stream(
        &mut self,
        rate: f64,
        n: u64,
        target: impl Fn(u64) -> usize,
        mut during: impl FnMut(u64),
    ) -> anyhow::Result<()> {
        let period = (1e9 / rate) as u64;
        let start = monotonic_ns();
        for i in 0..n {
            sleep_until_ns(start + i * period);
            during(i);
            if i % (rate as u64 / 2).max(1) == 0 {
                self.goals.send(self.set)?;
            }
            self.pose(target(i))?;
        }
        Ok(())
    }

    /// Poses until the first command comes back (the robot side is up).
    fn warm_up(&mut self, rate: f64, back: &Returns) -> anyhow::Result<()> {
        let until = monotonic_ns() + 60_000_000_000;
        while back.snapshot().is_empty() {
            if monotonic_ns() > until {
                bail!("no command came back within 60 s");
            }
            self.stream(rate, (rate as u64 / 10).max(1), |_| 0, |_| {})?;
        }
        Ok(())
    }
}

struct LatencyRow {
    rate: f64,
    poses: u64,
    a_to_b: Pct,
    round_trip: Pct,
    executed: usize,
    returned: usize,
    bare: Pct,
}

fn bridge_latency(
    exe: &Path,
    dir: &Path,
    rate: f64,
    seconds: f64,
) -> anyhow::Result<(Pct, Pct, u64, usize, usize)> {
    let rig = Rig::start(exe, dir, rate, None, free_port()?)?;
    let back = Returns::start(&rig.op_prefix)?;
    let mut dev = Device::open(&rig.op_prefix)?;
    dev.connect()?;
    dev.warm_up(rate, &back)?;
    let first = dev.seq;
    let n = (rate * seconds) as u64;
    dev.stream(rate, n, |_| 0, |_| {})?;
    std::thread::sleep(Duration::from_millis(500));
    let returned = back.snapshot();
    drop(back);
    let rows = rig.stop()?;
    let (mut ab, mut rt) = (Lat::new(), Lat::new());
    let mut executed = 0;
    for r in rows
        .iter()
        .filter(|r| r.seq >= first && r.flags & command_flags::SAFE_STOP == 0)
    {
        if let Some(&(cap, _)) = dev.captured.get(&r.seq) {
            ab.record(r.received_ns.saturating_sub(cap));
            executed += 1;
        }
    }
    let mut back_n = 0;
    for (seq, t) in returned.range(first..) {
        if let Some(&(cap, _)) = dev.captured.get(seq) {
            rt.record(t.saturating_sub(cap));
            back_n += 1;
        }
    }
    Ok((ab.summary(), rt.summary(), n, executed, back_n))
}

/// Two Zenoh sessions on loopback, one echoing: the round trip of an 80-byte sample.
fn bare_zenoh(rate: f64, seconds: f64) -> anyhow::Result<Pct> {
    use zenoh::qos::{CongestionControl, Priority};
    let port = free_port()?;
    let conf = |listen: bool| -> anyhow::Result<zenoh::Config> {
        let mut c = zenoh::Config::default();
        let e = format!("[\"tcp/127.0.0.1:{port}\"]");
        let err = |e: zenoh::Error| anyhow::anyhow!("{e}");
        c.insert_json5("scouting/multicast/enabled", "false")
            .map_err(err)?;
        if listen {
            c.insert_json5("listen/endpoints", &e).map_err(err)?;
        } else {
            c.insert_json5("mode", "\"client\"").map_err(err)?;
            c.insert_json5("connect/endpoints", &e).map_err(err)?;
        }
        Ok(c)
    };
    let err = |e: zenoh::Error| anyhow::anyhow!("{e}");
    let a = zenoh::open(conf(true)?).wait().map_err(err)?;
    let b = zenoh::open(conf(false)?).wait().map_err(err)?;
    let qos = |s: &zenoh::Session, k: &'static str| {
        s.declare_publisher(k)
            .congestion_control(CongestionControl::Drop)
            .priority(Priority::InteractiveHigh)
            .express(true)
            .wait()
            .map_err(err)
    };
    let pong = qos(&b, "bench/pong")?;
    let _echo = b
        .declare_subscriber("bench/ping")
        .callback(move |s| {
            let _ = pong.put(s.payload().to_bytes().into_owned()).wait();
        })
        .wait()
        .map_err(err)?;
    let seen: Arc<Mutex<Vec<(u64, u64)>>> = Arc::new(Mutex::new(Vec::new()));
    let s2 = seen.clone();
    let _back = a
        .declare_subscriber("bench/pong")
        .callback(move |s| {
            let t = monotonic_ns();
            let b = s.payload().to_bytes();
            if b.len() >= 16 {
                let mut x = [0u8; 8];
                x.copy_from_slice(&b[8..16]);
                if let Ok(mut v) = s2.lock() {
                    v.push((t, u64::from_le_bytes(x)));
                }
            }
        })
        .wait()
        .map_err(err)?;
    let ping = qos(&a, "bench/ping")?;
    std::thread::sleep(Duration::from_millis(500));
    let period = (1e9 / rate) as u64;
    let n = (rate * seconds) as u64;
    let start = monotonic_ns();
    let mut buf = [0u8; 80];
    for i in 0..n {
        sleep_until_ns(start + i * period);
        buf[0..8].copy_from_slice(&i.to_le_bytes());
        buf[8..16].copy_from_slice(&monotonic_ns().to_le_bytes());
        ping.put(&buf[..]).wait().map_err(err)?;
    }
    std::thread::sleep(Duration::from_millis(300));
    let mut lat = Lat::new();
    for &(t, sent) in seen.lock().map_err(|_| anyhow::anyhow!("lock"))?.iter() {
        lat.record(t.saturating_sub(sent));
    }
    let _ = a.close().wait();
    let _ = b.close().wait();
    Ok(lat.summary())
}

struct FaultRow {
    delay_ms: u64,
    accuracy: f64,
    a_to_b: Pct,
    executed: usize,
    poses: u64,
    stop_after_arrival_ms: f64,
    stop_after_capture_ms: f64,
    oldest_executed_after_stall_ms: f64,
    recovery_ms: f64,
}

fn fault_run(
    exe: &Path,
    dir: &Path,
    rate: f64,
    delay_ms: u64,
    stall_s: f64,
) -> anyhow::Result<FaultRow> {
    let robot_port = free_port()?;
    let proxy = FaultProxy::start("127.0.0.1:0", ([127, 0, 0, 1], robot_port).into())?;
    // The link has its delay from the start, as a real one would: the robot side's arrival
    // judge learns it as part of the best-case delay.
    proxy
        .faults
        .set_delay(Duration::from_millis(delay_ms), Duration::ZERO);
    let rig = Rig::start(exe, dir, rate, Some(proxy.addr().port()), robot_port)?;
    let back = Returns::start(&rig.op_prefix)?;
    let mut dev = Device::open(&rig.op_prefix)?;
    dev.connect()?;
    dev.warm_up(rate, &back)?;
    // Accuracy: 4 s to goal 0, then 4 s to goal 1.
    let first = dev.seq;
    let half = (4.0 * rate) as u64;
    dev.stream(rate, 2 * half, |i| usize::from(i >= half), |_| {})?;
    let measured_until = dev.seq;
    // The stall, while the hand keeps going, and 2 s after it.
    let stall_n = (stall_s * rate) as u64;
    let after_n = (2.0 * rate) as u64;
    let (mut stalled_at, mut resumed_at) = (0u64, 0u64);
    let faults = proxy.faults.clone();
    dev.stream(
        rate,
        stall_n + after_n,
        |_| 1,
        |i| {
            if i == 0 {
                stalled_at = monotonic_ns();
                faults.stall();
            } else if i == stall_n {
                resumed_at = monotonic_ns();
                faults.resume();
            }
        },
    )?;
    std::thread::sleep(Duration::from_millis(500));
    drop(back);
    let rows = rig.stop()?;
    drop(proxy);

    let commands = |r: &&Row| r.flags & command_flags::SAFE_STOP == 0;
    let mut ab = Lat::new();
    let (mut right, mut executed) = (0usize, 0usize);
    for r in rows
        .iter()
        .filter(commands)
        .filter(|r| (first..measured_until).contains(&r.seq))
    {
        if let Some(&(cap, target)) = dev.captured.get(&r.seq) {
            ab.record(r.received_ns.saturating_sub(cap));
            executed += 1;
            if r.goal_id == target as i64 {
                right += 1;
            }
        }
    }
    let stop = rows
        .iter()
        .position(|r| r.flags & command_flags::SAFE_STOP != 0 && r.received_ns > stalled_at)
        .context("no safe stop after the stall")?;
    let last = rows[..stop]
        .iter()
        .rev()
        .find(commands)
        .context("no command before the stall")?;
    let cap_last = dev.captured.get(&last.seq).map_or(0, |c| c.0);
    let after: Vec<&Row> = rows[stop..].iter().filter(commands).collect();
    let oldest = after
        .iter()
        .filter_map(|r| {
            dev.captured
                .get(&r.seq)
                .map(|c| r.received_ns.saturating_sub(c.0))
        })
        .max()
        .unwrap_or(0);
    let assisted = after
        .iter()
        .find(|r| r.flags & command_flags::ASSISTED != 0)
        .context("no assistance after the stall")?;
    let ms = |ns: u64| ns as f64 * 1e-6;
    Ok(FaultRow {
        delay_ms,
        accuracy: right as f64 / executed.max(1) as f64,
        a_to_b: ab.summary(),
        executed,
        poses: measured_until - first,
        stop_after_arrival_ms: ms(rows[stop].received_ns - last.stamp_ns),
        stop_after_capture_ms: ms(rows[stop].received_ns.saturating_sub(cap_last)),
        oldest_executed_after_stall_ms: ms(oldest),
        recovery_ms: ms(assisted.received_ns.saturating_sub(resumed_at)),
    })
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let exe = shared_intent_bench::iox_run::service_exe(args.exe.clone())?;
    let scratch = std::env::temp_dir().join(format!("si-bench-bridge-{}", std::process::id()));
    let steal0 = steal_ticks();
    let load0 = load_average();
    let mut lat_rows = Vec::new();
    for (i, &rate) in args.rates.iter().enumerate() {
        let (a_to_b, round_trip, poses, executed, returned) =
            bridge_latency(&exe, &scratch.join(format!("lat{i}")), rate, args.seconds)?;
        let bare = bare_zenoh(rate, args.seconds)?;
        lat_rows.push(LatencyRow {
            rate,
            poses,
            a_to_b,
            round_trip,
            executed,
            returned,
            bare,
        });
    }
    let mut fault_rows = Vec::new();
    for (i, &d) in args.delays_ms.iter().enumerate() {
        fault_rows.push(fault_run(
            &exe,
            &scratch.join(format!("fault{i}")),
            args.fault_rate,
            d,
            args.stall_s,
        )?);
    }
    let steal = steal_percent(steal0, steal_ticks());
    let load1 = load_average();
    let _ = std::fs::remove_dir_all(&scratch);

    println!(
        "Steal {} over the run; load average {} → {}.\n",
        steal.map_or("unknown".into(), |s| format!("{s:.1} %")),
        load0.map_or("unknown".into(), |l| format!("{:.2}", l[0])),
        load1.map_or("unknown".into(), |l| format!("{:.2}", l[0]))
    );
    println!("| rate | poses | pose A → command B p50 / p99 µs | A → B → A p50 / p99 µs | bare Zenoh round trip p50 / p99 µs | A → B → A ÷ bare (p50) | executed on B | back on A |");
    println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for r in &lat_rows {
        println!(
            "| {} Hz | {} | {:.0} / {:.0} | {:.0} / {:.0} | {:.0} / {:.0} | {:.1} | {} | {} |",
            r.rate,
            r.poses,
            r.a_to_b.p50,
            r.a_to_b.p99,
            r.round_trip.p50,
            r.round_trip.p99,
            r.bare.p50,
            r.bare.p99,
            r.round_trip.p50 / r.bare.p50.max(1e-9),
            r.executed,
            r.returned
        );
    }
    println!();
    println!("| added delay | accuracy | pose A → command B p50 / p99 ms | executed / poses | safe stop after the last pose arrived | … after it was captured | oldest pose executed after the stall | assistance after the link resumed |");
    println!("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for r in &fault_rows {
        println!(
            "| {} ms | {:.1} % | {:.2} / {:.2} | {} / {} | {:.1} ms | {:.1} ms | {:.1} ms | {:.1} ms |",
            r.delay_ms, 100.0 * r.accuracy, r.a_to_b.p50 * 1e-3, r.a_to_b.p99 * 1e-3, r.executed, r.poses,
            r.stop_after_arrival_ms, r.stop_after_capture_ms, r.oldest_executed_after_stall_ms, r.recovery_ms
        );
    }
    Ok(())
}
