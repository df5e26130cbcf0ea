//! The `ros2` stage: ROS hand poses, goals and obstacles into the pipeline, the pipeline's commands,
//! posterior, markers and health out to ROS. Inputs arrive through
//! [`super::transport::BridgeTransport`] like any stage's; the ROS writers are the stage's
//! own, because what it publishes (a twist with the source pose's stamp, a marker array, a
//! diagnostic array) is not one of the pipeline's five messages.
//!
//! Waiting: after forwarding a pose the stage sleeps on `PREFIX/command` (its answer comes
//! within the pipeline's e2e, ~0.1–0.3 ms), waking every [`ANSWER_POLL_NS`] to look at the
//! DDS readers too; with nothing in flight it sleeps in the DDS poll, so a pose wakes it at
//! once. Both sleeps end by the next diagnostics second.

use std::cell::RefCell;
use std::rc::Rc;

use ipc_types::{command_flags, Command, GoalSet, Intent, IssueKind, ObstacleSet, Topic};

use super::config::Ros2Config;
use super::convert;
use super::diagnostics::Window;
use super::markers;
use super::msgs::{DiagnosticArray, Header, Time};
use super::node::{Outputs, RosNode};
use super::pairing::Pairing;
use super::time;
use super::transport::{Intake, RING};
use shared_intent_runtime::config::Budget;
use shared_intent_runtime::latency::StageLatency;
use shared_intent_runtime::report::ServiceReport;
use shared_intent_runtime::{Ctx, InputSpec, Msg, OutputSpec, Since, Stage, StageError, WaitFor};

const POSE: usize = 0;
const GOALS: usize = 1;
const INTENT: usize = 2;
const COMMAND: usize = 3;
const OBSTACLES: usize = 4;

const OUT_POSE: usize = 0;
const OUT_GOALS: usize = 1;
const OUT_OBSTACLES: usize = 2;

const SECOND_NS: u64 = 1_000_000_000;
/// While a pose's command is outstanding, how often the stage also looks at DDS, ns.
pub const ANSWER_POLL_NS: u64 = 100_000;
/// A forwarded pose whose command has not come by then is given up on (counted lost).
const ANSWER_WAIT_NS: u64 = 50_000_000;

/// The latency budgets the bridge judges the pipeline by in its diagnostics: the app's
/// `[budgets]`, reduced to the two spans the bridge sees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageBudgets {
    /// From a forwarded pose to its intent (the app's pose-to-infer plus inference).
    pub pose_to_intent: Budget,
    /// From a pose's capture to its command.
    pub end_to_end: Budget,
}

/// The ROS 2 bridge's own figures in its report ([`ServiceReport::figures`]): what it
/// forwarded to the ROS side, as blend and actuate count them in a pipeline of their own.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Ros2Figures {
    /// Commands published to ROS as `TwistStamped` (the runner's `sent` counts the poses
    /// this bridge forwarded into the pipeline; DDS writes are the stage's own).
    pub commands_published: u64,
    /// Commands forwarded that passed the user through for want of a fresh intent.
    pub stale: u64,
    /// Commands forwarded that the blend had assisted.
    pub assisted: u64,
    /// Zero twists sent when commands stopped for the timeout.
    pub safe_stops: u64,
    /// The newest hand position from ROS.
    pub final_position: Option<[f64; 3]>,
}

/// The bridge stage.
pub struct Ros2Stage {
    node: RosNode,
    figures: Ros2Figures,
    out: Outputs,
    intake: Rc<RefCell<Intake>>,
    frame_id: String,
    hardware_id: String,
    marker_period_ns: u64,
    command_timeout_ns: u64,
    chain_budget: Budget,
    /// Our numbering of forwarded poses → the source pose's ROS stamp and when we sent it.
    echo: Vec<(u64, Time, u64)>,
    /// Forwarded pose sent → its command back, on iceoryx2: the pipeline's own share of the
    /// bridge's round trip, so a benchmark can subtract it (report key `pipeline_round_trip`).
    pipeline: StageLatency,
    next_seq: u64,
    goals: Option<GoalSet>,
    /// `ros2.obstacles_topic` is set: the bridge writes `PREFIX/obstacles`.
    takes_obstacles: bool,
    obstacles: Option<ObstacleSet>,
    hand: [f64; 3],
    /// Each pose's intent and its command's (α, source stamp), published as one when both
    /// are here.
    pairing: Pairing<Intent, (f64, Time)>,
    /// The newest forwarded pose without its command yet: (seq, when forwarded).
    pending: Option<(u64, u64)>,
    window: Window,
    next_diag_ns: u64,
    next_marker_ns: u64,
    /// A marker whose time had come when its command arrived before the pose's intent:
    /// (command, its source stamp, the hand then). It goes out when that intent arrives,
    /// or without probabilities when the next command comes first (infer skipped the pose),
    /// so a marker never shows an empty belief for a pose that had one.
    marker_due: Option<(Command, Time, [f64; 3])>,
    mismatches: Vec<(String, String)>,
}

impl Ros2Stage {
    pub fn new(
        node: RosNode,
        out: Outputs,
        intake: Rc<RefCell<Intake>>,
        cfg: &Ros2Config,
        budgets: &StageBudgets,
        command_timeout_ms: u64,
    ) -> Self {
        let infer_budget = budgets.pose_to_intent;
        Self {
            figures: Ros2Figures::default(),
            node,
            out,
            intake,
            frame_id: cfg.frame_id.clone(),
            hardware_id: format!("shared_intent bridge, domain {}", cfg.domain_id),
            marker_period_ns: (1e9 / cfg.markers_hz) as u64,
            command_timeout_ns: command_timeout_ms * 1_000_000,
            chain_budget: budgets.end_to_end,
            echo: vec![(u64::MAX, Time::default(), 0); RING],
            pipeline: StageLatency::new(budgets.end_to_end),
            next_seq: 1,
            goals: None,
            takes_obstacles: !cfg.obstacles_topic.is_empty(),
            obstacles: None,
            hand: [0.0; 3],
            pairing: Pairing::default(),
            pending: None,
            window: Window::new(infer_budget, budgets.end_to_end),
            next_diag_ns: 0,
            next_marker_ns: 0,
            marker_due: None,
            mismatches: Vec::new(),
        }
    }

    fn echoed(&self, seq: u64) -> Option<(Time, u64)> {
        let (s, t, sent) = self.echo[(seq % RING as u64) as usize];
        (s == seq).then_some((t, sent))
    }

    /// Moves the transport's refusals into the runner's bad-input accounting.
    fn drain_refusals(&mut self, ctx: &mut Ctx) {
        let mut intake = self.intake.borrow_mut();
        for r in intake.refusals.drain(..) {
            ctx.refuse(r.kind, r.message, &r.detail);
            self.window.refused += 1;
        }
        for _ in 0..std::mem::take(&mut intake.overflow) {
            ctx.refuse(
                IssueKind::Other,
                "ROS input",
                &"more bad input than was queued",
            );
            self.window.refused += 1;
        }
    }

    /// Writers of another type on our input topics, each reported once.
    fn check_types(&mut self, ctx: &mut Ctx) {
        for (topic, theirs, ours) in self.node.mismatched_writers() {
            if self
                .mismatches
                .iter()
                .any(|(t, y)| *t == topic && *y == theirs)
            {
                continue;
            }
            let detail = format!(
                "{topic}: a publisher of type {theirs} is on this topic; the bridge reads {ours} (its samples cannot reach the pipeline)"
            );
            ctx.refuse(IssueKind::Other, "type mismatch", &detail);
            self.window.refused += 1;
            self.mismatches.push((topic, theirs));
        }
    }

    fn publish_diagnostics(&mut self, ctx: &mut Ctx) {
        let msg = DiagnosticArray {
            header: Header {
                stamp: time::now(),
                frame_id: String::new(),
            },
            status: self.window.statuses(&self.hardware_id),
        };
        if let Err(e) = self.out.diagnostics.publish(msg) {
            ctx.note(
                IssueKind::Other,
                "DiagnosticArray",
                &format!("not sent: {e:?}"),
            );
        }
        self.window = self.window.next();
    }

    fn publish_intent(&mut self, i: &Intent, alpha: f64, stamp: Time, ctx: &mut Ctx) {
        let m = convert::intent_array(i, alpha, stamp);
        if let Err(e) = self.out.intent.publish(m) {
            ctx.note(
                IssueKind::Other,
                "Float64MultiArray",
                &format!("not sent: {e:?}"),
            );
        }
    }

    /// The belief markers for command `c` (source stamp `stamp`), with the probabilities of
    /// `intent`, which callers pass only when it is the intent of the same pose.
    fn publish_markers(
        &mut self,
        c: &Command,
        intent: Option<&Intent>,
        stamp: Time,
        hand: [f64; 3],
        ctx: &mut Ctx,
    ) {
        let Some(goals) = &self.goals else {
            return;
        };
        let header = Header {
            stamp,
            frame_id: self.frame_id.clone(),
        };
        let m = markers::belief(&header, goals, intent, c, hand);
        if let Err(e) = self.out.markers.publish(m) {
            ctx.note(IssueKind::Other, "MarkerArray", &format!("not sent: {e:?}"));
        }
    }

    fn on_command(&mut self, c: &Command, ctx: &mut Ctx) {
        let Some((stamp, forwarded_ns)) = self.echoed(c.seq) else {
            let detail = format!(
                "a command for pose {} that this bridge did not forward (another publisher on hand_pose?)",
                c.seq
            );
            ctx.refuse(IssueKind::Other, "Command", &detail);
            return;
        };
        if self.pending.is_some_and(|(s, _)| s <= c.seq) {
            self.pending = None;
        }
        let twist = convert::command_twist(c, stamp, &self.frame_id);
        match self.out.command.publish(twist) {
            Ok(()) => self.figures.commands_published += 1,
            Err(e) => ctx.note(
                IssueKind::Other,
                "TwistStamped",
                &format!("not sent: {e:?}"),
            ),
        }
        self.window.commands += 1;
        self.pipeline
            .record(ctx.now_ns.saturating_sub(forwarded_ns));
        self.window
            .chain
            .record(c.sent_ns.saturating_sub(c.stamp_ns));
        if c.flags & command_flags::INTENT_STALE != 0 {
            self.window.stale += 1;
            self.figures.stale += 1;
        }
        if c.flags & command_flags::ASSISTED != 0 {
            self.figures.assisted += 1;
        }
        if let Some((i, (alpha, stamp))) = self.pairing.command(c.seq, (c.alpha, stamp)) {
            self.publish_intent(&i, alpha, stamp, ctx);
        }
        let own_intent = self.pairing.intent_of(c.seq).copied();
        // A marker still waiting for an intent that did not come: its pose got none.
        if let Some((due, stamp, hand)) = self.marker_due.take() {
            self.publish_markers(&due, None, stamp, hand, ctx);
        }
        if ctx.now_ns >= self.next_marker_ns && self.goals.is_some() {
            self.next_marker_ns = ctx.now_ns + self.marker_period_ns;
            match own_intent {
                Some(i) => self.publish_markers(c, Some(&i), stamp, self.hand, ctx),
                None => self.marker_due = Some((*c, stamp, self.hand)),
            }
        }
    }
}

impl Stage for Ros2Stage {
    fn role(&self) -> &'static str {
        "ros2"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        let mut inputs = vec![
            InputSpec::main(Topic::HandPose),
            InputSpec::side(Topic::Goals),
            InputSpec::side(Topic::Intent),
            InputSpec::side(Topic::Command)
                .waking()
                .with_latency("ros_pose_to_command", Since::Capture, self.chain_budget)
                .with_deadline(self.command_timeout_ns),
        ];
        if self.takes_obstacles {
            inputs.push(InputSpec::side(Topic::Obstacles));
        }
        inputs
    }

    /// Side outputs all: what this bridge sends into the pipeline is ROS's input, and its
    /// product, the commands it writes to DDS, goes past the runner (so it counts those
    /// writes as `sent` itself, in `on_command`).
    fn outputs(&self) -> Vec<OutputSpec> {
        let mut outputs = vec![
            // What the bridge forwards into the pipeline: the runner's `sent`.
            OutputSpec::main(Topic::HandPose),
            OutputSpec::side(Topic::Goals),
        ];
        if self.takes_obstacles {
            outputs.push(OutputSpec::side(Topic::Obstacles));
        }
        outputs
    }

    fn start(&mut self, ctx: &mut Ctx) -> Result<(), StageError> {
        self.next_diag_ns = ctx.now_ns + SECOND_NS;
        Ok(())
    }

    fn on_message(&mut self, input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError> {
        match (input, msg) {
            (POSE, Msg::Pose(p)) => {
                let Some(stamp) = self.intake.borrow().stamp(p.seq) else {
                    // Only if more than RING poses arrived in one round.
                    ctx.refuse(
                        IssueKind::Other,
                        "PoseStamped",
                        &"its stamp was overwritten",
                    );
                    return Ok(());
                };
                let mut out = *p;
                out.seq = self.next_seq;
                self.next_seq += 1;
                self.echo[(out.seq % RING as u64) as usize] = (out.seq, stamp, ctx.now_ns);
                self.hand = out.position;
                self.pending = Some((out.seq, ctx.now_ns));
                self.window.poses_in += 1;
                self.window.forwarded += 1;
                ctx.send(OUT_POSE, Msg::Pose(out));
            }
            (GOALS, Msg::Goals(g)) => {
                self.goals = Some(*g);
                ctx.send(OUT_GOALS, Msg::Goals(*g));
            }
            (OBSTACLES, Msg::Obstacles(o)) => {
                self.obstacles = Some(*o);
                ctx.send(OUT_OBSTACLES, Msg::Obstacles(*o));
            }
            (INTENT, Msg::Intent(i)) => {
                self.window
                    .infer
                    .record(i.sent_ns.saturating_sub(i.stamp_ns));
                // Published now if its command went out first (blend did not wait for
                // it), with that command's α; else when the command comes.
                if let Some((i, (alpha, stamp))) = self.pairing.intent(i.seq, *i) {
                    self.publish_intent(&i, alpha, stamp, ctx);
                }
                if let Some((due, stamp, hand)) = self.marker_due.take_if(|(c, ..)| c.seq == i.seq)
                {
                    self.publish_markers(&due, Some(i), stamp, hand, ctx);
                }
            }
            (COMMAND, Msg::Command(c)) => self.on_command(c, ctx),
            _ => {}
        }
        Ok(())
    }

    fn on_deadline(&mut self, input: usize, ctx: &mut Ctx) -> Result<(), StageError> {
        if input != COMMAND {
            return Ok(());
        }
        // Commands stopped: tell the robot to stop rather than leave it on the last twist
        // (MoveIt Servo halts on its own timeout too; this makes it explicit and immediate).
        let stop = convert::stop_twist(time::now(), &self.frame_id);
        if let Err(e) = self.out.command.publish(stop) {
            ctx.note(
                IssueKind::Other,
                "TwistStamped",
                &format!("stop not sent: {e:?}"),
            );
        }
        self.window.safe_stops += 1;
        self.figures.safe_stops += 1;
        self.pending = None;
        Ok(())
    }

    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        self.drain_refusals(ctx);
        if let Some((_, at)) = self.pending {
            if ctx.now_ns.saturating_sub(at) > ANSWER_WAIT_NS {
                self.pending = None;
            }
        }
        if ctx.now_ns >= self.next_diag_ns {
            self.check_types(ctx);
            self.publish_diagnostics(ctx);
            // Late joiners of PREFIX/goals (an infer restarted) get the set.
            if self.goals.is_some() {
                ctx.refresh(OUT_GOALS);
            }
            if self.obstacles.is_some() {
                ctx.refresh(OUT_OBSTACLES);
            }
            self.next_diag_ns = (self.next_diag_ns + SECOND_NS).max(ctx.now_ns + 1);
        }
        Ok(false)
    }

    fn wait_for(&self, now_ns: u64) -> WaitFor {
        match self.pending {
            Some(_) => {
                WaitFor::input(COMMAND).until((now_ns + ANSWER_POLL_NS).min(self.next_diag_ns))
            }
            None => WaitFor::input(POSE).until(self.next_diag_ns),
        }
    }

    fn on_stop(&mut self, ctx: &mut Ctx) -> Result<(), StageError> {
        self.drain_refusals(ctx);
        Ok(())
    }

    fn finish(&mut self, report: &mut ServiceReport) -> Result<(), StageError> {
        self.figures.final_position = Some(self.hand);
        report
            .latency
            .insert("pipeline_round_trip".into(), self.pipeline.summary());
        report.set_figures(&self.figures)?;
        Ok(())
    }
}
