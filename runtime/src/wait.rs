//! Wait strategies: how a service sleeps between inputs. The choice decides the latency more
//! than the transfer does (a wake-up through the event service costs ~10 µs and far more at
//! the tail on a loaded machine; a shared-memory poll costs ~1 µs).
//!
//! The hybrid strategy uses that the input is periodic: it learns the period and the delay of
//! its input behind the pose capture, sleeps (with a tightened timer slack) until shortly
//! before the next input is due, spins briefly around the due time, and falls back to
//! blocking on the event when the input is late, so a stopped input costs no CPU.

use std::time::Duration;

use super::clock::{monotonic_ns, sleep_until_ns, tighten_timer_slack};
use super::config::{WaitConfig, WaitMode};
use super::transport::TransportError;

/// An input a [`Waiter`] can block on: the runner's view of one transport port.
pub trait Wake {
    /// Whether [`Wake::block`] really blocks (else the waiter sleeps a timer).
    fn can_block(&self) -> bool;
    /// Sleeps until the input may have data or `timeout` passes.
    fn block(&mut self, timeout: Duration) -> Result<(), TransportError>;
}

/// Longest a service ever blocks before it looks at its stop flag again.
pub const MAX_BLOCK_NS: u64 = 100_000_000;

/// Predicts when the next input of a periodic stream is due.
///
/// Capture stamps carry the writer's own wake-up jitter (always late, never early), so the
/// schedule is anchored on the earliest stamps seen, not on the last one: a late pose does
/// not make the reader sleep past the next, punctual one.
#[derive(Debug, Clone, Copy)]
pub struct Pacer {
    period_ns: f64,
    /// The smallest recent delay of an input behind its pose capture, ns.
    delay_ns: f64,
    /// A (seq, stamp) on or before the capture schedule.
    anchor: Option<(u64, f64)>,
    last: Option<(u64, u64)>,
    /// Consecutive per-pose intervals outside the band around `period_ns`, and their sum.
    outliers: u32,
    outlier_sum_ns: f64,
}

/// Intervals in a row, outside the tracking band, after which the period is taken to have
/// changed: a writer whose rate differs from the configured one (a foreign device driver at
/// 1 kHz against a config saying 50 Hz) would otherwise make the reader sleep a configured
/// period past every input. One outlier alone is a pause, not a new rate.
const RATE_CHANGE_AFTER: u32 = 8;

impl Pacer {
    /// `period_ns`: the configured pose period, refined from the stamps as inputs arrive.
    pub fn new(period_ns: u64) -> Self {
        Self {
            period_ns: period_ns.max(1) as f64,
            delay_ns: 0.0,
            anchor: None,
            last: None,
            outliers: 0,
            outlier_sum_ns: 0.0,
        }
    }

    /// Follows slow drift of the period inside a band of 0.5-2× the estimate; adopts the mean
    /// of [`RATE_CHANGE_AFTER`] consecutive intervals outside it.
    fn track_period(&mut self, per: f64) {
        if per > 0.5 * self.period_ns && per < 2.0 * self.period_ns {
            self.period_ns += 0.02 * (per - self.period_ns);
            self.outliers = 0;
            self.outlier_sum_ns = 0.0;
            return;
        }
        self.outliers += 1;
        self.outlier_sum_ns += per;
        if self.outliers >= RATE_CHANGE_AFTER {
            self.period_ns = (self.outlier_sum_ns / f64::from(self.outliers)).max(1.0);
            self.outliers = 0;
            self.outlier_sum_ns = 0.0;
            // The schedule anchored on the old period says nothing about the new one.
            self.anchor = None;
        }
    }

    fn update_anchor(&mut self, seq: u64, stamp_ns: u64) {
        let stamp = stamp_ns as f64;
        self.anchor = Some(match self.anchor {
            Some((s0, t0)) if seq >= s0 => {
                let predicted = t0 + (seq - s0) as f64 * self.period_ns;
                if stamp <= predicted || stamp > predicted + 0.5 * self.period_ns {
                    // Earlier than the schedule (a better anchor), or a phase jump (the
                    // writer paused or restarted its clock): re-anchor.
                    (seq, stamp)
                } else {
                    // Creep towards later, 0.05 % of a period per input, so an anchor
                    // taken on a stamp that was early by chance does not stay forever.
                    (s0, t0 + 0.0005 * self.period_ns)
                }
            }
            _ => (seq, stamp),
        });
    }

    /// Records an input answering pose `seq` captured at `stamp_ns`, received at `now_ns`.
    /// `censored`: the input was already waiting when the reader woke from a sleep, so the
    /// true arrival was earlier than `now_ns` — the reader overslept. Such a sample must not
    /// raise the estimate (that would feed back into ever later wake-ups); it halves it.
    #[inline]
    pub fn on_arrival(&mut self, seq: u64, stamp_ns: u64, now_ns: u64, censored: bool) {
        let delay = now_ns.saturating_sub(stamp_ns) as f64;
        if let Some((last_seq, last_stamp)) = self.last {
            if seq > last_seq && stamp_ns > last_stamp {
                let per = (stamp_ns - last_stamp) as f64 / (seq - last_seq) as f64;
                self.track_period(per);
            }
            if censored {
                self.delay_ns = delay.min(0.5 * self.delay_ns);
            } else {
                // Minimum tracker that creeps up by 0.1 % of a period per input, so a
                // lasting increase (a slower upstream stage) is followed within a few
                // hundred inputs; errors stay on the early (spinning) side.
                self.delay_ns = delay.min(self.delay_ns + 0.001 * self.period_ns);
            }
        } else {
            self.delay_ns = 0.0;
        }
        self.update_anchor(seq, stamp_ns);
        self.last = Some((seq, stamp_ns));
    }

    /// When the next input should arrive, ns of CLOCK_MONOTONIC.
    #[inline]
    pub fn next_due_ns(&self) -> Option<u64> {
        let (last_seq, _) = self.last?;
        let (s0, t0) = self.anchor?;
        let capture = t0 + (last_seq + 1).saturating_sub(s0) as f64 * self.period_ns;
        Some((capture + self.delay_ns) as u64)
    }

    pub fn period_ns(&self) -> f64 {
        self.period_ns
    }
}

/// How a service's inputs found it waiting: the figures to tune the hybrid by (inputs caught
/// while spinning cost ~1 µs; after an oversleep or an event wake-up, tens of µs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WaitStats {
    /// Found by the poll right after a spin step.
    pub while_spinning: u64,
    /// Already waiting when a timed sleep ended (the sleep overshot).
    pub after_sleep: u64,
    /// Found after blocking on the event service.
    pub after_block: u64,
    /// Found without waiting at all (the input was there at the first poll).
    pub without_waiting: u64,
}

impl WaitStats {
    pub fn total(&self) -> u64 {
        self.while_spinning + self.after_sleep + self.after_block + self.without_waiting
    }
}

/// The shares as reports print them: `93 % while spinning, 2 % after a sleep, …`.
impl std::fmt::Display for WaitStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let pct = |n: u64| 100.0 * n as f64 / self.total().max(1) as f64;
        write!(
            f,
            "{:.0} % while spinning, {:.0} % after a sleep, {:.0} % after blocking, {:.0} % without waiting",
            pct(self.while_spinning),
            pct(self.after_sleep),
            pct(self.after_block),
            pct(self.without_waiting)
        )
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LastWait {
    None,
    Spun,
    Slept,
    Blocked,
}

/// One service's waiting policy.
#[derive(Debug, Clone, Copy)]
pub struct Waiter {
    mode: WaitMode,
    spin_before_ns: u64,
    /// The hybrid's current lead before the due time, ≥ `spin_before_ns` (see `adapt_lead`).
    lead_ns: f64,
    max_lead_ns: f64,
    spin_after_ns: u64,
    spin_yield: bool,
    pacer: Pacer,
    /// The last idle() ended a sleep (not a spin or an event wake-up).
    just_slept: bool,
    last_wait: LastWait,
    stats: WaitStats,
}

impl Waiter {
    pub fn new(cfg: &WaitConfig, period_ns: u64) -> Self {
        if cfg.mode == WaitMode::Hybrid {
            tighten_timer_slack();
        }
        Self {
            mode: cfg.mode,
            spin_before_ns: cfg.spin_before_us * 1000,
            lead_ns: (cfg.spin_before_us * 1000) as f64,
            max_lead_ns: ((cfg.spin_before_us * 1000) as f64).max(period_ns as f64 / 4.0),
            spin_after_ns: cfg.spin_after_us * 1000,
            spin_yield: cfg.spin_yield,
            pacer: Pacer::new(period_ns),
            just_slept: false,
            last_wait: LastWait::None,
            stats: WaitStats::default(),
        }
    }

    /// Records an input (see [`Pacer::on_arrival`]); call it for what a poll found.
    #[inline]
    pub fn on_arrival(&mut self, seq: u64, stamp_ns: u64, now_ns: u64) {
        let censored = self.just_slept;
        self.pacer.on_arrival(seq, stamp_ns, now_ns, censored);
        self.just_slept = false;
        self.adapt_lead();
        let counter = match self.last_wait {
            LastWait::None => &mut self.stats.without_waiting,
            LastWait::Spun => &mut self.stats.while_spinning,
            LastWait::Slept => &mut self.stats.after_sleep,
            LastWait::Blocked => &mut self.stats.after_block,
        };
        *counter += 1;
        self.last_wait = LastWait::None;
    }

    /// Wake-up latency varies with the machine's load: an input that was already waiting when
    /// a timed sleep ended means the lead was too short, and it grows by half; an input caught
    /// while spinning shrinks it by 1 %. That settles where about 2-3 % of the inputs are
    /// overslept, the lead tracking the wake-up latency's tail instead of a fixed guess,
    /// between `spin_before_us` and a quarter period.
    fn adapt_lead(&mut self) {
        let least = self.spin_before_ns as f64;
        match self.last_wait {
            LastWait::Slept => self.lead_ns = (self.lead_ns * 1.5 + 5_000.0).min(self.max_lead_ns),
            LastWait::Spun => self.lead_ns = (self.lead_ns * 0.99).max(least),
            _ => {}
        }
    }

    /// The current lead of the hybrid's wake-up before the due time, ns.
    pub fn lead_ns(&self) -> u64 {
        self.lead_ns as u64
    }

    pub fn stats(&self) -> WaitStats {
        self.stats
    }

    pub fn pacer(&self) -> &Pacer {
        &self.pacer
    }

    pub fn mode(&self) -> WaitMode {
        self.mode
    }

    /// Whether the input needs a listener (everything but pure spinning sleeps on events).
    pub fn needs_listener(mode: WaitMode) -> bool {
        mode != WaitMode::Spin
    }

    /// Called after a poll of `input` found nothing: waits a little according to the mode and
    /// returns, so the caller polls again. Never waits past `deadline_ns` (when the caller has
    /// something to do then, such as declaring an intent stale) nor past [`MAX_BLOCK_NS`].
    #[inline]
    pub fn idle<W: Wake>(
        &mut self,
        input: &mut W,
        deadline_ns: Option<u64>,
    ) -> Result<(), TransportError> {
        self.just_slept = false;
        match self.mode {
            WaitMode::Spin => {
                self.spin_once();
                Ok(())
            }
            // `auto` is resolved by `scheduling::settle` before a Waiter is made; should an
            // unsettled config arrive here, blocking is the choice that is safe everywhere.
            WaitMode::Event | WaitMode::Auto => {
                self.last_wait = LastWait::Blocked;
                self.block(input, deadline_ns)
            }
            WaitMode::Hybrid => {
                let now = monotonic_ns();
                let Some(due) = self.pacer.next_due_ns() else {
                    self.last_wait = LastWait::Blocked;
                    return self.block(input, deadline_ns);
                };
                let lead = self.lead_ns as u64;
                if now + lead < due {
                    let mut wake = due - lead;
                    if let Some(d) = deadline_ns {
                        wake = wake.min(d);
                    }
                    sleep_until_ns(wake.min(now + MAX_BLOCK_NS));
                    self.just_slept = true;
                    self.last_wait = LastWait::Slept;
                    Ok(())
                } else if now < due + self.spin_after_ns && deadline_ns.is_none_or(|d| now < d) {
                    self.spin_once();
                    Ok(())
                } else {
                    self.last_wait = LastWait::Blocked;
                    self.block(input, deadline_ns)
                }
            }
        }
    }

    #[inline]
    fn spin_once(&mut self) {
        self.last_wait = LastWait::Spun;
        if self.spin_yield {
            // SAFETY: sched_yield has no preconditions.
            unsafe { libc::sched_yield() };
        } else {
            std::hint::spin_loop();
        }
    }

    fn block<W: Wake>(
        &self,
        input: &mut W,
        deadline_ns: Option<u64>,
    ) -> Result<(), TransportError> {
        let now = monotonic_ns();
        let until = deadline_ns.map_or(MAX_BLOCK_NS, |d| d.saturating_sub(now).min(MAX_BLOCK_NS));
        if until == 0 {
            return Ok(());
        }
        if input.can_block() {
            input.block(Duration::from_nanos(until))
        } else {
            sleep_until_ns(now + until.min(1_000_000));
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hybrid_lead_widens_on_oversleeps_and_narrows_while_spinning_catches() {
        let cfg = WaitConfig {
            mode: WaitMode::Hybrid,
            ..WaitConfig::default()
        };
        let mut w = Waiter::new(&cfg, 1_000_000);
        let least = cfg.spin_before_us * 1000;
        assert_eq!(w.lead_ns(), least);
        w.last_wait = LastWait::Slept;
        w.on_arrival(0, 1_000, 2_000);
        assert_eq!(w.lead_ns(), least * 3 / 2 + 5_000);
        for _ in 0..20 {
            w.last_wait = LastWait::Slept;
            w.on_arrival(0, 1_000, 2_000);
        }
        assert_eq!(w.lead_ns(), 250_000, "capped at a quarter period");
        for _ in 0..2_000 {
            w.last_wait = LastWait::Spun;
            w.on_arrival(0, 1_000, 2_000);
        }
        assert_eq!(w.lead_ns(), least);
        let s = w.stats();
        assert_eq!((s.after_sleep, s.while_spinning), (21, 2_000));
    }

    #[test]
    fn pacer_learns_period_and_delay() {
        let mut p = Pacer::new(1_000_000);
        assert_eq!(p.next_due_ns(), None);
        let mut t = 10_000_000u64;
        for seq in 0..500u64 {
            // True period 1.01 ms, delay 20 µs with an occasional late wake-up.
            let late = if seq % 10 == 0 { 200_000 } else { 0 };
            p.on_arrival(seq, t, t + 20_000 + late, false);
            t += 1_010_000;
        }
        assert!(
            (p.period_ns() - 1_010_000.0).abs() < 2_000.0,
            "{}",
            p.period_ns()
        );
        let due = p.next_due_ns().unwrap();
        let expected = t + 20_000;
        assert!(due.abs_diff(expected) < 10_000, "{due} vs {expected}");
    }

    #[test]
    fn a_writer_at_another_rate_than_configured_is_followed_and_a_pause_is_not() {
        // Configured for 50 Hz; the writer runs at 1 kHz.
        let mut p = Pacer::new(20_000_000);
        let mut t = 1_000_000_000u64;
        let feed = |p: &mut Pacer, t: &mut u64, seqs: std::ops::Range<u64>| {
            for seq in seqs {
                p.on_arrival(seq, *t, *t + 10_000, false);
                *t += 1_000_000;
            }
            assert!(
                (p.period_ns() - 1_000_000.0).abs() < 20_000.0,
                "{}",
                p.period_ns()
            );
        };
        feed(&mut p, &mut t, 0..40);
        let due = p.next_due_ns().unwrap();
        assert!(due.abs_diff(t + 10_000) < 50_000, "{due} vs {}", t + 10_000);
        // A pause of 0.5 s, then the same rate again: the period stays.
        t += 500_000_000;
        feed(&mut p, &mut t, 40..50);
    }

    #[test]
    fn a_late_stamp_does_not_delay_the_next_wake_up() {
        let mut p = Pacer::new(1_000_000);
        for seq in 0..100u64 {
            let stamp = 1_000_000_000 + seq * 1_000_000;
            p.on_arrival(seq, stamp, stamp + 5_000, false);
        }
        // Pose 100 is captured 400 µs late; pose 101 is due on schedule again.
        let late = 1_000_000_000 + 100 * 1_000_000 + 400_000;
        p.on_arrival(100, late, late + 5_000, false);
        let due = p.next_due_ns().unwrap();
        let on_schedule = 1_000_000_000 + 101 * 1_000_000 + 5_000;
        assert!(due.abs_diff(on_schedule) < 20_000, "{due} vs {on_schedule}");
        // Oversleeping (censored samples) lowers the delay estimate instead of raising it.
        let t = 1_000_000_000 + 101 * 1_000_000;
        p.on_arrival(101, t, t + 300_000, true);
        assert!(p.next_due_ns().unwrap() < 1_000_000_000 + 102 * 1_000_000 + 10_000);
    }
}
