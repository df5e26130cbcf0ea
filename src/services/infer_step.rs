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
    /// Written into every intent: the model's version (0 the one started with, +1 per
    /// [`InferStep::replace_model`]) and the approaches it learned from online.
    model_version: u32,
    model_approaches: u32,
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
            model_version: 0,
            model_approaches: 0,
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
        self.tell_predictor_obstacles();
    }

    /// Swaps in a refitted behaviour model between two steps (online adaptation): the new
    /// predictor is told the current goals and obstacles and starts from a reset state; the
    /// window of observations is kept. Called rarely (once per accepted refit), so it may
    /// allocate; `observe`/`infer` stay allocation-free.
    ///
    /// `predictor` must be built for the same window length and method as the one it
    /// replaces (the window is kept, and intents keep their `method`); `gmr` is the model
    /// p_T is planned on from now. `version` and `approaches` go into every following intent
    /// (`Intent::model_version`, `Intent::model_approaches`).
    pub fn replace_model(
        &mut self,
        predictor: Box<dyn GoalPredictor>,
        gmr: Arc<Gmr>,
        version: u32,
        approaches: u32,
    ) {
        self.predictor = predictor;
        self.gmr = gmr;
        self.model_version = version;
        self.model_approaches = approaches;
        // As at start-up: obstacles first (with_obstacles), then the goal set when one came.
        self.tell_predictor_obstacles();
        if self.has_goals {
            self.tell_predictor_goals();
        }
        self.predictor.reset();
    }

    /// The version of the model intents are computed with (0 the one started with).
    pub fn model_version(&self) -> u32 {
        self.model_version
    }

    /// The approaches the current model learned from online (0 without adaptation).
    pub fn model_approaches(&self) -> u32 {
        self.model_approaches
    }

    /// Gives the predictor the obstacles in force (resets its memory).
    fn tell_predictor_obstacles(&mut self) {
        self.predictor.set_obstacles(&self.obstacles);
    }

    /// Gives the predictor the goals in force (may allocate; resets its memory).
    fn tell_predictor_goals(&mut self) {
        self.predictor.set_goals(&self.goals[..self.goal_count]);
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
        self.tell_predictor_goals();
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

    /// The newest observation (what online adaptation learns from: the position infer
    /// plans from and the user's velocity u).
    pub fn latest_observation(&self) -> Option<&Observation> {
        self.window.latest()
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
            model_version: self.model_version,
            model_approaches: self.model_approaches,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::assist::plan_around;
    use crate::behavior::{Component, SedsParams};
    use crate::intent::{build_predictor, Method, PredictorConfig};

    fn default_gmr() -> Arc<Gmr> {
        Arc::new(super::super::defaults::model().unwrap().gmr().clone())
    }

    /// Another model, as a refit would give: two components, another field.
    fn refitted_gmr() -> Arc<Gmr> {
        let c = |mx: f64, a: f64| Component {
            prior: 0.5,
            mu_x: vec![mx, 0.0, 0.0],
            sigma_x: vec![0.02, 0.0, 0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 0.02],
            a: vec![a, 0.0, 0.0, 0.0, a, 0.0, 0.0, 0.0, a],
        };
        let params = SedsParams {
            dim: 3,
            components: vec![c(-0.1, -1.5), c(0.1, -2.5)],
        };
        Arc::new(Gmr::new(&params).expect("valid model"))
    }

    fn pose(seq: u64) -> HandPose {
        HandPose {
            seq,
            stamp_ns: 1_000_000_000 + seq * 20_000_000,
            position: [0.01 * seq as f64, 0.0, 0.1],
            ..HandPose::default()
        }
    }

    #[test]
    fn a_replaced_model_answers_the_next_intent_with_its_version_and_the_window_kept() {
        let pcfg = PredictorConfig::default();
        let assist = AssistConfig::default();
        let (start, refit) = (default_gmr(), refitted_gmr());
        let built = BuiltPredictor::new(Method::Sdd, &pcfg, start.clone());
        let mut step = InferStep::new(built, start.clone(), assist, 20_000_000);
        let goals = [[0.4, 0.0, 0.1], [-0.2, 0.3, 0.1]];
        step.set_goals(&GoalSet::from_positions(1, &goals).unwrap());
        let n = pcfg.window as u64 + 8;
        for seq in 0..n {
            let p = pose(seq);
            step.observe(&p);
            let i = step.infer(&p, false);
            assert_eq!((i.model_version, i.model_approaches), (0, 0));
        }
        assert_eq!((step.model_version(), step.model_approaches()), (0, 0));

        let predictor = build_predictor(Method::Sdd, &pcfg, refit.clone());
        step.replace_model(predictor, refit.clone(), 1, 12);
        assert_eq!((step.model_version(), step.model_approaches()), (1, 12));

        let p = pose(n);
        step.observe(&p);
        let i = step.infer(&p, false);
        assert_eq!((i.model_version, i.model_approaches), (1, 12));
        // The new predictor was told the goals, and the window was kept (not warming up).
        assert_eq!(i.count, 2, "{i:?}");
        assert_eq!(i.flags & intent_flags::WARMING_UP, 0, "{i:?}");
        assert_ne!(i.best, NONE, "{i:?}");
        assert!(i.planned_velocity.iter().all(|v| v.is_finite()), "{i:?}");
        let sum: f64 = i.probabilities[..2].iter().sum();
        assert!((sum - 1.0).abs() < 1e-9, "{i:?}");
        // p_T is planned on the new model.
        let (at, goal) = (
            DVec3::from_array(p.position),
            DVec3::from_array(goals[i.best as usize]),
        );
        let on_refit = plan_around(&refit, at, goal, &assist, &Obstacles::none());
        let on_start = plan_around(&start, at, goal, &assist, &Obstacles::none());
        assert_eq!(i.planned_velocity, on_refit.to_array());
        assert_ne!(on_refit, on_start, "the two models plan alike: a weak test");
    }
}
