//! Byte-stream transports for the baselines: Unix domain sockets and TCP on loopback
//! (TCP_NODELAY), behind one stream type so each service is written once. Readers block in
//! the kernel (read, or ppoll over several sockets), the sockets' natural way to wait.

use std::io::{self, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::os::fd::{AsRawFd, RawFd};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};

/// Which socket family carries the pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Transport {
    Uds,
    Tcp,
}

impl Transport {
    pub fn name(self) -> &'static str {
        match self {
            Transport::Uds => "uds",
            Transport::Tcp => "tcp",
        }
    }

    pub fn parse(s: &str) -> anyhow::Result<Self> {
        match s {
            "uds" => Ok(Transport::Uds),
            "tcp" => Ok(Transport::Tcp),
            _ => bail!("unknown transport {s:?} (uds or tcp)"),
        }
    }
}

/// A connected stream of either family.
pub enum Stream {
    Unix(UnixStream),
    Tcp(TcpStream),
}

impl Read for Stream {
    #[inline]
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        match self {
            Stream::Unix(s) => s.read(buf),
            Stream::Tcp(s) => s.read(buf),
        }
    }
}

impl Write for Stream {
    #[inline]
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Stream::Unix(s) => s.write(buf),
            Stream::Tcp(s) => s.write(buf),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Stream {
    pub fn set_nonblocking(&self, on: bool) -> io::Result<()> {
        match self {
            Stream::Unix(s) => s.set_nonblocking(on),
            Stream::Tcp(s) => s.set_nonblocking(on),
        }
    }
}

impl AsRawFd for Stream {
    fn as_raw_fd(&self) -> RawFd {
        match self {
            Stream::Unix(s) => s.as_raw_fd(),
            Stream::Tcp(s) => s.as_raw_fd(),
        }
    }
}

/// A listening socket and the address peers connect to.
pub enum Listener {
    Unix(UnixListener),
    Tcp(TcpListener),
}

impl Listener {
    /// UDS: a socket file `name.sock` in `dir`; TCP: an ephemeral port on 127.0.0.1.
    /// Returns the listener and its address as text.
    pub fn bind(t: Transport, dir: &Path, name: &str) -> anyhow::Result<(Self, String)> {
        match t {
            Transport::Uds => {
                let path = dir.join(format!("{name}.sock"));
                let _ = std::fs::remove_file(&path);
                let l = UnixListener::bind(&path)
                    .with_context(|| format!("cannot bind {}", path.display()))?;
                Ok((Listener::Unix(l), path.display().to_string()))
            }
            Transport::Tcp => {
                let l = TcpListener::bind("127.0.0.1:0").context("cannot bind 127.0.0.1:0")?;
                let addr = l.local_addr()?.to_string();
                Ok((Listener::Tcp(l), addr))
            }
        }
    }

    pub fn accept(&self) -> anyhow::Result<Stream> {
        Ok(match self {
            Listener::Unix(l) => Stream::Unix(l.accept().context("accept")?.0),
            Listener::Tcp(l) => {
                let s = l.accept().context("accept")?.0;
                s.set_nodelay(true)?;
                Stream::Tcp(s)
            }
        })
    }
}

/// Connects to `addr`, retrying until `timeout` (the peer may still be starting).
pub fn connect(t: Transport, addr: &str, timeout: Duration) -> anyhow::Result<Stream> {
    let until = Instant::now() + timeout;
    loop {
        let r = match t {
            Transport::Uds => UnixStream::connect(addr).map(Stream::Unix),
            Transport::Tcp => TcpStream::connect(addr).and_then(|s| {
                s.set_nodelay(true)?;
                Ok(Stream::Tcp(s))
            }),
        };
        match r {
            Ok(s) => return Ok(s),
            Err(e) if Instant::now() > until => {
                return Err(e).with_context(|| format!("cannot connect to {addr}"))
            }
            Err(_) => std::thread::sleep(Duration::from_millis(2)),
        }
    }
}

/// Which of `fds` are readable (data or end of stream), waiting at most `timeout`
/// (`None`: block until one is). `ready[i]` is set for each readable `fds[i]`.
pub fn wait_readable(
    fds: &[RawFd],
    timeout: Option<Duration>,
    ready: &mut [bool],
) -> io::Result<usize> {
    let mut p = [libc::pollfd {
        fd: -1,
        events: 0,
        revents: 0,
    }; 4];
    assert!(fds.len() <= p.len() && ready.len() >= fds.len());
    for (slot, &fd) in p.iter_mut().zip(fds) {
        slot.fd = fd;
        slot.events = libc::POLLIN;
    }
    let ts = timeout.map(|d| libc::timespec {
        tv_sec: d.as_secs() as libc::time_t,
        tv_nsec: d.subsec_nanos() as libc::c_long,
    });
    let tsp = ts
        .as_ref()
        .map_or(std::ptr::null(), |t| t as *const libc::timespec);
    loop {
        // SAFETY: `p` holds fds.len() initialised pollfds; `tsp` is null or points to a
        // live timespec; no signal mask is changed.
        let n = unsafe {
            libc::ppoll(
                p.as_mut_ptr(),
                fds.len() as libc::nfds_t,
                tsp,
                std::ptr::null(),
            )
        };
        if n >= 0 {
            for (r, slot) in ready.iter_mut().zip(&p[..fds.len()]) {
                *r = slot.revents & (libc::POLLIN | libc::POLLHUP | libc::POLLERR) != 0;
            }
            return Ok(n as usize);
        }
        let e = io::Error::last_os_error();
        if e.kind() != io::ErrorKind::Interrupted {
            return Err(e);
        }
    }
}

/// Is `fd` readable right now (without blocking)?
#[inline]
pub fn readable_now(fd: RawFd) -> io::Result<bool> {
    let mut r = [false];
    wait_readable(&[fd], Some(Duration::ZERO), &mut r)?;
    Ok(r[0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::framing::{read_frame, write_frame};
    use ipc_types::HandPose;

    #[test]
    fn frames_cross_both_transports_and_poll_sees_them() {
        let dir = tempfile::tempdir().unwrap();
        for t in [Transport::Uds, Transport::Tcp] {
            let (l, addr) = Listener::bind(t, dir.path(), "test").unwrap();
            let mut a = connect(t, &addr, Duration::from_secs(5)).unwrap();
            let mut b = l.accept().unwrap();
            assert!(!readable_now(b.as_raw_fd()).unwrap());
            let pose = HandPose {
                seq: 3,
                ..HandPose::default()
            };
            write_frame(&mut a, &pose).unwrap();
            let mut ready = [false];
            wait_readable(&[b.as_raw_fd()], Some(Duration::from_secs(5)), &mut ready).unwrap();
            assert!(ready[0], "{t:?}");
            assert_eq!(read_frame::<HandPose>(&mut b).unwrap(), Some(pose));
            drop(a);
            assert!(
                readable_now(b.as_raw_fd()).unwrap(),
                "end of stream is readable"
            );
            assert_eq!(read_frame::<HandPose>(&mut b).unwrap(), None);
        }
        assert!(Transport::parse("udp").is_err());
    }
}
