//! The `infer` stage: hand poses (and the goal set) in, one [`Intent`] per pose out. On
//! overrun it observes every queued pose but infers only on the newest.

use ipc_types::{hand_pose_flags, intent_flags, IssueKind, Topic};

use super::config::PipelineConfig;
use super::goal_input::GoalInput;
use super::infer_step::InferStep;
use crate::runtime::{Ctx, InputSpec, Msg, Since, Stage, StageError, WaitFor};

const GOALS: usize = 0;
const POSES: usize = 1;

/// The inference stage around its pure step.
pub struct InferStage {
    step: InferStep,
    goals: GoalInput,
    budgets: super::config::Budgets,
    prefix: String,
    newest: Option<ipc_types::HandPose>,
    observed: u64,
}

impl InferStage {
    pub fn new(cfg: &PipelineConfig, step: InferStep) -> Self {
        Self {
            step,
            goals: GoalInput::new(),
            budgets: cfg.budgets,
            prefix: cfg.prefix.clone(),
            newest: None,
            observed: 0,
        }
    }
}

impl Stage for InferStage {
    fn role(&self) -> &'static str {
        "infer"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        vec![
            InputSpec::side(Topic::Goals),
            InputSpec::main(Topic::HandPose).with_latency(
                "pose_to_infer",
                Since::Capture,
                self.budgets.pose_to_infer,
            ),
        ]
    }

    fn outputs(&self) -> Vec<Topic> {
        vec![Topic::Intent]
    }

    fn on_message(&mut self, input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError> {
        match (input, msg) {
            (GOALS, Msg::Goals(set)) => {
                self.goals.accept(set, &mut self.step, ctx);
            }
            (POSES, Msg::Pose(pose)) => {
                if pose.flags & hand_pose_flags::TRACKING_LOST != 0 {
                    // A stale position says nothing about the intent; blend holds the arm.
                    let detail = format_args!("seq {}", pose.seq);
                    ctx.note(IssueKind::TrackingLost, "HandPose", &detail);
                    self.step.tracking_lost();
                    return Ok(());
                }
                self.step.observe(pose);
                if self.step.at_rest() {
                    let detail = format_args!("seq {}", pose.seq);
                    ctx.note(IssueKind::AtRest, "HandPose", &detail);
                }
                self.newest = Some(*pose);
                self.observed += 1;
            }
            _ => {}
        }
        Ok(())
    }

    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        let Some(pose) = self.newest.take() else {
            return Ok(false);
        };
        let intent = self.step.infer(&pose, self.observed > 1);
        if intent.flags & intent_flags::NO_GOALS != 0 {
            let detail = format_args!(
                "seq {}: no goal set on {}/goals yet; intents carry NO_GOALS",
                pose.seq, self.prefix
            );
            ctx.note(IssueKind::NoGoalSet, "HandPose", &detail);
        }
        ctx.send(0, Msg::Intent(intent));
        ctx.report.sent += 1;
        ctx.report.skipped += self.observed - 1;
        self.observed = 0;
        Ok(true)
    }

    fn compute_latency(&self) -> Option<(&'static str, super::config::Budget)> {
        Some(("inference", self.budgets.inference))
    }

    fn wait_for(&self, _now_ns: u64) -> WaitFor {
        WaitFor::input(POSES)
    }
}
