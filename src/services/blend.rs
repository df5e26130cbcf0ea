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
use crate::runtime::{Ctx, InputSpec, Msg, OutputSpec, Since, Stage, StageError, WaitFor};

const GOALS: usize = 0;
const INTENTS: usize = 1;
const POSES: usize = 2;
const OUT_COMMANDS: usize = 0;
const OUT_GOALS: usize = 1;

/// Least interval between two republications of the kept goal set, ns: an infer without
/// goals has the set again one round after its first intent, and a stream of `NO_GOALS`
/// intents at 1 kHz costs at most 50 sends a second.
const GOAL_REPUBLISH_NS: u64 = 20_000_000;

/// blend's own figures in its report ([`crate::runtime::report::ServiceReport::figures`]).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct BlendFigures {
    /// Commands that passed the user through because no fresh intent answered their pose
    /// (flagged INTENT_STALE).
    pub stale: u64,
    /// Commands blended with α > 0.
    pub assisted: u64,
    /// Times it republished the goal set for an infer that had none.
    pub goals_republished: u64,
}

/// The blending stage around its pure step.
pub struct BlendStage {
    step: BlendStep,
    figures: BlendFigures,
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
            figures: BlendFigures::default(),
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

    fn emit(&mut self, pending: &PendingPose, intent: Option<Intent>, ctx: &mut Ctx) {
        let cmd: Command = self.step.command(pending, intent.as_ref(), ctx.now_ns);
        ctx.send(OUT_COMMANDS, Msg::Command(cmd));
        if cmd.flags & command_flags::INTENT_STALE != 0 {
            self.figures.stale += 1;
        }
        if cmd.flags & command_flags::ASSISTED != 0 {
            self.figures.assisted += 1;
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
        self.figures.goals_republished += 1;
    }

    fn on_pose(&mut self, pose: &ipc_types::HandPose, ctx: &mut Ctx) {
        if pose.flags & hand_pose_flags::TRACKING_LOST != 0 {
            let detail = format_args!("seq {}", pose.seq);
            ctx.note(IssueKind::TrackingLost, "HandPose", &detail);
        }
        // A newer pose supersedes the pending one: it is answered now, with its intent if
        // that is in, else passed through.
        if let Some(p) = self.pending.take() {
            self.emit(&p, self.latest, ctx);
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

    fn outputs(&self) -> Vec<OutputSpec> {
        vec![OutputSpec::main(Topic::Command)]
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
                self.emit(&p, self.latest, ctx);
                self.pending = None;
            }
        }
        Ok(false)
    }

    fn finish(
        &mut self,
        report: &mut crate::runtime::report::ServiceReport,
    ) -> Result<(), StageError> {
        report.set_figures(&self.figures)?;
        Ok(())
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
            self.emit(&p, self.latest, ctx);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::stage::StepHarness;
    use ipc_types::{GoalSet, HandPose};

    const MS: u64 = 1_000_000;

    fn stage() -> BlendStage {
        BlendStage::new(&PipelineConfig {
            rate_hz: 100.0,
            ..PipelineConfig::default()
        })
    }

    fn pose(seq: u64, x: f64) -> Msg {
        Msg::Pose(HandPose {
            seq,
            stamp_ns: 1_000 * MS + seq * 10 * MS,
            position: [x, 0.0, 0.0],
            ..HandPose::default()
        })
    }

    fn goals() -> GoalSet {
        GoalSet::from_positions(7, &[[0.2, 0.0, 0.1], [-0.2, 0.0, 0.1]]).unwrap()
    }

    fn intent_for(seq: u64, set: &GoalSet) -> Intent {
        Intent {
            seq,
            stamp_ns: 1_000 * MS + seq * 10 * MS,
            goal_set_version: set.version,
            count: 2,
            best: 0,
            confidence: 1.0,
            probabilities: {
                let mut p = [0.0; ipc_types::MAX_GOALS];
                p[0] = 1.0;
                p
            },
            planned_velocity: [0.1, 0.0, 0.0],
            ..Intent::default()
        }
    }

    fn commands(h: &StepHarness) -> Vec<Command> {
        h.sent
            .iter()
            .filter_map(|(_, m)| match m {
                Msg::Command(c) => Some(*c),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn a_pose_waits_for_its_intent_and_is_then_blended() {
        let (mut b, mut h) = (stage(), StepHarness::new("blend"));
        let set = goals();
        let t = 1_000 * MS;
        h.at(t, |c| b.on_message(GOALS, &Msg::Goals(set), c))
            .unwrap();
        h.at(t, |c| {
            b.on_message(INTENTS, &Msg::Intent(intent_for(0, &set)), c)
        })
        .unwrap();
        h.at(t, |c| b.on_message(POSES, &pose(0, 0.0), c)).unwrap();
        h.at(t, |c| b.on_message(POSES, &pose(1, 0.001), c))
            .unwrap();
        // Pose 0 was superseded by pose 1 with its intent in: answered, assisted.
        let c = commands(&h);
        assert_eq!(c.len(), 1);
        assert_eq!(
            c[0].flags & command_flags::ASSISTED,
            command_flags::ASSISTED
        );
        // Pose 1 waits; its intent comes; the round answers it.
        h.at(t + MS, |c| {
            b.on_message(INTENTS, &Msg::Intent(intent_for(1, &set)), c)
        })
        .unwrap();
        h.at(t + MS, |c| b.process(c)).unwrap();
        let c = commands(&h);
        assert_eq!(c.len(), 2);
        assert_eq!(c[1].seq, 1);
        assert_eq!(c[1].flags & command_flags::INTENT_STALE, 0);
    }

    #[test]
    fn without_infer_a_pose_passes_through_at_once_and_late_ones_go_stale() {
        let (mut b, mut h) = (stage(), StepHarness::new("blend"));
        let t = 1_000 * MS;
        // No intent ever came: infer counts as gone, the pose is answered in the round.
        h.at(t, |c| b.on_message(POSES, &pose(0, 0.0), c)).unwrap();
        h.at(t, |c| b.process(c)).unwrap();
        let c = commands(&h);
        assert_eq!(c.len(), 1);
        assert_ne!(c[0].flags & command_flags::INTENT_STALE, 0);
        // Infer alive, the intent does not come: stale once the intent age has passed.
        let set = goals();
        h.at(t, |c| b.on_message(GOALS, &Msg::Goals(set), c))
            .unwrap();
        h.at(t, |c| {
            b.on_message(INTENTS, &Msg::Intent(intent_for(0, &set)), c)
        })
        .unwrap();
        h.at(t, |c| b.on_message(POSES, &pose(1, 0.001), c))
            .unwrap();
        h.at(t + MS, |c| b.process(c)).unwrap();
        assert_eq!(commands(&h).len(), 1, "still within the intent age");
        let late = b.step.deadline_ns(&b.pending.unwrap()) + 1;
        h.at(late, |c| b.process(c)).unwrap();
        let c = commands(&h);
        assert_eq!(c.len(), 2);
        assert_ne!(c[1].flags & command_flags::INTENT_STALE, 0);
        // The intents' deadline says infer is gone: the wait moves to the poses.
        assert_eq!(b.wait_for(late).input, Some(INTENTS));
        h.at(late, |c| b.on_deadline(INTENTS, c)).unwrap();
        assert_eq!(b.wait_for(late).input, Some(POSES));
    }

    #[test]
    fn an_infer_without_goals_gets_the_kept_set_again() {
        let (mut b, mut h) = (stage(), StepHarness::new("blend"));
        let set = goals();
        let t = 1_000 * MS;
        h.at(t, |c| b.on_message(GOALS, &Msg::Goals(set), c))
            .unwrap();
        let no_goals = Intent {
            flags: ipc_types::intent_flags::NO_GOALS,
            ..intent_for(0, &set)
        };
        for i in 0..5 {
            h.at(t + i * MS, |c| {
                b.on_message(INTENTS, &Msg::Intent(no_goals), c)
            })
            .unwrap();
        }
        let republished: Vec<_> = h
            .sent
            .iter()
            .filter(|(o, m)| *o == OUT_GOALS && matches!(m, Msg::Goals(g) if *g == set))
            .collect();
        assert_eq!(republished.len(), 1, "rate-limited to one per 20 ms");
        assert_eq!(b.figures.goals_republished, 1);
        // A copy of the same set coming back changes nothing.
        h.at(t, |c| b.on_message(GOALS, &Msg::Goals(set), c))
            .unwrap();
        assert_eq!(h.noted(IssueKind::GoalSetChanged), 0);
    }
}
