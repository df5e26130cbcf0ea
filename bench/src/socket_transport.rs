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
use crate::net::{wait_readable, Stream};

/// Frames queued per topic before the reader takes them: more than a burst after a stall.
const QUEUE: usize = 64;

fn tag(topic: Topic) -> u8 {
    match topic {
        Topic::HandPose => b'P',
        Topic::Goals => b'G',
        Topic::Intent => b'I',
        Topic::Command => b'C',
        Topic::RobotState => b'S',
        Topic::JointState => b'J',
        Topic::Obstacles => b'O',
    }
}

/// Writes `msg` as one tagged frame.
pub fn write_msg(s: &mut Stream, msg: &Msg) -> io::Result<()> {
    fn put<T: Frame>(s: &mut Stream, t: u8, v: &T) -> io::Result<()> {
        // One buffer, one write: a frame is never split across two sends by us.
        let mut buf = [0u8; 1 + crate::framing::MAX_FRAME];
        buf[0] = t;
        let bytes = crate::framing::as_bytes(v);
        buf[1..1 + bytes.len()].copy_from_slice(bytes);
        io::Write::write_all(s, &buf[..1 + bytes.len()])
    }
    let t = tag(msg.topic());
    match msg {
        Msg::Pose(m) => put(s, t, m),
        Msg::Goals(m) => put(s, t, m),
        Msg::Intent(m) => put(s, t, m),
        Msg::Command(m) => put(s, t, m),
        // Not carried: nobody reads them in the benchmark.
        Msg::State(_) | Msg::Joints(_) | Msg::Obstacles(_) => Ok(()),
    }
}

/// Bytes of the frame body after a tag, `None` for an unknown tag.
fn body_len(tag: u8) -> Option<usize> {
    Some(match tag {
        b'P' => HandPose::SIZE,
        b'G' => GoalSet::SIZE,
        b'I' => Intent::SIZE,
        b'C' => Command::SIZE,
        _ => return None,
    })
}

/// Decodes one frame from the start of `buf`: `Ok(None)` when it is not complete yet.
fn decode(buf: &[u8]) -> io::Result<Option<(Msg, usize)>> {
    let Some(&tag) = buf.first() else {
        return Ok(None);
    };
    let len = body_len(tag).ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("unknown frame tag {tag}"),
        )
    })?;
    if buf.len() < 1 + len {
        return Ok(None);
    }
    let mut body = &buf[1..1 + len];
    let msg = match tag {
        b'P' => read_frame::<HandPose>(&mut body)?.map(Msg::Pose),
        b'G' => read_frame::<GoalSet>(&mut body)?.map(Msg::Goals),
        b'I' => read_frame::<Intent>(&mut body)?.map(Msg::Intent),
        _ => read_frame::<Command>(&mut body)?.map(Msg::Command),
    };
    Ok(msg.map(|m| (m, 1 + len)))
}

struct Connection {
    stream: Stream,
    /// Frames read but not yet taken, per topic.
    queues: Vec<(Topic, VecDeque<Msg>)>,
    /// Bytes read but not yet decoded (at most a partial frame between pumps): `buf[..len]`.
    buf: Box<[u8]>,
    len: usize,
    ended: bool,
    /// The last read found the socket empty, and the runner has not slept since: another
    /// read now would only cost a syscall (anything arriving meanwhile wakes the next wait).
    drained: bool,
}

/// Read buffer per connection: many frames, so a burst is taken in one read.
const BUF: usize = 64 * 1024;

impl Connection {
    fn new(stream: Stream) -> Self {
        Self {
            stream,
            queues: Vec::new(),
            buf: vec![0u8; BUF].into_boxed_slice(),
            len: 0,
            ended: false,
            drained: false,
        }
    }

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

    /// Reads what the socket holds now (non-blocking: one read when it is empty, one per
    /// buffer-full otherwise) and sorts the complete frames into the queues.
    fn pump(&mut self, topic: Topic) -> Result<(), TransportError> {
        let err = |e: io::Error| TransportError::Receive {
            topic: topic.suffix().to_string(),
            source: source(e),
        };
        while !self.ended {
            let filled = self.len;
            let r = self.stream.read(&mut self.buf[filled..]);
            let n = match &r {
                Ok(n) => *n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                Err(_) => 0,
            };
            self.len = filled + n;
            let mut at = 0;
            while let Some((m, used)) = decode(&self.buf[at..self.len]).map_err(err)? {
                at += used;
                let m: Msg = m;
                self.queue(m.topic()).push_back(m);
            }
            // Keep the partial frame, if any, at the start.
            self.buf.copy_within(at..self.len, 0);
            self.len -= at;
            match r {
                Ok(0) => {
                    self.ended = true;
                    if self.len > 0 {
                        return Err(err(io::Error::new(
                            io::ErrorKind::UnexpectedEof,
                            "stream ended inside a frame",
                        )));
                    }
                }
                // Less than asked for: the socket had no more.
                Ok(n) if filled + n < BUF => {
                    self.drained = true;
                    return Ok(());
                }
                Ok(_) => {}
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                    self.drained = true;
                    return Ok(());
                }
                Err(e) => return Err(err(e)),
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
        self.connections.push(Connection::new(stream));
        self.connections.len() - 1
    }

    /// Messages of `topic` are read from connection `c` (which becomes non-blocking: the
    /// runner polls, and waits with ppoll).
    pub fn route_in(&mut self, topic: Topic, c: usize) -> io::Result<()> {
        self.connections[c].stream.set_nonblocking(true)?;
        self.routes_in.push((topic, c));
        Ok(())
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
        if conn.queue(topic).is_empty() && !conn.drained {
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
        // After any sleep every connection is read again.
        for conn in &mut self.connections {
            conn.drained = false;
        }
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
        t.route_in(Topic::Goals, c).unwrap();
        t.route_in(Topic::HandPose, c).unwrap();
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
        // Read dry until the runner sleeps; the end shows after the wait.
        assert_eq!(t.receive(poses).unwrap(), Received::Empty);
        t.wait(poses, Duration::from_millis(10)).unwrap();
        assert_eq!(t.receive(poses).unwrap(), Received::Closed);
        assert_eq!(t.receive(goals).unwrap(), Received::Closed);
    }
}
