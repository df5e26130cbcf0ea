//! An HdrHistogram interval log (V2 compressed histograms, one per interval), readable by
//! HdrHistogram's own tools (HistogramLogAnalyzer, `hdr-plot`, …). Values are nanoseconds;
//! the max column is in microseconds.

use std::io::Write;
use std::path::Path;
use std::time::{Duration, SystemTime};

use anyhow::{anyhow, Context};
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::Histogram;

/// Writes one interval histogram per `interval` of recorded latencies.
pub struct HdrIntervalLog {
    file: std::io::BufWriter<std::fs::File>,
    serializer: V2DeflateSerializer,
    current: Histogram<u64>,
    interval_ns: u64,
    origin_ns: u64,
    start_ns: u64,
    tag: &'static str,
}

impl HdrIntervalLog {
    pub fn create(
        path: &Path,
        tag: &'static str,
        interval: Duration,
        now_ns: u64,
    ) -> anyhow::Result<Self> {
        let f = std::fs::File::create(path)
            .with_context(|| format!("cannot create HDR log {}", path.display()))?;
        let mut file = std::io::BufWriter::new(f);
        let mut serializer = V2DeflateSerializer::new();
        {
            let mut b = IntervalLogWriterBuilder::new();
            b.add_comment("shared-intent latency, values in ns")
                .with_start_time(SystemTime::now())
                .with_base_time(SystemTime::now())
                .with_max_value_divisor(1000.0);
            b.begin_log_with(&mut file, &mut serializer)
                .context("writing the HDR log header")?;
        }
        let current = Histogram::new_with_bounds(1, 60_000_000_000, 3)
            .map_err(|e| anyhow!("histogram: {e:?}"))?;
        Ok(Self {
            file,
            serializer,
            current,
            interval_ns: interval.as_nanos().max(1) as u64,
            origin_ns: now_ns,
            start_ns: now_ns,
            tag,
        })
    }

    /// Records one value, closing the interval first when it is over.
    pub fn record(&mut self, ns: u64, now_ns: u64) -> anyhow::Result<()> {
        if now_ns >= self.start_ns + self.interval_ns {
            self.flush_interval(now_ns)?;
        }
        self.current.saturating_record(ns.clamp(1, 60_000_000_000));
        Ok(())
    }

    fn flush_interval(&mut self, now_ns: u64) -> anyhow::Result<()> {
        if !self.current.is_empty() {
            let mut buf = Vec::new();
            {
                let mut w = IntervalLogWriterBuilder::new()
                    .with_max_value_divisor(1000.0)
                    .begin_log_with(&mut buf, &mut self.serializer)
                    .context("HDR log")?;
                w.write_histogram(
                    &self.current,
                    Duration::from_nanos(self.start_ns - self.origin_ns),
                    Duration::from_nanos(now_ns - self.start_ns),
                    Tag::new(self.tag),
                )
                .map_err(|e| anyhow!("writing an HDR interval: {e:?}"))?;
            }
            self.file.write_all(&buf).context("writing the HDR log")?;
            self.current.reset();
        }
        self.start_ns = now_ns;
        Ok(())
    }

    /// Writes the last interval and flushes the file.
    pub fn finish(mut self, now_ns: u64) -> anyhow::Result<()> {
        self.flush_interval(now_ns)?;
        self.file.flush().context("flushing the HDR log")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};

    #[test]
    fn writes_a_log_hdr_tools_can_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("e2e.hlog");
        let mut log = HdrIntervalLog::create(&p, "e2e", Duration::from_secs(1), 0).unwrap();
        for i in 0..3000u64 {
            log.record(10_000 + i, i * 1_000_000).unwrap(); // 3 s at 1 kHz
        }
        log.finish(3_000_000_000).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let intervals: Vec<_> = IntervalLogIterator::new(&bytes)
            .filter_map(|e| match e {
                Ok(LogEntry::Interval(i)) => {
                    Some((i.tag().map(|t| t.as_str().to_string()), i.max()))
                }
                _ => None,
            })
            .collect();
        assert_eq!(intervals.len(), 3, "{intervals:?}");
        assert_eq!(intervals[0].0.as_deref(), Some("e2e"));
        assert!((intervals[2].1 - 13.0).abs() < 0.1, "{intervals:?}");
    }
}
