//! The `publish` stage: the goal set once (history 1), then one [`HandPose`] per period
//! from a [`PoseSource`], stamped with CLOCK_MONOTONIC just before it is sent. A source that
//! looks at the robot (the study's operator in the loop) gets the actuator's robot state as
//! a side input, taken just before each tick: the feedback path of a closed loop.

use ipc_types::{GoalSet, HandPose, Topic};

use super::config::PipelineConfig;
use super::source::PoseSource;
use crate::runtime::clock::monotonic_ns;
use crate::runtime::{
    AwaitReaders, Ctx, InputSpec, Msg, OutputSpec, Source, Stage, StageError, WaitFor,
};

const OUT_GOALS: usize = 0;
const OUT_POSES: usize = 1;

/// The source stage: a [`PoseSource`] ticked at the pipeline rate.
pub struct PublishStage<'a> {
    source: &'a mut dyn PoseSource,
    set: Option<GoalSet>,
    period_ns: u64,
    max_poses: u64,
    wait_for_readers_s: f64,
    source_knows_goals: bool,
}

impl<'a> PublishStage<'a> {
    pub fn new(cfg: &PipelineConfig, source: &'a mut dyn PoseSource) -> Self {
        Self {
            source,
            set: None,
            period_ns: cfg.period_ns(),
            max_poses: cfg.publish.poses,
            wait_for_readers_s: cfg.publish.wait_for_readers_s,
            source_knows_goals: false,
        }
    }
}

impl Stage for PublishStage<'_> {
    fn role(&self) -> &'static str {
        "publish"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        if self.source.wants_robot_state() {
            vec![InputSpec::side(Topic::RobotState)]
        } else {
            Vec::new()
        }
    }

    fn outputs(&self) -> Vec<OutputSpec> {
        vec![
            OutputSpec::side(Topic::Goals),
            OutputSpec::main(Topic::HandPose),
        ]
    }

    fn start(&mut self, ctx: &mut Ctx) -> Result<(), StageError> {
        let goals = self.source.goals();
        let Some(set) = GoalSet::from_positions(monotonic_ns(), goals) else {
            return Err(StageError::Refused(format!(
                "the scene has {} goals, at most {} are allowed",
                goals.len(),
                ipc_types::MAX_GOALS
            )));
        };
        set.validate(&ipc_types::Limits::default())
            .map_err(|e| StageError::Refused(e.to_string()))?;
        ctx.send(OUT_GOALS, Msg::Goals(set));
        self.set = Some(set);
        Ok(())
    }

    fn on_message(&mut self, _: usize, msg: &Msg, _: &mut Ctx) -> Result<(), StageError> {
        if let Msg::State(state) = msg {
            self.source.on_robot_state(state);
        }
        Ok(())
    }

    /// Never asked: a source runs on its clock ([`Source::tick`]).
    fn wait_for(&self, _now_ns: u64) -> WaitFor {
        WaitFor {
            input: None,
            until_ns: None,
        }
    }
}

/// What a source of hand poses waits for before its first pose: the pipeline's own readers
/// (infer and blend on hand_pose, blend on intent, actuate on command), at most `wait_s`
/// seconds; `None` for a `wait_s` of 0 (do not wait).
pub fn pipeline_readers(wait_s: f64) -> Option<AwaitReaders> {
    (wait_s > 0.0).then(|| AwaitReaders {
        readers: vec![
            (Topic::HandPose, 2),
            (Topic::Intent, 1),
            (Topic::Command, 1),
        ],
        timeout_ns: (wait_s * 1e9) as u64,
    })
}

impl Source for PublishStage<'_> {
    fn await_readers(&self) -> Option<AwaitReaders> {
        pipeline_readers(self.wait_for_readers_s)
    }

    fn period_ns(&self) -> u64 {
        self.period_ns
    }

    fn tick(&mut self, seq: u64, ctx: &mut Ctx) -> Result<bool, StageError> {
        if self.max_poses != 0 && seq >= self.max_poses {
            return Ok(false);
        }
        let Some(p) = self.source.next_pose() else {
            return Ok(false);
        };
        if seq == 0 {
            self.source_knows_goals = p.true_goal.is_some();
        }
        let pose = HandPose {
            seq,
            stamp_ns: monotonic_ns(),
            position: p.position,
            ..HandPose::default()
        };
        ctx.send(OUT_POSES, Msg::Pose(pose));
        // Late joiners get the goal set (history 1) as soon as they connect.
        ctx.refresh(OUT_GOALS);
        if let (true, Some(set)) = (self.source_knows_goals, &self.set) {
            let id = p.true_goal.map_or(ipc_types::NONE, |g| {
                set.ids[g as usize % ipc_types::MAX_GOALS]
            });
            ctx.report.note_goal(seq, id);
        }
        ctx.report.first_seq.get_or_insert(seq);
        ctx.report.last_seq = Some(seq);
        Ok(self.max_poses == 0 || seq + 1 < self.max_poses)
    }
}
