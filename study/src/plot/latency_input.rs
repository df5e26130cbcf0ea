//! Latency inputs for `plot latency`: a run or service report (JSON, as `run --json`,
//! `run --report` and each service's `--report` write it) or an HdrHistogram interval log
//! (V2, one tag per stage, as any HdrHistogram tool reads and writes it).
//!
//! A report carries a few percentiles per stage (p50, p99, p99.9, max); a log carries whole
//! histograms, so its curves are complete.

use std::collections::BTreeMap;
use std::path::Path;

use base64::Engine as _;
use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
use hdrhistogram::serialization::Deserializer;
use hdrhistogram::Histogram;
use serde_json::Value;

use super::PlotError;

/// One stage's latency distribution as points (quantile in [0, 1], latency in µs).
#[derive(Debug, Clone, PartialEq)]
pub struct StageCurve {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    /// Samples behind the curve, when known.
    pub count: Option<u64>,
    /// The stage's maximum, µs (drawn past the last percentile).
    pub max: Option<f64>,
    /// The stage's budget: (percentile in %, µs).
    pub budget: Option<(f64, f64)>,
}

/// Where the curves came from, for the caption.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LatencySource {
    Report,
    HdrLog,
}

/// Reads a report or an interval log, telling them apart by content. `log_unit_ns` is the
/// length of one log count unit in ns (the pipeline records ns: 1).
pub fn read_latency(
    path: &Path,
    log_unit_ns: f64,
) -> Result<(LatencySource, Vec<StageCurve>), PlotError> {
    let bytes = std::fs::read(path).map_err(|e| PlotError::Input {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let first = bytes.iter().find(|b| !b.is_ascii_whitespace()).copied();
    let curves = if first == Some(b'{') {
        (LatencySource::Report, report_curves(&bytes, path)?)
    } else {
        (
            LatencySource::HdrLog,
            log_curves(&bytes, path, log_unit_ns)?,
        )
    };
    if curves.1.is_empty() {
        return Err(PlotError::Input {
            path: path.to_path_buf(),
            reason: "no latency stages with samples in this file".into(),
        });
    }
    Ok(curves)
}

/// Stages from a report: `stages` (full summaries with counts and budgets, in `run`'s
/// report), else `latency_us` (`run --json`'s four percentiles), else `latency` (one
/// service's report).
pub fn report_curves(bytes: &[u8], path: &Path) -> Result<Vec<StageCurve>, PlotError> {
    let v: Value = serde_json::from_slice(bytes).map_err(|e| PlotError::InputLine {
        path: path.to_path_buf(),
        line: e.line(),
        reason: format!("not valid JSON: {e}"),
    })?;
    let table = ["stages", "latency_us", "latency"]
        .iter()
        .find_map(|k| v.get(*k).and_then(Value::as_object).map(|o| (*k, o)));
    let Some((key, table)) = table else {
        return Err(PlotError::Input {
            path: path.to_path_buf(),
            reason: "not a latency report: no \"stages\", \"latency_us\" or \"latency\" object"
                .into(),
        });
    };
    let mut out = Vec::new();
    for (name, stage) in table {
        let field = |f: &str| stage.get(f).and_then(Value::as_f64);
        let mut points = Vec::new();
        for (q, f) in [(0.5, "p50"), (0.99, "p99"), (0.999, "p999")] {
            match field(f) {
                Some(us) if us.is_finite() && us >= 0.0 => points.push((q, us)),
                Some(bad) => {
                    return Err(PlotError::Input {
                        path: path.to_path_buf(),
                        reason: format!("{key}.{name}.{f} is {bad}, not a latency"),
                    })
                }
                None => {}
            }
        }
        if points.is_empty() {
            return Err(PlotError::Input {
                path: path.to_path_buf(),
                reason: format!("{key}.{name} has none of p50, p99, p999"),
            });
        }
        let count = stage.get("count").and_then(Value::as_u64);
        if count == Some(0) {
            continue; // a stage that saw no samples reports zeros
        }
        let budget = match (field("budget_percentile"), field("budget_us")) {
            (Some(p), Some(us)) if p > 0.0 && p < 100.0 && us > 0.0 => Some((p, us)),
            _ => None,
        };
        out.push(StageCurve {
            name: name.clone(),
            points,
            count,
            max: field("max").filter(|m| m.is_finite() && *m >= 0.0),
            budget,
        });
    }
    Ok(out)
}

/// Stages from an interval log: every interval with the same tag is summed (untagged ones
/// form a stage called "latency"), and the curve is read off the sum.
pub fn log_curves(bytes: &[u8], path: &Path, unit_ns: f64) -> Result<Vec<StageCurve>, PlotError> {
    let line_at = |offset: usize| {
        bytes[..offset.min(bytes.len())]
            .iter()
            .filter(|b| **b == b'\n')
            .count()
            + 1
    };
    let mut sums: BTreeMap<String, Histogram<u64>> = BTreeMap::new();
    let mut de = Deserializer::new();
    for entry in IntervalLogIterator::new(bytes) {
        let entry = entry.map_err(|e| {
            let hdrhistogram::serialization::interval_log::LogIteratorError::ParseError { offset } =
                e;
            PlotError::InputLine {
                path: path.to_path_buf(),
                line: line_at(offset),
                reason: "neither a JSON report nor an HdrHistogram interval log line".into(),
            }
        })?;
        let LogEntry::Interval(h) = entry else {
            continue;
        };
        let tag = h.tag().map_or("latency", |t| t.as_str()).to_string();
        let encoded = h.encoded_histogram();
        let line = line_at(encoded.as_ptr() as usize - bytes.as_ptr() as usize);
        let raw = base64::engine::general_purpose::STANDARD
            .decode(encoded)
            .map_err(|e| PlotError::InputLine {
                path: path.to_path_buf(),
                line,
                reason: format!("histogram is not base64: {e}"),
            })?;
        let hist: Histogram<u64> =
            de.deserialize(&mut raw.as_slice())
                .map_err(|e| PlotError::InputLine {
                    path: path.to_path_buf(),
                    line,
                    reason: format!("histogram cannot be decoded: {e:?}"),
                })?;
        match sums.get_mut(&tag) {
            Some(sum) => sum.add(&hist).map_err(|e| PlotError::InputLine {
                path: path.to_path_buf(),
                line,
                reason: format!("histogram cannot be added to tag {tag}: {e:?}"),
            })?,
            None => {
                sums.insert(tag, hist);
            }
        }
    }
    let us = |v: u64| v as f64 * unit_ns / 1000.0;
    Ok(sums
        .into_iter()
        .filter(|(_, h)| !h.is_empty())
        .map(|(name, h)| {
            let points = h
                .iter_quantiles(4)
                .map(|it| (it.quantile_iterated_to(), us(it.value_iterated_to())))
                .filter(|(q, _)| *q < 1.0)
                .collect();
            StageCurve {
                name,
                points,
                count: Some(h.len()),
                max: Some(us(h.max())),
                budget: None,
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrhistogram::serialization::interval_log::IntervalLogWriterBuilder;
    use hdrhistogram::serialization::V2DeflateSerializer;
    use std::time::{Duration, SystemTime};

    #[test]
    fn run_report_stages_with_budgets() {
        let json = br#"{"poses_published": 10, "latency_us": {"end_to_end": {"p50": 1, "p99": 2, "p999": 3, "max": 4}},
            "stages": {"end_to_end": {"count": 500, "p50": 20.5, "p99": 80.0, "p999": 150.0, "max": 300.0, "mean": 25.0,
                       "budget_us": 250.0, "budget_percentile": 99.0, "budget_met": true, "misses": 1},
                       "idle": {"count": 0, "p50": 0.0, "p99": 0.0, "p999": 0.0, "max": 0.0}}}"#;
        let c = report_curves(json, Path::new("r.json")).unwrap();
        assert_eq!(c.len(), 1, "the empty stage is left out");
        assert_eq!(c[0].points, vec![(0.5, 20.5), (0.99, 80.0), (0.999, 150.0)]);
        assert_eq!(
            (c[0].count, c[0].max, c[0].budget),
            (Some(500), Some(300.0), Some((99.0, 250.0)))
        );
    }

    #[test]
    fn json_summary_and_service_report_shapes() {
        let summary =
            br#"{"latency_us": {"inference": {"p50": 5, "p99": 9, "p999": 12, "max": 40}}}"#;
        let c = report_curves(summary, Path::new("s.json")).unwrap();
        assert_eq!((c[0].name.as_str(), c[0].max), ("inference", Some(40.0)));
        let service = br#"{"role": "infer", "latency": {"compute": {"count": 3, "p50": 1.0, "p99": 2.0, "p999": 2.5, "max": 3.0}}}"#;
        assert_eq!(
            report_curves(service, Path::new("x")).unwrap()[0].name,
            "compute"
        );
    }

    #[test]
    fn bad_reports_say_what_is_wrong() {
        let e = report_curves(b"{\n\"a\": [1,\n", Path::new("r.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("r.json: line 3") && e.contains("JSON"), "{e}");
        let e = report_curves(br#"{"poses": 1}"#, Path::new("r.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a latency report"), "{e}");
        let e = report_curves(br#"{"latency": {"x": {"p50": -1}}}"#, Path::new("r.json"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("latency.x.p50 is -1"), "{e}");
    }

    fn log_with(stages: &[(&str, &[u64])]) -> Vec<u8> {
        let mut buf = Vec::new();
        let mut ser = V2DeflateSerializer::new();
        {
            let mut w = IntervalLogWriterBuilder::new()
                .with_base_time(SystemTime::UNIX_EPOCH)
                .begin_log_with(&mut buf, &mut ser)
                .unwrap();
            for (i, (tag, values)) in stages.iter().enumerate() {
                let mut h = Histogram::<u64>::new(3).unwrap();
                for v in *values {
                    h.record(*v).unwrap();
                }
                w.write_histogram(
                    &h,
                    Duration::from_secs(i as u64),
                    Duration::from_secs(1),
                    hdrhistogram::serialization::interval_log::Tag::new(tag),
                )
                .unwrap();
            }
        }
        buf
    }

    #[test]
    fn interval_log_intervals_are_summed_per_tag() {
        let a: Vec<u64> = (1..=1000).map(|v| v * 1000).collect(); // 1..1000 µs in ns
        let b: Vec<u64> = (1..=1000).map(|v| v * 2000).collect();
        let log = log_with(&[("end_to_end", &a), ("inference", &b), ("end_to_end", &a)]);
        let c = log_curves(&log, Path::new("l.hlog"), 1.0).unwrap();
        assert_eq!(c.len(), 2);
        let e2e = c.iter().find(|s| s.name == "end_to_end").unwrap();
        assert_eq!(e2e.count, Some(2000));
        let p50 = e2e.points.iter().find(|(q, _)| *q >= 0.5).unwrap().1;
        assert!((p50 - 500.0).abs() < 2.0, "{p50}");
        assert!((e2e.max.unwrap() - 1000.0).abs() < 1.0);
        assert!(e2e
            .points
            .windows(2)
            .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1));
        let inf = c.iter().find(|s| s.name == "inference").unwrap();
        assert!((inf.max.unwrap() - 2000.0).abs() < 2.0);
    }

    #[test]
    fn garbage_log_names_the_line() {
        let mut log = log_with(&[("x", &[5, 6, 7])]);
        log.extend_from_slice(b"this is not a log line\n");
        let e = log_curves(&log, Path::new("l.hlog"), 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("l.hlog: line"), "{e}");
    }
}
