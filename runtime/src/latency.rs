//! Latency recording against budgets: one HDR histogram per stage, allocated up front so
//! recording in the hot path never allocates, with budget misses counted as they happen.

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

use super::config::Budget;

/// Highest recordable latency, ns (a minute); larger values saturate.
const MAX_NS: u64 = 60_000_000_000;

/// The latency of one stage.
#[derive(Debug, Clone)]
pub struct StageLatency {
    hist: Histogram<u64>,
    budget: Budget,
    budget_ns: u64,
    misses: u64,
}

impl StageLatency {
    pub fn new(budget: Budget) -> Self {
        // Bounds are constants within hdrhistogram's limits, so creation cannot fail.
        let mut hist = Histogram::new_with_bounds(1, MAX_NS, 3)
            .unwrap_or_else(|_| unreachable!("constant histogram bounds are valid"));
        hist.auto(false);
        Self {
            hist,
            budget,
            budget_ns: (budget.value_us * 1000.0) as u64,
            misses: 0,
        }
    }

    /// Records one latency. Never allocates.
    #[inline]
    pub fn record(&mut self, ns: u64) {
        if ns > self.budget_ns {
            self.misses += 1;
        }
        self.hist.saturating_record(ns.clamp(1, MAX_NS));
    }

    pub fn count(&self) -> u64 {
        self.hist.len()
    }

    pub fn histogram(&self) -> &Histogram<u64> {
        &self.hist
    }

    pub fn summary(&self) -> LatencySummary {
        let us = |q: f64| {
            if self.hist.is_empty() {
                0.0
            } else {
                self.hist.value_at_quantile(q) as f64 / 1000.0
            }
        };
        let at_budget = us(self.budget.percentile / 100.0);
        LatencySummary {
            count: self.hist.len(),
            p50: us(0.5),
            p99: us(0.99),
            p999: us(0.999),
            max: if self.hist.is_empty() {
                0.0
            } else {
                self.hist.max() as f64 / 1000.0
            },
            mean: self.hist.mean() / 1000.0,
            budget_us: self.budget.value_us,
            budget_percentile: self.budget.percentile,
            budget_met: self.hist.is_empty() || at_budget <= self.budget.value_us,
            misses: self.misses,
        }
    }
}

/// Percentiles of one stage in µs, and how it did against its budget.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    pub count: u64,
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
    pub mean: f64,
    pub budget_us: f64,
    pub budget_percentile: f64,
    /// The budget's percentile is at or below its value.
    pub budget_met: bool,
    /// Samples above the budget value.
    pub misses: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_and_misses() {
        let mut s = StageLatency::new(Budget {
            value_us: 100.0,
            percentile: 99.0,
        });
        for i in 1..=1000u64 {
            s.record(i * 1000); // 1..1000 µs
        }
        let sum = s.summary();
        assert_eq!(sum.count, 1000);
        assert!((sum.p50 - 500.0).abs() < 1.0, "{}", sum.p50);
        assert!((sum.p999 - 999.0).abs() < 1.0, "{}", sum.p999);
        assert_eq!(sum.misses, 900);
        assert!(!sum.budget_met);
        s.record(u64::MAX); // saturates, does not panic
        assert_eq!(s.summary().count, 1001);
    }

    #[test]
    fn empty_stage_is_reported_as_zero() {
        let s = StageLatency::new(Budget {
            value_us: 10.0,
            percentile: 50.0,
        });
        let sum = s.summary();
        assert_eq!((sum.count, sum.p99, sum.misses), (0, 0.0, 0));
        assert!(sum.budget_met);
    }
}
