//! What each service reports when it stops: counts, sequence accounting and latency per
//! stage. Written as JSON to the file `run` gives it (`--report`), and printed as a table
//! when a service runs alone.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::latency::LatencySummary;

/// A report that could not be written or read back, naming the file.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{doing} {}: {source}", path.display())]
    Io {
        doing: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("report {}: {source}", path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("{role}'s figures: {source}")]
    Figures {
        role: String,
        source: serde_json::Error,
    },
    #[error("{role}'s figures are not a struct of named fields")]
    NotFields { role: String },
    #[error("{role}'s figures: field `{field}` is one of the runner's counts")]
    Clash { role: String, field: String },
}

/// The names of the runner's own fields in a report's JSON.
fn runner_fields() -> Vec<String> {
    let mut names = match serde_json::to_value(ServiceReport::default()) {
        Ok(serde_json::Value::Object(m)) => m.keys().cloned().collect(),
        _ => Vec::new(),
    };
    names.push("summary".into()); // left out when empty
    names
}

/// A run of consecutive poses sharing one goal id, from `from_seq` on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct GoalSegment {
    pub from_seq: u64,
    pub goal_id: u32,
}

/// Appends to a run-length list of goal ids (no entry when the goal did not change).
pub fn push_segment(segments: &mut Vec<GoalSegment>, seq: u64, goal_id: u32) {
    if segments.last().is_none_or(|s| s.goal_id != goal_id) {
        segments.push(GoalSegment {
            from_seq: seq,
            goal_id,
        });
    }
}

/// Most goal segments a report keeps: 256 KiB, reserved (and touched) when the service
/// starts, so a long run's record of goal changes never grows the process. A run that changes
/// goals more often than this (stale intents flapping under overload) stops recording and
/// says from which seq.
pub const GOAL_SEGMENT_CAP: usize = 16_384;

/// The goal id in force at `seq`.
pub fn goal_at(segments: &[GoalSegment], seq: u64) -> Option<u32> {
    let i = segments.partition_point(|s| s.from_seq <= seq);
    (i > 0).then(|| segments[i - 1].goal_id)
}

/// The report of one service process.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ServiceReport {
    pub role: String,
    /// Messages sent on the stage's main outputs, counted by the runner (poses by `publish`,
    /// intents by `infer`, commands by `blend`, states by `actuate`, what a bridge forwards
    /// or republishes; see [`crate::OutputSpec`]).
    pub sent: u64,
    /// Valid messages received on the main input.
    pub received: u64,
    /// Messages refused by validation, with the first reason.
    pub invalid: u64,
    pub first_invalid: Option<String>,
    /// Sequence numbers missing on the main input.
    pub missing: u64,
    pub out_of_order: u64,
    /// Bad or noteworthy input by [`ipc_types::IssueKind::name`] (non-zero ones only): the
    /// refused kinds never reached computation, the others were accepted and counted.
    #[serde(default)]
    pub issues: BTreeMap<String, u64>,
    /// Latency per stage.
    pub latency: BTreeMap<String, LatencySummary>,
    /// publish: the simulated user's true goal per pose; actuate: the goal the commands named.
    pub goals: Vec<GoalSegment>,
    pub first_seq: Option<u64>,
    pub last_seq: Option<u64>,
    /// The first seq whose goal could not be recorded (the list reached [`GOAL_SEGMENT_CAP`]).
    #[serde(default)]
    pub goals_truncated_at: Option<u64>,
    /// How the main input found the service waiting (blend: its wait for intents).
    #[serde(default)]
    pub wait: super::wait::WaitStats,
    /// The wait strategy and real-time priority the service settled on (see
    /// [`super::scheduling::Scheduling::describe`]).
    #[serde(default)]
    pub scheduling: String,
    pub seconds: f64,
    /// The stage's own lines for the human summary ([`Self::table`]), e.g. actuate's robot.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub summary: String,
    /// The stage's own figures (blend's assisted commands, actuate's robot, infer's
    /// adaptation), stored under their field names beside the runner's counts: the runner
    /// carries them without knowing any stage, and a reader gets them back typed
    /// ([`Self::set_figures`], [`Self::figures`]). Flattened, so the JSON reads as one object.
    #[serde(flatten)]
    pub figures: BTreeMap<String, serde_json::Value>,
}

impl ServiceReport {
    pub fn new(role: &str) -> Self {
        Self {
            role: role.into(),
            ..Self::default()
        }
    }

    /// Reserves the goal record in full now, while the service starts (see
    /// [`GOAL_SEGMENT_CAP`]).
    pub fn reserve_goals(&mut self) {
        self.goals.resize(
            GOAL_SEGMENT_CAP,
            GoalSegment {
                from_seq: 0,
                goal_id: 0,
            },
        );
        self.goals.clear();
    }

    /// Records that `goal_id` is in force from `seq`, up to [`GOAL_SEGMENT_CAP`] changes.
    pub fn note_goal(&mut self, seq: u64, goal_id: u32) {
        if self.goals_truncated_at.is_some() {
            return;
        }
        let changes = self.goals.last().is_none_or(|s| s.goal_id != goal_id);
        if changes && self.goals.len() == GOAL_SEGMENT_CAP {
            self.goals_truncated_at = Some(seq);
            return;
        }
        push_segment(&mut self.goals, seq, goal_id);
    }

    pub fn note_invalid(&mut self, reason: impl std::fmt::Display) {
        self.invalid += 1;
        if self.first_invalid.is_none() {
            self.first_invalid = Some(reason.to_string());
        }
    }

    /// Stores a stage's own figures (a struct of named fields) in the report. A field named
    /// like one of the runner's counts is refused: it would shadow that count when read back.
    pub fn set_figures<F: Serialize>(&mut self, figures: &F) -> Result<(), ReportError> {
        let json = |source| ReportError::Figures {
            role: self.role.clone(),
            source,
        };
        let serde_json::Value::Object(fields) = serde_json::to_value(figures).map_err(json)? else {
            return Err(ReportError::NotFields {
                role: self.role.clone(),
            });
        };
        let runners = runner_fields();
        if let Some(clash) = fields.keys().find(|k| runners.contains(*k)) {
            return Err(ReportError::Clash {
                role: self.role.clone(),
                field: clash.clone(),
            });
        }
        self.figures.extend(fields);
        Ok(())
    }

    /// A stage's figures back, typed: the fields `F` names, from what the stage stored (a
    /// field it did not store takes `F`'s default, so `F` should be `#[serde(default)]`).
    pub fn figures<F: serde::de::DeserializeOwned>(&self) -> Result<F, ReportError> {
        let fields = serde_json::Map::from_iter(self.figures.clone());
        serde_json::from_value(serde_json::Value::Object(fields)).map_err(|source| {
            ReportError::Figures {
                role: self.role.clone(),
                source,
            }
        })
    }

    /// Writes the JSON report atomically (a half-written report is never read).
    pub fn write(&self, path: &Path) -> Result<(), ReportError> {
        let tmp = path.with_extension("tmp");
        let text = serde_json::to_string_pretty(self).map_err(|source| ReportError::Json {
            path: path.to_owned(),
            source,
        })?;
        std::fs::write(&tmp, text).map_err(|source| ReportError::Io {
            doing: "writing",
            path: tmp.clone(),
            source,
        })?;
        std::fs::rename(&tmp, path).map_err(|source| ReportError::Io {
            doing: "writing",
            path: path.to_owned(),
            source,
        })
    }

    pub fn read(path: &Path) -> Result<Self, ReportError> {
        let text = std::fs::read_to_string(path).map_err(|source| ReportError::Io {
            doing: "reading",
            path: path.to_owned(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|source| ReportError::Json {
            path: path.to_owned(),
            source,
        })
    }

    /// A human-readable summary.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{}: sent {}, received {}, invalid {}, missing {}, out of order {}",
            self.role, self.sent, self.received, self.invalid, self.missing, self.out_of_order,
        );
        // The stage's own counts (its other figures say themselves in `summary`).
        for (k, v) in &self.figures {
            if let Some(n) = v.as_u64() {
                s += &format!(", {} {n}", k.replace('_', " "));
            }
        }
        s += "\n";
        if !self.scheduling.is_empty() {
            s += &format!("  scheduling: {}\n", self.scheduling);
        }
        if let Some(r) = &self.first_invalid {
            s += &format!("  first invalid message: {r}\n");
        }
        if self.wait.total() > 0 {
            s += &format!("  inputs found: {}\n", self.wait);
        }
        s += &issue_line(&self.issues);
        s += &self.summary;
        if !self.latency.is_empty() {
            s += &latency_table(self.latency.iter());
        }
        s
    }
}

/// `  input issues: at_rest 3, seq_jump 1` for a non-empty count per kind, else nothing.
pub fn issue_line(issues: &BTreeMap<String, u64>) -> String {
    if issues.is_empty() {
        return String::new();
    }
    let list: Vec<String> = issues.iter().map(|(k, n)| format!("{k} {n}")).collect();
    format!("  input issues: {}\n", list.join(", "))
}

/// Latency rows in µs with their budgets.
pub fn latency_table<'a>(rows: impl Iterator<Item = (&'a String, &'a LatencySummary)>) -> String {
    let mut s = format!(
        "  {:<18} {:>8} {:>9} {:>9} {:>9} {:>9}  {:>16} {:>8}\n",
        "stage (µs)", "count", "p50", "p99", "p99.9", "max", "budget", "misses"
    );
    for (name, l) in rows {
        s += &format!(
            "  {:<18} {:>8} {:>9.1} {:>9.1} {:>9.1} {:>9.1}  {:>9} @p{:<4} {:>8}{}\n",
            name,
            l.count,
            l.p50,
            l.p99,
            l.p999,
            l.max,
            l.budget_us,
            l.budget_percentile,
            l.misses,
            if l.budget_met { "" } else { "  OVER BUDGET" }
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_goal_record_is_bounded_and_says_where_it_stopped() {
        let mut r = ServiceReport::new("actuate");
        r.reserve_goals();
        let cap = r.goals.capacity();
        for seq in 0..(2 * GOAL_SEGMENT_CAP as u64) {
            r.note_goal(seq, (seq % 2) as u32);
        }
        assert_eq!(r.goals.len(), GOAL_SEGMENT_CAP);
        assert_eq!(r.goals.capacity(), cap, "the record reallocated");
        assert_eq!(r.goals_truncated_at, Some(GOAL_SEGMENT_CAP as u64));
        let mut r = ServiceReport::new("publish");
        r.note_goal(5, 1);
        r.note_goal(6, 1);
        assert_eq!(r.goals.len(), 1);
    }

    #[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
    #[serde(default)]
    struct Counted {
        assisted: u64,
        final_position: Option<[f64; 3]>,
    }

    #[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
    #[serde(default)]
    struct Other {
        refits: u64,
    }

    #[test]
    fn a_stages_figures_come_back_typed_through_the_json() {
        let mut r = ServiceReport::new("blend");
        r.sent = 7;
        let mine = Counted {
            assisted: 3,
            final_position: Some([0.1, 0.2, 0.3]),
        };
        r.set_figures(&mine).unwrap();
        let text = serde_json::to_string(&r).unwrap();
        // One object: the figures sit beside the runner's counts.
        let flat: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(
            (flat["assisted"].as_u64(), flat["sent"].as_u64()),
            (Some(3), Some(7))
        );
        let back: ServiceReport = serde_json::from_str(&text).unwrap();
        assert_eq!(back.sent, 7);
        assert_eq!(back.figures::<Counted>().unwrap(), mine);
        // A reader asking for figures the stage never stored gets their defaults.
        assert_eq!(back.figures::<Other>().unwrap(), Other::default());
        assert!(back.table().contains("assisted 3"), "{}", back.table());
    }

    #[test]
    fn figures_that_would_shadow_the_runners_counts_are_refused() {
        #[derive(Serialize)]
        struct Shadow {
            sent: u64,
        }
        let mut r = ServiceReport::new("blend");
        let e = r.set_figures(&Shadow { sent: 1 }).unwrap_err().to_string();
        assert!(e.contains("`sent`") && e.contains("blend"), "{e}");
        let e = r.set_figures(&5u64).unwrap_err().to_string();
        assert!(e.contains("not a struct"), "{e}");
        assert!(r.figures.is_empty());
    }

    #[test]
    fn segments_run_length_encode() {
        let mut v = Vec::new();
        for (seq, g) in [(0, 1), (1, 1), (2, 1), (3, 2), (4, 2), (5, 1)] {
            push_segment(&mut v, seq, g);
        }
        assert_eq!(v.len(), 3);
        assert_eq!(goal_at(&v, 2), Some(1));
        assert_eq!(goal_at(&v, 3), Some(2));
        assert_eq!(goal_at(&v, 99), Some(1));
        let late = vec![GoalSegment {
            from_seq: 10,
            goal_id: 0,
        }];
        assert_eq!(goal_at(&late, 9), None);
    }
}
