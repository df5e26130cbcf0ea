//! [`ZenohTransport`]: the runner's ports on a Zenoh session (see the module doc of
//! [`super`]).

use std::sync::Arc;
use std::time::Duration;

use ipc_types::{IssueKind, Topic};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::Wait;

use super::link::{encoding_of, ZenohLink};
use super::queue::{Arrival, Inbox};
use crate::link_clock::{ArrivalJudge, OffsetEstimate, RoundTripClock, Verdict};
use crate::wire;
use shared_intent_runtime::bad_input::BadInput;
use shared_intent_runtime::clock::monotonic_ns;
use shared_intent_runtime::message::Msg;
use shared_intent_runtime::transport::{PortId, Received, Transport, TransportError};

/// How often the transport writes its clock and link figures to stderr, ns.
const REPORT_EVERY_NS: u64 = 10_000_000_000;

struct Input {
    topic: Topic,
    queue: usize,
    judge: ArrivalJudge,
    _subscriber: zenoh::pubsub::Subscriber<()>,
}

struct Output {
    topic: Topic,
    publisher: zenoh::pubsub::Publisher<'static>,
}

/// What the link did, for the bridge's report.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinkFigures {
    /// Messages accepted (fresh, well-formed).
    pub received: u64,
    /// Refused on arrival: later than the allowed excess over the link's best delay.
    pub stale: u64,
    /// Refused: not the topic's layout or encoding.
    pub malformed: u64,
    /// Dropped because the runner fell behind by a whole queue.
    pub overflowed: u64,
    /// NTP estimate of the other host's clock against ours (from round trips of poses).
    pub offset: Option<OffsetEstimate>,
    /// From one-way arrivals: min(arrival − remote stamp) = (local − remote clock) + the best
    /// delay, ns; what the remote stamps are shifted by.
    pub offset_bound_ns: Option<i64>,
}

/// One stage's ports on a Zenoh session.
pub struct ZenohTransport {
    link: Arc<ZenohLink>,
    inbox: Arc<Inbox>,
    ins: Vec<Input>,
    outs: Vec<Output>,
    max_excess_ns: u64,
    clock: RoundTripClock,
    figures: LinkFigures,
    bad: BadInput,
    role: &'static str,
    last_report_ns: u64,
    buf: [u8; wire::MAX_SIZE],
}

impl ZenohTransport {
    /// Ports of the stage `role` on `link`. A message arriving more than `max_excess_ns`
    /// later than the link's best recent delay is refused as stale; each input queues at most
    /// `queue_depth` messages.
    pub fn new(
        link: Arc<ZenohLink>,
        role: &'static str,
        max_excess_ns: u64,
        queue_depth: usize,
    ) -> Self {
        Self {
            link,
            inbox: Arc::new(Inbox::new(queue_depth)),
            ins: Vec::new(),
            outs: Vec::new(),
            max_excess_ns,
            clock: RoundTripClock::default(),
            figures: LinkFigures::default(),
            bad: BadInput::new(role),
            role,
            last_report_ns: monotonic_ns(),
            buf: [0; wire::MAX_SIZE],
        }
    }

    /// The figures so far (call after the run for the final ones).
    pub fn figures(&self) -> LinkFigures {
        let mut f = self.figures;
        f.overflowed = self.inbox.overflowed();
        f.offset = self.clock.estimate();
        f.offset_bound_ns = self
            .ins
            .iter()
            .find(|i| i.topic != Topic::Goals)
            .and_then(|i| i.judge.offset_bound_ns());
        f
    }

    /// The runner's view of one arrival: `Some` when it may be acted on, re-stamped.
    fn accept(&mut self, port: PortId, arrival: Arrival) -> Option<Msg> {
        let (arrival_ns, mut msg) = match arrival {
            Arrival::Msg { arrival_ns, msg } => (arrival_ns, msg),
            Arrival::Malformed { detail } => {
                self.figures.malformed += 1;
                let topic = self.link.key(self.ins[port].topic);
                self.bad.note(
                    IssueKind::Other,
                    "Zenoh sample",
                    &format_args!("on {topic}: {detail}"),
                    monotonic_ns(),
                );
                return None;
            }
        };
        let Some((seq, remote_stamp)) = msg.seq_stamp() else {
            // The goal set carries no stamp: a version, judged by the stages.
            self.figures.received += 1;
            return Some(msg);
        };
        let input = &mut self.ins[port];
        match input.judge.judge(remote_stamp, arrival_ns) {
            Verdict::Fresh { .. } => {}
            Verdict::Stale { excess_ns } => {
                self.figures.stale += 1;
                let detail = format_args!(
                    "seq {seq} arrived {:.1} ms later than the link's best delay (at most {:.1} ms is acted on)",
                    excess_ns as f64 * 1e-6,
                    self.max_excess_ns as f64 * 1e-6
                );
                self.bad
                    .note(IssueKind::StampPast, msg.type_name(), &detail, arrival_ns);
                return None;
            }
        }
        // The answer to a pose this host sent: a round trip for the clock estimate.
        if let Msg::Command(c) = &msg {
            if let Some(t1) = self.link.sent.get(c.seq) {
                self.clock.sample(t1, c.stamp_ns, c.sent_ns, arrival_ns);
            }
        }
        let base = input.judge.offset_bound_ns().unwrap_or(0);
        restamp(&mut msg, base);
        self.figures.received += 1;
        Some(msg)
    }

    fn report_now_and_then(&mut self, now_ns: u64) {
        if now_ns < self.last_report_ns + REPORT_EVERY_NS {
            return;
        }
        self.last_report_ns = now_ns;
        let f = self.figures();
        eprintln!("{}: link: {}", self.role, describe(&f));
    }
}

/// One line about the link: what arrived, what was refused, the clock.
pub fn describe(f: &LinkFigures) -> String {
    let clock = match (f.offset, f.offset_bound_ns) {
        (Some(o), _) => format!(
            "clock offset (remote − local) {:.3} ms from a round trip of {:.3} ms",
            o.offset_ns as f64 * 1e-6,
            o.round_trip_ns as f64 * 1e-6
        ),
        (None, Some(b)) => format!(
            "clock offset (remote − local) minus the best one-way delay {:.3} ms",
            -(b as f64) * 1e-6
        ),
        (None, None) => "no clock estimate yet".into(),
    };
    format!(
        "{} received, {} stale on arrival, {} malformed, {} overflowed; {clock}",
        f.received, f.stale, f.malformed, f.overflowed
    )
}

/// Puts the other host's stamps onto this host's clock: `+ base`, where base = min(arrival −
/// remote stamp) is offset + best delay. The spacing of the sender's stamps is kept (the
/// stages take finite differences of them) except across a step of the base: it drops when
/// a message arrives faster than any in the windows (mostly while the link settles) and may
/// rise when a window rolls over, and a finite difference across the step is scaled by
/// step / interval for that one pose. A stamp lands at its best-case arrival, never after
/// the actual one; the excess (a late message's age) was judged just before.
fn restamp(msg: &mut Msg, base: i64) {
    let shift = |t: &mut u64| *t = (*t as i128 + base as i128).clamp(1, u64::MAX as i128) as u64;
    match msg {
        Msg::Pose(p) => shift(&mut p.stamp_ns),
        Msg::Goals(_) | Msg::Obstacles(_) => {}
        Msg::Intent(i) => {
            shift(&mut i.stamp_ns);
            shift(&mut i.sent_ns);
        }
        Msg::Command(c) => {
            shift(&mut c.stamp_ns);
            shift(&mut c.sent_ns);
        }
        Msg::State(s) => shift(&mut s.stamp_ns),
        Msg::Joints(j) => shift(&mut j.stamp_ns),
    }
}

fn open_err(what: &'static str, key: String) -> impl FnOnce(zenoh::Error) -> TransportError {
    move |source| TransportError::Open {
        what,
        topic: key,
        source,
    }
}

impl Transport for ZenohTransport {
    fn subscribe(&mut self, topic: Topic, _wake: bool) -> Result<PortId, TransportError> {
        let key = self.link.key(topic);
        let queue = self.inbox.add();
        let inbox = self.inbox.clone();
        let expected = encoding_of(topic);
        let subscriber = self
            .link
            .session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                let arrival_ns = monotonic_ns();
                let a = if sample.encoding() != &expected {
                    Arrival::Malformed {
                        detail: format!("encoding {}, expected {expected}", sample.encoding()),
                    }
                } else {
                    match wire::decode(topic, &sample.payload().to_bytes()) {
                        Ok(msg) => Arrival::Msg { arrival_ns, msg },
                        Err(e) => Arrival::Malformed {
                            detail: e.to_string(),
                        },
                    }
                };
                inbox.push(queue, a);
            })
            .wait()
            .map_err(open_err("a Zenoh subscriber", key))?;
        self.ins.push(Input {
            topic,
            queue,
            judge: ArrivalJudge::new(self.max_excess_ns),
            _subscriber: subscriber,
        });
        Ok(self.ins.len() - 1)
    }

    fn publish(&mut self, topic: Topic) -> Result<PortId, TransportError> {
        let key = self.link.key(topic);
        // Poses and answers are superseded by the next one: late is useless, so a congested
        // link drops instead of queueing. The goal set is not superseded and must arrive.
        let congestion = if topic == Topic::Goals {
            CongestionControl::Block
        } else {
            CongestionControl::Drop
        };
        let publisher = self
            .link
            .session
            .declare_publisher(key.clone())
            .encoding(encoding_of(topic))
            .congestion_control(congestion)
            .priority(Priority::InteractiveHigh)
            .express(true)
            .wait()
            .map_err(open_err("a Zenoh publisher", key))?;
        self.outs.push(Output { topic, publisher });
        Ok(self.outs.len() - 1)
    }

    fn receive(&mut self, input: PortId) -> Result<Received, TransportError> {
        let queue = self
            .ins
            .get(input)
            .ok_or_else(|| TransportError::Setup(format!("no input port {input}")))?
            .queue;
        let now = monotonic_ns();
        self.bad.poll(now);
        self.report_now_and_then(now);
        while let Some(a) = self.inbox.pop(queue) {
            if let Some(msg) = self.accept(input, a) {
                return Ok(Received::Msg(msg));
            }
        }
        Ok(Received::Empty)
    }

    fn send(&mut self, output: PortId, msg: &Msg) -> Result<usize, TransportError> {
        let out = self
            .outs
            .get(output)
            .ok_or_else(|| TransportError::Setup(format!("no output port {output}")))?;
        if msg.topic() != out.topic {
            return Err(TransportError::WrongType {
                topic: out.topic.suffix().to_string(),
                expected: shared_intent_runtime::message::type_name(out.topic),
                found: msg.type_name(),
            });
        }
        if let Msg::Pose(p) = msg {
            self.link.sent.record(p.seq, p.stamp_ns);
        }
        let n = wire::encode(msg, &mut self.buf);
        out.publisher
            .put(&self.buf[..n])
            .wait()
            .map_err(|source| TransportError::Send {
                topic: self.link.key(out.topic),
                source,
            })?;
        // Zenoh does not say who received a put.
        Ok(1)
    }

    fn can_block(&self, _input: PortId) -> bool {
        true
    }

    /// Blocks until any input of this transport has a sample (the bridge forwards whatever
    /// arrives first), or `timeout`.
    fn wait(&mut self, _input: PortId, timeout: Duration) -> Result<(), TransportError> {
        self.inbox.wait(timeout);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{Command, HandPose};

    #[test]
    fn restamping_moves_every_stamp_by_the_base_and_keeps_their_spacing() {
        let mut p = Msg::Pose(HandPose {
            seq: 1,
            stamp_ns: 5_000_000_000,
            ..HandPose::default()
        });
        restamp(&mut p, -4_000_000_000);
        assert_eq!(p.seq_stamp(), Some((1, 1_000_000_000)));
        let mut c = Msg::Command(Command {
            stamp_ns: 100,
            sent_ns: 300,
            ..Command::default()
        });
        restamp(&mut c, 1_000);
        assert_eq!(
            (c.seq_stamp().map(|s| s.1), c.sent_ns()),
            (Some(1_100), Some(1_300))
        );
        // A stamp that would fall before the clock's start stays a valid, non-zero one.
        let mut early = Msg::Pose(HandPose {
            stamp_ns: 10,
            ..HandPose::default()
        });
        restamp(&mut early, -1_000);
        assert_eq!(early.seq_stamp().map(|s| s.1), Some(1));
    }
}
