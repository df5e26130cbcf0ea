//! Counting and rate-limited logging of bad input at a receiver. A foreign device spewing
//! garbage at 1 kHz must neither flood stderr nor go unnoticed: each [`IssueKind`] gets a
//! counter, its first occurrence is logged at once, and after that at most one line per
//! kind per second says how many were suppressed.

use std::collections::BTreeMap;
use std::fmt::Display;

use ipc_types::{IssueKind, SeqVerdict, ValidationError};

use super::report::ServiceReport;

/// Minimum interval between two log lines of one kind, ns.
pub const LOG_INTERVAL_NS: u64 = 1_000_000_000;

const N: usize = IssueKind::ALL.len();

/// The bad-input accounting of one service.
#[derive(Debug)]
pub struct BadInput {
    role: &'static str,
    counts: [u64; N],
    /// Occurrences since the last line, per kind.
    pending: [u64; N],
    last_line_ns: [Option<u64>; N],
    last_message: [&'static str; N],
    any_pending: bool,
    /// Lines are collected here instead of printed (tests).
    captured: Option<Vec<String>>,
}

impl BadInput {
    /// Logs to stderr, each line starting with `role`.
    pub fn new(role: &'static str) -> Self {
        Self {
            role,
            counts: [0; N],
            pending: [0; N],
            last_line_ns: [None; N],
            last_message: [""; N],
            any_pending: false,
            captured: None,
        }
    }

    /// Collects the lines (see [`BadInput::lines`]) instead of printing them.
    pub fn capturing(role: &'static str) -> Self {
        Self {
            captured: Some(Vec::new()),
            ..Self::new(role)
        }
    }

    pub fn lines(&self) -> &[String] {
        self.captured.as_deref().unwrap_or(&[])
    }

    pub fn count(&self, kind: IssueKind) -> u64 {
        self.counts[kind.index()]
    }

    fn emit(&mut self, line: String) {
        match &mut self.captured {
            Some(v) => v.push(line),
            None => eprintln!("{line}"),
        }
    }

    fn verb(kind: IssueKind) -> &'static str {
        if kind.is_refusal() {
            "refused"
        } else {
            "accepted"
        }
    }

    /// Counts one `message` ("HandPose", …) of `kind` at `now_ns`; `detail` is formatted
    /// only when a line is written, so the common case does not allocate.
    pub fn note(
        &mut self,
        kind: IssueKind,
        message: &'static str,
        detail: &dyn Display,
        now_ns: u64,
    ) {
        let k = kind.index();
        self.counts[k] += 1;
        self.last_message[k] = message;
        match self.last_line_ns[k] {
            None => {
                self.last_line_ns[k] = Some(now_ns);
                let line = format!(
                    "{}: {message} {} ({}): {detail}; further ones at most once per second",
                    self.role,
                    Self::verb(kind),
                    kind.describe()
                );
                self.emit(line);
            }
            Some(last) if now_ns >= last.saturating_add(LOG_INTERVAL_NS) => {
                let n = self.pending[k] + 1;
                self.pending[k] = 0;
                self.last_line_ns[k] = Some(now_ns);
                let line = format!(
                    "{}: {n} {message} {} ({}) in the last {:.1} s; latest: {detail}",
                    self.role,
                    Self::verb(kind),
                    kind.describe(),
                    (now_ns - last) as f64 * 1e-9
                );
                self.emit(line);
            }
            Some(_) => {
                self.pending[k] += 1;
                self.any_pending = true;
            }
        }
    }

    /// Counts a validation refusal, and in `report.invalid` with the first reason.
    pub fn refuse(&mut self, report: &mut ServiceReport, e: &ValidationError, now_ns: u64) {
        self.note(e.kind(), e.message(), e, now_ns);
        report.note_invalid(e);
    }

    /// Counts what a [`SeqVerdict`] says about `message` with sequence number `seq`.
    /// Returns whether the message is to be used.
    pub fn seq(
        &mut self,
        verdict: SeqVerdict,
        message: &'static str,
        seq: u64,
        now_ns: u64,
    ) -> bool {
        let kind = match verdict {
            SeqVerdict::First | SeqVerdict::Next => return true,
            SeqVerdict::Gap { missing } => {
                self.note(
                    IssueKind::SeqJump,
                    message,
                    &format_args!("seq {seq}, {missing} skipped"),
                    now_ns,
                );
                return true;
            }
            SeqVerdict::Restart => IssueKind::SeqRestart,
            SeqVerdict::Stale => IssueKind::SeqBackwards,
            SeqVerdict::Repeat => IssueKind::SeqRepeat,
        };
        self.note(kind, message, &format_args!("seq {seq}"), now_ns);
        verdict.accepted()
    }

    /// Writes the lines still owed for kinds whose interval has passed (call it from the
    /// service loop, so a burst that stopped is still reported within about a second).
    pub fn poll(&mut self, now_ns: u64) {
        if self.any_pending {
            self.write_pending(now_ns, false);
        }
    }

    fn write_pending(&mut self, now_ns: u64, all: bool) {
        self.any_pending = false;
        for kind in IssueKind::ALL {
            let k = kind.index();
            if self.pending[k] == 0 {
                continue;
            }
            let last = self.last_line_ns[k].unwrap_or(now_ns);
            if !all && now_ns < last.saturating_add(LOG_INTERVAL_NS) {
                self.any_pending = true;
                continue;
            }
            let line = format!(
                "{}: {} {} {} ({}) in the last {:.1} s",
                self.role,
                self.pending[k],
                self.last_message[k],
                Self::verb(kind),
                kind.describe(),
                now_ns.saturating_sub(last) as f64 * 1e-9
            );
            self.pending[k] = 0;
            self.last_line_ns[k] = Some(now_ns);
            self.emit(line);
        }
    }

    /// The non-zero counters by [`IssueKind::name`], as reports carry them.
    pub fn counts(&self) -> BTreeMap<String, u64> {
        IssueKind::ALL
            .iter()
            .filter(|k| self.counts[k.index()] > 0)
            .map(|k| (k.name().to_string(), self.counts[k.index()]))
            .collect()
    }

    /// At stop: writes what is still owed and puts the counters into the report.
    pub fn finish(&mut self, report: &mut ServiceReport, now_ns: u64) {
        self.write_pending(now_ns, true);
        report.issues = self.counts();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: u64 = 1_000_000_000;

    #[test]
    fn logs_the_first_at_once_then_at_most_once_per_second_per_kind() {
        let mut b = BadInput::capturing("infer");
        let e = ValidationError::NotFinite {
            message: "HandPose",
            field: "position",
        };
        let mut report = ServiceReport::new("infer");
        // 1 kHz of NaN poses for 2.5 s.
        for i in 0..2500u64 {
            b.refuse(&mut report, &e, 10 * S + i * 1_000_000);
            b.poll(10 * S + i * 1_000_000);
        }
        assert_eq!(b.count(IssueKind::NotFinite), 2500);
        assert_eq!(report.invalid, 2500);
        let lines = b.lines().to_vec();
        assert_eq!(lines.len(), 3, "{lines:#?}");
        assert!(lines[0].starts_with("infer: HandPose refused (value not finite)"));
        assert!(lines[0].contains("HandPose.position is not finite"));
        assert!(
            lines[1]
                .starts_with("infer: 1000 HandPose refused (value not finite) in the last 1.0 s"),
            "{}",
            lines[1]
        );
        // Another kind has its own budget.
        b.note(
            IssueKind::SeqJump,
            "HandPose",
            &"seq 9",
            12 * S + 600_000_000,
        );
        assert_eq!(b.lines().len(), 4);
        assert!(b.lines()[3].contains("HandPose accepted (seq jumped"));
        // What was suppressed since the last line comes out at the end.
        b.finish(&mut report, 13 * S);
        let last = b.lines().last().unwrap();
        assert!(
            last.starts_with("infer: 499 HandPose refused"),
            "{:#?}",
            b.lines()
        );
        assert_eq!(report.issues["not_finite"], 2500);
        assert_eq!(report.issues["seq_jump"], 1);
        assert_eq!(report.issues.len(), 2);
    }

    #[test]
    fn a_burst_that_stops_is_reported_by_poll() {
        let mut b = BadInput::capturing("blend");
        for i in 0..10 {
            b.note(IssueKind::SeqRepeat, "HandPose", &"seq 3", S + i);
        }
        b.poll(S + 500_000_000);
        assert_eq!(b.lines().len(), 1);
        b.poll(2 * S + 1);
        assert_eq!(b.lines().len(), 2);
        assert!(b.lines()[1].starts_with("blend: 9 HandPose refused (seq repeated)"));
        b.poll(5 * S);
        assert_eq!(b.lines().len(), 2, "nothing owed, nothing written");
    }

    #[test]
    fn seq_verdicts_map_to_kinds() {
        let mut b = BadInput::capturing("actuate");
        assert!(b.seq(SeqVerdict::Next, "Command", 2, S));
        assert!(b.seq(SeqVerdict::Gap { missing: 3 }, "Command", 6, S));
        assert!(b.seq(SeqVerdict::Restart, "Command", 0, S));
        assert!(!b.seq(SeqVerdict::Stale, "Command", 1, S));
        assert!(!b.seq(SeqVerdict::Repeat, "Command", 1, S));
        for k in [
            IssueKind::SeqJump,
            IssueKind::SeqRestart,
            IssueKind::SeqBackwards,
            IssueKind::SeqRepeat,
        ] {
            assert_eq!(b.count(k), 1, "{k:?}");
        }
    }
}
