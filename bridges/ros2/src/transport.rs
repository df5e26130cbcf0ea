//! The bridge's transport: the pipeline's iceoryx2 topics and the ROS 2 readers behind the
//! one [`Transport`] the runner drives. Routing is by direction, which is fixed for a
//! bridge: its hand-pose, goal and obstacle inputs come from ROS, everything else (the
//! intent and command it reads, the hand pose, goals and obstacles it writes) is iceoryx2.
//! This routing lives here, not in the runtime: it is the bridge's, not a general composite
//! transport.
//!
//! A ROS reader's `receive` takes samples until one converts ([`super::convert`]); each
//! refused one goes to the shared [`Intake`], which the stage drains into the runner's
//! bad-input accounting (the runner gives a transport no context to count in). `wait` on a
//! ROS input blocks in a mio poll on the DDS readers, so a pose wakes the runner at once.

use std::cell::RefCell;
use std::rc::Rc;
use std::time::Duration;

use ipc_types::{IssueKind, Limits, Topic};
use ros2_client::dds::rustdds::mio1::{Events, Interest, Poll, Token};
use ros2_client::Subscription;

use super::config::Ros2Config;
use super::convert::{self, Arrival, Refusal, VirtualHand};
use super::msgs::Time;
use super::node::Inputs;
use super::time;
use shared_intent_runtime::iceoryx::IceoryxTransport;
use shared_intent_runtime::transport::source;
use shared_intent_runtime::{Msg, PortId, Received, Transport, TransportError};

/// Poses whose ROS stamp is kept for echoing; far more than can be in flight.
pub const RING: usize = 4096;
/// Refusals kept between two drains; more are counted, not kept.
const MAX_QUEUED: usize = 256;

/// What the transport hands the stage beside the messages: refusals, and each forwarded
/// pose's ROS stamp by the transport's sequence number.
pub struct Intake {
    pub refusals: Vec<Refusal>,
    /// Refusals beyond [`MAX_QUEUED`] since the last drain.
    pub overflow: u64,
    stamps: Vec<(u64, Time)>,
}

impl Intake {
    pub fn new() -> Self {
        Self {
            refusals: Vec::with_capacity(MAX_QUEUED),
            overflow: 0,
            stamps: vec![(u64::MAX, Time::default()); RING],
        }
    }

    fn refuse(&mut self, r: Refusal) {
        if self.refusals.len() < MAX_QUEUED {
            self.refusals.push(r);
        } else {
            self.overflow += 1;
        }
    }

    /// The ROS stamp of the pose the transport numbered `seq`.
    pub fn stamp(&self, seq: u64) -> Option<Time> {
        let (s, t) = self.stamps[(seq % RING as u64) as usize];
        (s == seq).then_some(t)
    }
}

impl Default for Intake {
    fn default() -> Self {
        Self::new()
    }
}

#[derive(Debug, Clone, Copy)]
enum Port {
    Iox(PortId),
    Pose,
    Goals,
    Obstacles,
}

const POSE: Token = Token(0);
const TWIST: Token = Token(1);
const GOALS: Token = Token(2);
const OBSTACLES: Token = Token(3);

/// iceoryx2 for the pipeline, DDS for the ROS inputs.
pub struct BridgeTransport {
    iox: IceoryxTransport,
    ros: Inputs,
    poll: Poll,
    events: Events,
    ports: Vec<Port>,
    intake: Rc<RefCell<Intake>>,
    frame_id: String,
    goal_ids: Vec<u32>,
    limits: Limits,
    hand: VirtualHand,
    next_seq: u64,
    goal_version: u64,
    /// The last obstacle set forwarded: a repeat of it keeps its version, so infer and
    /// actuate see a writer's refresh as the same set.
    obstacles: Option<ipc_types::ObstacleSet>,
}

impl BridgeTransport {
    pub fn new(
        iox: IceoryxTransport,
        mut ros: Inputs,
        cfg: &Ros2Config,
        limits: Limits,
        intake: Rc<RefCell<Intake>>,
    ) -> Result<Self, TransportError> {
        let setup = |what: &str, e: std::io::Error| {
            TransportError::Setup(format!("ROS 2: cannot {what}: {e}"))
        };
        let poll = Poll::new().map_err(|e| setup("create the DDS poll", e))?;
        let reg = poll.registry();
        reg.register(&mut ros.pose, POSE, Interest::READABLE)
            .map_err(|e| setup("poll the hand pose reader", e))?;
        if let Some(t) = ros.twist.as_mut() {
            reg.register(t, TWIST, Interest::READABLE)
                .map_err(|e| setup("poll the hand twist reader", e))?;
        }
        reg.register(&mut ros.goals, GOALS, Interest::READABLE)
            .map_err(|e| setup("poll the goals reader", e))?;
        if let Some(o) = ros.obstacles.as_mut() {
            reg.register(o, OBSTACLES, Interest::READABLE)
                .map_err(|e| setup("poll the obstacles reader", e))?;
        }
        Ok(Self {
            iox,
            ros,
            poll,
            events: Events::with_capacity(16),
            ports: Vec::new(),
            intake,
            frame_id: cfg.frame_id.clone(),
            goal_ids: cfg.goal_ids.clone(),
            limits,
            hand: VirtualHand::new(
                cfg.workspace_min,
                cfg.workspace_max,
                cfg.twist_home,
                cfg.twist_reset_s,
            ),
            next_seq: 1,
            goal_version: 0,
            obstacles: None,
        })
    }

    fn arrival<'a>(&'a self, topic: &'a str) -> Arrival<'a> {
        Arrival {
            topic,
            frame_id: &self.frame_id,
            now_ros_ns: time::realtime_ns(),
            limits: &self.limits,
        }
    }

    /// The next pose that converts, from the pose reader, then the twist reader.
    fn next_pose(&mut self) -> Received {
        loop {
            let taken = self.ros.pose.take();
            let converted = match taken {
                Ok(Some((m, _))) => {
                    convert::hand_pose(&m, &self.arrival(&self.ros.pose_topic), time::offset_ns())
                        .map(|p| (p, m.header.stamp))
                }
                Ok(None) => break,
                Err(e) => Err(undecodable(&self.ros.pose_topic, "PoseStamped", &e)),
            };
            if let Some(r) = self.forward(converted) {
                return r;
            }
        }
        loop {
            let Some(sub) = self.ros.twist.as_ref() else {
                return Received::Empty;
            };
            let converted = match sub.take() {
                Ok(Some((m, _))) => {
                    let at = Arrival {
                        topic: &self.ros.twist_topic,
                        frame_id: &self.frame_id,
                        now_ros_ns: time::realtime_ns(),
                        limits: &self.limits,
                    };
                    self.hand
                        .step(&m, &at, time::offset_ns())
                        .map(|p| (p, m.header.stamp))
                }
                Ok(None) => return Received::Empty,
                Err(e) => Err(undecodable(&self.ros.twist_topic, "TwistStamped", &e)),
            };
            if let Some(r) = self.forward(converted) {
                return r;
            }
        }
    }

    /// A converted pose numbered and its stamp kept, or the refusal queued (`None`).
    fn forward(
        &mut self,
        converted: Result<(ipc_types::HandPose, Time), Refusal>,
    ) -> Option<Received> {
        match converted {
            Ok((mut p, stamp)) => {
                p.seq = self.next_seq;
                self.next_seq += 1;
                let mut intake = self.intake.borrow_mut();
                intake.stamps[(p.seq % RING as u64) as usize] = (p.seq, stamp);
                Some(Received::Msg(Msg::Pose(p)))
            }
            Err(r) => {
                self.intake.borrow_mut().refuse(r);
                None
            }
        }
    }

    /// The newest goal array that converts (older ones waiting are superseded).
    fn next_goals(&mut self) -> Received {
        let Some(m) = newest(
            &self.ros.goals,
            &self.ros.goals_topic,
            "PoseArray",
            &self.intake,
        ) else {
            return Received::Empty;
        };
        let version = self.goal_version + 1;
        match convert::goal_set(
            &m,
            &self.arrival(&self.ros.goals_topic),
            &self.goal_ids,
            version,
        ) {
            Ok(set) => {
                self.goal_version = version;
                Received::Msg(Msg::Goals(set))
            }
            Err(r) => {
                self.intake.borrow_mut().refuse(r);
                Received::Empty
            }
        }
    }

    /// The newest marker array that converts, as the obstacle set (older ones waiting are
    /// superseded; a repeat of the set in force keeps its version).
    fn next_obstacles(&mut self) -> Received {
        let Some(sub) = self.ros.obstacles.as_ref() else {
            return Received::Empty;
        };
        let Some(m) = newest(sub, &self.ros.obstacles_topic, "MarkerArray", &self.intake) else {
            return Received::Empty;
        };
        let last = self.obstacles.map_or(0, |o| o.version);
        match convert::obstacle_set(&m, &self.arrival(&self.ros.obstacles_topic), last + 1) {
            Ok(mut set) => {
                // `spheres()` ends at each set's count, so equal iterators mean equal sets.
                if let Some(prev) = self.obstacles.filter(|p| p.spheres().eq(set.spheres())) {
                    set.version = prev.version;
                }
                self.obstacles = Some(set);
                Received::Msg(Msg::Obstacles(set))
            }
            Err(r) => {
                self.intake.borrow_mut().refuse(r);
                Received::Empty
            }
        }
    }
}

/// Takes every sample waiting on `sub` and returns the newest (a latched set's older samples
/// are superseded); each one that does not decode is refused into `intake`.
fn newest<M: 'static + serde::de::DeserializeOwned>(
    sub: &Subscription<M>,
    topic: &str,
    ty: &'static str,
    intake: &RefCell<Intake>,
) -> Option<M> {
    let mut newest = None;
    loop {
        match sub.take() {
            Ok(Some((m, _))) => newest = Some(m),
            Ok(None) => return newest,
            Err(e) => intake.borrow_mut().refuse(undecodable(topic, ty, &e)),
        }
    }
}

/// A sample that does not deserialise as the type we read: a publisher with the right type
/// name and another layout (a Humble peer on a Jazzy type, a hand-written IDL).
fn undecodable(topic: &str, ty: &'static str, e: &dyn std::fmt::Debug) -> Refusal {
    Refusal::new(
        IssueKind::Other,
        ty,
        format!("{topic}: a sample does not decode as {ty} (type mismatch?): {e:?}"),
    )
}

impl Transport for BridgeTransport {
    fn subscribe(&mut self, topic: Topic, wake: bool) -> Result<PortId, TransportError> {
        let port = match topic {
            Topic::HandPose => Port::Pose,
            Topic::Goals => Port::Goals,
            Topic::Obstacles => Port::Obstacles,
            _ => Port::Iox(self.iox.subscribe(topic, wake)?),
        };
        self.ports.push(port);
        Ok(self.ports.len() - 1)
    }

    fn publish(&mut self, topic: Topic) -> Result<PortId, TransportError> {
        let port = Port::Iox(self.iox.publish(topic)?);
        self.ports.push(port);
        Ok(self.ports.len() - 1)
    }

    fn receive(&mut self, input: PortId) -> Result<Received, TransportError> {
        match self.ports[input] {
            Port::Iox(p) => self.iox.receive(p),
            Port::Pose => Ok(self.next_pose()),
            Port::Goals => Ok(self.next_goals()),
            Port::Obstacles => Ok(self.next_obstacles()),
        }
    }

    fn send(&mut self, output: PortId, msg: &Msg) -> Result<usize, TransportError> {
        match self.ports[output] {
            Port::Iox(p) => self.iox.send(p, msg),
            _ => Err(TransportError::Setup(format!(
                "{}: the bridge sends nothing to ROS through the runner",
                msg.type_name()
            ))),
        }
    }

    fn can_block(&self, input: PortId) -> bool {
        match self.ports[input] {
            Port::Iox(p) => self.iox.can_block(p),
            _ => true,
        }
    }

    fn wait(&mut self, input: PortId, timeout: Duration) -> Result<(), TransportError> {
        match self.ports[input] {
            Port::Iox(p) => self.iox.wait(p, timeout),
            _ => match self.poll.poll(&mut self.events, Some(timeout)) {
                Ok(()) => Ok(()),
                // A signal: the runner looks at its stop token.
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(()),
                Err(e) => Err(TransportError::Wait {
                    topic: self.ros.pose_topic.clone(),
                    source: source(e),
                }),
            },
        }
    }

    fn drain_wakeups(&mut self, input: PortId) {
        if let Port::Iox(p) = self.ports[input] {
            self.iox.drain_wakeups(p);
        }
    }

    fn refresh(&mut self, output: PortId) -> Result<(), TransportError> {
        match self.ports[output] {
            Port::Iox(p) => self.iox.refresh(p),
            _ => Ok(()),
        }
    }

    fn readers(&mut self, topic: Topic) -> Result<Option<usize>, TransportError> {
        self.iox.readers(topic)
    }
}
