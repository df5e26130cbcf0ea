//! What the runner needs of a transport: typed ports by topic, a non-blocking receive, a
//! send, and a way to sleep until an input may have something. iceoryx2 (the pipeline's own,
//! [`super::iceoryx::IceoryxTransport`]), the benchmark's sockets and the network edges
//! implement it; a stage never sees which one carries its messages.

use std::time::Duration;

use ipc_types::Topic;

use super::message::Msg;

/// A port opened on a transport: an index into the transport's own table.
pub type PortId = usize;

/// What one non-blocking receive found.
// The goal set makes the variants unequal (~0.5 KiB): boxing it would allocate on a
// receive, and moving half a KiB costs ~20 ns beside a hop of µs.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Received {
    Msg(Msg),
    /// Nothing waiting now.
    Empty,
    /// The input has ended for good (a socket's peer closed it); iceoryx2 inputs never end.
    Closed,
}

/// A transport failure, with the topic and the transport's own error kept as the source (not
/// flattened into text), so a caller can still match on it.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    #[error("cannot open {what} on {topic}")]
    Open {
        what: &'static str,
        topic: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error("cannot receive from {topic}")]
    Receive {
        topic: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error("cannot send on {topic}")]
    Send {
        topic: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error("cannot wait on {topic}")]
    Wait {
        topic: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error("{topic}: a {found} arrived where a {expected} belongs")]
    WrongType {
        topic: String,
        expected: &'static str,
        found: &'static str,
    },
    /// The topic exists with a payload of another type, size or alignment: a peer built on
    /// another version of the contract (the first one held 16 goals) created it.
    #[error(
        "{topic} carries another payload layout than {type_name} ({size} bytes): a process \
         built on another version of the contract created it (the goal set and the intent \
         hold {max_goals} goals since the layout named [128]; peers written for 16 goals must \
         be updated, see docs/interfaces.md)"
    )]
    IncompatibleLayout {
        topic: String,
        type_name: &'static str,
        size: usize,
        max_goals: usize,
    },
    #[error("{0}")]
    Setup(String),
}

/// Boxes a transport's own error as a [`TransportError`] source.
pub fn source<E: std::error::Error + Send + Sync + 'static>(
    e: E,
) -> Box<dyn std::error::Error + Send + Sync> {
    Box::new(e)
}

/// A carrier of the pipeline's messages for one stage process.
pub trait Transport {
    /// Opens an input on `topic`. `wake`: the runner will sleep on it (a spinning reader
    /// needs no wake-up machinery).
    fn subscribe(&mut self, topic: Topic, wake: bool) -> Result<PortId, TransportError>;
    /// Opens an output on `topic`.
    fn publish(&mut self, topic: Topic) -> Result<PortId, TransportError>;
    /// The next message on `input`, without blocking.
    fn receive(&mut self, input: PortId) -> Result<Received, TransportError>;
    /// Sends `msg` on `output` and wakes its readers; returns the readers reached.
    fn send(&mut self, output: PortId, msg: &Msg) -> Result<usize, TransportError>;
    /// Whether [`Transport::wait`] can block on `input` (else the runner sleeps a timer).
    fn can_block(&self, input: PortId) -> bool;
    /// Sleeps until `input` may have data, or `timeout` passes, or a signal arrives.
    fn wait(&mut self, input: PortId, timeout: Duration) -> Result<(), TransportError>;
    /// Consumes pending wake-ups of `input` without blocking, so data found by polling does
    /// not wake the reader again.
    fn drain_wakeups(&mut self, _input: PortId) {}
    /// Hands late joiners of `output` what they are owed (iceoryx2 connects new subscribers
    /// and delivers history only when the publisher sends or asks); a no-op elsewhere.
    fn refresh(&mut self, _output: PortId) -> Result<(), TransportError> {
        Ok(())
    }
    /// Readers currently connected to `topic`, where the transport can tell.
    fn readers(&mut self, _topic: Topic) -> Result<Option<usize>, TransportError> {
        Ok(None)
    }
}
