//! An HdrHistogram interval log (V2 compressed histograms, one per interval), readable by
//! HdrHistogram's own tools (HistogramLogAnalyzer, `hdr-plot`, …). Values are nanoseconds;
//! the max column is in microseconds.

use std::io::Write;
use std::path::Path;
use std::time::{Duration, SystemTime};

use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::Histogram;

/// A failure writing the log; the path is named in the message.
#[derive(Debug, thiserror::Error)]
pub enum HdrLogError {
    #[error("{what} {path}")]
    Io {
        what: &'static str,
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// hdrhistogram's encoder errors implement `Debug` only, so they travel as text.
    #[error("encoding the HDR log {path}: {detail}")]
    Encode { path: String, detail: String },
}

/// Writes one interval histogram per `interval` of recorded latencies.
pub struct HdrIntervalLog {
    file: std::io::BufWriter<std::fs::File>,
    serializer: V2DeflateSerializer,
    current: Histogram<u64>,
    interval_ns: u64,
    origin_ns: u64,
    start_ns: u64,
    tag: &'static str,
    path: String,
}

impl HdrIntervalLog {
    pub fn create(
        path: &Path,
        tag: &'static str,
        interval: Duration,
        now_ns: u64,
    ) -> Result<Self, HdrLogError> {
        let shown = path.display().to_string();
        let f = std::fs::File::create(path).map_err(|source| HdrLogError::Io {
            what: "cannot create HDR log",
            path: shown.clone(),
            source,
        })?;
        let mut file = std::io::BufWriter::new(f);
        let mut serializer = V2DeflateSerializer::new();
        {
            let mut b = IntervalLogWriterBuilder::new();
            b.add_comment("shared-intent latency, values in ns")
                .with_start_time(SystemTime::now())
                .with_base_time(SystemTime::now())
                .with_max_value_divisor(1000.0);
            b.begin_log_with(&mut file, &mut serializer)
                .map_err(|e| HdrLogError::Encode {
                    path: shown.clone(),
                    detail: format!("header: {e:?}"),
                })?;
        }
        // Constant bounds within hdrhistogram's limits: creation cannot fail.
        let current = Histogram::new_with_bounds(1, 60_000_000_000, 3)
            .unwrap_or_else(|_| unreachable!("constant histogram bounds are valid"));
        Ok(Self {
            file,
            serializer,
            current,
            interval_ns: interval.as_nanos().max(1) as u64,
            origin_ns: now_ns,
            start_ns: now_ns,
            tag,
            path: shown,
        })
    }

    /// Records one value, closing the interval first when it is over.
    pub fn record(&mut self, ns: u64, now_ns: u64) -> Result<(), HdrLogError> {
        if now_ns >= self.start_ns + self.interval_ns {
            self.flush_interval(now_ns)?;
        }
        self.current.saturating_record(ns.clamp(1, 60_000_000_000));
        Ok(())
    }

    fn flush_interval(&mut self, now_ns: u64) -> Result<(), HdrLogError> {
        let encode = |detail: String| HdrLogError::Encode {
            path: self.path.clone(),
            detail,
        };
        if !self.current.is_empty() {
            let mut buf = Vec::new();
            {
                let mut w = IntervalLogWriterBuilder::new()
                    .with_max_value_divisor(1000.0)
                    .begin_log_with(&mut buf, &mut self.serializer)
                    .map_err(|e| encode(format!("{e:?}")))?;
                w.write_histogram(
                    &self.current,
                    Duration::from_nanos(self.start_ns - self.origin_ns),
                    Duration::from_nanos(now_ns - self.start_ns),
                    Tag::new(self.tag),
                )
                .map_err(|e| encode(format!("interval: {e:?}")))?;
            }
            let path = &self.path;
            self.file
                .write_all(&buf)
                .map_err(|source| HdrLogError::Io {
                    what: "writing the HDR log",
                    path: path.clone(),
                    source,
                })?;
            self.current.reset();
        }
        self.start_ns = now_ns;
        Ok(())
    }

    /// Writes the last interval and flushes the file.
    pub fn finish(mut self, now_ns: u64) -> Result<(), HdrLogError> {
        self.flush_interval(now_ns)?;
        let path = self.path.clone();
        self.file.flush().map_err(|source| HdrLogError::Io {
            what: "flushing the HDR log",
            path,
            source,
        })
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
