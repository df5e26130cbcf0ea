//! The goal-set input infer and blend share: every new valid set replaces the current one (a
//! change of version mid-run is noted); the same set announced again — by blend's keeper,
//! or a writer refreshing its late joiners — changes nothing, so a predictor's memory is not
//! reset by a repeat.

use ipc_types::{GoalSet, IssueKind};

use crate::runtime::Ctx;

/// A per-pose step that acts on the current goal set.
pub trait GoalSink {
    /// The version of the set in force, `None` before the first.
    fn goal_version(&self) -> Option<u64>;
    fn set_goals(&mut self, set: &GoalSet);
}

/// The set in force, to tell a new set from a repeat of it.
#[derive(Debug, Clone, Default)]
pub struct GoalInput {
    current: Option<GoalSet>,
}

impl GoalInput {
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes a (validated) set into `step` unless it is the one in force. Returns whether
    /// it was new.
    pub fn accept(&mut self, set: &GoalSet, step: &mut impl GoalSink, ctx: &mut Ctx) -> bool {
        if self.current.as_ref() == Some(set) {
            return false;
        }
        if step.goal_version().is_some_and(|v| v != set.version) {
            let detail = format_args!("version {}", set.version);
            ctx.note(IssueKind::GoalSetChanged, "GoalSet", &detail);
        }
        step.set_goals(set);
        self.current = Some(*set);
        true
    }

    /// The set in force.
    pub fn current(&self) -> Option<&GoalSet> {
        self.current.as_ref()
    }
}
