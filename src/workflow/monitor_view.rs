//! What `monitor` shows: the latest intent and command of a running pipeline, message
//! rates, and latency percentiles, as a text frame redrawn a few times a second.
//!
//! Latencies come from the messages' own stamps (CLOCK_MONOTONIC on one machine): pose
//! capture → intent sent and pose capture → command sent. They are the pipeline's latencies
//! as the messages carry them, not the monitor's (which polls and would add its own).

use std::fmt::Write as _;

use hdrhistogram::Histogram;

/// The latest intent, decoupled from the wire type.
#[derive(Debug, Clone, PartialEq)]
pub struct IntentView {
    pub seq: u64,
    pub best: Option<usize>,
    pub confidence: f64,
    pub probabilities: Vec<f64>,
    pub warming_up: bool,
    pub no_goals: bool,
    /// The behaviour model that answered: its version (0 the one infer started with, +1 per
    /// online refit) and the approaches it learned from online.
    pub model_version: u32,
    pub model_approaches: u32,
}

/// The latest command.
#[derive(Debug, Clone, PartialEq)]
pub struct CommandView {
    pub seq: u64,
    pub alpha: f64,
    pub goal_id: Option<u32>,
    pub speed: f64,
    pub assisted: bool,
    pub stale: bool,
    pub safe_stop: bool,
}

/// A latency stage, ns histogram.
#[derive(Debug, Clone)]
pub struct Stage {
    pub name: &'static str,
    hist: Histogram<u64>,
}

impl Stage {
    pub fn new(name: &'static str) -> Self {
        // Constant bounds within hdrhistogram's limits: creation cannot fail.
        let hist = Histogram::new_with_bounds(1, 60_000_000_000, 3)
            .unwrap_or_else(|_| unreachable!("constant histogram bounds are valid"));
        Self { name, hist }
    }

    /// Records `later − earlier` (ns); a negative difference (clock skew between machines,
    /// a corrupt stamp) is not a latency and is skipped.
    pub fn record(&mut self, earlier_ns: u64, later_ns: u64) {
        if later_ns >= earlier_ns {
            self.hist
                .saturating_record((later_ns - earlier_ns).clamp(1, 60_000_000_000));
        }
    }

    pub fn count(&self) -> u64 {
        self.hist.len()
    }

    fn row(&self) -> String {
        if self.hist.is_empty() {
            return format!("  {:<20} {:>9}", self.name, "no samples");
        }
        let us = |q: f64| self.hist.value_at_quantile(q) as f64 / 1000.0;
        format!(
            "  {:<20} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>9}",
            self.name,
            us(0.5),
            us(0.99),
            us(0.999),
            self.hist.max() as f64 / 1000.0,
            self.hist.len()
        )
    }
}

/// Everything the monitor knows.
#[derive(Debug, Clone)]
pub struct MonitorState {
    pub prefix: String,
    /// Goal ids and positions of the current goal set, when one was received.
    pub goals: Vec<(u32, [f64; 3])>,
    pub intent: Option<IntentView>,
    pub command: Option<CommandView>,
    pub intents: u64,
    pub commands: u64,
    /// Rates over the last refresh interval, messages/s.
    pub intent_rate: f64,
    pub command_rate: f64,
    pub stages: [Stage; 2],
    pub invalid: u64,
    pub elapsed_s: f64,
}

impl MonitorState {
    pub fn new(prefix: &str) -> Self {
        Self {
            prefix: prefix.into(),
            goals: Vec::new(),
            intent: None,
            command: None,
            intents: 0,
            commands: 0,
            intent_rate: 0.0,
            command_rate: 0.0,
            stages: [
                Stage::new("pose → intent sent"),
                Stage::new("pose → command sent"),
            ],
            invalid: 0,
            elapsed_s: 0.0,
        }
    }

    /// The frame as text, `width` columns wide (bars scale with it).
    pub fn render(&self, width: usize) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "shared-intent monitor · prefix {} · {:.1} s · intents {} ({:.1}/s) · commands {} ({:.1}/s){}",
            self.prefix,
            self.elapsed_s,
            self.intents,
            self.intent_rate,
            self.commands,
            self.command_rate,
            if self.invalid > 0 {
                format!(" · {} invalid", self.invalid)
            } else {
                String::new()
            }
        );
        let _ = writeln!(s);
        match &self.intent {
            None => {
                let _ = writeln!(s, "  waiting for intents on {}/intent …", self.prefix);
            }
            Some(i) => {
                let bar_w = width.saturating_sub(48).clamp(10, 60);
                let _ = writeln!(
                    s,
                    "  {:<4} {:<5} {:<24} probability",
                    "goal", "id", "position (m)"
                );
                for (k, p) in i.probabilities.iter().enumerate() {
                    let (id, pos) =
                        self.goals
                            .get(k)
                            .map_or(("?".to_string(), "?".to_string()), |(id, g)| {
                                (
                                    id.to_string(),
                                    format!("({:6.3},{:6.3},{:6.3})", g[0], g[1], g[2]),
                                )
                            });
                    let p = if p.is_finite() {
                        p.clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let filled = (p * bar_w as f64).round() as usize;
                    let _ = writeln!(
                        s,
                        "  {:<4} {:<5} {:<24} {}{} {:5.3}{}",
                        k,
                        id,
                        pos,
                        "█".repeat(filled),
                        "·".repeat(bar_w - filled),
                        p,
                        if i.best == Some(k) { "  ◀ best" } else { "" }
                    );
                }
                let mut notes = Vec::new();
                if i.warming_up {
                    notes.push("warming up (window not full)");
                }
                if i.no_goals {
                    notes.push("no goals");
                }
                let _ = writeln!(
                    s,
                    "\n  confidence {:.3}   model v{} ({} approach{})   (intent seq {}){}",
                    i.confidence,
                    i.model_version,
                    i.model_approaches,
                    if i.model_approaches == 1 { "" } else { "es" },
                    i.seq,
                    if notes.is_empty() {
                        String::new()
                    } else {
                        format!("   {}", notes.join(", "))
                    }
                );
            }
        }
        match &self.command {
            None => {
                let _ = writeln!(s, "  waiting for commands on {}/command …", self.prefix);
            }
            Some(c) => {
                let mut flags = Vec::new();
                if c.assisted {
                    flags.push("assisted");
                }
                if c.stale {
                    flags.push("INTENT STALE");
                }
                if c.safe_stop {
                    flags.push("SAFE STOP");
                }
                let _ = writeln!(
                    s,
                    "  α {:.3}   goal {}   |u*| {:.3} m/s   (command seq {})   {}",
                    c.alpha,
                    c.goal_id.map_or("none".to_string(), |g| g.to_string()),
                    c.speed,
                    c.seq,
                    flags.join(", ")
                );
            }
        }
        let _ = writeln!(
            s,
            "\n  {:<20} {:>9} {:>9} {:>9} {:>9} {:>9}",
            "latency (µs)", "p50", "p99", "p99.9", "max", "n"
        );
        for st in &self.stages {
            let _ = writeln!(s, "{}", st.row());
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_shows_bars_confidence_alpha_and_latency() {
        let mut m = MonitorState::new("test_prefix");
        let empty = m.render(100);
        assert!(empty.contains("waiting for intents on test_prefix/intent"));
        assert!(empty.contains("no samples"));

        m.goals = vec![(7, [0.2, 0.0, 0.1]), (9, [-0.2, 0.0, 0.1])];
        m.intent = Some(IntentView {
            seq: 41,
            best: Some(0),
            confidence: 0.42,
            probabilities: vec![0.75, 0.25],
            warming_up: false,
            no_goals: false,
            model_version: 3,
            model_approaches: 12,
        });
        m.command = Some(CommandView {
            seq: 41,
            alpha: 0.35,
            goal_id: Some(7),
            speed: 0.2,
            assisted: true,
            stale: false,
            safe_stop: false,
        });
        for i in 0..100u64 {
            m.stages[0].record(1_000, 1_000 + 20_000 + i * 100);
        }
        m.stages[1].record(10, 5); // skew: skipped
        let f = m.render(100);
        let bar_w = 52;
        let line0 = f.lines().find(|l| l.contains("◀ best")).unwrap();
        assert!(
            line0.contains(&"█".repeat(39)) && line0.contains("0.750"),
            "{line0}"
        );
        assert_eq!(
            line0.matches('█').count() + line0.matches('·').count(),
            bar_w
        );
        assert!(
            f.contains("(-0.200, 0.000, 0.100)") && f.contains(" 9 "),
            "{f}"
        );
        assert!(f.contains("confidence 0.420"));
        let line = f.lines().find(|l| l.contains("confidence")).unwrap();
        assert!(
            line.contains("model v3 (12 approaches)") && line.contains("(intent seq 41)"),
            "{line}"
        );
        assert!(f.contains("α 0.350") && f.contains("goal 7") && f.contains("assisted"));
        let lat = f.lines().find(|l| l.contains("pose → intent")).unwrap();
        assert!(
            lat.contains(" 24.9 ") && lat.contains(" 29.9 ") && lat.trim_end().ends_with("100"),
            "{lat}"
        );
        assert_eq!(m.stages[1].count(), 0);
    }

    #[test]
    fn odd_values_do_not_break_the_frame() {
        let mut m = MonitorState::new("p");
        m.intent = Some(IntentView {
            seq: 1,
            best: None,
            confidence: f64::NAN,
            probabilities: vec![f64::NAN, 1.5, -1.0],
            warming_up: true,
            no_goals: false,
            model_version: 0,
            model_approaches: 1,
        });
        let f = m.render(10);
        assert!(f.contains("warming up"));
        assert!(f.contains("model v0 (1 approach)"), "{f}");
        assert_eq!(f.lines().filter(|l| l.contains("  ?  ")).count(), 3, "{f}");
    }
}
