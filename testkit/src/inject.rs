//! The fault injector: a foreign device (or rogue process) that publishes an otherwise valid
//! stream — a goal set and a straight approach — with bad messages of one kind mixed in, so
//! the receivers' hardening can be exercised over real shared memory. The message schedule
//! ([`Injector`]) is pure; [`run`] sends it as a source on the pipeline's own runner and
//! iceoryx2 transport, as any device would.

use std::time::Duration;

use anyhow::bail;
use ipc_types::{Command, GoalSet, HandPose, Intent, Topic, MAX_GOALS};
use serde::Serialize;

use shared_intent::runtime::clock::monotonic_ns;
use shared_intent::runtime::config::WaitConfig;
use shared_intent::runtime::iceoryx::IceoryxTransport;
use shared_intent::runtime::{
    run_source, AwaitReaders, Ctx, InputSpec, Msg, OutputSpec, RunError, RunOptions, Source, Stage,
    StageError, StopToken, WaitFor,
};
use shared_intent::services::publish::pipeline_readers;

/// What is mixed into the stream, one kind per run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Case {
    NanPosition,
    InfPosition,
    HugePosition,
    BadQuaternion,
    StampFuture,
    StampPast,
    StampZero,
    SeqBackwards,
    SeqRepeat,
    SeqJump,
    SeqRestart,
    GoalCount,
    NanGoal,
    GoalsChange,
    Still,
    TrackingLost,
    IntentNan,
    IntentBest,
    IntentConfidence,
    IntentPlan,
    IntentVersion,
    IntentSum,
    CommandNan,
    CommandHuge,
    CommandAlpha,
    CommandFast,
}

/// Every case with its name on the command line and what it sends.
pub const CASES: [(Case, &str, &str); 26] = [
    (
        Case::NanPosition,
        "nan-position",
        "HandPose with a NaN position (same seq as the good pose after it)",
    ),
    (
        Case::InfPosition,
        "inf-position",
        "HandPose with an infinite position",
    ),
    (
        Case::HugePosition,
        "huge-position",
        "HandPose 1000 km away (|component| > 100 m)",
    ),
    (
        Case::BadQuaternion,
        "bad-quaternion",
        "HandPose whose orientation is not a unit quaternion",
    ),
    (
        Case::StampFuture,
        "stamp-future",
        "HandPose stamped 10 s in the future",
    ),
    (
        Case::StampPast,
        "stamp-past",
        "HandPose stamped 10 s in the past",
    ),
    (Case::StampZero, "stamp-zero", "HandPose with stamp 0"),
    (
        Case::SeqBackwards,
        "seq-backwards",
        "a pose sent 5 periods ago, again (seq and stamp older)",
    ),
    (
        Case::SeqRepeat,
        "seq-repeat",
        "the pose just sent, again (duplicate seq)",
    ),
    (
        Case::SeqJump,
        "seq-jump",
        "seq jumps by 5 (4 poses look lost)",
    ),
    (
        Case::SeqRestart,
        "seq-restart",
        "the device restarts: seq from 0 again, stamps newer",
    ),
    (
        Case::GoalCount,
        "goal-count",
        "GoalSet with count MAX_GOALS + 1",
    ),
    (
        Case::NanGoal,
        "nan-goal",
        "GoalSet with a NaN goal position",
    ),
    (
        Case::GoalsChange,
        "goals-change",
        "a new, valid goal set mid-trajectory (2 and 3 goals alternating)",
    ),
    (
        Case::Still,
        "still",
        "the hand rests (zero motion) every other N poses",
    ),
    (
        Case::TrackingLost,
        "tracking-lost",
        "HandPose flagged tracking lost (position frozen): the arm must hold",
    ),
    (
        Case::IntentNan,
        "intent-nan",
        "rogue Intent with NaN probabilities on PREFIX/intent",
    ),
    (
        Case::IntentBest,
        "intent-best",
        "rogue Intent whose best index is not below count",
    ),
    (
        Case::IntentConfidence,
        "intent-confidence",
        "rogue Intent with confidence 1.5",
    ),
    (
        Case::IntentPlan,
        "intent-plan",
        "rogue Intent with a NaN planned velocity",
    ),
    (
        Case::IntentVersion,
        "intent-version",
        "rogue, otherwise valid Intent computed on an unknown goal set",
    ),
    (
        Case::IntentSum,
        "intent-sum",
        "rogue Intent whose probabilities sum to 1.8",
    ),
    (
        Case::CommandNan,
        "command-nan",
        "rogue Command with a NaN velocity on PREFIX/command",
    ),
    (
        Case::CommandHuge,
        "command-huge",
        "rogue Command at 1e6 m/s",
    ),
    (
        Case::CommandAlpha,
        "command-alpha",
        "rogue Command with alpha 1.5",
    ),
    (
        Case::CommandFast,
        "command-fast",
        "rogue Command at 5 m/s: plausible, but above the speed limit",
    ),
];

impl Case {
    pub fn name(self) -> &'static str {
        CASES.iter().find(|c| c.0 == self).map_or("?", |c| c.1)
    }

    /// The case named `name`; the error lists the valid names.
    pub fn parse(name: &str) -> anyhow::Result<Case> {
        match CASES.iter().find(|c| c.1 == name) {
            Some(c) => Ok(c.0),
            None => {
                let names: Vec<&str> = CASES.iter().map(|c| c.1).collect();
                bail!("unknown case {name:?}; the cases are {}", names.join(", "))
            }
        }
    }

    fn writes_intents(self) -> bool {
        self.name().starts_with("intent-")
    }

    fn writes_commands(self) -> bool {
        self.name().starts_with("command-")
    }
}

/// Hand speed of the approach, m/s.
pub const SPEED: f64 = 0.15;
const GOALS_A: [[f64; 3]; 2] = [[0.3, 0.1, 0.0], [0.3, -0.1, 0.0]];
const GOALS_B: [[f64; 3]; 3] = [[-0.3, 0.1, 0.0], [0.3, 0.1, 0.05], [0.0, 0.3, 0.0]];

/// The message schedule of one run: tick `i` is one pose period.
#[derive(Debug, Clone)]
pub struct Injector {
    case: Case,
    every: u64,
    period_ns: u64,
    tick: u64,
    seq: u64,
    position: [f64; 3],
    goals: GoalSet,
    use_b: bool,
    history: Vec<HandPose>,
    clean_from: u64,
    pub last_bad_seq: Option<u64>,
}

fn goal_set(version: u64, b: bool) -> GoalSet {
    let mut set = if b {
        GoalSet::from_positions(version, &GOALS_B)
    } else {
        GoalSet::from_positions(version, &GOALS_A)
    }
    .unwrap_or_default();
    if b {
        for (i, id) in set.ids.iter_mut().enumerate().take(GOALS_B.len()) {
            *id = 10 + i as u32;
        }
    }
    set
}

impl Injector {
    /// `every`: one bad message (or fault) per this many poses; `version`: of the first set.
    pub fn new(case: Case, rate_hz: f64, every: u64, version: u64) -> Self {
        Self {
            case,
            every: every.max(1),
            period_ns: (1e9 / rate_hz) as u64,
            tick: 0,
            seq: 0,
            position: [0.0; 3],
            goals: goal_set(version, false),
            use_b: false,
            history: Vec::with_capacity(8),
            clean_from: u64::MAX,
            last_bad_seq: None,
        }
    }

    /// No faults from tick `tick` on: the clean tail shows the receivers recovered.
    pub fn clean_from(mut self, tick: u64) -> Self {
        self.clean_from = tick;
        self
    }

    /// The goal set to send before the stream.
    pub fn initial_goals(&self) -> GoalSet {
        self.goals
    }

    /// The messages of the next tick at `now_ns`, in sending order, each with `true` when
    /// it is bad (or, for the accepted cases, the fault itself).
    pub fn next(&mut self, now_ns: u64, out: &mut Vec<(Msg, bool)>) {
        out.clear();
        let i = self.tick;
        self.tick += 1;
        let faulty = (i + 1).is_multiple_of(self.every) && i < self.clean_from;
        let moving = self.case != Case::Still || (i / self.every).is_multiple_of(2);
        if i > 0 && moving {
            let step = SPEED * self.period_ns as f64 * 1e-9;
            let target = GOALS_A[0];
            let d: Vec<f64> = (0..3).map(|k| target[k] - self.position[k]).collect();
            let n = d.iter().map(|v| v * v).sum::<f64>().sqrt();
            if n > step {
                for (k, dk) in d.iter().enumerate() {
                    self.position[k] += step * dk / n;
                }
            }
        }
        if i > 0 {
            self.seq += 1;
        }
        if faulty {
            match self.case {
                Case::SeqJump => self.seq += 4,
                Case::SeqRestart => self.seq = 0,
                _ => {}
            }
        }
        let mut pose = HandPose {
            seq: self.seq,
            stamp_ns: now_ns,
            position: self.position,
            ..HandPose::default()
        };
        if faulty && self.case == Case::TrackingLost {
            pose.flags = ipc_types::hand_pose_flags::TRACKING_LOST;
            if let Some(last) = self.history.last() {
                pose.position = last.position;
            }
        }
        if faulty {
            self.bad_before(pose, now_ns, out);
        }
        out.push((Msg::Pose(pose), faulty && self.fault_is_the_pose()));
        if faulty {
            self.bad_after(pose, now_ns, out);
            self.last_bad_seq = Some(pose.seq);
        }
        if self.history.len() == 8 {
            self.history.remove(0);
        }
        self.history.push(pose);
    }

    fn fault_is_the_pose(&self) -> bool {
        matches!(
            self.case,
            Case::SeqJump | Case::SeqRestart | Case::Still | Case::TrackingLost
        )
    }

    fn bad_before(&mut self, pose: HandPose, now_ns: u64, out: &mut Vec<(Msg, bool)>) {
        let mut bad = pose;
        match self.case {
            Case::NanPosition => bad.position[1] = f64::NAN,
            Case::InfPosition => bad.position[0] = f64::INFINITY,
            Case::HugePosition => bad.position = [1e6, 0.0, 0.0],
            Case::BadQuaternion => bad.orientation = [0.5, 0.5, 0.5, 0.9],
            Case::StampFuture => bad.stamp_ns = now_ns + 10_000_000_000,
            Case::StampPast => bad.stamp_ns = now_ns.saturating_sub(10_000_000_000).max(1),
            Case::StampZero => bad.stamp_ns = 0,
            Case::GoalCount => {
                let mut set = self.goals;
                set.version += 1;
                set.count = MAX_GOALS as u32 + 1;
                out.push((Msg::Goals(set), true));
                return;
            }
            Case::NanGoal => {
                let mut set = self.goals;
                set.version += 1;
                set.positions[0][0] = f64::NAN;
                out.push((Msg::Goals(set), true));
                return;
            }
            Case::GoalsChange => {
                self.use_b = !self.use_b;
                self.goals = goal_set(self.goals.version + 1, self.use_b);
                out.push((Msg::Goals(self.goals), true));
                return;
            }
            _ => return,
        }
        out.push((Msg::Pose(bad), true));
    }

    fn bad_after(&mut self, pose: HandPose, now_ns: u64, out: &mut Vec<(Msg, bool)>) {
        let intent = || {
            let mut i = Intent {
                seq: pose.seq,
                stamp_ns: pose.stamp_ns,
                sent_ns: now_ns,
                goal_set_version: self.goals.version,
                count: self.goals.count,
                best: 0,
                confidence: 0.9,
                planned_velocity: [0.1, 0.0, 0.0],
                ..Intent::default()
            };
            i.probabilities[0] = 0.95;
            i.probabilities[1] = 0.05;
            i
        };
        let command = || Command {
            seq: pose.seq,
            stamp_ns: pose.stamp_ns,
            sent_ns: now_ns,
            velocity: [0.1, 0.0, 0.0],
            user_velocity: [0.1, 0.0, 0.0],
            alpha: 0.0,
            ..Command::default()
        };
        let msg = match self.case {
            Case::SeqBackwards => match self.history.len().checked_sub(5) {
                Some(k) => Msg::Pose(self.history[k]),
                None => return,
            },
            Case::SeqRepeat => Msg::Pose(pose),
            Case::IntentNan => {
                let mut i = intent();
                i.probabilities[0] = f64::NAN;
                Msg::Intent(i)
            }
            Case::IntentBest => Msg::Intent(Intent {
                best: self.goals.count + 3,
                ..intent()
            }),
            Case::IntentConfidence => Msg::Intent(Intent {
                confidence: 1.5,
                ..intent()
            }),
            Case::IntentPlan => Msg::Intent(Intent {
                planned_velocity: [f64::NAN, 0.0, 0.0],
                ..intent()
            }),
            Case::IntentSum => {
                let mut i = intent();
                i.probabilities[1] = 0.85;
                Msg::Intent(i)
            }
            Case::IntentVersion => Msg::Intent(Intent {
                goal_set_version: self.goals.version.wrapping_add(1000),
                ..intent()
            }),
            Case::CommandNan => Msg::Command(Command {
                velocity: [f64::NAN, 0.0, 0.0],
                ..command()
            }),
            Case::CommandHuge => Msg::Command(Command {
                velocity: [1e6, 0.0, 0.0],
                ..command()
            }),
            Case::CommandAlpha => Msg::Command(Command {
                alpha: 1.5,
                ..command()
            }),
            Case::CommandFast => Msg::Command(Command {
                velocity: [5.0, 0.0, 0.0],
                ..command()
            }),
            _ => return,
        };
        out.push((msg, true));
    }
}

/// How one injection run went (printed as JSON by `inject`).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct InjectSummary {
    pub case: String,
    pub prefix: String,
    /// Messages sent per topic.
    pub poses: u64,
    pub goal_sets: u64,
    pub intents: u64,
    pub commands: u64,
    /// Bad messages (or faults) among them.
    pub bad: u64,
    /// seq of the last pose at which a bad message was sent.
    pub last_bad_seq: Option<u64>,
    pub last_seq: Option<u64>,
}

/// Options of one run.
#[derive(Debug, Clone)]
pub struct InjectOptions {
    pub prefix: String,
    pub case: Case,
    pub rate_hz: f64,
    pub duration_s: f64,
    pub every: u64,
    /// Wait this long for a whole pipeline to be listening (0: do not wait), s.
    pub wait_s: f64,
    pub queue_depth: usize,
}

/// The injector as a source on the pipeline's runner: the runner waits for the pipeline's
/// readers, keeps the clock and sends, so the injector is one more device to the services.
struct InjectSource {
    inj: Injector,
    period_ns: u64,
    ticks: u64,
    wait_s: f64,
    /// Output indices of the rogue intent and command writers, where the case has them.
    intents: Option<usize>,
    commands: Option<usize>,
    batch: Vec<(Msg, bool)>,
    summary: InjectSummary,
}

const POSES: usize = 0;
const GOALS: usize = 1;

impl InjectSource {
    fn new(opts: &InjectOptions) -> Self {
        let ticks = (opts.duration_s * opts.rate_hz).round().max(1.0) as u64;
        let intents = opts.case.writes_intents().then_some(2);
        let commands = opts
            .case
            .writes_commands()
            .then_some(2 + usize::from(intents.is_some()));
        Self {
            inj: Injector::new(opts.case, opts.rate_hz, opts.every, monotonic_ns())
                .clean_from(ticks - ticks / 5),
            period_ns: (1e9 / opts.rate_hz) as u64,
            ticks,
            wait_s: opts.wait_s,
            intents,
            commands,
            batch: Vec::with_capacity(4),
            summary: InjectSummary {
                case: opts.case.name().into(),
                prefix: opts.prefix.clone(),
                ..InjectSummary::default()
            },
        }
    }
}

impl Stage for InjectSource {
    fn role(&self) -> &'static str {
        "inject"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        Vec::new()
    }

    fn outputs(&self) -> Vec<OutputSpec> {
        let mut out = vec![
            OutputSpec::main(Topic::HandPose),
            OutputSpec::side(Topic::Goals),
        ];
        if self.intents.is_some() {
            out.push(OutputSpec::side(Topic::Intent));
        }
        if self.commands.is_some() {
            out.push(OutputSpec::side(Topic::Command));
        }
        out
    }

    fn start(&mut self, ctx: &mut Ctx) -> Result<(), StageError> {
        ctx.send(GOALS, Msg::Goals(self.inj.initial_goals()));
        self.summary.goal_sets += 1;
        Ok(())
    }

    fn on_message(&mut self, _: usize, _: &Msg, _: &mut Ctx) -> Result<(), StageError> {
        Ok(())
    }

    /// Never asked: a source runs on its clock.
    fn wait_for(&self, _now_ns: u64) -> WaitFor {
        WaitFor {
            input: None,
            until_ns: None,
        }
    }
}

impl Source for InjectSource {
    fn period_ns(&self) -> u64 {
        self.period_ns
    }

    fn await_readers(&self) -> Option<AwaitReaders> {
        pipeline_readers(self.wait_s)
    }

    fn tick(&mut self, n: u64, ctx: &mut Ctx) -> Result<bool, StageError> {
        if n >= self.ticks {
            return Ok(false);
        }
        let mut batch = std::mem::take(&mut self.batch);
        self.inj.next(ctx.now_ns, &mut batch);
        let s = &mut self.summary;
        for &(msg, bad) in &batch {
            match msg {
                Msg::Pose(p) => {
                    ctx.send(POSES, msg);
                    s.poses += 1;
                    if !bad {
                        s.last_seq = Some(p.seq);
                    }
                }
                Msg::Goals(_) => {
                    ctx.send(GOALS, msg);
                    s.goal_sets += 1;
                }
                Msg::Intent(_) => {
                    if let Some(o) = self.intents {
                        ctx.send(o, msg);
                        s.intents += 1;
                    }
                }
                Msg::Command(_) => {
                    if let Some(o) = self.commands {
                        ctx.send(o, msg);
                        s.commands += 1;
                    }
                }
                // The injector writes no robot state and no obstacles.
                Msg::State(_) | Msg::Joints(_) | Msg::Obstacles(_) => {}
            }
            s.bad += u64::from(bad);
        }
        self.batch = batch;
        // Late joiners get the goal set (history 1) as soon as they connect.
        ctx.refresh(GOALS);
        Ok(n + 1 < self.ticks)
    }
}

/// Publishes the schedule of `opts.case` for `opts.duration_s` (or until a termination
/// signal) on the pipeline's runner and transport; the last fifth of the run is clean. With
/// `opts.wait_s` > 0 it first waits for infer, blend and actuate to be listening.
pub fn run(opts: &InjectOptions, stop: &StopToken) -> anyhow::Result<InjectSummary> {
    let mut source = InjectSource::new(opts);
    let mut transport = IceoryxTransport::open(&opts.prefix, "inject", opts.queue_depth)?;
    let run_opts = RunOptions::on_events(WaitConfig::default(), source.period_ns, "event");
    run_source(&mut transport, &mut source, &run_opts, stop).map_err(|e| match e {
        RunError::NotReady { .. } => anyhow::anyhow!(
            "{e}: no pipeline is listening on {}; start infer, blend and actuate first or pass --wait 0",
            opts.prefix
        ),
        e => e.into(),
    })?;
    let mut summary = source.summary;
    summary.last_bad_seq = source.inj.last_bad_seq;
    // Keep the ports a moment so the readers take the last messages.
    std::thread::sleep(Duration::from_millis(200));
    drop(transport);
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ipc_types::{Limits, SeqTracker, SeqVerdict};

    const NOW: u64 = 100_000_000_000;
    const P: u64 = 5_000_000;

    fn schedule(case: Case, ticks: u64) -> Vec<(u64, Msg, bool)> {
        let mut inj = Injector::new(case, 200.0, 10, 7);
        let mut out = Vec::new();
        let mut all = Vec::new();
        for t in 0..ticks {
            inj.next(NOW + t * P, &mut out);
            all.extend(out.drain(..).map(|(m, b)| (t, m, b)));
        }
        all
    }

    #[test]
    fn names_parse_back_and_are_unique() {
        for (c, name, _) in CASES {
            assert_eq!(Case::parse(name).unwrap(), c);
            assert_eq!(c.name(), name);
        }
        let e = Case::parse("nan").unwrap_err().to_string();
        assert!(
            e.contains("nan-position") && e.contains("command-fast"),
            "{e}"
        );
    }

    #[test]
    fn the_good_stream_is_valid_and_each_bad_message_fails_as_intended() {
        let l = Limits::default();
        for (case, name, _) in CASES {
            let all = schedule(case, 40);
            let bad: Vec<_> = all.iter().filter(|m| m.2).collect();
            assert_eq!(bad.len(), 4, "{name}: one fault per 10 poses");
            let mut seq = SeqTracker::new();
            let mut poses = 0;
            for (t, m, is_bad) in all.iter().cloned() {
                let now = NOW + t * P;
                let valid = match &m {
                    Msg::Pose(p) => {
                        let ok = p.validate(now, &l).is_ok()
                            && seq.observe_stamped(p.seq, p.stamp_ns).accepted();
                        poses += usize::from(ok);
                        ok
                    }
                    Msg::Goals(g) => g.validate(&l).is_ok(),
                    Msg::Intent(i) => i.validate(now, &l).is_ok() && case != Case::IntentVersion,
                    Msg::Command(c) => {
                        c.validate(now, &l).is_ok()
                            && shared_intent::services::actuate::over_speed_limit(c, 0.5).is_none()
                    }
                    Msg::State(_) | Msg::Joints(_) | Msg::Obstacles(_) => {
                        unreachable!("the injector writes no robot state and no obstacles")
                    }
                };
                let accepted_fault = matches!(
                    case,
                    Case::SeqJump
                        | Case::SeqRestart
                        | Case::Still
                        | Case::GoalsChange
                        | Case::TrackingLost
                );
                assert_eq!(valid, !is_bad || accepted_fault, "{name} tick {t}: {m:?}");
            }
            assert_eq!(poses, 40, "{name}: every tick has one usable pose");
        }
    }

    #[test]
    fn faults_that_are_accepted_look_as_intended() {
        let mut seq = SeqTracker::new();
        let verdicts: Vec<SeqVerdict> = schedule(Case::SeqJump, 20)
            .iter()
            .filter_map(|(_, m, _)| match m {
                Msg::Pose(p) => Some(seq.observe_stamped(p.seq, p.stamp_ns)),
                _ => None,
            })
            .collect();
        assert_eq!(verdicts[9], SeqVerdict::Gap { missing: 4 });
        let mut seq = SeqTracker::new();
        for (_, m, _) in schedule(Case::SeqRestart, 20) {
            if let Msg::Pose(p) = m {
                seq.observe_stamped(p.seq, p.stamp_ns);
            }
        }
        assert_eq!(seq.restarts, 2);
        // At rest: the position repeats exactly while resting, and moves otherwise.
        let pos: Vec<[f64; 3]> = schedule(Case::Still, 30)
            .iter()
            .filter_map(|(_, m, _)| match m {
                Msg::Pose(p) => Some(p.position),
                _ => None,
            })
            .collect();
        assert_ne!(pos[5], pos[6]);
        assert_eq!(pos[15], pos[16]);
        assert_ne!(pos[25], pos[26]);
        let versions: Vec<(u64, u32)> = schedule(Case::GoalsChange, 20)
            .iter()
            .filter_map(|(_, m, _)| match m {
                Msg::Goals(g) => Some((g.version, g.count)),
                _ => None,
            })
            .collect();
        assert_eq!(versions, vec![(8, 3), (9, 2)]);
        let mut inj = Injector::new(Case::NanPosition, 200.0, 10, 1).clean_from(25);
        let mut out = Vec::new();
        let mut bad_ticks = Vec::new();
        for t in 0..50 {
            inj.next(NOW + t * P, &mut out);
            if out.iter().any(|m| m.1) {
                bad_ticks.push(t);
            }
        }
        assert_eq!(bad_ticks, vec![9, 19]);
        assert_eq!(inj.last_bad_seq, Some(19));
    }
}
