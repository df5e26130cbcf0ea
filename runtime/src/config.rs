//! The runner's own settings: how a stage waits for its input, and latency budgets. They
//! are part of the pipeline's TOML (`[wait]`, `[budgets]`), re-exported by
//! `services::config`, but belong here because the runner, not a service, applies them.

use serde::{Deserialize, Serialize};

/// How a service waits for its next input.
///
/// Parsed from its lowercase name ([`WaitMode::NAMES`], as in the TOML), so a command line
/// can take it without this crate depending on a CLI parser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WaitMode {
    /// The hybrid at real-time priority where the system grants SCHED_FIFO, else the event
    /// (see `runtime::scheduling`): the default.
    Auto,
    /// Block on the topic's event service: no CPU while idle, a wake-up per message.
    Event,
    /// Busy-poll the subscriber: the lowest latency only with a free core per waiting
    /// process; on a shared machine the worst.
    Spin,
    /// Sleep until shortly before the next sample is due (the input is periodic), spin
    /// briefly around the due time, then fall back to the event.
    Hybrid,
}

impl WaitMode {
    /// Every mode, in the order of [`WaitMode::NAMES`].
    pub const ALL: [WaitMode; 4] = [
        WaitMode::Auto,
        WaitMode::Event,
        WaitMode::Spin,
        WaitMode::Hybrid,
    ];
    /// The modes' names, as the TOML and the command line write them.
    pub const NAMES: [&'static str; 4] = ["auto", "event", "spin", "hybrid"];

    pub fn name(self) -> &'static str {
        match self {
            WaitMode::Auto => "auto",
            WaitMode::Event => "event",
            WaitMode::Spin => "spin",
            WaitMode::Hybrid => "hybrid",
        }
    }
}

impl std::fmt::Display for WaitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A wait mode's name that is none of [`WaitMode::NAMES`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown wait mode {0:?} (expected one of auto, event, spin, hybrid)")]
pub struct UnknownWaitMode(pub String);

impl std::str::FromStr for WaitMode {
    type Err = UnknownWaitMode;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        WaitMode::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownWaitMode(s.to_owned()))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WaitConfig {
    pub mode: WaitMode,
    /// Hybrid: the least lead of the wake-up before the next sample is due, µs; the lead
    /// widens by itself when the machine wakes the service late (see `Waiter::lead_ns`).
    pub spin_before_us: u64,
    /// Hybrid: keep spinning this long after it was due before blocking on the event, µs.
    pub spin_after_us: u64,
    /// Spin by yielding the core (`sched_yield`) between polls instead of a pause
    /// instruction. With more spinning stages than cores, a pure spinner holds its core
    /// until the scheduler preempts it (milliseconds), so the stage it waits for cannot run;
    /// a yielding one hands the core over at once.
    pub spin_yield: bool,
    /// With a real-time priority, rank every stage above the stages it feeds (the priority
    /// is the base plus the stage's places above the chain's end, see
    /// `runtime::scheduling`): on a machine with fewer cores than waiting stages, the cores
    /// go to the stages whose input comes next instead of being shared by turns. Off: every
    /// stage at the one configured priority.
    pub chain_priority: bool,
}

impl Default for WaitConfig {
    /// Auto: the real-time hybrid met the latency targets on this 2-core machine both quiet
    /// and under CPU-bound competition; without the privilege, events degrade least
    /// (BENCHMARKS.md, pipeline section).
    fn default() -> Self {
        Self {
            mode: WaitMode::Auto,
            spin_before_us: 60,
            spin_after_us: 150,
            spin_yield: true,
            chain_priority: true,
        }
    }
}

/// A latency budget: the `percentile` of a stage must stay at or below `value_us`; every
/// sample above `value_us` counts as a miss.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Budget {
    pub value_us: f64,
    pub percentile: f64,
}
