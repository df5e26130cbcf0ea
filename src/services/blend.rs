//! The `blend` stage: hand poses and intents in, one [`Command`] per pose out. A pose is
//! answered as soon as its intent arrives, or passed through (intent stale) when the intent
//! does not come within the configured age, a newer pose supersedes it, or infer is gone.
//!
//! It also keeps the goal set: when intents say infer has no goal set (`NO_GOALS`) while
//! blend holds one, blend republishes it, so a restarted infer gets the set even from a
//! foreign writer that published it once and never refreshes its late joiners. Only then:
//! a copy sent while sets change could reach infer after a newer one and undo it.

use ipc_types::{command_flags, hand_pose_flags, Command, Intent, IssueKind, Topic};

use super::blend_step::{BlendStep, PendingPose};
use super::config::PipelineConfig;
use super::goal_input::GoalInput;
use crate::runtime::{Ctx, InputSpec, Msg, Since, Stage, StageError, WaitFor};

const GOALS: usize = 0;
const INTENTS: usize = 1;
const POSES: usize = 2;
const OUT_COMMANDS: usize = 0;
const OUT_GOALS: usize = 1;

/// Least interval between two republications of the kept goal set, ns: an infer without
/// goals has the set again one round after its first intent, and a stream of `NO_GOALS`
/// intents at 1 kHz costs at most 50 sends a second.
const GOAL_REPUBLISH_NS: u64 = 20_000_000;

/// The blending stage around its pure step.
pub struct BlendStage {
    step: BlendStep,
    goals: GoalInput,
    cfg_budget: super::config::Budget,
    max_age_ns: u64,
    infer_gone_ns: u64,
    /// Intents have arrived and not been silent for `infer_gone_ns`.
    infer_alive: bool,
    pending: Option<PendingPose>,
    latest: Option<Intent>,
    last_goal_republish_ns: Option<u64>,
}

impl BlendStage {
    pub fn new(cfg: &PipelineConfig) -> Self {
        let max_age_ns = cfg.blend.max_intent_age_us * 1000;
        Self {
            step: BlendStep::new(cfg.assist, max_age_ns, cfg.period_ns()),
            goals: GoalInput::new(),
            cfg_budget: cfg.budgets.infer_to_blend,
            max_age_ns,
            // Without an intent for this long, infer is taken to be gone: poses pass through
            // at once instead of each waiting out its intent age, and blend sleeps on poses.
            infer_gone_ns: (20 * cfg.period_ns()).max(200_000_000),
            infer_alive: false,
            pending: None,
            latest: None,
            last_goal_republish_ns: None,
        }
    }

    fn emit(&self, pending: &PendingPose, intent: Option<&Intent>, ctx: &mut Ctx) {
        let cmd: Command = self.step.command(pending, intent, ctx.now_ns);
        ctx.send(OUT_COMMANDS, Msg::Command(cmd));
        ctx.report.sent += 1;
        if cmd.flags & command_flags::INTENT_STALE != 0 {
            ctx.report.stale += 1;
        }
        if cmd.flags & command_flags::ASSISTED != 0 {
            ctx.report.assisted += 1;
        }
    }

    fn on_intent(&mut self, i: &Intent, ctx: &mut Ctx) {
        self.infer_alive = true;
        if i.flags & ipc_types::intent_flags::NO_GOALS != 0 {
            self.republish_goals(ctx);
        }
        let no_goals =
            self.step.goal_version().is_none() || i.flags & ipc_types::intent_flags::NO_GOALS != 0;
        if no_goals || self.step.matches_goals(i) {
            // (Without a goal set on either side nothing is blended: the pose passes through
            // at once, as at start-up before the set arrives.)
            self.latest = Some(*i);
        } else {
            // Computed on another goal set: its indices and plan mean other goals. Never
            // blended; the pose waits for a matching one.
            let detail = format_args!(
                "seq {} on goal set {} ({} goals), current {:?} ({} goals)",
                i.seq,
                i.goal_set_version,
                i.count,
                self.step.goal_version(),
                self.step.goal_count()
            );
            ctx.note(IssueKind::GoalSetMismatch, "Intent", &detail);
        }
    }

    /// Sends the kept set again for an infer that has none (see the module doc).
    fn republish_goals(&mut self, ctx: &mut Ctx) {
        let Some(set) = self.goals.current() else {
            return;
        };
        if self
            .last_goal_republish_ns
            .is_some_and(|t| ctx.now_ns < t + GOAL_REPUBLISH_NS)
        {
            return;
        }
        self.last_goal_republish_ns = Some(ctx.now_ns);
        ctx.send(OUT_GOALS, Msg::Goals(*set));
        ctx.report.goals_republished += 1;
    }

    fn on_pose(&mut self, pose: &ipc_types::HandPose, ctx: &mut Ctx) {
        if pose.flags & hand_pose_flags::TRACKING_LOST != 0 {
            let detail = format_args!("seq {}", pose.seq);
            ctx.note(IssueKind::TrackingLost, "HandPose", &detail);
        }
        // A newer pose supersedes the pending one: it is answered now, with its intent if
        // that is in, else passed through.
        if let Some(p) = self.pending.take() {
            self.emit(&p, self.latest.as_ref(), ctx);
        }
        let p = self.step.on_pose(pose);
        if p.hold {
            // Nothing to wait for: the arm holds whatever infer says.
            self.emit(&p, None, ctx);
        } else {
            self.pending = Some(p);
        }
    }
}

impl Stage for BlendStage {
    fn role(&self) -> &'static str {
        "blend"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        let mut intents = InputSpec::side(Topic::Intent)
            .waking()
            .with_latency("infer_to_blend", Since::Sent, self.cfg_budget)
            .with_deadline(self.infer_gone_ns);
        intents.report_wait = true;
        let mut poses = InputSpec::main(Topic::HandPose);
        poses.report_wait = false;
        vec![InputSpec::side(Topic::Goals), intents, poses]
    }

    fn outputs(&self) -> Vec<Topic> {
        vec![Topic::Command]
    }

    fn optional_outputs(&self) -> Vec<Topic> {
        // A foreign process may have created the goal topic with room for fewer publishers;
        // then blend runs without the keeper rather than not at all.
        vec![Topic::Goals]
    }

    fn on_message(&mut self, input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError> {
        match (input, msg) {
            (GOALS, Msg::Goals(set)) => {
                // (A republished copy of our own comes back here as a repeat: ignored.)
                self.goals.accept(set, &mut self.step, ctx);
            }
            (INTENTS, Msg::Intent(i)) => self.on_intent(i, ctx),
            (POSES, Msg::Pose(p)) => self.on_pose(p, ctx),
            _ => {}
        }
        Ok(())
    }

    fn on_deadline(&mut self, input: usize, _ctx: &mut Ctx) -> Result<(), StageError> {
        if input == INTENTS {
            self.infer_alive = false;
        }
        Ok(())
    }

    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        if let Some(p) = self.pending {
            let answered = self.latest.is_some_and(|i| i.seq == p.seq);
            if answered || !self.infer_alive || ctx.now_ns > self.step.deadline_ns(&p) {
                self.emit(&p, self.latest.as_ref(), ctx);
                self.pending = None;
            }
        }
        Ok(false)
    }

    fn wait_for(&self, now_ns: u64) -> WaitFor {
        if self.infer_alive {
            // Without a pending pose, look again after one intent age at the latest, so
            // poses are answered even when the intents stop.
            let until = match self.pending {
                Some(p) => self.step.deadline_ns(&p),
                None => now_ns + self.max_age_ns,
            };
            WaitFor::input(INTENTS).until(until)
        } else {
            // Infer is gone (or not there yet): the next pose is what to wait for.
            WaitFor::input(POSES).until(now_ns + self.max_age_ns)
        }
    }

    fn on_stop(&mut self, ctx: &mut Ctx) -> Result<(), StageError> {
        if let Some(p) = self.pending.take() {
            self.emit(&p, self.latest.as_ref(), ctx);
        }
        Ok(())
    }
}
