//! The goal-set input infer and blend share: every valid set replaces the current one (a
//! change of version mid-run is noted), every invalid one is refused and counted.

use ipc_types::{GoalSet, IssueKind, Limits};

use super::bad_input::BadInput;
use super::clock::monotonic_ns;
use super::ports::In;
use super::report::ServiceReport;

/// A per-pose step that acts on the current goal set.
pub trait GoalSink {
    /// The version of the set in force, `None` before the first.
    fn goal_version(&self) -> Option<u64>;
    fn set_goals(&mut self, set: &GoalSet);
}

/// Takes every goal set waiting on `goals` into `step`.
pub fn receive_goal_sets(
    goals: &In<GoalSet>,
    limits: &Limits,
    bad: &mut BadInput,
    report: &mut ServiceReport,
    step: &mut impl GoalSink,
) -> anyhow::Result<()> {
    while let Some(g) = goals.receive()? {
        let now = monotonic_ns();
        match g.validate(limits) {
            Ok(()) => {
                if step.goal_version().is_some_and(|v| v != g.version) {
                    let detail = format_args!("version {}", g.version);
                    bad.note(IssueKind::GoalSetChanged, "GoalSet", &detail, now);
                }
                step.set_goals(&g);
            }
            Err(e) => bad.refuse(report, &e, now),
        }
    }
    Ok(())
}
