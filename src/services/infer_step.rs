//! The per-pose computation of the `infer` service, free of IPC so it can be tested and
//! proven allocation-free: pose → window → predictor → posterior → p_T → [`Intent`].
//!
//! With [`InferStep::plan_from_robot`] the observation's position and the start of p_T are
//! the robot's (from its published state) rather than the hand's, while the velocity stays
//! the hand's (the user's command u): once the assistance moves the robot away from where
//! the hand alone would have put it, the robot is what p_T = f̂(ξ − G*) must start from, and
//! the predictor asks whether u is what the behaviour would do *from there*.

use std::sync::Arc;

use glam::DVec3;
use ipc_types::{intent_flags, GoalSet, HandPose, Intent, MAX_GOALS, NONE};

use super::predictor::BuiltPredictor;
use crate::assist::{plan_around, AssistConfig, Obstacles};
use crate::behavior::Gmr;
use crate::intent::{GoalPredictor, Observation, Posterior, Window};
use crate::runtime::stamps::finite_difference_dt;
use crate::runtime::stamps::RobotFeedback;

/// A pause in the input longer than this starts a new approach: window and memory are reset.
pub const RESET_AFTER_NS: u64 = 1_000_000_000;

/// The state of inference between poses. Everything is allocated in [`InferStep::new`] and
/// [`InferStep::set_goals`]; [`InferStep::observe`] and [`InferStep::infer`] never allocate.
pub struct InferStep {
    predictor: Box<dyn GoalPredictor>,
    gmr: Arc<Gmr>,
    assist: AssistConfig,
    method_code: u32,
    period_ns: u64,
    window: Window,
    posterior: Posterior,
    goals: [DVec3; MAX_GOALS],
    goal_count: usize,
    goal_version: u64,
    has_goals: bool,
    origin_ns: Option<u64>,
    last: Option<(u64, u64, DVec3)>,
    at_rest: bool,
    /// Plan from the robot (its newest state), not the hand.
    robot: Option<RobotFeedback>,
    /// The position of the newest observation (hand or robot).
    observed_at: DVec3,
    /// What the plan goes around.
    obstacles: Obstacles,
}

impl InferStep {
    /// `built`: the predictor with its window length and wire code; `period_ns`: the nominal
    /// pose period (see [`finite_difference_dt`]).
    pub fn new(built: BuiltPredictor, gmr: Arc<Gmr>, assist: AssistConfig, period_ns: u64) -> Self {
        Self {
            predictor: built.predictor,
            gmr,
            assist,
            method_code: built.method_code,
            period_ns,
            window: Window::new(built.window),
            posterior: Posterior::default(),
            goals: [DVec3::ZERO; MAX_GOALS],
            goal_count: 0,
            goal_version: 0,
            has_goals: false,
            origin_ns: None,
            last: None,
            at_rest: false,
            robot: None,
            observed_at: DVec3::ZERO,
            obstacles: Obstacles::none(),
        }
    }

    /// Plans around `obstacles` (the modulation of `assist::Obstacles`), and scores the
    /// goals against that modulated field ([`GoalPredictor::set_obstacles`]).
    pub fn with_obstacles(mut self, obstacles: Obstacles) -> Self {
        self.set_obstacles(obstacles);
        self
    }

    /// Replaces the obstacles (a new set on `PREFIX/obstacles`); resets the predictor's
    /// memory, whose terms were computed on the old field.
    pub fn set_obstacles(&mut self, obstacles: Obstacles) {
        self.obstacles = obstacles;
        self.predictor.set_obstacles(&obstacles);
    }

    /// Places observations at the robot and plans from it: before the first state the robot
    /// is at `start`; states are moved on by their velocity for at most
    /// `max_extrapolation_ns` (see [`RobotFeedback`]).
    pub fn plan_from_robot(mut self, start: [f64; 3], max_extrapolation_ns: u64) -> Self {
        self.robot = Some(RobotFeedback::new(start, max_extrapolation_ns));
        self
    }

    /// Whether observations are placed at the robot.
    pub fn uses_robot(&self) -> bool {
        self.robot.is_some()
    }

    /// The actuator's newest (validated) state. Ignored when planning from the hand.
    #[inline]
    pub fn on_robot_state(&mut self, state: &ipc_types::RobotState) {
        if let Some(r) = self.robot.as_mut() {
            r.update(state);
        }
    }

    pub fn goal_version(&self) -> Option<u64> {
        self.has_goals.then_some(self.goal_version)
    }

    /// Installs a new (validated) goal set; resets the predictor's memory. May allocate.
    pub fn set_goals(&mut self, set: &GoalSet) {
        let positions = set.valid_positions();
        self.goal_count = positions.len();
        for (g, p) in self.goals.iter_mut().zip(positions) {
            *g = DVec3::from_array(*p);
        }
        self.goal_version = set.version;
        self.has_goals = true;
        self.predictor.set_goals(&self.goals[..self.goal_count]);
    }

    /// Pushes a (validated) pose into the window. Called for every pose, including those
    /// skipped on overrun, so the window stays complete.
    #[inline]
    pub fn observe(&mut self, pose: &HandPose) {
        let position = DVec3::from_array(pose.position);
        self.at_rest = self.last.is_some_and(|(_, _, prev)| prev == position);
        let velocity = match self.last {
            Some((seq, stamp, prev)) if pose.stamp_ns > stamp && pose.seq > seq => {
                let gap = pose.stamp_ns - stamp;
                if gap > RESET_AFTER_NS {
                    self.window.clear();
                    self.predictor.reset();
                    DVec3::ZERO
                } else {
                    (position - prev) / finite_difference_dt(gap, pose.seq - seq, self.period_ns)
                }
            }
            _ => DVec3::ZERO,
        };
        let origin = *self.origin_ns.get_or_insert(pose.stamp_ns);
        self.observed_at = match &self.robot {
            Some(r) => r.position_at(pose.stamp_ns),
            None => position,
        };
        self.window.push(Observation {
            seq: pose.seq,
            time: pose.stamp_ns.saturating_sub(origin) as f64 * 1e-9,
            position: self.observed_at,
            velocity,
        });
        self.last = Some((pose.seq, pose.stamp_ns, position));
    }

    /// The device lost tracking (the pose is not observed): the next pose starts a new
    /// finite difference, so the jump to the re-acquired position is not taken for motion.
    pub fn tracking_lost(&mut self) {
        self.last = None;
    }

    /// Whether the last observed pose lay exactly where the previous one did (hand at rest:
    /// zero velocity, no direction of motion).
    #[inline]
    pub fn at_rest(&self) -> bool {
        self.at_rest
    }

    /// The intent for the newest observed pose `pose` (observe it first; p_T starts where
    /// that observation was placed). `skipped`: older
    /// poses were observed but not inferred on. `sent_ns` is left for the sender to fill.
    #[inline]
    pub fn infer(&mut self, pose: &HandPose, skipped: bool) -> Intent {
        let mut out = Intent {
            seq: pose.seq,
            stamp_ns: pose.stamp_ns,
            goal_set_version: self.goal_version,
            method: self.method_code,
            ..Intent::default()
        };
        if skipped {
            out.flags |= intent_flags::SKIPPED_POSES;
        }
        if self.goal_count == 0 {
            out.flags |= intent_flags::NO_GOALS;
            return out;
        }
        if !self.window.is_full() {
            out.flags |= intent_flags::WARMING_UP;
        }
        self.predictor.step(&self.window, &mut self.posterior);
        let count = self.posterior.count.min(self.goal_count);
        out.count = count as u32;
        out.probabilities[..count].copy_from_slice(&self.posterior.probabilities[..count]);
        out.confidence = if self.posterior.confidence.is_finite() {
            self.posterior.confidence.clamp(0.0, 1.0)
        } else {
            0.0
        };
        match self.posterior.best.filter(|&b| b < count) {
            Some(b) => {
                out.best = b as u32;
                let p = plan_around(
                    &self.gmr,
                    self.observed_at,
                    self.goals[b],
                    &self.assist,
                    &self.obstacles,
                );
                out.planned_velocity = p.to_array();
            }
            None => out.best = NONE,
        }
        out
    }
}

impl super::goal_input::GoalSink for InferStep {
    fn goal_version(&self) -> Option<u64> {
        InferStep::goal_version(self)
    }

    fn set_goals(&mut self, set: &GoalSet) {
        InferStep::set_goals(self, set)
    }
}
