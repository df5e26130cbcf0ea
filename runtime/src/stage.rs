//! A stage: a step with named, typed inputs and outputs, and no loop of its own.
//!
//! In the manner of copper-rs's tasks, the stage only says what it reads and writes and what
//! to do with one message; the runner ([`super::runner`]) owns the loop: receiving,
//! validation, sequence accounting, bad-input counting, latency, waiting, deadlines, the
//! report and the stop. So a policy (blend's pending pose, actuate's hold) lives in the
//! stage's methods, where a unit test reaches it with plain values, and the same stage runs
//! over iceoryx2, sockets or a network edge.

use std::fmt::Display;

use ipc_types::{IssueKind, Topic};

use super::bad_input::BadInput;
use super::config::Budget;
use super::message::Msg;
use super::report::ServiceReport;
use super::transport::TransportError;

/// Which stamp a latency is measured from, to the moment the runner accepted the message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Since {
    /// The pose capture (`stamp_ns`): the chain up to here.
    Capture,
    /// The previous stage's send (`sent_ns`): this hop alone.
    Sent,
}

/// One latency the runner records for an input, into an HDR histogram with a budget.
#[derive(Debug, Clone, Copy)]
pub struct LatencySpec {
    /// The key in the report's `latency` table.
    pub name: &'static str,
    pub since: Since,
    pub budget: Budget,
}

/// A declared input of a stage.
#[derive(Debug, Clone)]
pub struct InputSpec {
    pub topic: Topic,
    /// The runner may sleep on this input (it gets a wait strategy of its own).
    pub wake: bool,
    /// The stage's main stream: its sequence numbers are tracked, out-of-order and repeated
    /// messages refused, and the counts go into the report (`received`, `missing`, …).
    pub sequenced: bool,
    /// Latencies recorded for every accepted message.
    pub latency: Vec<LatencySpec>,
    /// Silence after which [`Stage::on_deadline`] is called (once per silence), ns.
    pub deadline_ns: Option<u64>,
    /// The report's `wait` figures are this input's.
    pub report_wait: bool,
}

impl InputSpec {
    /// An input the stage takes as it comes, with no sleeping, sequence or latency on it
    /// (the goal set, beside a main stream).
    pub fn side(topic: Topic) -> Self {
        Self {
            topic,
            wake: false,
            sequenced: false,
            latency: Vec::new(),
            deadline_ns: None,
            report_wait: false,
        }
    }

    /// The stage's sequenced main input, which it sleeps on and whose wait figures it reports.
    pub fn main(topic: Topic) -> Self {
        Self {
            wake: true,
            sequenced: true,
            report_wait: true,
            ..Self::side(topic)
        }
    }

    pub fn with_latency(mut self, name: &'static str, since: Since, budget: Budget) -> Self {
        self.latency.push(LatencySpec {
            name,
            since,
            budget,
        });
        self
    }

    pub fn with_deadline(mut self, ns: u64) -> Self {
        self.deadline_ns = Some(ns);
        self
    }

    pub fn waking(mut self) -> Self {
        self.wake = true;
        self
    }
}

/// A declared output of a stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputSpec {
    pub topic: Topic,
    /// Its messages are the stage's product: the runner counts each one it sends as the
    /// report's `sent` (poses, intents, commands, robot states, what a bridge forwards). A
    /// side output (the goal set beside the poses, the joint state beside the robot state)
    /// is sent the same way and not counted.
    pub counted: bool,
}

impl OutputSpec {
    /// An output whose sends are the report's `sent`.
    pub fn main(topic: Topic) -> Self {
        Self {
            topic,
            counted: true,
        }
    }

    /// An output beside the stage's product, not counted.
    pub fn side(topic: Topic) -> Self {
        Self {
            topic,
            counted: false,
        }
    }
}

/// What to sleep on when a round found nothing to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WaitFor {
    /// Index into [`Stage::inputs`]; `None`: a plain timed sleep.
    pub input: Option<usize>,
    /// Wake up by then at the latest (ns of CLOCK_MONOTONIC), for the stage's own timers.
    pub until_ns: Option<u64>,
}

impl WaitFor {
    pub fn input(i: usize) -> Self {
        Self {
            input: Some(i),
            until_ns: None,
        }
    }

    pub fn until(mut self, ns: u64) -> Self {
        self.until_ns = Some(ns);
        self
    }
}

/// Before a source's first tick: topics that must have readers, and how long to wait.
#[derive(Debug, Clone)]
pub struct AwaitReaders {
    pub readers: Vec<(Topic, usize)>,
    pub timeout_ns: u64,
}

/// A failure inside a step: I/O of the stage's own files, or a refusal of its settings.
#[derive(Debug, thiserror::Error)]
pub enum StageError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("{what}")]
    Io {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Refused(String),
    /// The stage's figures could not be stored in its report.
    #[error(transparent)]
    Report(#[from] crate::report::ReportError),
}

impl StageError {
    pub fn io(what: impl Into<String>, source: std::io::Error) -> Self {
        Self::Io {
            what: what.into(),
            source,
        }
    }
}

/// What a step may do besides computing: queue messages, note bad input, count into the
/// report, end the run.
pub struct Ctx<'a> {
    /// CLOCK_MONOTONIC when the runner handed over this message or round.
    pub now_ns: u64,
    pub report: &'a mut ServiceReport,
    pub(super) outbox: &'a mut Vec<Action>,
    pub(super) bad: &'a mut BadInput,
    pub(super) finished: &'a mut bool,
}

/// A queued effect, carried out by the runner right after the step returns.
// The goal set makes the variants unequal (~0.5 KiB): boxing it would allocate on a
// receive, and moving half a KiB costs ~20 ns beside a hop of µs.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy)]
pub enum Action {
    /// Send on output `0` (index into [`Stage::outputs`]).
    Send(usize, Msg),
    /// Hand late joiners of output `0` what they are owed.
    Refresh(usize),
}

impl Ctx<'_> {
    /// Queues `msg` on output `output`; the runner stamps `sent_ns` and sends it as soon as
    /// the step returns. Never allocates (the queue is reserved at start).
    #[inline]
    pub fn send(&mut self, output: usize, msg: Msg) {
        self.outbox.push(Action::Send(output, msg));
    }

    pub fn refresh(&mut self, output: usize) {
        self.outbox.push(Action::Refresh(output));
    }

    /// Counts and logs (rate-limited) something noteworthy about `message` (a type name);
    /// `detail` is formatted only when a line is written.
    #[inline]
    pub fn note(&mut self, kind: IssueKind, message: &'static str, detail: &dyn Display) {
        self.bad.note(kind, message, detail, self.now_ns);
    }

    /// As [`Ctx::note`], and counts the message as invalid in the report.
    pub fn refuse(&mut self, kind: IssueKind, message: &'static str, detail: &dyn Display) {
        self.bad.note(kind, message, detail, self.now_ns);
        self.report.note_invalid(detail);
    }

    /// Ends the run after this round (a recorder that has what it was asked for).
    pub fn finish(&mut self) {
        *self.finished = true;
    }
}

/// A step of the pipeline. Every method but [`Stage::on_message`] has a default that does
/// nothing, so a stage states only what it does.
pub trait Stage {
    /// The name in logs and reports.
    fn role(&self) -> &'static str;
    /// The inputs, in the order the runner drains them each round.
    fn inputs(&self) -> Vec<InputSpec>;
    /// The outputs; [`Ctx::send`] addresses them by index. The runner counts what it sends
    /// on the [`OutputSpec::main`] ones, so a stage never counts its own sends.
    fn outputs(&self) -> Vec<OutputSpec>;
    /// Outputs the stage can do without, numbered after [`Stage::outputs`]: one that cannot
    /// be opened is warned about, and what is sent to it is dropped. Never counted as `sent`.
    fn optional_outputs(&self) -> Vec<Topic> {
        Vec::new()
    }

    /// Once, after the ports are open.
    fn start(&mut self, _ctx: &mut Ctx) -> Result<(), StageError> {
        Ok(())
    }
    /// A stage-specific check after the contract's validation, before sequence accounting;
    /// `false` drops the message (the stage says why with [`Ctx::refuse`]).
    fn screen(&mut self, _input: usize, _msg: &Msg, _ctx: &mut Ctx) -> bool {
        true
    }
    /// One accepted message of input `input`.
    fn on_message(&mut self, input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError>;
    /// Input `input` has been silent past its declared deadline.
    fn on_deadline(&mut self, _input: usize, _ctx: &mut Ctx) -> Result<(), StageError> {
        Ok(())
    }
    /// After each round of receiving: work that needs the whole round's input. Returns
    /// whether it computed something, which the runner times as [`Stage::compute_latency`].
    fn process(&mut self, _ctx: &mut Ctx) -> Result<bool, StageError> {
        Ok(false)
    }
    /// The name and budget of the time [`Stage::process`] takes when it computes.
    fn compute_latency(&self) -> Option<(&'static str, Budget)> {
        None
    }
    /// What to sleep on after a round with nothing to do.
    fn wait_for(&self, now_ns: u64) -> WaitFor;
    /// At stop, before the report: answer what is pending.
    fn on_stop(&mut self, _ctx: &mut Ctx) -> Result<(), StageError> {
        Ok(())
    }
    /// Puts the stage's own figures into the report and closes its files.
    fn finish(&mut self, _report: &mut ServiceReport) -> Result<(), StageError> {
        Ok(())
    }
}

/// A stage driven by a clock rather than by its inputs (`publish`): [`crate::run_source`]
/// waits for its readers, then calls [`Source::tick`] every period. Its inputs, if it has any,
/// are feedback (the robot state an operator in the loop looks at), drained without waiting
/// just before each tick, so its [`Stage::wait_for`] is never asked.
pub trait Source: Stage {
    /// The period of [`Source::tick`], ns.
    fn period_ns(&self) -> u64;
    /// The `n`-th tick, at start + n × period; returns whether more follow.
    fn tick(&mut self, n: u64, ctx: &mut Ctx) -> Result<bool, StageError>;
    /// Readers to wait for before the first tick, so nothing is published into the void.
    fn await_readers(&self) -> Option<AwaitReaders> {
        None
    }
}

/// What a stage's step did, for unit tests of a stage without a runner or transport: owns
/// what a [`Ctx`] borrows and hands one out per call, and counts the sends on the stage's
/// main outputs into `report.sent` as the runner does.
pub struct StepHarness {
    pub report: ServiceReport,
    pub sent: Vec<(usize, Msg)>,
    outbox: Vec<Action>,
    bad: BadInput,
    finished: bool,
    /// counted[o]: output `o` is an [`OutputSpec::main`] one.
    counted: Vec<bool>,
}

impl StepHarness {
    /// A harness that counts no sends (a stage's outputs unknown).
    pub fn new(role: &'static str) -> Self {
        Self {
            report: ServiceReport::new(role),
            sent: Vec::new(),
            outbox: Vec::new(),
            bad: BadInput::capturing(role),
            finished: false,
            counted: Vec::new(),
        }
    }

    /// A harness for `stage`: its role, and its main outputs counted as the runner counts them.
    pub fn of<S: Stage>(stage: &S) -> Self {
        Self {
            counted: stage.outputs().iter().map(|o| o.counted).collect(),
            ..Self::new(stage.role())
        }
    }

    /// Calls `f` with a context at `now_ns`; what it queued to send lands in [`Self::sent`].
    pub fn at<R>(&mut self, now_ns: u64, f: impl FnOnce(&mut Ctx) -> R) -> R {
        let mut ctx = Ctx {
            now_ns,
            report: &mut self.report,
            outbox: &mut self.outbox,
            bad: &mut self.bad,
            finished: &mut self.finished,
        };
        let r = f(&mut ctx);
        for a in self.outbox.drain(..) {
            if let Action::Send(o, m) = a {
                if self.counted.get(o) == Some(&true) {
                    self.report.sent += 1;
                }
                self.sent.push((o, m));
            }
        }
        r
    }

    /// The count of one kind of noted input.
    pub fn noted(&self, kind: IssueKind) -> u64 {
        self.bad.count(kind)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{GoalSet, HandPose};

    /// A source-like stage with a main and a side output, as `publish` has.
    struct PosesAndGoals;

    impl Stage for PosesAndGoals {
        fn role(&self) -> &'static str {
            "poses-and-goals"
        }
        fn inputs(&self) -> Vec<InputSpec> {
            Vec::new()
        }
        fn outputs(&self) -> Vec<OutputSpec> {
            vec![
                OutputSpec::side(Topic::Goals),
                OutputSpec::main(Topic::HandPose),
            ]
        }
        fn on_message(&mut self, _: usize, _: &Msg, _: &mut Ctx) -> Result<(), StageError> {
            Ok(())
        }
        fn wait_for(&self, _: u64) -> WaitFor {
            WaitFor::input(0)
        }
    }

    #[test]
    fn only_the_main_outputs_count_as_sent() {
        let stage = PosesAndGoals;
        let mut h = StepHarness::of(&stage);
        assert_eq!(h.report.role, "poses-and-goals");
        let goals = GoalSet::from_positions(1, &[[0.0; 3]]).expect("one goal");
        h.at(0, |ctx| {
            ctx.send(0, Msg::Goals(goals));
            ctx.send(1, Msg::Pose(HandPose::default()));
            ctx.send(1, Msg::Pose(HandPose::default()));
            ctx.refresh(0);
        });
        assert_eq!(h.sent.len(), 3);
        assert_eq!(h.report.sent, 2, "the two poses, not the goal set");
        // A harness that does not know the stage's outputs counts nothing.
        let mut blind = StepHarness::new("blind");
        blind.at(0, |ctx| ctx.send(1, Msg::Pose(HandPose::default())));
        assert_eq!(blind.report.sent, 0);
    }
}
