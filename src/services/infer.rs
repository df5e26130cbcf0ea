//! The `infer` stage: hand poses (and the goal set) in, one [`Intent`] per pose out. On
//! overrun it observes every queued pose but infers only on the newest. With
//! `infer.plan_from = "robot"` it also reads the actuator's robot state (a side input, taken
//! before the poses of the same round) and plans from the robot. The obstacles on
//! `PREFIX/obstacles` (a side input) replace the config's as they arrive. With
//! `infer.adapt` every observation also goes to the adaptation worker
//! ([`super::adaptation`]), and a model it accepted is swapped in before the next step.

use ipc_types::{hand_pose_flags, intent_flags, IssueKind, Topic};

use super::config::PipelineConfig;
use super::goal_input::GoalInput;
use super::infer_step::InferStep;
use super::obstacle_input::ObstacleInput;
use crate::runtime::{Ctx, InputSpec, Msg, OutputSpec, Since, Stage, StageError, WaitFor};

const GOALS: usize = 0;
const OBSTACLES: usize = 1;
/// The robot state's input, when planning from the robot; the poses come after it, so a
/// round's poses see the newest state.
const ROBOT: usize = 2;

/// The inference stage around its pure step.
pub struct InferStage {
    step: InferStep,
    figures: InferFigures,
    goals: GoalInput,
    obstacles: ObstacleInput,
    budgets: super::config::Budgets,
    prefix: String,
    newest: Option<ipc_types::HandPose>,
    observed: u64,
    /// Index of the pose input (after the robot state's, when there is one).
    poses: usize,
    /// Online adaptation, when `infer.adapt`.
    adaptation: Option<super::adaptation::AdaptationWorker>,
}

/// infer's own figures in its report ([`crate::runtime::report::ServiceReport::figures`]).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct InferFigures {
    /// Poses observed but not inferred on (overrun: skipped to the newest).
    pub skipped: u64,
    /// Online adaptation, when on: the model's lineage and the refits.
    pub adaptation: Option<super::adaptation::AdaptationReport>,
}

impl InferStage {
    /// The stage as configured: the model (`infer.model`, else the embedded default), the
    /// predictor with its buffers, the window.
    pub fn from_config(cfg: &PipelineConfig) -> anyhow::Result<Self> {
        use anyhow::Context;
        let model = match &cfg.infer.model {
            Some(p) => crate::behavior::Model::load(p)
                .with_context(|| format!("loading the model {}", p.display()))?,
            None => super::defaults::model()?,
        };
        let gmr = std::sync::Arc::new(model.gmr().clone());
        let prior = gmr.clone();
        let built = super::predictor::build(&cfg.infer, gmr.clone())?;
        let obstacles = cfg.obstacles.build().context("obstacles")?;
        let mut step =
            InferStep::new(built, gmr, cfg.assist, cfg.period_ns()).with_obstacles(obstacles);
        if cfg.infer.plan_from == super::config::PlanFrom::Robot {
            step = step.plan_from_robot(
                cfg.actuate.start,
                cfg.actuate.command_timeout_ms * 1_000_000,
            );
        }
        let mut stage = Self::new(cfg, step);
        if cfg.infer.adapt {
            stage.adaptation = Some(
                super::adaptation::AdaptationWorker::start(
                    &cfg.infer,
                    prior,
                    cfg.budgets.inference,
                )
                .context("infer.adapt")?,
            );
        }
        Ok(stage)
    }

    pub fn new(cfg: &PipelineConfig, step: InferStep) -> Self {
        Self {
            poses: if step.uses_robot() { ROBOT + 1 } else { ROBOT },
            figures: InferFigures::default(),
            step,
            goals: GoalInput::new(),
            obstacles: ObstacleInput::new(cfg.obstacles.margin),
            budgets: cfg.budgets,
            prefix: cfg.prefix.clone(),
            newest: None,
            observed: 0,
            adaptation: None,
        }
    }
}

impl Stage for InferStage {
    fn role(&self) -> &'static str {
        "infer"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        let mut inputs = vec![
            InputSpec::side(Topic::Goals),
            InputSpec::side(Topic::Obstacles),
        ];
        if self.step.uses_robot() {
            inputs.push(InputSpec::side(Topic::RobotState));
        }
        inputs.push(InputSpec::main(Topic::HandPose).with_latency(
            "pose_to_infer",
            Since::Capture,
            self.budgets.pose_to_infer,
        ));
        inputs
    }

    fn outputs(&self) -> Vec<OutputSpec> {
        vec![OutputSpec::main(Topic::Intent)]
    }

    fn on_message(&mut self, input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError> {
        match (input, msg) {
            (GOALS, Msg::Goals(set)) if self.goals.accept(set, &mut self.step, ctx) => {
                if let Some(a) = self.adaptation.as_mut() {
                    a.set_goals(set.valid_positions());
                }
            }
            (OBSTACLES, Msg::Obstacles(set)) => {
                if let Some(o) = self.obstacles.accept(set, ctx) {
                    self.step.set_obstacles(o);
                }
            }
            (_, Msg::State(state)) => self.step.on_robot_state(state),
            (i, Msg::Pose(pose)) if i == self.poses => {
                if pose.flags & hand_pose_flags::TRACKING_LOST != 0 {
                    // A stale position says nothing about the intent; blend holds the arm.
                    let detail = format_args!("seq {}", pose.seq);
                    ctx.note(IssueKind::TrackingLost, "HandPose", &detail);
                    self.step.tracking_lost();
                    return Ok(());
                }
                self.step.observe(pose);
                if let (Some(a), Some(o)) =
                    (self.adaptation.as_mut(), self.step.latest_observation())
                {
                    a.observe(o.time, o.position, o.velocity);
                }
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
        // A step that overlaps a refit is also recorded on its own (see `adaptation`).
        let started = self
            .adaptation
            .as_ref()
            .map(|a| (crate::runtime::clock::monotonic_ns(), a.refitting()));
        if let Some(swap) = self.adaptation.as_mut().and_then(|a| a.take_model()) {
            self.step.replace_model(
                swap.built.predictor,
                swap.gmr,
                swap.version,
                swap.approaches,
            );
        }
        let intent = self.step.infer(&pose, self.observed > 1);
        if intent.flags & intent_flags::NO_GOALS != 0 {
            let detail = format_args!(
                "seq {}: no goal set on {}/goals yet; intents carry NO_GOALS",
                pose.seq, self.prefix
            );
            ctx.note(IssueKind::NoGoalSet, "HandPose", &detail);
        }
        ctx.send(0, Msg::Intent(intent));
        if let (Some(a), Some((t0, refit_at_start))) = (self.adaptation.as_mut(), started) {
            if refit_at_start || a.refitting() {
                let ns = crate::runtime::clock::monotonic_ns().saturating_sub(t0);
                a.record_during_refit(ns);
            }
        }
        self.figures.skipped += self.observed - 1;
        self.observed = 0;
        Ok(true)
    }

    fn compute_latency(&self) -> Option<(&'static str, super::config::Budget)> {
        Some(("inference", self.budgets.inference))
    }

    fn wait_for(&self, _now_ns: u64) -> WaitFor {
        WaitFor::input(self.poses)
    }

    fn finish(
        &mut self,
        report: &mut crate::runtime::report::ServiceReport,
    ) -> Result<(), StageError> {
        if let Some(a) = self.adaptation.as_mut() {
            self.figures.adaptation = Some(a.finish());
        }
        report.set_figures(&self.figures)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::stage::StepHarness;
    use ipc_types::{GoalSet, HandPose};
    use std::sync::Arc;

    /// Planning from the hand, the poses are the second input.
    const POSES: usize = ROBOT;

    fn stage() -> InferStage {
        let cfg = PipelineConfig::default();
        let gmr = Arc::new(super::super::defaults::model().unwrap().gmr().clone());
        let built = super::super::predictor::build(&cfg.infer, gmr.clone()).unwrap();
        let step = InferStep::new(built, gmr, cfg.assist, cfg.period_ns());
        InferStage::new(&cfg, step)
    }

    fn pose(seq: u64) -> Msg {
        Msg::Pose(HandPose {
            seq,
            stamp_ns: 1_000_000_000 + seq * 20_000_000,
            position: [0.01 * seq as f64, 0.0, 0.1],
            ..HandPose::default()
        })
    }

    fn intents(h: &StepHarness) -> Vec<ipc_types::Intent> {
        h.sent
            .iter()
            .filter_map(|(_, m)| match m {
                Msg::Intent(i) => Some(*i),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn without_a_goal_set_intents_say_so_and_it_is_noted() {
        let (mut s, mut h) = (stage(), StepHarness::new("infer"));
        h.at(0, |c| s.on_message(POSES, &pose(0), c)).unwrap();
        assert!(h.at(0, |c| s.process(c)).unwrap());
        let i = intents(&h);
        assert_eq!(i.len(), 1);
        assert_ne!(i[0].flags & intent_flags::NO_GOALS, 0);
        assert_eq!(h.noted(IssueKind::NoGoalSet), 1);
    }

    #[test]
    fn an_obstacle_set_from_the_topic_bends_the_plan_and_a_repeat_changes_nothing() {
        let goals = GoalSet::from_positions(1, &[[0.4, 0.0, 0.1], [-0.2, 0.3, 0.1]]).unwrap();
        let run = |set: Option<ipc_types::ObstacleSet>| {
            let (mut s, mut h) = (stage(), StepHarness::new("infer"));
            h.at(0, |c| s.on_message(GOALS, &Msg::Goals(goals), c))
                .unwrap();
            if let Some(set) = set {
                for _ in 0..2 {
                    h.at(0, |c| s.on_message(OBSTACLES, &Msg::Obstacles(set), c))
                        .unwrap();
                }
            }
            for seq in 0..10 {
                h.at(0, |c| s.on_message(POSES, &pose(seq), c)).unwrap();
                assert!(h.at(0, |c| s.process(c)).unwrap());
            }
            (
                intents(&h).pop().unwrap(),
                h.noted(IssueKind::ObstaclesChanged),
            )
        };
        // The hand moves along +x at y = 0 towards goal 0; a ball stands just ahead of it.
        let ball = ipc_types::ObstacleSet::from_spheres(4, &[([0.14, 0.0, 0.1], 0.03)]).unwrap();
        let (free, none_noted) = run(None);
        let (round, noted) = run(Some(ball));
        assert_eq!(
            (none_noted, noted),
            (0, 1),
            "one change noted, the repeat not"
        );
        let (a, b) = (free.planned_velocity, round.planned_velocity);
        let moved = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
        assert!(moved > 1e-3, "the plan ignored the ball: {a:?} vs {b:?}");
    }

    #[test]
    fn on_overrun_every_pose_is_observed_and_the_newest_inferred() {
        let mut s = stage();
        let mut h = StepHarness::of(&s);
        let set = GoalSet::from_positions(1, &[[0.2, 0.0, 0.1], [-0.2, 0.0, 0.1]]).unwrap();
        h.at(0, |c| s.on_message(GOALS, &Msg::Goals(set), c))
            .unwrap();
        for seq in 0..3 {
            h.at(0, |c| s.on_message(POSES, &pose(seq), c)).unwrap();
        }
        assert!(h.at(0, |c| s.process(c)).unwrap());
        assert!(
            !h.at(0, |c| s.process(c)).unwrap(),
            "nothing new, nothing inferred"
        );
        let i = intents(&h);
        assert_eq!(i.len(), 1);
        assert_eq!(i[0].seq, 2);
        assert_ne!(i[0].flags & intent_flags::SKIPPED_POSES, 0);
        assert_eq!((h.report.sent, s.figures.skipped), (1, 2));
    }

    #[test]
    fn planning_from_the_robot_observes_and_plans_where_the_robot_is() {
        let cfg = PipelineConfig::default();
        let gmr = Arc::new(super::super::defaults::model().unwrap().gmr().clone());
        let built = super::super::predictor::build(&cfg.infer, gmr.clone()).unwrap();
        let step = InferStep::new(built, gmr.clone(), cfg.assist, cfg.period_ns())
            .plan_from_robot([0.0, -0.4, 0.1], 100_000_000);
        let mut s = InferStage::new(&cfg, step);
        let inputs = s.inputs();
        assert_eq!(inputs.len(), 4);
        assert_eq!(inputs[OBSTACLES].topic, Topic::Obstacles);
        assert_eq!(inputs[ROBOT].topic, Topic::RobotState);
        assert_eq!(inputs[ROBOT + 1].topic, Topic::HandPose);
        let mut h = StepHarness::new("infer");
        let goals = [[0.2, 0.0, 0.1], [-0.2, 0.0, 0.1]];
        let set = GoalSet::from_positions(1, &goals).unwrap();
        h.at(0, |c| s.on_message(GOALS, &Msg::Goals(set), c))
            .unwrap();
        // The robot stands 0.15 m beside the hand (the assistance moved it), still.
        let robot = [0.15, -0.3, 0.1];
        let state = Msg::State(ipc_types::RobotState {
            seq: 0,
            stamp_ns: 1_000_000_000,
            position: robot,
            velocity: [0.0; 3],
        });
        h.at(0, |c| s.on_message(ROBOT, &state, c)).unwrap();
        for seq in 0..5 {
            h.at(0, |c| s.on_message(ROBOT + 1, &pose(seq), c)).unwrap();
            assert!(h.at(0, |c| s.process(c)).unwrap());
        }
        let last = intents(&h).pop().unwrap();
        let best = last.best as usize;
        assert!(best < 2, "{last:?}");
        let from_robot = crate::assist::plan(
            &gmr,
            glam::DVec3::from_array(robot),
            glam::DVec3::from_array(goals[best]),
            &cfg.assist,
        );
        assert_eq!(last.planned_velocity, from_robot.to_array());
        let hand = match pose(4) {
            Msg::Pose(p) => p.position,
            _ => unreachable!(),
        };
        let from_hand = crate::assist::plan(
            &gmr,
            glam::DVec3::from_array(hand),
            glam::DVec3::from_array(goals[best]),
            &cfg.assist,
        );
        assert_ne!(last.planned_velocity, from_hand.to_array());
    }
}
