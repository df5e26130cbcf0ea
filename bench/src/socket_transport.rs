//! The runner's transport over byte streams (Unix domain sockets or TCP on loopback), so the
//! socket baselines run the very stages the iceoryx2 pipeline runs: same runner, same
//! validation, sequence accounting, policies and latency records; only the carrier differs.
//!
//! A connection carries tagged frames (one byte naming the message type, then its
//! `#[repr(C)]` bytes, [`crate::framing`]); one stream may carry two topics (the pose stream
//! starts with the goal set), so frames are sorted into a queue per topic as they are read.
//! Waiting blocks in the kernel (ppoll), the sockets' natural way. End of stream is the
//! stop signal: an input whose stream ended reports [`Received::Closed`].

use std::collections::VecDeque;
use std::io::{self, Read};
use std::os::fd::AsRawFd;
use std::time::Duration;

use ipc_types::{Command, GoalSet, HandPose, Intent, Topic};
use shared_intent::runtime::transport::source;
use shared_intent::runtime::{Msg, PortId, Received, Transport, TransportError};

use crate::framing::{read_frame, Frame};
use crate::net::{readable_now, wait_readable, Stream};

/// Frames queued per topic before the reader takes them: more than a burst after a stall.
const QUEUE: usize = 64;

fn tag(topic: Topic) -> u8 {
    match topic {
        Topic::HandPose => b'P',
        Topic::Goals => b'G',
        Topic::Intent => b'I',
        Topic::Command => b'C',
        Topic::RobotState => b'S',
    }
}

/// Writes `msg` as one tagged frame.
pub fn write_msg(s: &mut Stream, msg: &Msg) -> io::Result<()> {
    fn put<T: Frame>(s: &mut Stream, t: u8, v: &T) -> io::Result<()> {
        // One buffer, one write: a frame is never split across two sends by us.
        let mut buf = [0u8; 1 + 512];
        buf[0] = t;
        let bytes = crate::framing::as_bytes(v);
        buf[1..1 + bytes.len()].copy_from_slice(bytes);
        write_frame_bytes(s, &buf[..1 + bytes.len()])
    }
    let t = tag(msg.topic());
    match msg {
        Msg::Pose(m) => put(s, t, m),
        Msg::Goals(m) => put(s, t, m),
        Msg::Intent(m) => put(s, t, m),
        Msg::Command(m) => put(s, t, m),
        Msg::State(_) => Ok(()), // not carried: nobody reads it in the benchmark
    }
}

fn write_frame_bytes(s: &mut Stream, bytes: &[u8]) -> io::Result<()> {
    io::Write::write_all(s, bytes)
}

/// Reads one tagged frame; `None` at a clean end of stream.
fn read_msg(s: &mut Stream) -> io::Result<Option<Msg>> {
    let mut t = [0u8];
    loop {
        match s.read(&mut t) {
            Ok(0) => return Ok(None),
            Ok(_) => break,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    let eof = || io::Error::new(io::ErrorKind::UnexpectedEof, "stream ended inside a frame");
    Ok(Some(match t[0] {
        b'P' => Msg::Pose(read_frame::<HandPose>(s)?.ok_or_else(eof)?),
        b'G' => Msg::Goals(read_frame::<GoalSet>(s)?.ok_or_else(eof)?),
        b'I' => Msg::Intent(read_frame::<Intent>(s)?.ok_or_else(eof)?),
        b'C' => Msg::Command(read_frame::<Command>(s)?.ok_or_else(eof)?),
        other => {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("unknown frame tag {other}"),
            ))
        }
    }))
}

struct Connection {
    stream: Stream,
    /// Frames read but not yet taken, per topic.
    queues: Vec<(Topic, VecDeque<Msg>)>,
    ended: bool,
}

impl Connection {
    fn queue(&mut self, topic: Topic) -> &mut VecDeque<Msg> {
        let i = match self.queues.iter().position(|(t, _)| *t == topic) {
            Some(i) => i,
            None => {
                self.queues.push((topic, VecDeque::with_capacity(QUEUE)));
                self.queues.len() - 1
            }
        };
        &mut self.queues[i].1
    }

    /// Reads every frame available now into the queues.
    fn pump(&mut self, topic: Topic) -> Result<(), TransportError> {
        let err = |e: io::Error| TransportError::Receive {
            topic: topic.suffix().to_string(),
            source: source(e),
        };
        while !self.ended && readable_now(self.stream.as_raw_fd()).map_err(err)? {
            match read_msg(&mut self.stream).map_err(err)? {
                Some(m) => self.queue(m.topic()).push_back(m),
                None => self.ended = true,
            }
        }
        Ok(())
    }
}

/// Streams in and out of one socket service.
#[derive(Default)]
pub struct SocketTransport {
    connections: Vec<Connection>,
    /// Per subscribed input: (connection, topic).
    inputs: Vec<(usize, Topic)>,
    /// Per output: the connections it is written to (in order), empty for a sink.
    outputs: Vec<Vec<usize>>,
    /// Which connections carry which topics, set up before the runner opens ports.
    routes_in: Vec<(Topic, usize)>,
    routes_out: Vec<(Topic, Vec<usize>)>,
}

impl SocketTransport {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a connected stream; returns its index for the routes.
    pub fn connection(&mut self, stream: Stream) -> usize {
        self.connections.push(Connection {
            stream,
            queues: Vec::new(),
            ended: false,
        });
        self.connections.len() - 1
    }

    /// Messages of `topic` are read from connection `c`.
    pub fn route_in(&mut self, topic: Topic, c: usize) {
        self.routes_in.push((topic, c));
    }

    /// Messages of `topic` are written to connections `cs`, in this order.
    pub fn route_out(&mut self, topic: Topic, cs: Vec<usize>) {
        self.routes_out.push((topic, cs));
    }
}

impl Transport for SocketTransport {
    fn subscribe(&mut self, topic: Topic, _wake: bool) -> Result<PortId, TransportError> {
        let c = self
            .routes_in
            .iter()
            .find(|(t, _)| *t == topic)
            .map(|(_, c)| *c)
            .ok_or_else(|| {
                TransportError::Setup(format!("no stream carries {}", topic.suffix()))
            })?;
        self.connections[c].queue(topic);
        self.inputs.push((c, topic));
        Ok(self.inputs.len() - 1)
    }

    fn publish(&mut self, topic: Topic) -> Result<PortId, TransportError> {
        let cs = self
            .routes_out
            .iter()
            .find(|(t, _)| *t == topic)
            .map(|(_, cs)| cs.clone());
        // A topic no stream carries is a sink: nobody reads the arm's state or blend's
        // goal keeper in the benchmark, and the routes are fixed in `socket_services`.
        self.outputs.push(cs.unwrap_or_default());
        Ok(self.outputs.len() - 1)
    }

    #[inline]
    fn receive(&mut self, input: PortId) -> Result<Received, TransportError> {
        let (c, topic) = self.inputs[input];
        let conn = &mut self.connections[c];
        if conn.queue(topic).is_empty() {
            conn.pump(topic)?;
        }
        Ok(match conn.queue(topic).pop_front() {
            Some(m) => Received::Msg(m),
            None if conn.ended => Received::Closed,
            None => Received::Empty,
        })
    }

    #[inline]
    fn send(&mut self, output: PortId, msg: &Msg) -> Result<usize, TransportError> {
        let n = self.outputs[output].len();
        for k in 0..n {
            let c = self.outputs[output][k];
            write_msg(&mut self.connections[c].stream, msg).map_err(|e| TransportError::Send {
                topic: msg.topic().suffix().to_string(),
                source: source(e),
            })?;
        }
        Ok(n)
    }

    fn can_block(&self, _input: PortId) -> bool {
        true
    }

    fn wait(&mut self, input: PortId, timeout: Duration) -> Result<(), TransportError> {
        let (c, topic) = self.inputs[input];
        let conn = &mut self.connections[c];
        if conn.ended || !conn.queue(topic).is_empty() {
            return Ok(());
        }
        let mut ready = [false];
        wait_readable(&[conn.stream.as_raw_fd()], Some(timeout), &mut ready).map_err(|e| {
            TransportError::Wait {
                topic: topic.suffix().to_string(),
                source: source(e),
            }
        })?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::net::UnixStream;

    #[test]
    fn tagged_frames_are_sorted_by_topic_and_the_end_is_seen() {
        let (a, b) = UnixStream::pair().unwrap();
        let mut w = Stream::Unix(a);
        let mut t = SocketTransport::new();
        let c = t.connection(Stream::Unix(b));
        t.route_in(Topic::Goals, c);
        t.route_in(Topic::HandPose, c);
        let goals = t.subscribe(Topic::Goals, true).unwrap();
        let poses = t.subscribe(Topic::HandPose, true).unwrap();
        let pose = HandPose {
            seq: 5,
            ..HandPose::default()
        };
        write_msg(&mut w, &Msg::Pose(pose)).unwrap();
        write_msg(&mut w, &Msg::Goals(GoalSet::default())).unwrap();
        drop(w);
        assert!(matches!(
            t.receive(goals).unwrap(),
            Received::Msg(Msg::Goals(_))
        ));
        assert_eq!(t.receive(poses).unwrap(), Received::Msg(Msg::Pose(pose)));
        assert_eq!(t.receive(poses).unwrap(), Received::Closed);
        assert_eq!(t.receive(goals).unwrap(), Received::Closed);
    }
}
