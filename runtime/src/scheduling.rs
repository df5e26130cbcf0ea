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
//!
//! **The chain's order.** The stages form a chain (publish → infer → blend → actuate), and
//! each one's input arrives a few microseconds after the previous stage's. With one priority
//! for all, three hybrids spinning around the same due time on two cores take turns through
//! `sched_yield`, so a stage whose input has just arrived often waits for a context switch
//! behind a stage whose input cannot have arrived yet (each hop then takes a context switch
//! longer than a bare spinning hop; BENCHMARKS.md, pipeline latency). With
//! [`WaitConfig::chain_priority`] (the default) a stage outranks every stage it feeds: the
//! priority is the base plus the number of places below it in the chain ([`chain_depth`]).
//! Then at most as many stages spin as there are cores, and they are the ones whose input
//! comes next; when a stage has handed its output on and sleeps until its next period, the
//! kernel gives its core to the highest waiting stage — the next in the chain. A downstream
//! stage's early wake-up costs no CPU while it waits for a core. Each stage still learns its
//! input's rate, phase and delay behind the capture (that delay includes the upstream stages'
//! service times) in its [`super::wait::Pacer`].

use ipc_types::Topic;

use super::clock::set_realtime_priority;
use super::config::{WaitConfig, WaitMode};

/// The base SCHED_FIFO priority `auto` asks for when `realtime_priority` is 0: above every
/// ordinary process, and with the chain's order (base to base + [`CHAIN_PLACES`], 50-54)
/// below the 80-99 that robot and device drivers typically run at.
pub const AUTO_REALTIME_PRIORITY: u8 = 50;

/// Places in the chain below the source: a stage woken by `robot_state` (a reader of the
/// actuator's feedback) is the deepest.
pub const CHAIN_PLACES: u8 = 4;

/// How many stages a message of `topic` has passed since the pose was captured.
fn hops_from_capture(topic: Topic) -> u8 {
    match topic {
        Topic::HandPose | Topic::Goals | Topic::Obstacles => 0,
        Topic::Intent => 1,
        Topic::Command => 2,
        Topic::RobotState | Topic::JointState => 3,
    }
}

/// A stage's place in the chain from the topics that wake it: 0 for a source (nothing wakes
/// it, it ticks), else one past the deepest of its waking inputs.
pub fn chain_depth(waking: impl IntoIterator<Item = Topic>) -> u8 {
    waking
        .into_iter()
        .map(|t| hops_from_capture(t) + 1)
        .max()
        .unwrap_or(0)
}

/// The SCHED_FIFO priority of a stage at `depth` on `base`: upstream stages rank higher
/// (see the module's docs); clamped to the kernel's 1-99.
pub fn chain_priority(base: u8, depth: u8, ordered: bool) -> u8 {
    let above = if ordered {
        CHAIN_PLACES.saturating_sub(depth)
    } else {
        0
    };
    base.saturating_add(above).clamp(1, 99)
}

/// [`chain_depth`] of a stage, from the inputs it declares.
pub fn stage_depth(inputs: &[super::InputSpec]) -> u8 {
    chain_depth(inputs.iter().filter(|i| i.wake).map(|i| i.topic))
}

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
/// `depth`: the stage's place in the chain ([`chain_depth`]). A refused real-time priority
/// never fails the service: with an explicit mode it is warned about on stderr (the user
/// asked for it), under `auto` it selects the event strategy and is said in the report.
pub fn settle(wait: WaitConfig, realtime_priority: u8, role: &str, depth: u8) -> Scheduling {
    let mut wait = wait;
    let ordered = wait.chain_priority;
    if wait.mode != WaitMode::Auto {
        let realtime =
            (realtime_priority > 0).then(|| chain_priority(realtime_priority, depth, ordered));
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
    let base = match realtime_priority {
        0 => AUTO_REALTIME_PRIORITY,
        p => p,
    };
    let priority = chain_priority(base, depth, ordered);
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

    #[test]
    fn auto_settles_on_a_concrete_mode_that_matches_the_priority_held() {
        // The pipeline's defaults: auto, and no configured priority.
        let (wait, priority) = (WaitConfig::default(), 0);
        assert_eq!(wait.mode, WaitMode::Auto);
        // Runs in a thread: SCHED_FIFO, if granted, applies to that thread only and ends
        // with it, so the rest of the test process keeps the ordinary scheduler.
        // An actuator's place: woken by commands.
        let depth = chain_depth([Topic::Command]);
        let s = std::thread::spawn(move || settle(wait, priority, "test", depth))
            .join()
            .expect("settle thread");
        match s.realtime {
            Some(p) => {
                assert_eq!(
                    (s.wait.mode, p),
                    (WaitMode::Hybrid, AUTO_REALTIME_PRIORITY + 1)
                );
                assert!(s.refused.is_none());
                assert_eq!(s.describe(), "hybrid, SCHED_FIFO 51");
            }
            None => {
                assert_eq!(s.wait.mode, WaitMode::Event);
                let why = s.refused.as_deref().unwrap_or_default();
                assert!(why.starts_with("auto: SCHED_FIFO 51 refused"), "{why}");
            }
        }
    }

    #[test]
    fn an_explicit_mode_is_kept_and_takes_no_priority_unless_asked() {
        let wait = WaitConfig {
            mode: WaitMode::Event,
            ..WaitConfig::default()
        };
        let s = std::thread::spawn(move || settle(wait, 0, "test", 0))
            .join()
            .expect("settle thread");
        assert_eq!((s.wait.mode, s.realtime), (WaitMode::Event, None));
        assert_eq!(s.describe(), "event");
    }

    #[test]
    fn every_stage_outranks_the_stages_it_feeds() {
        let publish = chain_depth([]);
        let infer = chain_depth([Topic::HandPose]);
        // The blender takes poses too, but it is woken by intents.
        let blend = chain_depth([Topic::Intent]);
        let actuate = chain_depth([Topic::Command]);
        let feedback_reader = chain_depth([Topic::RobotState, Topic::HandPose]);
        assert_eq!(
            [publish, infer, blend, actuate, feedback_reader],
            [0, 1, 2, 3, 4]
        );
        let ranks: Vec<u8> = [publish, infer, blend, actuate, feedback_reader]
            .iter()
            .map(|&d| chain_priority(50, d, true))
            .collect();
        assert_eq!(ranks, [54, 53, 52, 51, 50]);
        assert!(
            [0, 1, 2, 3, 4]
                .iter()
                .all(|&d| chain_priority(50, d, false) == 50),
            "one priority for all when the order is off"
        );
        assert_eq!(
            chain_priority(98, 0, true),
            99,
            "clamped to the kernel's range"
        );
    }
}
