//! The bare chain: four processes passing one HandPose-sized message along iceoryx2,
//! source → relay → relay → sink, paced at the pipeline's rate, with nothing else to do.
//! The like-for-like floor of the four-stage pipeline: the same processes, hops and
//! message, and each link waiting by spinning, by yielding between polls, or on the event
//! service. The sink measures source stamp → arrival on the shared monotonic clock.

use std::path::Path;
use std::time::Duration;

use anyhow::{bail, Context};
use ipc_types::HandPose;
use serde::{Deserialize, Serialize};
use shared_intent::runtime::clock::{monotonic_ns, sleep_until_ns, tighten_timer_slack};

use crate::child::Worker;
use crate::cpu::{thread_cpu_seconds, CpuTime};
use crate::floor::{IoxEnd, IoxWait, READY_TIMEOUT, STOP};
use crate::stats::{Lat, Pct};

/// First argument that makes a bench binary run a relay or the sink of the chain.
pub const CHAIN_WORKER: &str = "__chain";

/// Warm-up messages carry sequence numbers from here; the sink does not record them.
const WARM_SEQ: u64 = 1 << 62;
const WARM_UPS: u64 = 20;
/// How long a link waits for its next message before giving up (the source may pause).
const IDLE_TIMEOUT: Duration = Duration::from_secs(60);

impl IoxWait {
    pub const ALL: [IoxWait; 3] = [IoxWait::Yield, IoxWait::Event, IoxWait::Spin];

    pub fn name(self) -> &'static str {
        match self {
            IoxWait::Spin => "spin",
            IoxWait::Yield => "yield",
            IoxWait::Event => "event",
        }
    }

    pub fn parse(s: &str) -> anyhow::Result<Self> {
        Self::ALL
            .into_iter()
            .find(|w| w.name() == s)
            .with_context(|| format!("unknown chain wait {s:?} (yield, event or spin)"))
    }
}

/// What the sink hands back.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct SinkReport {
    e2e: Pct,
    received: u64,
    cpu: f64,
}

/// One run of the chain.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct ChainRun {
    /// Source stamp → sink arrival.
    pub e2e: Pct,
    pub sent: u64,
    pub received: u64,
    /// CPU seconds of source, relay 1, relay 2, sink.
    pub cpu: [f64; 4],
    pub seconds: f64,
}

/// Entry of a relay or the sink: `args` = role (`relay` or `sink`), wait, prefix, rx, tx.
pub fn worker_main(args: &[String]) -> anyhow::Result<()> {
    let [role, wait, prefix, rx, tx] = args else {
        bail!("usage: relay|sink WAIT PREFIX RX TX");
    };
    let wait = IoxWait::parse(wait)?;
    let end = IoxEnd::new(prefix, tx, rx, wait)?;
    let sink = match role.as_str() {
        "relay" => false,
        "sink" => true,
        other => bail!("unknown chain role {other:?}"),
    };
    let mut lat = Lat::new();
    let mut received = 0u64;
    println!("ready");
    loop {
        let Some(p) = end.receive(IDLE_TIMEOUT)? else {
            bail!("{role}: no message for {IDLE_TIMEOUT:?}");
        };
        if sink {
            if p.seq == STOP {
                break;
            }
            if p.seq < WARM_SEQ {
                lat.record(monotonic_ns().saturating_sub(p.stamp_ns));
                received += 1;
            }
        } else {
            end.send(p)?;
            if p.seq == STOP {
                break;
            }
        }
    }
    let cpu = CpuTime::of_self().total();
    if sink {
        let r = SinkReport {
            e2e: lat.summary(),
            received,
            cpu,
        };
        println!("report {}", serde_json::to_string(&r)?);
    } else {
        println!("report {cpu}");
    }
    Ok(())
}

/// Runs the chain with every link waiting by `wait`: this process is the source, sending
/// `poses` messages at `rate_hz` after a short warm-up; relays and sink are children.
pub fn run_chain(wait: IoxWait, rate_hz: f64, poses: u64, me: &Path) -> anyhow::Result<ChainRun> {
    tighten_timer_slack();
    let prefix = format!("si_chain_{}_{}", std::process::id(), monotonic_ns());
    let start = |role: &str, rx: &str, tx: &str| {
        let args = [CHAIN_WORKER, role, wait.name(), &prefix, rx, tx].map(String::from);
        Worker::start(&format!("chain {role} {rx}"), me, &args)
    };
    // Downstream first, so every subscriber exists before its publisher sends.
    let mut workers = vec![
        start("sink", "l2", "l3")?,
        start("relay", "l1", "l2")?,
        start("relay", "l0", "l1")?,
    ];
    for w in &mut workers {
        w.expect("ready", READY_TIMEOUT)?;
    }
    let source = IoxEnd::new(&prefix, "l0", "unused", wait)?;
    let period = (1e9 / rate_hz).round() as u64;
    let send = |seq: u64| {
        source.send(HandPose {
            seq,
            stamp_ns: monotonic_ns(),
            ..HandPose::default()
        })
    };
    // Warm-up: the first sends connect the ports.
    for s in 0..WARM_UPS {
        send(WARM_SEQ + s)?;
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(Duration::from_millis(50));
    let cpu0 = thread_cpu_seconds();
    let t_start = monotonic_ns();
    for seq in 0..poses {
        sleep_until_ns(t_start + seq * period);
        send(seq)?;
    }
    let seconds = (monotonic_ns() - t_start) as f64 * 1e-9;
    let source_cpu = thread_cpu_seconds() - cpu0;
    // Let the last message arrive before the stop overtakes nothing.
    std::thread::sleep(Duration::from_millis(20));
    send(STOP)?;
    let mut cpu = [source_cpu, 0.0, 0.0, 0.0];
    let mut sink = None;
    for (i, mut w) in workers.into_iter().enumerate() {
        let line = w.expect("report", Duration::from_secs(10))?;
        if i == 0 {
            let r: SinkReport = serde_json::from_str(&line).context("the sink's report")?;
            cpu[3] = r.cpu;
            sink = Some(r);
        } else {
            cpu[3 - i] = line.parse().context("a relay's report")?;
        }
        w.wait(Duration::from_secs(10))?;
    }
    let sink = sink.context("no sink report")?;
    Ok(ChainRun {
        e2e: sink.e2e,
        sent: poses,
        received: sink.received,
        cpu,
        seconds,
    })
}
