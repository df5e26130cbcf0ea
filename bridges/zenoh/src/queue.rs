//! What Zenoh's callback threads hand to the runner's thread: a bounded queue per input and
//! one condition variable for all of them, so the runner blocks until any input has
//! something (or its timeout) instead of polling.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex, MutexGuard};
use std::time::Duration;

use shared_intent_runtime::message::Msg;

/// One sample as it arrived: decoded, or why it could not be.
// The goal set makes the variants unequal (~0.5 KiB): boxing it would allocate per sample in
// Zenoh's callback, and the queue is reserved once.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Arrival {
    Msg {
        arrival_ns: u64,
        msg: Msg,
    },
    /// Not the topic's layout or encoding (a foreign writer's mistake or an attack).
    Malformed {
        detail: String,
    },
}

/// The queues of one transport's inputs.
pub struct Inbox {
    queues: Mutex<Vec<VecDeque<Arrival>>>,
    capacity: usize,
    /// Entries across all queues, read by [`Inbox::wait`] without the queues' lock.
    pending: AtomicUsize,
    /// Oldest entries dropped because a queue was full.
    overflowed: AtomicU64,
    signal: Mutex<()>,
    wake: Condvar,
}

/// A poisoned lock means a callback panicked mid-push; the queue itself is still a valid
/// `VecDeque`, so carry on with it rather than take the bridge down.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Inbox {
    pub fn new(capacity: usize) -> Self {
        Self {
            queues: Mutex::new(Vec::new()),
            capacity: capacity.max(1),
            pending: AtomicUsize::new(0),
            overflowed: AtomicU64::new(0),
            signal: Mutex::new(()),
            wake: Condvar::new(),
        }
    }

    /// Adds a queue; returns its index.
    pub fn add(&self) -> usize {
        let mut q = lock(&self.queues);
        q.push(VecDeque::with_capacity(self.capacity));
        q.len() - 1
    }

    /// From a callback: queues `a` on `input` (dropping the oldest when full) and wakes the
    /// runner.
    pub fn push(&self, input: usize, a: Arrival) {
        {
            let mut qs = lock(&self.queues);
            let Some(q) = qs.get_mut(input) else { return };
            if q.len() >= self.capacity {
                q.pop_front();
                self.overflowed.fetch_add(1, Ordering::Relaxed);
            } else {
                self.pending.fetch_add(1, Ordering::AcqRel);
            }
            q.push_back(a);
        }
        // Taking the signal's lock orders this wake-up after a waiter's check of `pending`.
        drop(lock(&self.signal));
        self.wake.notify_all();
    }

    pub fn pop(&self, input: usize) -> Option<Arrival> {
        let mut qs = lock(&self.queues);
        let a = qs.get_mut(input)?.pop_front()?;
        self.pending.fetch_sub(1, Ordering::AcqRel);
        Some(a)
    }

    /// Blocks until any queue has an entry or `timeout` passes.
    pub fn wait(&self, timeout: Duration) {
        let g = lock(&self.signal);
        if self.pending.load(Ordering::Acquire) > 0 {
            return;
        }
        let _ = self
            .wake
            .wait_timeout_while(g, timeout, |_| self.pending.load(Ordering::Acquire) == 0);
    }

    pub fn overflowed(&self) -> u64 {
        self.overflowed.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;
    use std::time::Instant;

    #[test]
    fn a_push_from_another_thread_ends_the_wait_and_a_full_queue_drops_the_oldest() {
        let inbox = Arc::new(Inbox::new(2));
        let a = inbox.add();
        let t0 = Instant::now();
        inbox.wait(Duration::from_millis(30));
        assert!(
            t0.elapsed() >= Duration::from_millis(30),
            "waited its timeout"
        );
        let i2 = inbox.clone();
        let pusher = std::thread::spawn(move || {
            std::thread::sleep(Duration::from_millis(20));
            for n in 0..3 {
                i2.push(
                    a,
                    Arrival::Malformed {
                        detail: n.to_string(),
                    },
                );
            }
        });
        // Generous: a loaded 2-core machine may delay the pusher, never by 10 s.
        let t0 = Instant::now();
        inbox.wait(Duration::from_secs(10));
        assert!(t0.elapsed() < Duration::from_secs(10), "woken by the push");
        pusher.join().unwrap();
        let mut got = Vec::new();
        while let Some(Arrival::Malformed { detail }) = inbox.pop(a) {
            got.push(detail);
        }
        assert_eq!(got, ["1", "2"]);
        assert_eq!(inbox.overflowed(), 1);
        assert_eq!(inbox.pending.load(Ordering::Acquire), 0);
    }
}
