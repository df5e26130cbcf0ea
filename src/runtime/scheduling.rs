//! How a service process schedules itself: the wait strategy it uses and the real-time
//! priority it holds, settled once at start.
//!
//! The default wait mode is `auto`: the hybrid strategy at SCHED_FIFO priority where the
//! system grants it, blocking on events where it does not. Measured on the 2-core VM this
//! project is developed on (BENCHMARKS.md, "auto"), the real-time hybrid is the only
//! configuration that meets the end-to-end targets at 1 kHz both on a quiet machine and
//! under CPU-bound competition: a real-time spinner yields only to the pipeline's own
//! real-time stages, whereas an ordinary one loses its core to the competing work for whole
//! time slices (the hybrid without real-time priority collapses to millisecond medians under
//! two CPU hogs). Without the privilege (no CAP_SYS_NICE, no rtprio limit, a cgroup without a
//! real-time budget) events are the robust choice: no CPU while idle and the least
//! degradation under load. The hybrid's spinning is bounded by design (a lead of at most a
//! quarter period before each due input, then a block on the event), so a real-time service
//! never holds a core while its input is stopped; should a bug make one spin anyway, the
//! kernel's real-time throttling (`sched_rt_runtime_us`, 95 % by default) still leaves the
//! core to ordinary processes 5 % of the time.

use super::clock::set_realtime_priority;
use super::config::{WaitConfig, WaitMode};

/// SCHED_FIFO priority `auto` asks for when `realtime_priority` is 0: above every ordinary
/// process, below the 80-99 that robot and device drivers typically run at, and at the level
/// the latency figures in BENCHMARKS.md were measured with.
pub const AUTO_REALTIME_PRIORITY: u8 = 50;

/// What a service settled on.
#[derive(Debug, Clone)]
pub struct Scheduling {
    /// The wait configuration in force (never `auto`).
    pub wait: WaitConfig,
    /// The SCHED_FIFO priority held, if any.
    pub realtime: Option<u8>,
    /// Why real-time scheduling is not in force although it was asked for.
    pub refused: Option<String>,
}

impl Scheduling {
    /// One line for reports, e.g. `hybrid, SCHED_FIFO 50` or
    /// `event (auto: SCHED_FIFO 50 refused: Operation not permitted)`.
    pub fn describe(&self) -> String {
        let mut s = self.wait.mode.to_string();
        if let Some(p) = self.realtime {
            s += &format!(", SCHED_FIFO {p}");
        }
        if let Some(why) = &self.refused {
            s += &format!(" ({why})");
        }
        s
    }
}

/// Applies the configured scheduling to this process and returns the wait strategy to use.
/// A refused real-time priority never fails the service: with an explicit mode it is warned
/// about on stderr (the user asked for it), under `auto` it selects the event strategy and
/// is said in the report.
pub fn settle(wait: WaitConfig, realtime_priority: u8, role: &str) -> Scheduling {
    let mut wait = wait;
    if wait.mode != WaitMode::Auto {
        let priority = realtime_priority;
        let realtime = (priority > 0).then_some(priority);
        let refused = realtime.and_then(|p| {
            set_realtime_priority(p).err().map(|e| {
                eprintln!("warning: {role}: cannot use SCHED_FIFO priority {p}: {e}");
                format!("SCHED_FIFO {p} refused: {e}")
            })
        });
        return Scheduling {
            wait,
            realtime: realtime.filter(|_| refused.is_none()),
            refused,
        };
    }
    let priority = match realtime_priority {
        0 => AUTO_REALTIME_PRIORITY,
        p => p,
    };
    match set_realtime_priority(priority) {
        Ok(()) => {
            wait.mode = WaitMode::Hybrid;
            Scheduling {
                wait,
                realtime: Some(priority),
                refused: None,
            }
        }
        Err(e) => {
            wait.mode = WaitMode::Event;
            Scheduling {
                wait,
                realtime: None,
                refused: Some(format!("auto: SCHED_FIFO {priority} refused: {e}")),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services::PipelineConfig;

    #[test]
    fn auto_settles_on_a_concrete_mode_that_matches_the_priority_held() {
        let cfg = PipelineConfig::default();
        assert_eq!(cfg.wait.mode, WaitMode::Auto);
        // Runs in a thread: SCHED_FIFO, if granted, applies to that thread only and ends
        // with it, so the rest of the test process keeps the ordinary scheduler.
        let s = std::thread::spawn(move || settle(cfg.wait, cfg.realtime_priority, "test"))
            .join()
            .expect("settle thread");
        match s.realtime {
            Some(p) => {
                assert_eq!((s.wait.mode, p), (WaitMode::Hybrid, AUTO_REALTIME_PRIORITY));
                assert!(s.refused.is_none());
                assert_eq!(s.describe(), "hybrid, SCHED_FIFO 50");
            }
            None => {
                assert_eq!(s.wait.mode, WaitMode::Event);
                let why = s.refused.as_deref().unwrap_or_default();
                assert!(why.starts_with("auto: SCHED_FIFO 50 refused"), "{why}");
            }
        }
    }

    #[test]
    fn an_explicit_mode_is_kept_and_takes_no_priority_unless_asked() {
        let mut cfg = PipelineConfig::default();
        cfg.wait.mode = WaitMode::Event;
        let s = std::thread::spawn(move || settle(cfg.wait, cfg.realtime_priority, "test"))
            .join()
            .expect("settle thread");
        assert_eq!((s.wait.mode, s.realtime), (WaitMode::Event, None));
        assert_eq!(s.describe(), "event");
    }
}
