//! Online adaptation of the behaviour model: the approaches a user makes while the assistance
//! runs become demonstrations, and the model is refitted from them with the stable learner
//! (the paper's future work: "the user's real time behavior will be taken into account to
//! modify the offline learned model").
//!
//! **Approaches end at a goal.** [`ApproachCutter`] cuts the stream of observations (the
//! position infer plans from, the user's command u) where it comes to rest within
//! [`AdaptOptions::goal_radius`] of a goal for [`AdaptOptions::dwell_s`]; the approach is
//! everything since the hand left the previous goal (or the stream began), less its leading
//! rest. Not `record`'s rest segmenter: that one cuts at every momentary stop, which a person
//! making corrective submovements pauses in — on the study's novice (re-planning every
//! 350 ms) only 6 of 30 assisted reaches in two-bins came out of it as one piece ending at a
//! goal; the rest were fragments, or the reach never rested slowly enough to end.
//!
//! **A refit on a bounded buffer, not incremental EM.** SEDS's stability comes from a
//! constrained optimisation over all parameters at once (A^k + A^kᵀ ≺ 0); an EM step with
//! forgetting updates the mixture but not under those constraints, so every incremental
//! model would need re-projecting onto the stable set, which is the refit anyway. A refit of
//! the newest [`AdaptOptions::buffer`] approaches keeps the guarantee by construction, forgets
//! old style by dropping old approaches, and bounds memory and the cost of each refit. It is
//! slow (hundreds of milliseconds), which is why the app runs it on a background thread and
//! swaps the result in between two steps.
//!
//! **Cold start, then specialise.** Before the user has made [`AdaptOptions::prior`]
//! approaches the buffer is topped up with rollouts of the starting model (the embedded
//! default, or any model file: one learned across many users is the paper's generalised
//! model) from the user's own starting points: one real approach among three rollouts bends
//! the prior rather than replacing it with a model of one reach. From `prior` approaches on,
//! the model is the user's alone.
//!
//! **Nothing unproven is swapped in.** Every candidate is checked as `model-check` checks a
//! file ([`accept`]): rebuilt from its parameters (which refuses a component whose
//! A^kᵀP + PA^k is not negative definite) and rolled out from a grid over the training data,
//! every start of which must reach the goal.

use std::collections::VecDeque;
use std::sync::Arc;

use glam::DVec3;

use super::demos::{DemoSet, Demonstration};
use super::error::BehaviorError;
use super::gmr::Gmr;
use super::learn::{learn, ComponentChoice, LearnOptions};
use super::metrics::converged_fraction;
use super::model_file::{Learner, Model, TrainingReport};
use super::params::SedsParams;
use super::preprocess::Preprocessing;
use super::rollout::RolloutOptions;

/// How adaptation keeps and learns from approaches.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptOptions {
    /// Approaches kept (the newest); older ones are forgotten. Bounds memory and refit time.
    pub buffer: usize,
    /// Until the user has made this many approaches, rollouts of the starting model fill the
    /// training set up to it.
    pub prior: usize,
    /// Each approach is thinned to at most this many samples (by an even stride).
    pub samples_per_approach: usize,
    /// An approach ends when the position stays within this distance of a goal for
    /// `dwell_s`, m; that goal is its target (the model is learned relative to it).
    pub goal_radius: f64,
    pub dwell_s: f64,
    /// A command slower than this (m/s) is the hand at rest: an approach begins at the
    /// first faster one.
    pub moving_speed: f64,
    /// An approach that begins closer to its goal than this (m) is a correction at the goal
    /// (an overshoot, a nudge), not an approach: not kept.
    pub min_distance: f64,
    /// A longer gap between observations (s) abandons the approach in progress.
    pub max_gap_s: f64,
    /// The longest approach held while it is made, in samples (memory bound); a longer one
    /// is abandoned.
    pub max_approach_samples: usize,
    /// Every rollout of the acceptance grid must reach the goal within this many times the
    /// longest approach's duration. `model-check` reports its grid at 20×; minimum-jerk
    /// reaches end in a slow tail that SEDS fits with a weak contraction near the goal, and
    /// four straight reaches gave a model (max eig −0.03) whose grid converges fully by 50×
    /// but only 82 % by 20×: slow, not stalled. 50× still refuses a field that stalls.
    pub horizon_factor: f64,
    /// The learner's settings (SEDS, K by BIC up to its max).
    pub learn: LearnOptions,
}

impl Default for AdaptOptions {
    fn default() -> Self {
        let mut learn = LearnOptions {
            components: ComponentChoice::Auto { max: 5 },
            ..LearnOptions::default()
        };
        learn.preprocessing.length_unit = "m".into();
        Self {
            buffer: 16,
            prior: 4,
            samples_per_approach: 80,
            goal_radius: 0.02,
            dwell_s: 0.2,
            moving_speed: 0.01,
            min_distance: 0.05,
            max_gap_s: 0.5,
            max_approach_samples: 60_000,
            horizon_factor: 50.0,
            learn,
        }
    }
}

impl AdaptOptions {
    /// Refuses settings that cannot adapt, naming the field.
    pub fn check(&self) -> Result<(), AdaptError> {
        let bad = |field: &'static str, reason: String| Err(AdaptError::Config { field, reason });
        if self.buffer < 2 {
            return bad(
                "buffer",
                format!("must keep at least 2 approaches, got {}", self.buffer),
            );
        }
        if self.samples_per_approach < 10 {
            return bad(
                "samples_per_approach",
                format!("must be at least 10, got {}", self.samples_per_approach),
            );
        }
        let positive = |v: f64| v.is_finite() && v > 0.0;
        for (field, v) in [
            ("goal_radius", self.goal_radius),
            ("moving_speed", self.moving_speed),
            ("max_gap_s", self.max_gap_s),
        ] {
            if !positive(v) {
                return bad(field, format!("must be positive, got {v}"));
            }
        }
        for (field, v) in [
            ("dwell_s", self.dwell_s),
            ("min_distance", self.min_distance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, format!("must be non-negative, got {v}"));
            }
        }
        if self.buffer < self.prior {
            return bad(
                "buffer",
                format!(
                    "must hold at least the {} approaches that replace the prior, got {}",
                    self.prior, self.buffer
                ),
            );
        }
        if self.max_approach_samples < self.samples_per_approach {
            return bad(
                "max_approach_samples",
                format!(
                    "must be at least samples_per_approach ({}), got {}",
                    self.samples_per_approach, self.max_approach_samples
                ),
            );
        }
        if !(self.horizon_factor.is_finite() && self.horizon_factor >= 1.0) {
            return bad(
                "horizon_factor",
                format!("must be at least 1, got {}", self.horizon_factor),
            );
        }
        self.learn.check().map_err(|e| AdaptError::Config {
            field: "learn",
            reason: e.to_string(),
        })
    }
}

/// Why adaptation cannot run, or why a refit was not swapped in.
#[derive(Debug, thiserror::Error)]
pub enum AdaptError {
    #[error("adapt.{field}: {reason}")]
    Config { field: &'static str, reason: String },
    #[error("the refit failed: {0}")]
    Learning(BehaviorError),
    #[error("refused: the refitted model is not provably stable (component {component}: max eig(AᵀP + PA) = {max_sym_eig:.3e}, must be < 0)")]
    Unstable { component: usize, max_sym_eig: f64 },
    #[error("refused: the refitted model is not a valid model: {0}")]
    Invalid(BehaviorError),
    #[error("refused: only {converged} of {starts} rollouts from a grid over the approaches reach the goal")]
    NotConvergent { converged: usize, starts: usize },
}

/// One approach, relative to the goal it ended at.
#[derive(Debug, Clone, PartialEq)]
pub struct Approach {
    pub goal: usize,
    pub times: Vec<f64>,
    pub positions: Vec<DVec3>,
    /// The direction of the user's command u at the speed the position moved at (forward
    /// difference; the position's own motion where u is at rest). Where the position is the
    /// hand's, that is u itself. Where it is the robot's, u alone would teach the model the
    /// user's *assisted* pace: a user whose robot is led commands less, so a model of u gets
    /// slower with every refit and leads less (on the study's training scenes the novice's
    /// effort ratio after 10 approaches was 0.798 with u, 0.793 with this, accuracy 0.847
    /// against 0.864); the robot's own velocity would teach it the assistance's direction.
    pub velocities: Vec<DVec3>,
}

/// One observation: time (s), position, and the velocity seen with it.
type Sample = (f64, DVec3, DVec3);

/// Cuts a stream of observations into approaches that end at a goal (see the module docs).
/// Holds at most [`AdaptOptions::max_approach_samples`] samples, allocated up front; a push
/// allocates only when it completes an approach.
#[derive(Debug, Clone)]
pub struct ApproachCutter {
    opts: AdaptOptions,
    buf: Vec<Sample>,
    /// The goal the stream rests at (nothing is gathered until it leaves).
    resting_at: Option<usize>,
    /// Inside a goal's radius since (goal, time).
    arriving: Option<(usize, f64)>,
    /// The previous observation's time.
    last: Option<f64>,
    /// Nothing is gathered until the hand is first seen at rest (the stream may begin, or
    /// resume after a gap, in the middle of a reach).
    waiting: bool,
}

impl ApproachCutter {
    pub fn new(opts: &AdaptOptions) -> Self {
        Self {
            buf: Vec::with_capacity(opts.max_approach_samples),
            opts: opts.clone(),
            resting_at: None,
            arriving: None,
            last: None,
            waiting: true,
        }
    }

    /// Samples of the approach in progress.
    pub fn pending(&self) -> usize {
        self.buf.len()
    }

    /// Feeds one observation; returns the approach it completes, relative to its goal.
    pub fn push(&mut self, t: f64, p: DVec3, v: DVec3, goals: &[DVec3]) -> Option<Approach> {
        if !(t.is_finite() && p.is_finite() && v.is_finite()) {
            return None;
        }
        match self.last {
            Some(tp) if t <= tp => return None,
            Some(tp) if t - tp > self.opts.max_gap_s => self.abandon(),
            _ => {}
        }
        self.last = Some(t);
        // At rest or moving is the user's command's speed, not the position's: where the
        // position is the robot's, the assistance may move it while the hand rests.
        let slow = v.length() < self.opts.moving_speed;
        if self.waiting {
            if !slow {
                return None;
            }
            self.waiting = false;
        }
        let near = goals
            .iter()
            .enumerate()
            .map(|(i, g)| (i, g.distance(p)))
            .filter(|(_, d)| *d <= self.opts.goal_radius)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i);
        if let Some(g) = self.resting_at {
            if near == Some(g) {
                // Still at the goal it reached: the next approach starts where the hand last
                // rested, so the way out of the goal's radius is part of it.
                if slow || self.buf.len() == self.opts.max_approach_samples {
                    self.buf.clear();
                }
                self.buf.push((t, p, v));
                return None;
            }
            self.resting_at = None;
        }
        if self.buf.len() == self.opts.max_approach_samples {
            self.abandon();
        }
        self.buf.push((t, p, v));
        match (near, self.arriving) {
            (None, _) => self.arriving = None,
            (Some(g), Some((a, _))) if a == g => {}
            (Some(g), _) => self.arriving = Some((g, t)),
        }
        let (g, since) = self.arriving?;
        if t - since < self.opts.dwell_s {
            return None;
        }
        self.arriving = None;
        self.resting_at = Some(g);
        // The dwell is part of the approach: its slow convergence on the goal is what the
        // model's field near the goal is learned from.
        let approach = self.cut(g, self.buf.len() - 1, goals[g]);
        self.buf.clear();
        self.buf.push((t, p, v));
        approach
    }

    fn abandon(&mut self) {
        self.buf.clear();
        self.arriving = None;
        self.resting_at = None;
        self.waiting = true;
    }

    /// The approach `buf[..=end]` to goal `g`, less its leading rest, thinned.
    fn cut(&self, g: usize, end: usize, goal: DVec3) -> Option<Approach> {
        let samples = &self.buf[..=end];
        let first = samples
            .iter()
            .position(|s| s.2.length() > self.opts.moving_speed)?;
        let samples = &samples[first..];
        if samples.len() < 10 || samples[0].1.distance(goal) < self.opts.min_distance {
            return None;
        }
        let stride = samples
            .len()
            .div_ceil(self.opts.samples_per_approach)
            .max(1);
        // Keep the last sample: it is where the approach converged.
        let n = samples.len();
        let mut keep: Vec<usize> = (0..n).rev().step_by(stride).collect();
        keep.reverse();
        let t0 = samples[keep[0]].0;
        // The user's direction at the pace the approach went (see `Approach::velocities`).
        let velocity = |i: usize| {
            let (t, p, v) = samples[i];
            let moved = match samples.get(i + 1) {
                Some(&(tn, pn, _)) => (pn - p) / (tn - t),
                None => DVec3::ZERO,
            };
            if v.length() < self.opts.moving_speed {
                moved
            } else {
                v.normalize() * moved.length()
            }
        };
        Some(Approach {
            goal: g,
            times: keep.iter().map(|&i| samples[i].0 - t0).collect(),
            positions: keep.iter().map(|&i| samples[i].1 - goal).collect(),
            velocities: keep.iter().map(|&i| velocity(i)).collect(),
        })
    }
}

/// The adaptation state: the buffer of approaches and the model's lineage.
#[derive(Debug, Clone)]
pub struct Adapter {
    opts: AdaptOptions,
    prior: Arc<Gmr>,
    approaches: VecDeque<Approach>,
    /// Approaches kept since the start (the buffer holds the newest of them).
    seen: usize,
}

impl Adapter {
    /// Adapts starting from `prior` (the model the pipeline starts with).
    pub fn new(prior: Arc<Gmr>, opts: AdaptOptions) -> Result<Self, AdaptError> {
        opts.check()?;
        if prior.dim() != 3 {
            return Err(AdaptError::Config {
                field: "model",
                reason: format!(
                    "adaptation learns 3-D approaches, the model is {}-D",
                    prior.dim()
                ),
            });
        }
        Ok(Self {
            approaches: VecDeque::with_capacity(opts.buffer),
            opts,
            prior,
            seen: 0,
        })
    }

    pub fn options(&self) -> &AdaptOptions {
        &self.opts
    }

    /// Approaches kept since the start.
    pub fn seen(&self) -> usize {
        self.seen
    }

    /// Approaches in the buffer.
    pub fn buffered(&self) -> usize {
        self.approaches.len()
    }

    /// Keeps approach `a` ([`ApproachCutter`]); the oldest is forgotten when the buffer is
    /// full.
    pub fn add(&mut self, a: Approach) {
        if self.approaches.len() == self.opts.buffer {
            self.approaches.pop_front();
        }
        self.approaches.push_back(a);
        self.seen += 1;
    }

    /// What the next refit learns from: the buffered approaches, topped up to
    /// [`AdaptOptions::prior`] with rollouts of the starting model from their starts.
    pub fn training_set(&self) -> DemoSet {
        let mut demos: Vec<Demonstration> = self
            .approaches
            .iter()
            .map(|a| Demonstration {
                index: 0,
                times: a.times.clone(),
                positions: a.positions.clone(),
                velocities: a.velocities.clone(),
            })
            .collect();
        let real = demos.len();
        if real > 0 {
            for i in 0..self.opts.prior.saturating_sub(real) {
                demos.push(self.prior_rollout(&self.approaches[i % real]));
            }
        }
        for (i, d) in demos.iter_mut().enumerate() {
            d.index = i;
        }
        DemoSet {
            dim: 3,
            demos,
            warnings: Vec::new(),
        }
    }

    /// The starting model's reach from where `a` began, sampled like `a`.
    fn prior_rollout(&self, a: &Approach) -> Demonstration {
        let dt = a.times.last().copied().unwrap_or(1.0) / (a.times.len().max(2) - 1) as f64;
        let opts = RolloutOptions {
            dt: dt.max(1e-3),
            tolerance: 1e-3,
            max_steps: self.opts.samples_per_approach * 4,
        };
        let path = self
            .prior
            .rollout(a.positions[0], DVec3::ZERO, &opts)
            .points;
        let stride = path.len().div_ceil(self.opts.samples_per_approach).max(1);
        let positions: Vec<DVec3> = path.iter().copied().step_by(stride).collect();
        Demonstration {
            index: 0,
            times: (0..positions.len())
                .map(|k| k as f64 * opts.dt * stride as f64)
                .collect(),
            velocities: positions.iter().map(|&x| self.prior.velocity(x)).collect(),
            positions,
        }
    }

    /// Refits from the buffer and checks the result ([`accept`]). Slow: call it off the hot
    /// path. `None` before the first approach.
    pub fn refit(&self) -> Option<Result<Model, AdaptError>> {
        if self.approaches.is_empty() {
            return None;
        }
        let set = self.training_set();
        Some(
            learn(&set, &self.opts.learn, &mut |_| {})
                .map_err(AdaptError::Learning)
                .and_then(|m| accept(Candidate::from(m), &set, self.opts.horizon_factor)),
        )
    }
}

/// A model as a learner proposes it, before it is trusted.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub params: SedsParams,
    pub preprocessing: Preprocessing,
    pub training: TrainingReport,
    pub learner: Learner,
    /// P of V(ξ) = ξᵀPξ, row-major; `None` for I (SEDS).
    pub lyapunov: Option<Vec<f64>>,
}

impl From<Model> for Candidate {
    fn from(m: Model) -> Self {
        Self {
            lyapunov: (m.learner != Learner::Seds).then(|| m.lyapunov.clone()),
            params: m.params,
            preprocessing: m.preprocessing,
            training: m.training,
            learner: m.learner,
        }
    }
}

/// Checks a candidate as `model-check` checks a file: rebuilt from its parameters (refusing
/// any component that is not provably stable) and rolled out from a grid spanning `demos`
/// (prepared as it was trained), every rollout of which must reach the goal within
/// `horizon_factor` times the longest demonstration.
pub fn accept(c: Candidate, demos: &DemoSet, horizon_factor: f64) -> Result<Model, AdaptError> {
    let model = Model::with_lyapunov(c.params, c.preprocessing, c.training, c.learner, c.lyapunov)
        .map_err(|e| match e {
            BehaviorError::Unstable {
                component,
                max_sym_eig,
            } => AdaptError::Unstable {
                component,
                max_sym_eig,
            },
            other => AdaptError::Invalid(other),
        })?;
    let prepared =
        super::preprocess::preprocess(demos, &model.preprocessing).map_err(AdaptError::Invalid)?;
    let grid = converged_fraction(model.gmr(), &prepared, horizon_factor);
    if grid.converged < grid.starts {
        return Err(AdaptError::NotConvergent {
            converged: grid.converged,
            starts: grid.starts,
        });
    }
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;

    /// A curved minimum-jerk reach from `start` to `goal` (a user with a sideways style),
    /// with a rest before and after and, optionally, a pause half way: (position, velocity).
    fn reach(start: DVec3, goal: DVec3, bend: DVec3, n: usize, pause: bool) -> Vec<(DVec3, DVec3)> {
        let mut positions: Vec<DVec3> = vec![start; 20];
        for i in 0..n {
            let s = i as f64 / (n - 1) as f64;
            let m = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
            positions.push(start + (goal - start) * m + bend * (std::f64::consts::PI * m).sin());
            if pause && i == n / 2 {
                let here = *positions.last().unwrap();
                positions.extend(std::iter::repeat_n(here, 30));
            }
        }
        positions.extend(std::iter::repeat_n(goal, 40));
        let mut velocities: Vec<DVec3> = positions.windows(2).map(|w| (w[1] - w[0]) / DT).collect();
        velocities.push(DVec3::ZERO);
        positions.into_iter().zip(velocities).collect()
    }

    /// Feeds `samples` from time `t0` on; returns the approaches cut.
    fn feed(
        c: &mut ApproachCutter,
        t0: f64,
        samples: &[(DVec3, DVec3)],
        goals: &[DVec3],
    ) -> Vec<Approach> {
        samples
            .iter()
            .enumerate()
            .filter_map(|(i, (p, v))| c.push(t0 + i as f64 * DT, *p, *v, goals))
            .collect()
    }

    fn prior() -> Arc<Gmr> {
        let m = Model::from_json(
            crate::DEFAULT_MODEL_JSON,
            std::path::Path::new("model.json"),
        )
        .unwrap();
        Arc::new(m.gmr().clone())
    }

    #[test]
    fn approaches_end_at_a_goal_and_a_pause_on_the_way_does_not_cut_them() {
        let goals = [DVec3::new(0.3, 0.0, 0.1), DVec3::new(-0.2, 0.1, 0.0)];
        let opts = AdaptOptions::default();
        let mut c = ApproachCutter::new(&opts);
        let start = DVec3::new(0.0, -0.3, 0.0);
        let bend = DVec3::new(0.0, 0.05, 0.0);
        let mut stream = reach(start, goals[0], bend, 150, true);
        // From the goal to the other goal, then back to nowhere (not an approach).
        stream.extend(reach(goals[0], goals[1], bend, 120, false));
        stream.extend(reach(goals[1], start, bend, 120, false));
        let cut = feed(&mut c, 0.0, &stream, &goals);
        assert_eq!(
            cut.len(),
            2,
            "{:?}",
            cut.iter().map(|a| a.goal).collect::<Vec<_>>()
        );
        assert_eq!((cut[0].goal, cut[1].goal), (0, 1));
        // The first begins where the hand began to move, paused half way and all.
        assert!((cut[0].positions[0] - (start - goals[0])).length() < 1e-3);
        assert!(cut[0].positions.len() <= opts.samples_per_approach);
        assert!(cut[0].times.windows(2).all(|w| w[1] > w[0]));
        // The second starts at the first goal, relative to the second.
        assert!((cut[1].positions[0] - (goals[0] - goals[1])).length() < 0.01);
        for a in &cut {
            assert!(a.positions.last().unwrap().length() <= opts.goal_radius);
        }
        // A gap abandons the approach in progress.
        let mut c = ApproachCutter::new(&opts);
        let s = reach(start, goals[0], bend, 150, false);
        feed(&mut c, 0.0, &s[..100], &goals);
        assert!(c.pending() > 0);
        assert!(feed(&mut c, 10.0, &s[100..], &goals).is_empty());
    }

    #[test]
    fn the_buffer_is_bounded_and_topped_up_with_prior_rollouts() {
        let goals = [DVec3::new(0.3, 0.0, 0.1)];
        let opts = AdaptOptions {
            buffer: 4,
            ..AdaptOptions::default()
        };
        let mut a = Adapter::new(prior(), opts.clone()).unwrap();
        assert!(a.refit().is_none());
        let mut c = ApproachCutter::new(&opts);
        let first = feed(
            &mut c,
            0.0,
            &reach(
                DVec3::new(0.0, -0.3, 0.0),
                goals[0],
                DVec3::ZERO,
                150,
                false,
            ),
            &goals,
        );
        a.add(first[0].clone());
        let set = a.training_set();
        assert_eq!(set.demos.len(), opts.prior, "1 approach and 3 rollouts");
        assert!(set.demos[1].positions.last().unwrap().length() < 0.01);
        for _ in 0..4 {
            a.add(first[0].clone());
        }
        assert_eq!((a.seen(), a.buffered()), (5, 4));
        assert_eq!(a.training_set().demos.len(), 4);
    }

    #[test]
    fn a_refit_learns_the_users_bend_and_is_checked_stable() {
        let goal = DVec3::new(0.3, 0.0, 0.1);
        let opts = AdaptOptions::default();
        let mut a = Adapter::new(prior(), opts.clone()).unwrap();
        let mut c = ApproachCutter::new(&opts);
        let bend = DVec3::new(0.0, 0.0, 0.08);
        for i in 0..6 {
            let start = DVec3::new(-0.1 + 0.02 * i as f64, -0.3, 0.0);
            for ap in feed(
                &mut c,
                10.0 * i as f64,
                &reach(start, goal, bend, 150, false),
                &[goal],
            ) {
                a.add(ap);
            }
        }
        assert_eq!(a.seen(), 6);
        let model = a.refit().unwrap().unwrap();
        assert!(model.lyapunov_max_eig() < 0.0);
        // Half way along a reach the user's field climbs (its bend is +z), which the
        // starting model knows nothing of.
        let mid = reach(DVec3::new(0.0, -0.3, 0.0), goal, bend, 150, false);
        let x = mid[60].0 - goal;
        let v = model.gmr().velocity(x);
        assert!(v.z > 0.0, "refit velocity {v} at {x}");
    }

    #[test]
    fn a_deliberately_unstable_candidate_is_refused() {
        let goal = DVec3::new(0.3, 0.0, 0.1);
        let opts = AdaptOptions::default();
        let mut a = Adapter::new(prior(), opts.clone()).unwrap();
        let mut c = ApproachCutter::new(&opts);
        for i in 0..4 {
            let start = DVec3::new(-0.1 + 0.03 * i as f64, -0.3, 0.0);
            for ap in feed(
                &mut c,
                10.0 * i as f64,
                &reach(start, goal, DVec3::ZERO, 120, false),
                &[goal],
            ) {
                a.add(ap);
            }
        }
        let set = a.training_set();
        let good = Candidate::from(a.refit().unwrap().unwrap());
        let h = a.options().horizon_factor;
        assert!(accept(good.clone(), &set, h).is_ok());
        // Flip one component's dynamics: A = +0.5 I pushes away from the goal.
        let mut bad = good;
        let k = bad.params.components.len() - 1;
        bad.params.components[k].a = vec![0.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.5];
        match accept(bad, &set, h) {
            Err(AdaptError::Unstable {
                component,
                max_sym_eig,
            }) => {
                assert_eq!(component, k);
                assert!(max_sym_eig > 0.0);
            }
            other => panic!("expected a refusal, got {other:?}"),
        }
    }

    #[test]
    fn settings_are_checked_by_name() {
        let e = AdaptOptions {
            buffer: 1,
            ..AdaptOptions::default()
        }
        .check()
        .unwrap_err();
        assert!(e.to_string().contains("adapt.buffer"), "{e}");
        let e = Adapter::new(
            prior(),
            AdaptOptions {
                goal_radius: f64::NAN,
                ..AdaptOptions::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("goal_radius"), "{e}");
    }
}
