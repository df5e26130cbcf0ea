//! The floors: a bare ping-pong of one HandPose-sized message (80 bytes) between two
//! processes, paced at the pipeline's rate, over iceoryx2 with busy-polling, over iceoryx2
//! woken through its event service, and over a Unix domain socket. One hop = half a round
//! trip; a pipeline of three hops cannot beat three of them.

use std::path::Path;
use std::time::Duration;

use anyhow::{anyhow, bail, Context};
use iceoryx2::port::listener::Listener as IoxListener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use ipc_types::HandPose;
use serde::{Deserialize, Serialize};
use shared_intent::runtime::clock::{monotonic_ns, sleep_until_ns, tighten_timer_slack};

use crate::child::{Scratch, Worker};
use crate::cpu::{thread_cpu_seconds, CpuTime};
use crate::framing::{read_frame, write_frame};
use crate::net::{connect, Listener, Transport};
use crate::stats::{Lat, Pct};

/// First argument that makes a bench binary run the pong side (see [`crate::worker_dispatch`]).
pub const PONG_WORKER: &str = "__pong";

/// How the two sides of a floor wait for each other.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FloorKind {
    /// iceoryx2, both sides busy-polling their subscriber.
    IoxSpin,
    /// iceoryx2, both sides sleeping on the event service until notified.
    IoxEvent,
    /// A Unix domain stream socket, both sides blocking in read.
    Uds,
}

impl FloorKind {
    pub const ALL: [FloorKind; 3] = [FloorKind::IoxSpin, FloorKind::IoxEvent, FloorKind::Uds];

    pub fn name(self) -> &'static str {
        match self {
            FloorKind::IoxSpin => "iox-spin",
            FloorKind::IoxEvent => "iox-event",
            FloorKind::Uds => "uds",
        }
    }

    fn iox_wait(self) -> IoxWait {
        if self == FloorKind::IoxEvent {
            IoxWait::Event
        } else {
            IoxWait::Spin
        }
    }

    fn parse(s: &str) -> anyhow::Result<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .with_context(|| format!("unknown floor {s:?}"))
    }
}

/// One floor measurement.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct FloorRun {
    /// Half the round trip, per ping.
    pub hop: Pct,
    pub round_trip: Pct,
    /// CPU of the pinging side (this thread) and of the pong process, s.
    pub ping_cpu: f64,
    pub pong_cpu: f64,
    pub seconds: f64,
}

type Ipc = ipc::Service;

/// How a bare iceoryx2 end waits for its next message (the floors use spin and event, the
/// bare chain all three).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IoxWait {
    /// Poll the subscriber in a busy loop.
    Spin,
    /// Poll the subscriber, yielding the core between polls.
    Yield,
    /// Sleep on the event service until the sender notifies.
    Event,
}

/// One bare iceoryx2 end: publishes on `tx`, subscribes to `rx` (a ping-pong side or a
/// link of the bare chain).
pub(crate) struct IoxEnd {
    _node: Node<Ipc>,
    publisher: Publisher<Ipc, HandPose, ()>,
    subscriber: Subscriber<Ipc, HandPose, ()>,
    notifier: Notifier<Ipc>,
    listener: IoxListener<Ipc>,
    wait: IoxWait,
}

fn name(s: &str) -> anyhow::Result<ServiceName> {
    s.try_into()
        .map_err(|e| anyhow!("invalid service name {s:?}: {e:?}"))
}

impl IoxEnd {
    pub(crate) fn new(prefix: &str, tx: &str, rx: &str, wait: IoxWait) -> anyhow::Result<Self> {
        shared_intent::runtime::iceoryx::cleanup::quiet();
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(|e| anyhow!("cannot create node: {e:?}"))?;
        let pubsub = |topic: &str| {
            let n = name(&format!("{prefix}/{topic}"))?;
            node.service_builder(&n)
                .publish_subscribe::<HandPose>()
                .open_or_create()
                .map_err(|e| anyhow!("cannot open {n}: {e:?}"))
        };
        let events = |topic: &str| {
            let n = name(&format!("{prefix}/{topic}"))?;
            node.service_builder(&n)
                .event()
                .open_or_create()
                .map_err(|e| anyhow!("cannot open event {n}: {e:?}"))
        };
        let publisher = pubsub(tx)?
            .publisher_builder()
            .create()
            .map_err(|e| anyhow!("publisher: {e:?}"))?;
        let subscriber = pubsub(rx)?
            .subscriber_builder()
            .create()
            .map_err(|e| anyhow!("subscriber: {e:?}"))?;
        let notifier = events(tx)?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow!("notifier: {e:?}"))?;
        let listener = events(rx)?
            .listener_builder()
            .create()
            .map_err(|e| anyhow!("listener: {e:?}"))?;
        Ok(Self {
            _node: node,
            publisher,
            subscriber,
            notifier,
            listener,
            wait,
        })
    }

    #[inline]
    pub(crate) fn send(&self, p: HandPose) -> anyhow::Result<()> {
        self.publisher
            .send_copy(p)
            .map_err(|e| anyhow!("send: {e:?}"))?;
        if self.wait == IoxWait::Event {
            self.notifier
                .notify()
                .map_err(|e| anyhow!("notify: {e:?}"))?;
        }
        Ok(())
    }

    /// The next message, busy-polling, yielding or sleeping on the event service; `None`
    /// after `timeout` without one.
    #[inline]
    pub(crate) fn receive(&self, timeout: Duration) -> anyhow::Result<Option<HandPose>> {
        let until = monotonic_ns() + timeout.as_nanos() as u64;
        loop {
            if let Some(s) = self
                .subscriber
                .receive()
                .map_err(|e| anyhow!("receive: {e:?}"))?
            {
                return Ok(Some(*s.payload()));
            }
            if monotonic_ns() > until {
                return Ok(None);
            }
            match self.wait {
                IoxWait::Event => {
                    self.listener
                        .timed_wait(|_| {}, Duration::from_millis(100))
                        .map_err(|e| anyhow!("wait: {e:?}"))?;
                }
                IoxWait::Yield => std::thread::yield_now(),
                IoxWait::Spin => std::hint::spin_loop(),
            }
        }
    }
}

pub(crate) const STOP: u64 = u64::MAX;
pub(crate) const READY_TIMEOUT: Duration = Duration::from_secs(20);
const REPLY_TIMEOUT: Duration = Duration::from_secs(5);

/// Entry of the pong process: `args` = kind, then the iceoryx2 prefix or the socket path.
pub fn pong_main(args: &[String]) -> anyhow::Result<()> {
    let [kind, target] = args else {
        bail!("usage: KIND PREFIX|PATH");
    };
    let kind = FloorKind::parse(kind)?;
    match kind {
        FloorKind::IoxSpin | FloorKind::IoxEvent => {
            let end = IoxEnd::new(target, "pong", "ping", kind.iox_wait())?;
            println!("ready");
            loop {
                // A generous timeout: the pinger paces at its rate and may pause.
                let Some(p) = end.receive(Duration::from_secs(60))? else {
                    bail!("no ping for 60 s");
                };
                if p.seq == STOP {
                    break;
                }
                end.send(p)?;
            }
        }
        FloorKind::Uds => {
            let mut s = connect(Transport::Uds, target, READY_TIMEOUT)?;
            println!("ready");
            while let Some(p) = read_frame::<HandPose>(&mut s)? {
                write_frame(&mut s, &p)?;
            }
        }
    }
    println!("report {}", serde_json::to_string(&CpuTime::of_self())?);
    Ok(())
}

/// Pings `pings` times at `rate_hz` (after a short warm-up) and measures each round trip.
pub fn run_floor(kind: FloorKind, rate_hz: f64, pings: u64, me: &Path) -> anyhow::Result<FloorRun> {
    let scratch = Scratch::new("floor")?;
    tighten_timer_slack();
    let period = (1e9 / rate_hz).round() as u64;
    let mut hop = Lat::new();
    let mut rtt = Lat::new();
    let args = |target: String| vec![PONG_WORKER.to_string(), kind.name().to_string(), target];
    let (pong, cpu0, t_start) = match kind {
        FloorKind::IoxSpin | FloorKind::IoxEvent => {
            let prefix = format!("si_floor_{}_{}", std::process::id(), monotonic_ns());
            let end = IoxEnd::new(&prefix, "ping", "pong", kind.iox_wait())?;
            let mut pong = Worker::start("pong", me, &args(prefix))?;
            pong.expect("ready", READY_TIMEOUT)?;
            let round = |seq: u64| -> anyhow::Result<u64> {
                let t0 = monotonic_ns();
                end.send(HandPose {
                    seq,
                    stamp_ns: t0,
                    ..HandPose::default()
                })?;
                match end.receive(REPLY_TIMEOUT)? {
                    Some(p) if p.seq == seq => Ok(monotonic_ns() - t0),
                    Some(p) => bail!("pong answered {} to ping {seq}", p.seq),
                    None => bail!("no pong within {REPLY_TIMEOUT:?}"),
                }
            };
            // Warm-up: the first sends connect the ports.
            for s in 0..20 {
                round(1_000_000 + s)?;
            }
            let cpu0 = thread_cpu_seconds();
            let t_start = monotonic_ns();
            for seq in 0..pings {
                sleep_until_ns(t_start + seq * period);
                let r = round(seq)?;
                rtt.record(r);
                hop.record(r / 2);
            }
            end.send(HandPose {
                seq: STOP,
                ..HandPose::default()
            })?;
            (pong, cpu0, t_start)
        }
        FloorKind::Uds => {
            let (listener, path) = Listener::bind(Transport::Uds, &scratch.0, "floor")?;
            let mut pong = Worker::start("pong", me, &args(path))?;
            let mut s = listener.accept()?;
            pong.expect("ready", READY_TIMEOUT)?;
            let mut round = |seq: u64| -> anyhow::Result<u64> {
                let t0 = monotonic_ns();
                write_frame(
                    &mut s,
                    &HandPose {
                        seq,
                        stamp_ns: t0,
                        ..HandPose::default()
                    },
                )?;
                match read_frame::<HandPose>(&mut s)? {
                    Some(p) if p.seq == seq => Ok(monotonic_ns() - t0),
                    Some(p) => bail!("pong answered {} to ping {seq}", p.seq),
                    None => bail!("pong closed the socket"),
                }
            };
            for s in 0..20 {
                round(1_000_000 + s)?;
            }
            let cpu0 = thread_cpu_seconds();
            let t_start = monotonic_ns();
            for seq in 0..pings {
                sleep_until_ns(t_start + seq * period);
                let r = round(seq)?;
                rtt.record(r);
                hop.record(r / 2);
            }
            drop(s);
            (pong, cpu0, t_start)
        }
    };
    let ping_cpu = thread_cpu_seconds() - cpu0;
    let seconds = (monotonic_ns() - t_start) as f64 * 1e-9;
    let mut pong = pong;
    let line = pong.expect("report", Duration::from_secs(10))?;
    let pong_cpu: CpuTime = serde_json::from_str(&line).context("pong's report")?;
    pong.wait(Duration::from_secs(10))?;
    Ok(FloorRun {
        hop: hop.summary(),
        round_trip: rtt.summary(),
        ping_cpu,
        pong_cpu: pong_cpu.total(),
        seconds,
    })
}
