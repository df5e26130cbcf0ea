//! The `/stats` message: what the pictures counted and the latencies of the last second,
//! from the messages' own stamps, so the live view and a recording compute it the same way.

use std::collections::BTreeMap;

use hdrhistogram::Histogram;
use serde::Serialize;

use super::frame::Counts;

/// The `/stats` message.
#[derive(Debug, Serialize)]
pub struct Stats<'a> {
    pub elapsed_s: f64,
    #[serde(flatten)]
    pub counts: Counts,
    pub intent_rate_hz: f64,
    pub command_rate_hz: f64,
    pub refused: u64,
    /// Clients connected (the live view only: a recording has none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clients: Option<usize>,
    pub frames: u64,
    pub latency_us: BTreeMap<&'static str, Percentiles>,
    pub prefix: &'a str,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub samples: u64,
}

/// The longest latency recorded, ns (a minute: anything longer is a stalled stage).
const MAX_NS: u64 = 60_000_000_000;

/// One latency over the last stats period.
pub struct Window {
    pub name: &'static str,
    hist: Histogram<u64>,
}

impl Window {
    pub fn new(name: &'static str) -> Self {
        // Constant bounds within hdrhistogram's limits: creation cannot fail.
        let hist = Histogram::new_with_bounds(1, MAX_NS, 3)
            .unwrap_or_else(|_| unreachable!("constant histogram bounds are valid"));
        Self { name, hist }
    }

    /// `later − earlier`; a pair out of order (clocks of two hosts) is not a latency.
    pub fn record(&mut self, earlier_ns: u64, later_ns: u64) {
        if later_ns >= earlier_ns {
            self.hist
                .saturating_record((later_ns - earlier_ns).clamp(1, MAX_NS));
        }
    }

    /// The percentiles so far, µs, and a fresh start.
    pub fn take(&mut self) -> Percentiles {
        let us = |q: f64| self.hist.value_at_quantile(q) as f64 / 1000.0;
        let p = Percentiles {
            p50: us(0.5),
            p99: us(0.99),
            samples: self.hist.len(),
        };
        self.hist.reset();
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_reports_and_restarts() {
        let mut w = Window::new("x");
        for us in 1..=100u64 {
            w.record(1_000, 1_000 + us * 1_000);
        }
        w.record(5, 1); // out of order: ignored
        let p = w.take();
        assert_eq!(p.samples, 100);
        assert!((p.p50 - 50.0).abs() < 0.1, "{p:?}");
        assert!((p.p99 - 99.0).abs() < 0.1, "{p:?}");
        assert_eq!(w.take().samples, 0);
    }
}
