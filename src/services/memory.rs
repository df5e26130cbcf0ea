//! Resident memory of the service processes, read from `/proc/<pid>/status` by `run` while
//! they work: a service that leaks grows its RSS, and a soak run has to show it does not.
//!
//! The first figure is taken after a warm-up, not at spawn: mapping the shared-memory
//! segments and the first samples through them touch pages once, which is not growth.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

/// Pages touched once while a service sets up are in its RSS by this time after spawn.
pub const WARMUP: Duration = Duration::from_secs(2);
/// How often `run` samples.
pub const SAMPLE_EVERY: Duration = Duration::from_millis(500);

/// RSS of one service over a run, KiB.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RssFigures {
    /// At the first sample after [`WARMUP`] (the first sample at all in a shorter run).
    pub start_kib: u64,
    /// At the last sample while the service was alive.
    pub end_kib: u64,
    /// The kernel's high-water mark (VmHWM) at the last sample.
    pub peak_kib: u64,
}

impl RssFigures {
    /// end − start, KiB (negative when the kernel reclaimed pages).
    pub fn growth_kib(&self) -> i64 {
        self.end_kib as i64 - self.start_kib as i64
    }
}

/// VmRSS and VmHWM of `pid`, KiB; `None` once the process is gone.
pub fn rss_of(pid: u32) -> Option<(u64, u64)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    parse_status(&text)
}

fn parse_status(text: &str) -> Option<(u64, u64)> {
    let field = |name: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(name))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// Samples a set of processes at most every [`SAMPLE_EVERY`].
#[derive(Debug)]
pub struct RssSampler {
    spawned: Instant,
    next: Instant,
    figures: BTreeMap<String, (RssFigures, bool)>,
}

impl RssSampler {
    pub fn new(spawned: Instant) -> Self {
        Self {
            spawned,
            next: spawned,
            figures: BTreeMap::new(),
        }
    }

    /// Samples every `(role, pid)` if a sample is due.
    pub fn tick<'a>(&mut self, now: Instant, procs: impl Iterator<Item = (&'a str, u32)>) {
        if now >= self.next {
            self.sample(now, procs);
        }
    }

    /// Samples every `(role, pid)` now (the last sample before the services stop).
    pub fn sample<'a>(&mut self, now: Instant, procs: impl Iterator<Item = (&'a str, u32)>) {
        self.next = now + SAMPLE_EVERY;
        let warm = now.duration_since(self.spawned) >= WARMUP;
        for (role, pid) in procs {
            if let Some((rss, hwm)) = rss_of(pid) {
                self.record(role, rss, hwm, warm);
            }
        }
    }

    fn record(&mut self, role: &str, rss: u64, hwm: u64, warm: bool) {
        let (f, started_warm) = self
            .figures
            .entry(role.to_string())
            .or_insert((RssFigures::default(), false));
        if f.start_kib == 0 || (warm && !*started_warm) {
            f.start_kib = rss;
            *started_warm = warm;
        }
        f.end_kib = rss;
        f.peak_kib = hwm;
    }

    pub fn figures(&self) -> BTreeMap<String, RssFigures> {
        self.figures
            .iter()
            .map(|(k, (f, _))| (k.clone(), *f))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_rss_and_high_water_mark() {
        let text = "Name:\tx\nVmHWM:\t  2048 kB\nVmRSS:\t  1024 kB\nThreads:\t1\n";
        assert_eq!(parse_status(text), Some((1024, 2048)));
        assert_eq!(parse_status("Name:\tx\n"), None);
        let own = rss_of(std::process::id()).expect("own status");
        assert!(own.0 > 0 && own.1 >= own.0);
    }

    #[test]
    fn start_is_the_first_warm_sample() {
        let mut s = RssSampler::new(Instant::now());
        s.record("infer", 100, 100, false);
        s.record("infer", 150, 150, false);
        assert_eq!(s.figures()["infer"].start_kib, 100);
        s.record("infer", 200, 210, true);
        s.record("infer", 220, 230, true);
        let f = s.figures()["infer"];
        assert_eq!((f.start_kib, f.end_kib, f.peak_kib), (200, 220, 230));
        assert_eq!(f.growth_kib(), 20);
    }
}
