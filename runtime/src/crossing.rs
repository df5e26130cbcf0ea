//! [`Crossing`]: one stage's inputs on one transport and its outputs on another — what a bridge
//! is. The bridge is an ordinary stage on the runner (forward what arrives); which side of the
//! link it reads and which it writes is this transport's routing, so the stage, its
//! validation, sequence accounting, deadlines and report are the runner's as everywhere.
//!
//! A direction is one stage: iceoryx2 → network on one thread, network → iceoryx2 on another,
//! each sleeping on its own inputs' wake-up (an iceoryx2 listener there, the network
//! transport's queue here), so neither direction waits behind the other.

use std::time::Duration;

use ipc_types::Topic;

use super::message::Msg;
use super::transport::{PortId, Received, Transport, TransportError};

/// Inputs from `from`, outputs to `to`.
pub struct Crossing<I: Transport, O: Transport> {
    pub from: I,
    pub to: O,
}

impl<I: Transport, O: Transport> Crossing<I, O> {
    pub fn new(from: I, to: O) -> Self {
        Self { from, to }
    }
}

impl<I: Transport, O: Transport> Transport for Crossing<I, O> {
    fn subscribe(&mut self, topic: Topic, wake: bool) -> Result<PortId, TransportError> {
        self.from.subscribe(topic, wake)
    }

    fn publish(&mut self, topic: Topic) -> Result<PortId, TransportError> {
        self.to.publish(topic)
    }

    #[inline]
    fn receive(&mut self, input: PortId) -> Result<Received, TransportError> {
        self.from.receive(input)
    }

    #[inline]
    fn send(&mut self, output: PortId, msg: &Msg) -> Result<usize, TransportError> {
        self.to.send(output, msg)
    }

    fn can_block(&self, input: PortId) -> bool {
        self.from.can_block(input)
    }

    fn wait(&mut self, input: PortId, timeout: Duration) -> Result<(), TransportError> {
        self.from.wait(input, timeout)
    }

    fn drain_wakeups(&mut self, input: PortId) {
        self.from.drain_wakeups(input)
    }

    fn refresh(&mut self, output: PortId) -> Result<(), TransportError> {
        self.to.refresh(output)
    }

    fn readers(&mut self, topic: Topic) -> Result<Option<usize>, TransportError> {
        self.to.readers(topic)
    }
}
