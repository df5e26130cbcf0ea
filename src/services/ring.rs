//! The window of the latest N observations as a lock-free single-writer ring (a seqlock), so
//! predictors may run on their own thread while the receiving thread keeps pushing poses.
//!
//! The writer bumps a version to odd, writes the slot, bumps it to even; a reader copies the
//! window and retries when the version moved meanwhile, so it never sees a torn window and
//! never blocks the writer. All shared words are atomics, so there is no data race.

use std::sync::atomic::{fence, AtomicU64, Ordering};
use std::sync::Arc;

use glam::DVec3;

use crate::intent::{Observation, Window};

const WORDS: usize = 8;

struct Inner {
    slots: Box<[[AtomicU64; WORDS]]>,
    /// Seqlock version: odd while a push is in progress.
    version: AtomicU64,
    /// Observations pushed so far.
    pushed: AtomicU64,
}

/// The only writer of a shared window (not `Clone`, so there is exactly one).
pub struct WindowWriter {
    inner: Arc<Inner>,
}

/// A reader of a shared window; clone one per reading thread.
#[derive(Clone)]
pub struct WindowReader {
    inner: Arc<Inner>,
}

/// A shared window of capacity `n` (at least 2).
pub fn shared_window(n: usize) -> (WindowWriter, WindowReader) {
    let n = n.max(2);
    let slots = (0..n)
        .map(|_| std::array::from_fn(|_| AtomicU64::new(0)))
        .collect::<Vec<_>>()
        .into_boxed_slice();
    let inner = Arc::new(Inner {
        slots,
        version: AtomicU64::new(0),
        pushed: AtomicU64::new(0),
    });
    (
        WindowWriter {
            inner: inner.clone(),
        },
        WindowReader { inner },
    )
}

fn encode(o: &Observation) -> [u64; WORDS] {
    [
        o.seq,
        o.time.to_bits(),
        o.position.x.to_bits(),
        o.position.y.to_bits(),
        o.position.z.to_bits(),
        o.velocity.x.to_bits(),
        o.velocity.y.to_bits(),
        o.velocity.z.to_bits(),
    ]
}

fn decode(w: &[u64; WORDS]) -> Observation {
    let f = |i: usize| f64::from_bits(w[i]);
    Observation {
        seq: w[0],
        time: f(1),
        position: DVec3::new(f(2), f(3), f(4)),
        velocity: DVec3::new(f(5), f(6), f(7)),
    }
}

impl WindowWriter {
    pub fn capacity(&self) -> usize {
        self.inner.slots.len()
    }

    /// Appends the newest observation. Wait-free; never allocates.
    #[inline]
    pub fn push(&mut self, obs: &Observation) {
        let inner = &*self.inner;
        let pushed = inner.pushed.load(Ordering::Relaxed);
        let slot = &inner.slots[(pushed % inner.slots.len() as u64) as usize];
        let v = inner.version.load(Ordering::Relaxed);
        inner.version.store(v.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        for (cell, word) in slot.iter().zip(encode(obs)) {
            cell.store(word, Ordering::Relaxed);
        }
        inner.pushed.store(pushed + 1, Ordering::Relaxed);
        inner.version.store(v.wrapping_add(2), Ordering::Release);
    }

    /// Forgets all observations (a new approach begins).
    pub fn clear(&mut self) {
        let inner = &*self.inner;
        let v = inner.version.load(Ordering::Relaxed);
        inner.version.store(v.wrapping_add(1), Ordering::Relaxed);
        fence(Ordering::Release);
        inner.pushed.store(0, Ordering::Relaxed);
        inner.version.store(v.wrapping_add(2), Ordering::Release);
    }
}

impl WindowReader {
    /// One attempt to copy a consistent window into `out` (oldest first). Returns false when
    /// the writer interfered; `out` is then unspecified and the caller retries.
    #[inline]
    pub fn try_snapshot(&self, out: &mut Window) -> bool {
        let inner = &*self.inner;
        let v1 = inner.version.load(Ordering::Acquire);
        if v1 & 1 == 1 {
            return false;
        }
        let cap = inner.slots.len() as u64;
        let pushed = inner.pushed.load(Ordering::Relaxed);
        let len = pushed.min(cap).min(out.capacity() as u64);
        out.clear();
        let mut words = [0u64; WORDS];
        for k in pushed - len..pushed {
            let slot = &inner.slots[(k % cap) as usize];
            for (w, cell) in words.iter_mut().zip(slot.iter()) {
                *w = cell.load(Ordering::Relaxed);
            }
            out.push(decode(&words));
        }
        fence(Ordering::Acquire);
        inner.version.load(Ordering::Relaxed) == v1
    }

    /// Copies a consistent window into `out`, retrying while the writer is mid-push. Never
    /// allocates; lock-free (it only waits for a push of eight words to finish).
    #[inline]
    pub fn snapshot(&self, out: &mut Window) {
        while !self.try_snapshot(out) {
            std::hint::spin_loop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(i: u64) -> Observation {
        let x = i as f64;
        Observation {
            seq: i,
            time: x * 0.5,
            position: DVec3::new(x, -x, 2.0 * x),
            velocity: DVec3::new(x + 1.0, x + 2.0, x + 3.0),
        }
    }

    #[test]
    fn keeps_latest_n() {
        let (mut w, r) = shared_window(4);
        let mut out = Window::new(4);
        r.snapshot(&mut out);
        assert!(out.is_empty());
        for i in 0..10 {
            w.push(&obs(i));
        }
        r.snapshot(&mut out);
        let seqs: Vec<u64> = out.iter().map(|o| o.seq).collect();
        assert_eq!(seqs, vec![6, 7, 8, 9]);
        assert_eq!(out.latest(), Some(&obs(9)));
        w.clear();
        r.snapshot(&mut out);
        assert!(out.is_empty());
    }

    /// A writer pushing flat out against readers copying flat out: every snapshot must be a
    /// run of consecutive observations, each internally consistent. A torn read (a slot half
    /// overwritten, or slots from two different pushes) breaks one of these checks.
    #[test]
    fn concurrent_readers_never_see_a_torn_window() {
        const N: usize = 8;
        const PUSHES: u64 = 200_000;
        let (mut w, r) = shared_window(N);
        let done = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let snapshots = Arc::new(AtomicU64::new(0));
        let readers: Vec<_> = (0..2)
            .map(|_| {
                let r = r.clone();
                let done = done.clone();
                let snapshots = snapshots.clone();
                std::thread::spawn(move || {
                    let mut out = Window::new(N);
                    let mut checked = 0u64;
                    while !done.load(Ordering::Relaxed) {
                        r.snapshot(&mut out);
                        let mut prev: Option<u64> = None;
                        for o in out.iter() {
                            assert_eq!(*o, obs(o.seq), "torn observation");
                            if let Some(p) = prev {
                                assert_eq!(o.seq, p + 1, "window not contiguous");
                            }
                            prev = Some(o.seq);
                        }
                        if let Some(last) = prev {
                            if last + 1 >= N as u64 {
                                assert_eq!(out.len(), N);
                            }
                        }
                        checked += 1;
                        snapshots.fetch_add(1, Ordering::Relaxed);
                    }
                    checked
                })
            })
            .collect();
        // Push until both the push count and enough snapshots are reached (readers may be
        // scheduled late on a busy machine), with short pauses so reads both collide with
        // pushes and complete; bounded in time so the test always ends.
        let until = std::time::Instant::now() + std::time::Duration::from_secs(20);
        let mut i = 0u64;
        while (i < PUSHES || snapshots.load(Ordering::Relaxed) < 10_000)
            && std::time::Instant::now() < until
        {
            w.push(&obs(i));
            i += 1;
            for _ in 0..(i % 64) {
                std::hint::spin_loop();
            }
        }
        done.store(true, Ordering::Relaxed);
        for h in readers {
            let checked = h.join().expect("reader panicked");
            assert!(checked > 0);
        }
    }
}
