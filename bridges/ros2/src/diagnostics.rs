//! `/diagnostics` (`diagnostic_msgs/DiagnosticArray`) once a second: what the bridge saw of
//! the pipeline in the last second, judged against the configured budgets. Pure: the stage
//! feeds a [`Window`] and turns it into statuses each second.
//!
//! Statuses and their levels (the figures are the last second's):
//! - `shared_intent: bridge` — poses in, refused, forwarded, commands out, lost (forwarded
//!   poses whose command did not come back), safe stops (zero twists sent because commands
//!   stopped). ERROR after a safe stop or when poses went in and no command came out; WARN
//!   with refusals or losses; STALE when no pose arrived; else OK.
//! - `shared_intent: infer` — capture → intent sent, p50/p99, against the budgets
//!   `pose_to_infer + inference`; WARN when p99 is over.
//! - `shared_intent: blend` — capture → command sent, p50/p99 against `end_to_end`, and
//!   commands that passed the user through for want of an intent (stale); WARN when p99 is
//!   over or any was stale.
//!
//! "Capture" is the pose's ROS stamp on CLOCK_MONOTONIC, so these include the DDS hop in.

use shared_intent_runtime::config::Budget;
use shared_intent_runtime::latency::StageLatency;

use super::msgs::{level, DiagnosticStatus, KeyValue};

/// One second's observations.
#[derive(Debug, Clone)]
pub struct Window {
    pub poses_in: u64,
    pub refused: u64,
    pub forwarded: u64,
    pub commands: u64,
    pub stale: u64,
    pub safe_stops: u64,
    pub infer: StageLatency,
    pub chain: StageLatency,
    infer_budget: Budget,
    chain_budget: Budget,
}

impl Window {
    pub fn new(infer_budget: Budget, chain_budget: Budget) -> Self {
        Self {
            poses_in: 0,
            refused: 0,
            forwarded: 0,
            commands: 0,
            stale: 0,
            safe_stops: 0,
            infer: StageLatency::new(infer_budget),
            chain: StageLatency::new(chain_budget),
            infer_budget,
            chain_budget,
        }
    }

    /// The next second's empty window (a histogram is allocated once a second, never per
    /// message).
    pub fn next(&self) -> Self {
        Self::new(self.infer_budget, self.chain_budget)
    }

    /// Forwarded poses that got no command within the window.
    pub fn lost(&self) -> u64 {
        self.forwarded.saturating_sub(self.commands)
    }

    pub fn statuses(&self, hardware_id: &str) -> Vec<DiagnosticStatus> {
        let kv = |k: &str, v: String| KeyValue {
            key: k.into(),
            value: v,
        };
        let lost = self.lost();
        let (lvl, msg) = if self.safe_stops > 0 {
            (level::ERROR, "safe stop: commands stopped arriving")
        } else if self.forwarded > 0 && self.commands == 0 {
            (level::ERROR, "poses forwarded, no command came back")
        } else if self.poses_in == 0 && self.refused == 0 {
            (level::STALE, "no hand pose arrived")
        } else if self.refused > 0 {
            (level::WARN, "bad input refused")
        } else if lost > 0 {
            (level::WARN, "commands missing")
        } else {
            (level::OK, "ok")
        };
        let bridge = DiagnosticStatus {
            level: lvl,
            name: "shared_intent: bridge".into(),
            message: msg.into(),
            hardware_id: hardware_id.into(),
            values: vec![
                kv("poses_in", self.poses_in.to_string()),
                kv("refused", self.refused.to_string()),
                kv("forwarded", self.forwarded.to_string()),
                kv("commands", self.commands.to_string()),
                kv("lost", lost.to_string()),
                kv("safe_stops", self.safe_stops.to_string()),
            ],
        };
        let stage = |name: &str, l: &StageLatency, extra: Vec<KeyValue>, warn: bool| {
            let s = l.summary();
            let over = s.count > 0 && !s.budget_met;
            let (lvl, msg) = if s.count == 0 {
                (level::STALE, "no samples".to_string())
            } else if over || warn {
                (
                    level::WARN,
                    if over {
                        format!(
                            "p{} {:.0} µs over the budget {:.0} µs",
                            s.budget_percentile, s.p99, s.budget_us
                        )
                    } else {
                        "stale intents".to_string()
                    },
                )
            } else {
                (level::OK, "within budget".to_string())
            };
            let mut values = vec![
                kv("count", s.count.to_string()),
                kv("p50_us", format!("{:.1}", s.p50)),
                kv("p99_us", format!("{:.1}", s.p99)),
                kv("budget_us", format!("{:.1}", s.budget_us)),
                kv("budget_misses", s.misses.to_string()),
            ];
            values.extend(extra);
            DiagnosticStatus {
                level: lvl,
                name: format!("shared_intent: {name}"),
                message: msg,
                hardware_id: hardware_id.into(),
                values,
            }
        };
        vec![
            bridge,
            stage("infer", &self.infer, Vec::new(), false),
            stage(
                "blend",
                &self.chain,
                vec![kv("stale", self.stale.to_string())],
                self.stale > 0,
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn budget(us: f64) -> Budget {
        Budget {
            value_us: us,
            percentile: 99.0,
        }
    }

    fn value<'a>(s: &'a DiagnosticStatus, k: &str) -> &'a str {
        &s.values.iter().find(|v| v.key == k).unwrap().value
    }

    #[test]
    fn levels_follow_the_window() {
        let mut w = Window::new(budget(200.0), budget(250.0));
        assert_eq!(w.statuses("h")[0].level, level::STALE);
        w.poses_in = 10;
        w.forwarded = 10;
        w.commands = 10;
        for _ in 0..10 {
            w.infer.record(100_000);
            w.chain.record(150_000);
        }
        let s = w.statuses("h");
        assert_eq!(
            s.iter().map(|s| s.level).collect::<Vec<_>>(),
            [level::OK; 3]
        );
        assert_eq!(value(&s[1], "p99_us"), "100.0");
        w.chain.record(900_000);
        w.chain.record(900_000);
        assert_eq!(w.statuses("h")[2].level, level::WARN);
        w.commands = 8;
        assert_eq!(value(&w.statuses("h")[0], "lost"), "2");
        assert_eq!(w.statuses("h")[0].level, level::WARN);
        w.commands = 0;
        assert_eq!(w.statuses("h")[0].level, level::ERROR);
        w.commands = 10;
        w.safe_stops = 1;
        assert_eq!(w.statuses("h")[0].level, level::ERROR);
        assert_eq!(w.next().poses_in, 0);
    }
}
