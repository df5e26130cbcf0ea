//! [`IceoryxTransport`]: the runner's ports on iceoryx2, one typed subscriber or publisher
//! per opened topic, behind the transport trait's message enum.

use std::time::Duration;

use ipc_types::{Command, GoalSet, HandPose, Intent, JointState, ObstacleSet, RobotState, Topic};

use super::cleanup;
use super::ports::{In, Out, Ports};
use crate::message::Msg;
use crate::transport::{PortId, Received, Transport, TransportError};

/// A subscriber of any of the contract's types.
enum AnyIn {
    Pose(In<HandPose>),
    Goals(In<GoalSet>),
    Intent(In<Intent>),
    Command(In<Command>),
    State(In<RobotState>),
    Joints(In<JointState>),
    Obstacles(In<ObstacleSet>),
}

/// A publisher of any of the contract's types.
enum AnyOut {
    Pose(Out<HandPose>),
    Goals(Out<GoalSet>),
    Intent(Out<Intent>),
    Command(Out<Command>),
    State(Out<RobotState>),
    Joints(Out<JointState>),
    Obstacles(Out<ObstacleSet>),
}

/// Applies `$body` to the typed port inside an [`AnyIn`]/[`AnyOut`].
macro_rules! each {
    ($kind:ident, $value:expr, |$p:ident| $body:expr) => {
        match $value {
            $kind::Pose($p) => $body,
            $kind::Goals($p) => $body,
            $kind::Intent($p) => $body,
            $kind::Command($p) => $body,
            $kind::State($p) => $body,
            $kind::Joints($p) => $body,
            $kind::Obstacles($p) => $body,
        }
    };
}

/// One process's node and its ports on iceoryx2.
pub struct IceoryxTransport {
    ports: Ports,
    ins: Vec<AnyIn>,
    outs: Vec<AnyOut>,
}

impl IceoryxTransport {
    /// Removes what crashed runs of `prefix` left (logged, this prefix only), then creates
    /// the node `prefix/role`.
    pub fn open(prefix: &str, role: &str, queue_depth: usize) -> Result<Self, TransportError> {
        cleanup::leftovers_of(prefix, role);
        Ok(Self {
            ports: Ports::new(prefix, role, queue_depth)?,
            ins: Vec::new(),
            outs: Vec::new(),
        })
    }

    fn input(&self, port: PortId) -> Result<&AnyIn, TransportError> {
        self.ins
            .get(port)
            .ok_or_else(|| TransportError::Setup(format!("no input port {port}")))
    }
}

impl Transport for IceoryxTransport {
    fn subscribe(&mut self, topic: Topic, wake: bool) -> Result<PortId, TransportError> {
        let p = &self.ports;
        let port = match topic {
            Topic::HandPose => AnyIn::Pose(p.subscriber(topic, wake)?),
            Topic::Goals => AnyIn::Goals(p.subscriber(topic, wake)?),
            Topic::Intent => AnyIn::Intent(p.subscriber(topic, wake)?),
            Topic::Command => AnyIn::Command(p.subscriber(topic, wake)?),
            Topic::RobotState => AnyIn::State(p.subscriber(topic, wake)?),
            Topic::JointState => AnyIn::Joints(p.subscriber(topic, wake)?),
            Topic::Obstacles => AnyIn::Obstacles(p.subscriber(topic, wake)?),
        };
        self.ins.push(port);
        Ok(self.ins.len() - 1)
    }

    fn publish(&mut self, topic: Topic) -> Result<PortId, TransportError> {
        let p = &self.ports;
        let port = match topic {
            Topic::HandPose => AnyOut::Pose(p.publisher(topic)?),
            Topic::Goals => AnyOut::Goals(p.publisher(topic)?),
            Topic::Intent => AnyOut::Intent(p.publisher(topic)?),
            Topic::Command => AnyOut::Command(p.publisher(topic)?),
            Topic::RobotState => AnyOut::State(p.publisher(topic)?),
            Topic::JointState => AnyOut::Joints(p.publisher(topic)?),
            Topic::Obstacles => AnyOut::Obstacles(p.publisher(topic)?),
        };
        self.outs.push(port);
        Ok(self.outs.len() - 1)
    }

    #[inline]
    fn receive(&mut self, input: PortId) -> Result<Received, TransportError> {
        let got = match self.input(input)? {
            AnyIn::Pose(p) => p.receive()?.map(Msg::Pose),
            AnyIn::Goals(p) => p.receive()?.map(Msg::Goals),
            AnyIn::Intent(p) => p.receive()?.map(Msg::Intent),
            AnyIn::Command(p) => p.receive()?.map(Msg::Command),
            AnyIn::State(p) => p.receive()?.map(Msg::State),
            AnyIn::Joints(p) => p.receive()?.map(Msg::Joints),
            AnyIn::Obstacles(p) => p.receive()?.map(Msg::Obstacles),
        };
        Ok(got.map_or(Received::Empty, Received::Msg))
    }

    #[inline]
    fn send(&mut self, output: PortId, msg: &Msg) -> Result<usize, TransportError> {
        let out = self
            .outs
            .get(output)
            .ok_or_else(|| TransportError::Setup(format!("no output port {output}")))?;
        match (out, msg) {
            (AnyOut::Pose(p), Msg::Pose(m)) => p.send(*m),
            (AnyOut::Goals(p), Msg::Goals(m)) => p.send(*m),
            (AnyOut::Intent(p), Msg::Intent(m)) => p.send(*m),
            (AnyOut::Command(p), Msg::Command(m)) => p.send(*m),
            (AnyOut::State(p), Msg::State(m)) => p.send(*m),
            (AnyOut::Joints(p), Msg::Joints(m)) => p.send(*m),
            (AnyOut::Obstacles(p), Msg::Obstacles(m)) => p.send(*m),
            (out, m) => {
                let topic = each!(AnyOut, out, |p| p.topic());
                Err(TransportError::WrongType {
                    topic: topic.suffix().to_string(),
                    expected: crate::message::type_name(topic),
                    found: m.type_name(),
                })
            }
        }
    }

    fn can_block(&self, input: PortId) -> bool {
        self.ins
            .get(input)
            .is_some_and(|i| each!(AnyIn, i, |p| p.has_listener()))
    }

    #[inline]
    fn wait(&mut self, input: PortId, timeout: Duration) -> Result<(), TransportError> {
        each!(AnyIn, self.input(input)?, |p| p.wait_event(timeout))
    }

    #[inline]
    fn drain_wakeups(&mut self, input: PortId) {
        if let Some(i) = self.ins.get(input) {
            each!(AnyIn, i, |p| p.drain_events())
        }
    }

    fn refresh(&mut self, output: PortId) -> Result<(), TransportError> {
        match self.outs.get(output) {
            Some(o) => each!(AnyOut, o, |p| p.update_connections()),
            None => Ok(()),
        }
    }

    fn readers(&mut self, topic: Topic) -> Result<Option<usize>, TransportError> {
        let p = &self.ports;
        let n = match topic {
            Topic::HandPose => p.subscribers_of::<HandPose>(topic)?,
            Topic::Goals => p.subscribers_of::<GoalSet>(topic)?,
            Topic::Intent => p.subscribers_of::<Intent>(topic)?,
            Topic::Command => p.subscribers_of::<Command>(topic)?,
            Topic::RobotState => p.subscribers_of::<RobotState>(topic)?,
            Topic::JointState => p.subscribers_of::<JointState>(topic)?,
            Topic::Obstacles => p.subscribers_of::<ObstacleSet>(topic)?,
        };
        Ok(Some(n))
    }
}
