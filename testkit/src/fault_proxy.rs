//! A TCP relay that plays a bad network between the two hosts of a bridge: it forwards
//! every byte both ways, and on command adds delay and jitter, stalls (holds every byte, the
//! connection stays up, then releases them in a burst — what a congested Wi-Fi link does),
//! severs the connections (link down) or refuses new ones. This kernel has no `sch_netem`,
//! so faults come from user space; a test drives it in-process through [`Faults`], a
//! benchmark through the `shared-intent-fault-proxy` binary.
//!
//! Order is kept within a direction (a TCP stream is ordered): each chunk's release time is
//! its arrival plus the delay and a random jitter, and never earlier than the previous
//! chunk's.

use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The faults in force, changed at any time from any thread.
#[derive(Debug, Default)]
pub struct Faults {
    delay_us: AtomicU64,
    jitter_us: AtomicU64,
    stalled: AtomicBool,
    refusing: AtomicBool,
    /// Bumped by [`Faults::sever`]: connections made before it close.
    epoch: AtomicU64,
    /// Bytes forwarded, both directions.
    pub forwarded: AtomicU64,
    /// Connections accepted.
    pub connections: AtomicU64,
}

impl Faults {
    /// Every chunk waits `delay` (+ up to `jitter`, uniformly) before it is forwarded.
    pub fn set_delay(&self, delay: Duration, jitter: Duration) {
        self.delay_us
            .store(delay.as_micros() as u64, Ordering::Relaxed);
        self.jitter_us
            .store(jitter.as_micros() as u64, Ordering::Relaxed);
    }

    /// Holds every byte (both directions) until [`Faults::resume`]; connections stay open.
    pub fn stall(&self) {
        self.stalled.store(true, Ordering::Release);
    }

    pub fn resume(&self) {
        self.stalled.store(false, Ordering::Release);
    }

    /// Closes every open connection (link down); new ones are accepted unless refusing.
    pub fn sever(&self) {
        self.epoch.fetch_add(1, Ordering::AcqRel);
    }

    /// Accepts and at once closes new connections while `on` (the far host unreachable).
    pub fn refuse(&self, on: bool) {
        self.refusing.store(on, Ordering::Release);
    }

    fn hold(&self) -> Duration {
        let d = self.delay_us.load(Ordering::Relaxed);
        let j = self.jitter_us.load(Ordering::Relaxed);
        let extra = if j == 0 { 0 } else { random_below(j + 1) };
        Duration::from_micros(d + extra)
    }
}

/// A small xorshift, seeded from the clock: jitter needs spread, not cryptography.
fn random_below(n: u64) -> u64 {
    use std::cell::Cell;
    thread_local! {
        static STATE: Cell<u64> = Cell::new(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0x9E37_79B9_7F4A_7C15, |d| d.as_nanos() as u64 | 1),
        );
    }
    STATE.with(|s| {
        let mut x = s.get();
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        s.set(x);
        x % n
    })
}

/// A running relay; stops (and closes its connections) when dropped.
pub struct FaultProxy {
    pub faults: Arc<Faults>,
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    acceptor: Option<JoinHandle<()>>,
}

impl FaultProxy {
    /// Listens on `listen` (port 0: any free port) and relays every connection to
    /// `upstream`.
    pub fn start(listen: &str, upstream: SocketAddr) -> std::io::Result<Self> {
        let listener = TcpListener::bind(listen)?;
        let addr = listener.local_addr()?;
        listener.set_nonblocking(true)?;
        let faults = Arc::new(Faults::default());
        let stop = Arc::new(AtomicBool::new(false));
        let (f, s) = (faults.clone(), stop.clone());
        let acceptor = std::thread::Builder::new()
            .name("fault-proxy".into())
            .spawn(move || accept_loop(listener, upstream, f, s))?;
        Ok(Self {
            faults,
            addr,
            stop,
            acceptor: Some(acceptor),
        })
    }

    /// Where to connect instead of the upstream.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Drop for FaultProxy {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        self.faults.sever();
        if let Some(a) = self.acceptor.take() {
            let _ = a.join();
        }
    }
}

fn accept_loop(
    listener: TcpListener,
    upstream: SocketAddr,
    faults: Arc<Faults>,
    stop: Arc<AtomicBool>,
) {
    while !stop.load(Ordering::Acquire) {
        match listener.accept() {
            Ok((client, _)) => {
                if faults.refusing.load(Ordering::Acquire) {
                    let _ = client.shutdown(Shutdown::Both);
                    continue;
                }
                faults.connections.fetch_add(1, Ordering::Relaxed);
                let Ok(server) = TcpStream::connect_timeout(&upstream, Duration::from_secs(2))
                else {
                    let _ = client.shutdown(Shutdown::Both);
                    continue;
                };
                let _ = client.set_nodelay(true);
                let _ = server.set_nodelay(true);
                relay(client, server, faults.clone(), stop.clone());
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(2));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(10)),
        }
    }
}

/// Two directions, each a reader (stamps chunks with their release time) and a writer.
fn relay(a: TcpStream, b: TcpStream, faults: Arc<Faults>, stop: Arc<AtomicBool>) {
    let epoch = faults.epoch.load(Ordering::Acquire);
    let streams = Arc::new(Mutex::new(Vec::new()));
    for (from, to) in [(&a, &b), (&b, &a)] {
        let (Ok(from), Ok(to)) = (from.try_clone(), to.try_clone()) else {
            return;
        };
        if let (Ok(x), Ok(y)) = (from.try_clone(), to.try_clone()) {
            if let Ok(mut s) = streams.lock() {
                s.push(x);
                s.push(y);
            }
        }
        let (tx, rx) = channel::<(Instant, Vec<u8>)>();
        let f = faults.clone();
        std::thread::spawn(move || {
            let mut from = from;
            let mut buf = vec![0u8; 64 * 1024];
            let mut last = Instant::now();
            loop {
                match from.read(&mut buf) {
                    Ok(0) | Err(_) => return,
                    Ok(n) => {
                        let release = (Instant::now() + f.hold()).max(last);
                        last = release;
                        if tx.send((release, buf[..n].to_vec())).is_err() {
                            return;
                        }
                    }
                }
            }
        });
        let (f, s, all) = (faults.clone(), stop.clone(), streams.clone());
        std::thread::spawn(move || {
            write_loop(to, rx, &f, &s, epoch);
            // Either direction ending ends the connection, as a TCP peer sees it.
            if let Ok(all) = all.lock() {
                for st in all.iter() {
                    let _ = st.shutdown(Shutdown::Both);
                }
            }
        });
    }
}

fn write_loop(
    mut to: TcpStream,
    rx: Receiver<(Instant, Vec<u8>)>,
    f: &Faults,
    stop: &AtomicBool,
    epoch: u64,
) {
    let alive = || !stop.load(Ordering::Acquire) && f.epoch.load(Ordering::Acquire) == epoch;
    while alive() {
        let (release, chunk) = match rx.recv_timeout(Duration::from_millis(5)) {
            Ok(c) => c,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => return,
        };
        loop {
            if !alive() {
                return;
            }
            let now = Instant::now();
            if f.stalled.load(Ordering::Acquire) {
                std::thread::sleep(Duration::from_millis(1));
            } else if now < release {
                std::thread::sleep((release - now).min(Duration::from_millis(5)));
            } else {
                break;
            }
        }
        if to.write_all(&chunk).is_err() {
            return;
        }
        f.forwarded.fetch_add(chunk.len() as u64, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn echo_server() -> SocketAddr {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = l.local_addr().unwrap();
        std::thread::spawn(move || {
            for s in l.incoming().flatten() {
                std::thread::spawn(move || {
                    let mut s = s;
                    let mut buf = [0u8; 1024];
                    while let Ok(n) = s.read(&mut buf) {
                        if n == 0 || s.write_all(&buf[..n]).is_err() {
                            return;
                        }
                    }
                });
            }
        });
        addr
    }

    fn round_trip(c: &mut TcpStream, msg: &[u8]) -> Vec<u8> {
        c.write_all(msg).unwrap();
        let mut got = vec![0u8; msg.len()];
        c.read_exact(&mut got).unwrap();
        got
    }

    #[test]
    fn relays_delays_stalls_and_severs() {
        let proxy = FaultProxy::start("127.0.0.1:0", echo_server()).unwrap();
        let mut c = TcpStream::connect(proxy.addr()).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        assert_eq!(round_trip(&mut c, b"hello"), b"hello");

        // 30 ms each way: the round trip takes at least 60 ms.
        proxy
            .faults
            .set_delay(Duration::from_millis(30), Duration::ZERO);
        let t = Instant::now();
        assert_eq!(round_trip(&mut c, b"slow"), b"slow");
        assert!(
            t.elapsed() >= Duration::from_millis(60),
            "{:?}",
            t.elapsed()
        );
        proxy.faults.set_delay(Duration::ZERO, Duration::ZERO);

        // A stall holds the bytes; they come through after it, in order.
        proxy.faults.stall();
        c.write_all(b"held").unwrap();
        c.set_read_timeout(Some(Duration::from_millis(200)))
            .unwrap();
        let mut b = [0u8; 4];
        assert!(
            c.read_exact(&mut b).is_err(),
            "nothing gets through a stall"
        );
        proxy.faults.resume();
        c.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        c.read_exact(&mut b).unwrap();
        assert_eq!(&b, b"held");

        // Severed: the connection ends.
        proxy.faults.sever();
        let mut rest = Vec::new();
        let _ = c.write_all(b"x");
        assert_eq!(c.read_to_end(&mut rest).map(|_| rest.len()).unwrap_or(0), 0);
        assert_eq!(proxy.faults.connections.load(Ordering::Relaxed), 1);
    }
}
