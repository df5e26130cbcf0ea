//! Time across a network link: every host stamps with its own CLOCK_MONOTONIC, and two hosts'
//! monotonic clocks have nothing in common (each starts at its own boot). So a stamp from the
//! other host is never compared with local time. Instead:
//!
//! - **freshness on arrival** ([`ArrivalJudge`]): `arrival − remote_stamp` is the clock offset
//!   plus this message's one-way delay. The offset is the same for every message, so the
//!   smallest such difference seen recently is offset + the best delay, and a message's excess
//!   over it is how much later than the best case it arrived — a figure without any offset in
//!   it. A message delayed past the allowed excess (a stall, then a burst of old poses) is
//!   stale and refused; the minimum is taken over sliding windows so that the clocks' drift
//!   (tens of ppm) does not accumulate into a false verdict.
//! - **the offset** ([`RoundTripClock`]): from a pose's round trip (sent here at t1, arrived
//!   there at t2, the answer sent there at t3, arrived here at t4), NTP's estimate
//!   θ = ((t2 − t1) + (t3 − t4)) / 2 from the round trip with the least delay. It is
//!   reported and used only to express latencies across the link, never to judge freshness.

/// Length of one window of the sliding minimum, ns. Two windows are kept; drift of 100 ppm
/// moves the minimum by 0.4 ms over them.
pub const WINDOW_NS: u64 = 2_000_000_000;

/// The smallest value over the current and the previous window. A window is closed only by a
/// sample that arrives after it, so a silence (a stall) never empties the memory: the first
/// samples after a stall are judged against the minimum from before it.
#[derive(Debug, Clone, Copy, Default)]
struct WindowMin {
    start_ns: u64,
    current: Option<i128>,
    previous: Option<i128>,
}

impl WindowMin {
    fn push(&mut self, value: i128, now_ns: u64) {
        if self.current.is_none() {
            self.start_ns = now_ns;
        } else if now_ns >= self.start_ns + WINDOW_NS {
            self.previous = self.current.take();
            self.start_ns = now_ns;
        }
        self.current = Some(self.current.map_or(value, |c| c.min(value)));
    }

    fn min(&self) -> Option<i128> {
        match (self.current, self.previous) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

/// What [`ArrivalJudge::judge`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Arrived within the allowed excess over the best recent delay.
    Fresh { excess_ns: u64 },
    /// Arrived later than that: stale, not to be acted on.
    Stale { excess_ns: u64 },
}

/// Judges each message of one stream from another host by its delay in excess of the best
/// recent one (see the module doc).
#[derive(Debug, Clone, Copy)]
pub struct ArrivalJudge {
    max_excess_ns: u64,
    base: WindowMin,
}

impl ArrivalJudge {
    /// `max_excess_ns`: the most a message may arrive later than the best case and still be
    /// acted on (the robot side uses its command timeout: nothing older reaches the arm).
    pub fn new(max_excess_ns: u64) -> Self {
        Self {
            max_excess_ns,
            base: WindowMin::default(),
        }
    }

    /// `remote_stamp_ns` on the sender's clock, `arrival_ns` on ours.
    pub fn judge(&mut self, remote_stamp_ns: u64, arrival_ns: u64) -> Verdict {
        let d = arrival_ns as i128 - remote_stamp_ns as i128;
        self.base.push(d, arrival_ns);
        let base = self.base.min().unwrap_or(d);
        let excess_ns = (d - base).clamp(0, u64::MAX as i128) as u64;
        if excess_ns <= self.max_excess_ns {
            Verdict::Fresh { excess_ns }
        } else {
            Verdict::Stale { excess_ns }
        }
    }

    /// min(arrival − remote stamp) over the windows: (our clock − the remote's) + the best
    /// one-way delay, ns.
    pub fn offset_bound_ns(&self) -> Option<i64> {
        self.base
            .min()
            .map(|b| b.clamp(i64::MIN as i128, i64::MAX as i128) as i64)
    }
}

/// One estimate of the other host's clock against ours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct OffsetEstimate {
    /// θ: remote clock − local clock, ns.
    pub offset_ns: i64,
    /// The round trip's delay (without the time spent on the other host), ns.
    pub round_trip_ns: u64,
}

/// NTP's offset estimate from the round trips with the least delay in the recent windows.
#[derive(Debug, Clone, Copy, Default)]
pub struct RoundTripClock {
    best: Option<(u64, OffsetEstimate)>,
    previous: Option<OffsetEstimate>,
    samples: u64,
}

impl RoundTripClock {
    /// t1, t4 on our clock; t2, t3 on the other host's. Returns this sample's estimate, or
    /// `None` when the stamps are inconsistent (the answer claims to be sent before the
    /// question arrived, or arrived here before it was asked).
    pub fn sample(&mut self, t1: u64, t2: u64, t3: u64, t4: u64) -> Option<OffsetEstimate> {
        if t3 < t2 || t4 < t1 {
            return None;
        }
        let delay = (t4 - t1).checked_sub(t3 - t2)?;
        let offset = ((t2 as i128 - t1 as i128) + (t3 as i128 - t4 as i128)) / 2;
        let e = OffsetEstimate {
            offset_ns: offset.clamp(i64::MIN as i128, i64::MAX as i128) as i64,
            round_trip_ns: delay,
        };
        self.samples += 1;
        match self.best {
            Some((start, _)) if t4 >= start + WINDOW_NS => {
                self.previous = self.best.map(|(_, b)| b);
                self.best = Some((t4, e));
            }
            Some((start, b)) if e.round_trip_ns < b.round_trip_ns => self.best = Some((start, e)),
            Some(_) => {}
            None => self.best = Some((t4, e)),
        }
        Some(e)
    }

    /// The estimate of the least-delay round trip over the current and the previous window.
    pub fn estimate(&self) -> Option<OffsetEstimate> {
        match (self.best.map(|(_, b)| b), self.previous) {
            (Some(a), Some(b)) => Some(if a.round_trip_ns <= b.round_trip_ns {
                a
            } else {
                b
            }),
            (a, b) => a.or(b),
        }
    }

    pub fn samples(&self) -> u64 {
        self.samples
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The remote clock is 5 s ahead of ours: `remote = local + 5 s`.
    const AHEAD: u64 = 5_000_000_000;

    #[test]
    fn fresh_messages_pass_whatever_the_offset_and_a_stalled_burst_is_stale() {
        for offset in [0i128, AHEAD as i128, -(AHEAD as i128 / 2)] {
            let mut j = ArrivalJudge::new(100_000_000);
            let local0 = 10_000_000_000u64;
            let remote = |local: u64| (local as i128 + offset) as u64;
            // 200 Hz with 1-3 ms of delay.
            let mut t = local0;
            for n in 0..400u64 {
                let delay = 1_000_000 + (n % 3) * 1_000_000;
                assert!(matches!(
                    j.judge(remote(t), t + delay),
                    Verdict::Fresh { .. }
                ));
                t += 5_000_000;
            }
            // A 2 s stall: the 400 poses captured meanwhile arrive together at its end.
            let release = t + 2_000_000_000;
            let mut stale = 0;
            for n in 0..400u64 {
                let captured = t + n * 5_000_000;
                if let Verdict::Stale { excess_ns } = j.judge(remote(captured), release) {
                    assert!(excess_ns > 100_000_000);
                    stale += 1;
                }
            }
            // Only those captured within 100 ms (+ the best delay) of the release pass.
            assert!(
                (378..=381).contains(&stale),
                "{stale} stale at offset {offset}"
            );
            // Then the stream is fresh again at once.
            let after = release + 5_000_000;
            assert!(matches!(
                j.judge(remote(after - 1_000_000), after),
                Verdict::Fresh { .. }
            ));
            let bound = j.offset_bound_ns().unwrap() as i128;
            assert_eq!(bound, -offset + 1_000_000);
        }
    }

    #[test]
    fn the_minimum_follows_drift_instead_of_freezing() {
        // The remote clock runs 100 ppm slow: over 60 s the difference grows by 6 ms.
        let mut j = ArrivalJudge::new(2_000_000);
        for n in 0..6_000u64 {
            let local = n * 10_000_000;
            let remote = local - local / 10_000;
            assert!(
                matches!(j.judge(remote, local + 500_000), Verdict::Fresh { .. }),
                "pose {n}"
            );
        }
    }

    #[test]
    fn ntp_offset_from_round_trips() {
        let mut c = RoundTripClock::default();
        // Symmetric 1 ms each way, 0.2 ms on the remote host.
        let t1 = 1_000_000_000u64;
        let t2 = t1 + AHEAD + 1_000_000;
        let t3 = t2 + 200_000;
        let t4 = t1 + 2_200_000;
        let e = c.sample(t1, t2, t3, t4).unwrap();
        assert_eq!(e.offset_ns, AHEAD as i64);
        assert_eq!(e.round_trip_ns, 2_000_000);
        // A slower, asymmetric round trip does not replace the best one.
        let t1b = t1 + 5_000_000;
        c.sample(
            t1b,
            t1b + AHEAD + 9_000_000,
            t1b + AHEAD + 9_100_000,
            t1b + 10_100_000,
        );
        assert_eq!(c.estimate(), Some(e));
        assert_eq!(c.samples(), 2);
        assert_eq!(
            c.sample(t1, t3, t2, t4),
            None,
            "answer sent before the question came"
        );
    }
}
