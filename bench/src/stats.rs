//! Latency statistics of the transport benchmarks: an HDR histogram in nanoseconds and its
//! four reported percentiles in microseconds, serialisable so worker processes can hand
//! their histograms' summaries back to the orchestrating process.

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// Highest recordable latency, ns (10 s); larger values saturate.
pub const MAX_NS: u64 = 10_000_000_000;

/// An HDR histogram of latencies in ns, 3 significant digits, allocated once.
#[derive(Debug, Clone)]
pub struct Lat {
    hist: Histogram<u64>,
}

impl Default for Lat {
    fn default() -> Self {
        Self::new()
    }
}

impl Lat {
    pub fn new() -> Self {
        // Constant bounds within hdrhistogram's limits: creation cannot fail.
        let hist = Histogram::new_with_bounds(1, MAX_NS, 3)
            .unwrap_or_else(|_| unreachable!("constant histogram bounds are valid"));
        Self { hist }
    }

    /// Records one latency (clamped to 1 ns .. [`MAX_NS`]); never allocates.
    #[inline]
    pub fn record(&mut self, ns: u64) {
        self.hist.saturating_record(ns.clamp(1, MAX_NS));
    }

    pub fn count(&self) -> u64 {
        self.hist.len()
    }

    pub fn summary(&self) -> Pct {
        Pct::of(&self.hist)
    }
}

/// p50, p99, p99.9 and max of a histogram, µs, and the sample count.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pct {
    pub count: u64,
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
}

impl Pct {
    /// `value_at_quantile`, not `value_at_percentile` (which turns 99.9 into the maximum).
    pub fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return Self::default();
        }
        let us = |q: f64| h.value_at_quantile(q) as f64 / 1000.0;
        Self {
            count: h.len(),
            p50: us(0.5),
            p99: us(0.99),
            p999: us(0.999),
            max: h.max() as f64 / 1000.0,
        }
    }
}

/// Median and 90th percentile of a sample (sorted in place); `None` when empty.
pub fn median_p90(xs: &mut [f64]) -> Option<(f64, f64)> {
    if xs.is_empty() {
        return None;
    }
    xs.sort_by(f64::total_cmp);
    let at = |q: f64| xs[((xs.len() - 1) as f64 * q).round() as usize];
    Some((at(0.5), at(0.9)))
}

/// `a / b`, or NaN when `b` is not positive (printed as "-").
pub fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 {
        a / b
    } else {
        f64::NAN
    }
}

/// A number for a markdown table: "-" for NaN, else `digits` decimals.
pub fn cell(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut l = Lat::new();
        for us in 1..=1000u64 {
            l.record(us * 1000);
        }
        let p = l.summary();
        assert_eq!(p.count, 1000);
        // 3 significant digits: within 0.1 %.
        assert!((p.p50 - 500.0).abs() <= 0.5, "{p:?}");
        assert!((p.p99 - 990.0).abs() <= 1.0, "{p:?}");
        assert!((p.p999 - 999.0).abs() <= 1.0, "{p:?}");
        assert!((p.max - 1000.0).abs() <= 1.0, "{p:?}");
        assert!(p.p999 < p.max || (p.p999 - p.max).abs() < 1.0);
    }

    #[test]
    fn empty_and_saturating() {
        assert_eq!(Lat::new().summary(), Pct::default());
        let mut l = Lat::new();
        l.record(0);
        l.record(u64::MAX);
        assert_eq!(l.count(), 2);
        assert!(l.summary().max >= MAX_NS as f64 / 1000.0 * 0.999);
    }

    #[test]
    fn median_and_p90() {
        let mut xs: Vec<f64> = (0..=10).rev().map(f64::from).collect();
        assert_eq!(median_p90(&mut xs), Some((5.0, 9.0)));
        assert_eq!(median_p90(&mut []), None);
        assert!(ratio(1.0, 0.0).is_nan());
        assert_eq!(cell(f64::NAN, 1), "-");
        assert_eq!(cell(2.26, 1), "2.3");
    }
}
