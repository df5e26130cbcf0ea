//! What the ROS 2 bridge adds to a command's latency, beside a plain DDS round trip, in one
//! run on this machine. For each rate:
//!
//! 1. the pipeline (infer, blend, actuate) and `shared-intent ros2`; this process is a ROS 2
//!    node (ros2-client) that publishes `PoseStamped` on `/shared_intent/hand_pose` and times
//!    each `TwistStamped` on `/shared_intent/command` that echoes a pose's stamp: the bridge
//!    round trip, pose in over DDS → command out over DDS;
//! 2. the bridge's own report: forwarded pose → its command back over iceoryx2 (the
//!    pipeline's share, `pipeline_round_trip`);
//! 3. a plain DDS round trip between two processes at the same rate and QoS: this process
//!    and an echo process (this binary, `--echo`) that answers each `PoseStamped` with a
//!    `TwistStamped` carrying its stamp.
//!
//! The bridge's added latency is (1) − (2), per percentile (a difference of percentiles, not
//! a percentile of differences: the samples are not paired). Prints a markdown table.
//!
//!     cargo build --release --workspace --features shared-intent-bench/ros2
//!     target/release/ros2_bridge --rates 200,1000 --seconds 10

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use clap::Parser;
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context as RosContext, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher,
    QosProfile, Subscription,
};
use shared_intent::ros2::msgs::{Header, Pose, PoseArray, PoseStamped, TwistStamped, Vector3};
use shared_intent::ros2::time;
use shared_intent::runtime::report::ServiceReport;
use shared_intent_bench::child::{Scratch, Worker};
use shared_intent_bench::cpu::{load_average, steal_percent, steal_ticks};
use shared_intent_bench::iox_run::service_exe;
use shared_intent_bench::stats::{Lat, Pct};

#[derive(Debug, Parser)]
struct Args {
    /// Pose rates to measure, Hz.
    #[arg(long, value_delimiter = ',', default_value = "200,1000")]
    rates: Vec<f64>,
    /// Seconds of poses per measurement (after the warm-up).
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
    /// Seconds of poses before the measurement starts.
    #[arg(long, default_value_t = 1.0)]
    warmup: f64,
    /// DDS domain of the runs.
    #[arg(long, default_value_t = 42)]
    domain: u16,
    /// The shared-intent binary [default: next to this one].
    #[arg(long)]
    exe: Option<PathBuf>,
    /// Run as the echo process of the plain DDS round trip.
    #[arg(long, hide = true)]
    echo: bool,
}

fn sensor() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

fn reliable() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

fn latched() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

fn node(domain: u16, name: &str) -> anyhow::Result<(RosContext, Node)> {
    let participant = ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain)
        .build()
        .context("DDS participant")?;
    let ctx = RosContext::from_domain_participant(participant).context("ROS 2 context")?;
    let node = ctx
        .new_node(
            NodeName::new("/bench", name).map_err(|e| anyhow::anyhow!("{e:?}"))?,
            NodeOptions::new().enable_rosout(false),
        )
        .map_err(|e| anyhow::anyhow!("node: {e:?}"))?;
    Ok((ctx, node))
}

fn publisher<M: serde::Serialize>(
    node: &mut Node,
    topic: &str,
    ty: (&str, &str),
    qos: QosProfile,
) -> anyhow::Result<Publisher<M>> {
    let name = Name::parse(topic).map_err(|e| anyhow::anyhow!("{topic}: {e:?}"))?;
    let t = node.create_topic(&name, MessageTypeName::new(ty.0, ty.1), &qos)?;
    Ok(node.create_publisher(&t, Some(qos))?)
}

fn subscription<M: 'static>(
    node: &mut Node,
    topic: &str,
    ty: (&str, &str),
    qos: QosProfile,
) -> anyhow::Result<Subscription<M>> {
    let name = Name::parse(topic).map_err(|e| anyhow::anyhow!("{topic}: {e:?}"))?;
    let t = node.create_topic(&name, MessageTypeName::new(ty.0, ty.1), &qos)?;
    Ok(node.create_subscription(&t, Some(qos))?)
}

const POSE: (&str, &str) = ("geometry_msgs", "PoseStamped");
const TWIST: (&str, &str) = ("geometry_msgs", "TwistStamped");

/// The echo process: each PoseStamped on /bench/ping back as a TwistStamped on /bench/pong.
fn echo(domain: u16) -> anyhow::Result<()> {
    let (_ctx, mut node) = node(domain, "echo")?;
    let mut ping: Subscription<PoseStamped> =
        subscription(&mut node, "/bench/ping", POSE, sensor())?;
    let pong: Publisher<TwistStamped> = publisher(&mut node, "/bench/pong", TWIST, reliable())?;
    let mut poll = Poll::new()?;
    poll.registry()
        .register(&mut ping, Token(0), Interest::READABLE)?;
    let mut events = Events::with_capacity(4);
    println!("ready");
    loop {
        poll.poll(&mut events, Some(Duration::from_millis(100)))?;
        while let Some((m, _)) = ping.take()? {
            let answer = TwistStamped {
                header: m.header,
                ..TwistStamped::default()
            };
            // A full send window drops the answer, as the bridge would.
            let _ = pong.publish(answer);
        }
    }
}

/// Poses out on `out_topic` at `rate`, answers timed on `in_topic` by the stamp they echo.
struct Measured {
    rtt: Lat,
    sent: u64,
    answered: u64,
}

fn measure(
    node: &mut Node,
    out_topic: &str,
    in_topic: &str,
    rate: f64,
    seconds: f64,
    warmup: f64,
) -> anyhow::Result<Measured> {
    let poses: Publisher<PoseStamped> = publisher(node, out_topic, POSE, sensor())?;
    let mut answers: Subscription<TwistStamped> = subscription(node, in_topic, TWIST, reliable())?;
    let mut poll = Poll::new()?;
    poll.registry()
        .register(&mut answers, Token(0), Interest::READABLE)?;
    let mut events = Events::with_capacity(4);
    // Discovery (~2 s with RustDDS and Cyclone alike).
    std::thread::sleep(Duration::from_secs(3));
    let period = Duration::from_secs_f64(1.0 / rate);
    let n_warm = (warmup * rate).round() as u64;
    let n = n_warm + (seconds * rate).round() as u64;
    let mut sent_at: HashMap<(i32, u32), (u64, Instant)> = HashMap::with_capacity(n as usize);
    let mut m = Measured {
        rtt: Lat::new(),
        sent: 0,
        answered: 0,
    };
    let start = Instant::now();
    let take =
        |m: &mut Measured, sent_at: &HashMap<(i32, u32), (u64, Instant)>| -> anyhow::Result<()> {
            while let Some((a, _)) = answers.take()? {
                let now = Instant::now();
                let key = (a.header.stamp.sec, a.header.stamp.nanosec);
                if let Some((i, t)) = sent_at.get(&key) {
                    if *i >= n_warm {
                        m.rtt.record((now - *t).as_nanos() as u64);
                        m.answered += 1;
                    }
                }
            }
            Ok(())
        };
    for i in 0..n {
        let due = start + period * i as u32;
        loop {
            let now = Instant::now();
            if now >= due {
                break;
            }
            poll.poll(&mut events, Some(due - now))?;
            take(&mut m, &sent_at)?;
        }
        let stamp = time::now();
        let pose = PoseStamped {
            header: Header {
                stamp,
                frame_id: "world".into(),
            },
            pose: Pose {
                position: Vector3 {
                    x: 0.02 + 0.3 * (i as f64 / n as f64),
                    y: 0.2 * (i as f64 / n as f64),
                    z: 0.1,
                },
                ..Pose::default()
            },
        };
        sent_at.insert((stamp.sec, stamp.nanosec), (i, Instant::now()));
        if poses.publish(pose).is_ok() && i >= n_warm {
            m.sent += 1;
        }
    }
    let tail = Instant::now() + Duration::from_secs(1);
    while Instant::now() < tail {
        poll.poll(&mut events, Some(Duration::from_millis(20)))?;
        take(&mut m, &sent_at)?;
    }
    Ok(m)
}

fn terminate(w: Worker) -> anyhow::Result<()> {
    // SAFETY: kill on the pid of our own child.
    unsafe { libc::kill(w.pid() as libc::pid_t, libc::SIGTERM) };
    w.wait(Duration::from_secs(20))
}

fn bridge_run(
    exe: &std::path::Path,
    args: &Args,
    rate: f64,
    run: usize,
) -> anyhow::Result<(Measured, Pct)> {
    let scratch = Scratch::new("ros2-bench")?;
    let report = scratch.0.join("ros2.json");
    let prefix = format!("si_bench_ros2_{}_{run}", std::process::id());
    let rate_s = rate.to_string();
    let common = |role: &str| -> Vec<String> {
        [role, "--prefix", &prefix, "--rate", &rate_s, "--quiet"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    };
    let mut services = Vec::new();
    for role in ["actuate", "blend", "infer"] {
        services.push(Worker::start(role, exe, &common(role))?);
    }
    let mut bridge_args = common("ros2");
    bridge_args.extend([
        "--domain-id".to_string(),
        args.domain.to_string(),
        "--report".to_string(),
        report.display().to_string(),
    ]);
    let bridge = Worker::start("ros2", exe, &bridge_args)?;
    let (_ctx, mut node) = node(args.domain, "client")?;
    let goals: Publisher<PoseArray> = publisher(
        &mut node,
        "/shared_intent/goals",
        ("geometry_msgs", "PoseArray"),
        latched(),
    )?;
    let set = PoseArray {
        header: Header {
            stamp: time::now(),
            frame_id: "world".into(),
        },
        poses: [
            [0.4, 0.3, 0.2],
            [-0.4, 0.3, 0.2],
            [0.4, -0.3, 0.2],
            [-0.4, -0.3, 0.2],
        ]
        .iter()
        .map(|p| Pose {
            position: Vector3::from_array(*p),
            ..Pose::default()
        })
        .collect(),
    };
    goals
        .publish(set)
        .map_err(|e| anyhow::anyhow!("goals: {e:?}"))?;
    let m = measure(
        &mut node,
        "/shared_intent/hand_pose",
        "/shared_intent/command",
        rate,
        args.seconds,
        args.warmup,
    )?;
    terminate(bridge)?;
    for s in services.into_iter().rev() {
        terminate(s)?;
    }
    let r = ServiceReport::read(&report)?;
    let Some(p) = r.latency.get("pipeline_round_trip") else {
        bail!("the bridge's report has no pipeline_round_trip");
    };
    Ok((
        m,
        Pct {
            count: p.count,
            p50: p.p50,
            p99: p.p99,
            p999: p.p999,
            max: p.max,
        },
    ))
}

fn plain_run(args: &Args, rate: f64) -> anyhow::Result<Measured> {
    let me = std::env::current_exe()?;
    let mut echo = Worker::start(
        "echo",
        &me,
        &[
            "--echo".to_string(),
            "--domain".to_string(),
            args.domain.to_string(),
        ],
    )?;
    echo.expect("ready", Duration::from_secs(20))?;
    let (_ctx, mut node) = node(args.domain, "pinger")?;
    let m = measure(
        &mut node,
        "/bench/ping",
        "/bench/pong",
        rate,
        args.seconds,
        args.warmup,
    )?;
    drop(echo);
    Ok(m)
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    if args.echo {
        return echo(args.domain);
    }
    let exe = service_exe(args.exe.clone())?;
    println!(
        "| rate Hz | bridge round trip p50 / p99 µs | pipeline (iceoryx2) p50 / p99 µs | added by the bridge p50 / p99 µs | plain DDS round trip p50 / p99 µs | added ÷ plain DDS p50 / p99 | answered | steal % | load avg 1 min |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for (run, &rate) in args.rates.iter().enumerate() {
        let steal0 = steal_ticks();
        let plain = plain_run(&args, rate).with_context(|| format!("plain DDS at {rate} Hz"))?;
        let (bridge, pipe) =
            bridge_run(&exe, &args, rate, run).with_context(|| format!("bridge at {rate} Hz"))?;
        let steal = steal_percent(steal0, steal_ticks());
        let (b, d) = (bridge.rtt.summary(), plain.rtt.summary());
        let added = (b.p50 - pipe.p50, b.p99 - pipe.p99);
        println!(
            "| {rate} | {:.0} / {:.0} | {:.0} / {:.0} | {:.0} / {:.0} | {:.0} / {:.0} | {:.2} / {:.2} | {} of {} (plain DDS {} of {}) | {} | {} |",
            b.p50,
            b.p99,
            pipe.p50,
            pipe.p99,
            added.0,
            added.1,
            d.p50,
            d.p99,
            added.0 / d.p50.max(1e-9),
            added.1 / d.p99.max(1e-9),
            bridge.answered,
            bridge.sent,
            plain.answered,
            plain.sent,
            steal.map_or("?".into(), |s| format!("{s:.1}")),
            load_average().map_or("?".into(), |l| format!("{:.2}", l[0])),
        );
    }
    Ok(())
}
