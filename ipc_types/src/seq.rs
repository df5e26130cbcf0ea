//! Sequence accounting at a receiver: lost and out-of-order messages.

/// What a newly received sequence number means relative to what came before.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqVerdict {
    /// The first message seen.
    First,
    /// Exactly the next one.
    Next,
    /// Newer, with `missing` messages skipped (lost or dropped on overrun).
    Gap { missing: u64 },
    /// Older than the newest seen: out of order (refused).
    Stale,
    /// Equal to the newest seen: a duplicate (refused, even with a newer stamp: a writer
    /// that restarts counts from below where it was).
    Repeat,
    /// A lower seq with a newer stamp: the writer restarted and counts from scratch.
    Restart,
}

impl SeqVerdict {
    /// Whether the message is to be used (stale and repeated ones are not).
    pub fn accepted(self) -> bool {
        !matches!(self, SeqVerdict::Stale | SeqVerdict::Repeat)
    }
}

/// Counts gaps and reorderings of a stream whose `seq` increases by one per message.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SeqTracker {
    last: Option<u64>,
    last_stamp: u64,
    /// Messages accepted (first, next or after a gap).
    pub received: u64,
    /// Sequence numbers skipped.
    pub missing: u64,
    /// Messages that arrived with a seq not above the newest seen (stale or repeated).
    pub out_of_order: u64,
    /// Of those, the ones repeating the newest seq.
    pub repeats: u64,
    /// Times the writer restarted its count.
    pub restarts: u64,
}

impl SeqTracker {
    pub fn new() -> Self {
        Self::default()
    }

    /// The newest accepted seq.
    pub fn last(&self) -> Option<u64> {
        self.last
    }

    /// As [`SeqTracker::observe`], but a lower seq carrying a newer stamp than the newest
    /// seen is a restarted writer (accepted, counted in `restarts`), not a stale message.
    pub fn observe_stamped(&mut self, seq: u64, stamp_ns: u64) -> SeqVerdict {
        let restarted = self.last.is_some_and(|l| seq < l) && stamp_ns > self.last_stamp;
        let verdict = if restarted {
            self.restarts += 1;
            self.received += 1;
            self.last = Some(seq);
            SeqVerdict::Restart
        } else {
            self.observe(seq)
        };
        if verdict.accepted() {
            self.last_stamp = stamp_ns;
        }
        verdict
    }

    /// Records `seq` and classifies it. Stale messages do not move `last`.
    pub fn observe(&mut self, seq: u64) -> SeqVerdict {
        let verdict = match self.last {
            None => SeqVerdict::First,
            Some(l) if seq == l.wrapping_add(1) => SeqVerdict::Next,
            Some(l) if seq > l => SeqVerdict::Gap {
                missing: seq - l - 1,
            },
            Some(l) if seq == l => SeqVerdict::Repeat,
            Some(_) => SeqVerdict::Stale,
        };
        match verdict {
            SeqVerdict::Stale => self.out_of_order += 1,
            SeqVerdict::Repeat => {
                self.out_of_order += 1;
                self.repeats += 1;
            }
            SeqVerdict::Gap { missing } => {
                self.missing += missing;
                self.received += 1;
                self.last = Some(seq);
            }
            _ => {
                self.received += 1;
                self.last = Some(seq);
            }
        }
        verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_gaps_and_reordering() {
        let mut t = SeqTracker::new();
        assert_eq!(t.observe(5), SeqVerdict::First);
        assert_eq!(t.observe(6), SeqVerdict::Next);
        assert_eq!(t.observe(9), SeqVerdict::Gap { missing: 2 });
        assert_eq!(t.observe(8), SeqVerdict::Stale);
        assert_eq!(t.observe(9), SeqVerdict::Repeat);
        assert_eq!(t.observe(10), SeqVerdict::Next);
        assert_eq!((t.received, t.missing, t.out_of_order), (4, 2, 2));
        assert_eq!(t.repeats, 1);
        assert_eq!(t.last(), Some(10));
    }

    #[test]
    fn a_restarted_writer_is_not_stale() {
        let mut t = SeqTracker::new();
        t.observe_stamped(100, 1_000);
        t.observe_stamped(101, 2_000);
        assert_eq!(t.observe_stamped(100, 1_500), SeqVerdict::Stale);
        assert_eq!(t.observe_stamped(0, 5_000), SeqVerdict::Restart);
        assert_eq!(t.observe_stamped(1, 6_000), SeqVerdict::Next);
        assert_eq!((t.restarts, t.out_of_order, t.received), (1, 1, 4));
    }

    #[test]
    fn a_duplicate_is_refused_even_with_a_newer_stamp() {
        let mut t = SeqTracker::new();
        t.observe_stamped(7, 1_000);
        assert_eq!(t.observe_stamped(7, 1_000), SeqVerdict::Repeat);
        assert_eq!(t.observe_stamped(7, 9_000), SeqVerdict::Repeat);
        assert!(!SeqVerdict::Repeat.accepted() && !SeqVerdict::Stale.accepted());
        // The refused duplicates did not move the stamp: an older seq with a stamp between
        // is still stale, not a restart.
        assert_eq!(t.observe_stamped(6, 900), SeqVerdict::Stale);
        assert_eq!(t.observe_stamped(8, 2_000), SeqVerdict::Next);
        assert_eq!((t.received, t.out_of_order, t.repeats), (2, 3, 2));
    }
}
