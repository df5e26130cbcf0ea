//! How much authority the assistance takes, and in which direction, step by step: the
//! paper's α(confidence), or the agreement arbitration that the closed-loop study chose as
//! the default (BENCHMARKS.md, "Closed-loop assistance study"; `docs/design-notes.md` says
//! what was tried).
//!
//! The paper's blend gives α from the confidence alone, so a confident prediction pulls
//! however the operator moves, and the planner p_T = f̂(ξ − G*) moves at the model's speed,
//! slower than a fast operator (blending then brakes them) and faster than a slow one. A
//! person's reach is not the model's average: it curves its own way this time, so a blend
//! towards the average path in mid-reach pulls sideways, and the operator pushes back. The
//! agreement arbitration keeps α(confidence) and adds what people need of it:
//! - **hand-back on disagreement**: averages of u and of p_T over the last
//!   `agreement_length_m` the operator's command travelled (each sample weighs |u|·dt: a
//!   direction is evidence in proportion to the motion that shows it, so the slow, noisy
//!   end of a reach, where a millimetre sideways is a large angle, barely counts, and a
//!   still hand (|u| < `min_speed`) keeps the verdict); when the averaged operator steers
//!   more than `angle_on` away from the averaged plan, α falls linearly to 0 at
//!   `angle_off`. An operator heading for a goal outside the set, or fighting a wrong
//!   prediction, gets control back;
//! - **never a brake**: p_T is paced at the largest of its own speed, the operator's and
//!   `approach_speed`, and its part along the operator's direction is at least the
//!   operator's speed, so the blend never opposes or slows the motion the person makes;
//! - **along the operator's own line while it moves fast, towards the goal where it is
//!   slow**: from `fast_speed` on the plan keeps only `fast_lateral` of its part across the
//!   operator's direction (help is a push along the person's own path, not a sideways pull
//!   it would fight); at `slow_speed` and below the whole of it acts, linearly between. The
//!   last centimetres, the pause before a corrective submovement and the submovement's slow
//!   start are where a person loses time: there the plan closes in, at a steady pace where
//!   a stable model's speed (and a person's) fades exponentially; at the goal itself
//!   (p_T = 0) it is still;
//! - **ahead of the operator, near the goal only when still**: the plan's pace is at least
//!   `lead_ratio` times the operator's speed, so the robot moves further than the hand
//!   along the predicted approach and the person, seeing it ahead, commands less; the
//!   approach speed acts only where the plan's own speed is below `near_speed` (the field
//!   fades towards its goal): an operator holding still far from the predicted goal is
//!   not arriving there, and the robot stays where they hold it;
//! - **no lead among crowded goals**: the lead acts only while the predicted goal's nearest
//!   other goal is at least `lead_clearance` away; a wrong prediction among goals a few
//!   centimetres apart is a wrong neighbour in almost the same direction, which the
//!   hand-back gate cannot see and a lead carries the robot towards;
//! - **never a takeover**: the plan moves at most `pace_ratio` times the larger of the
//!   operator's speed and `approach_speed`. A hand settling at a goal circles it by
//!   millimetres, and the likelihood posterior can then flip to a neighbour with full
//!   confidence; unbounded, the plan towards it ran at the model's speed 20–40 cm from that
//!   goal, up to the speed limit, and pulled the robot off the goal the operator was holding
//!   (found on the training scene two-bins; the bound is the study's choice).
//!
//! Only u, p_T and c(G*) are needed, so the blend service computes it without the model.
//! Pure and allocation-free; one [`Arbitration`] per approach (reset it when the goal set
//! changes or tracking is lost).

use glam::DVec3;

use super::blend::{blend, clamp_speed};
use super::config::{ArbitrationKind, AssistConfig};

/// What the arbitration needs of the prediction at a step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prediction {
    /// c(G*), the confidence of the most probable goal.
    pub confidence: f64,
    /// Distance from G* to the nearest other goal of the set ([`goal_clearances`]; +∞ for
    /// a goal alone).
    pub clearance: f64,
}

impl Prediction {
    /// A prediction with `confidence` of a goal `clearance` from its nearest neighbour.
    pub fn new(confidence: f64, clearance: f64) -> Self {
        Self {
            confidence,
            clearance,
        }
    }
}

/// For each goal, the distance to its nearest other goal (+∞ for a goal alone), into
/// `out[..goals.len()]`. Once per goal set: n² distances, 16 k at 128 goals.
pub fn goal_clearances(goals: &[DVec3], out: &mut [f64]) {
    for (i, (g, o)) in goals.iter().zip(out.iter_mut()).enumerate() {
        *o = goals
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, h)| g.distance(*h))
            .fold(f64::INFINITY, f64::min);
    }
}

/// One arbitrated step: the command, the authority, and the plan as it was blended (paced
/// and shaped), which the blend service logs and the study's metrics call the pull.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arbitrated {
    /// u*, with |u*| ≤ the speed limit.
    pub velocity: DVec3,
    pub alpha: f64,
    /// The plan the blend used ([`Arbitration::shaped_plan`]).
    pub plan: DVec3,
}

/// The arbitration's state for one approach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arbitration {
    cfg: AssistConfig,
    /// The averages of u and p_T (zero before any evidence: assistance allowed).
    user_mean: DVec3,
    plan_mean: DVec3,
    /// How much of the averaging distance the evidence covers, in [0, 1]: before the
    /// operator has travelled `agreement_length_m`, the verdict is weighed by it (no verdict
    /// from the first few millimetres).
    evidence: f64,
    gate: f64,
    /// The operator's speed, smoothed over [`SPEED_TIME_S`].
    speed: f64,
    /// The predicted goal's clearance at the last step ([`Prediction::clearance`]).
    clearance: f64,
}

/// Time constant of the operator's smoothed speed, s: long enough that the tremor (8–12 Hz)
/// does not flicker the authority, short against a reach.
const SPEED_TIME_S: f64 = 0.1;

impl Arbitration {
    pub fn new(cfg: AssistConfig) -> Self {
        Self {
            cfg,
            user_mean: DVec3::ZERO,
            plan_mean: DVec3::ZERO,
            evidence: 0.0,
            gate: 1.0,
            speed: 0.0,
            clearance: f64::INFINITY,
        }
    }

    pub fn config(&self) -> &AssistConfig {
        &self.cfg
    }

    /// Forgets the approach: no evidence, assistance allowed.
    pub fn reset(&mut self) {
        self.user_mean = DVec3::ZERO;
        self.plan_mean = DVec3::ZERO;
        self.evidence = 0.0;
        self.gate = 1.0;
        self.speed = 0.0;
        self.clearance = f64::INFINITY;
    }

    /// The current agreement gate in [0, 1] (1 under the paper's arbitration).
    pub fn gate(&self) -> f64 {
        self.gate
    }

    /// How much of the plan's part across the operator's direction acts at the current
    /// (smoothed) speed: 1 at `slow_speed` and below, `fast_lateral` from `fast_speed` on.
    fn lateral_share(&self) -> f64 {
        let (slow, fast) = (self.cfg.slow_speed, self.cfg.fast_speed);
        let t = ((self.speed - slow) / (fast - slow)).clamp(0.0, 1.0);
        1.0 - (1.0 - self.cfg.fast_lateral) * t
    }

    /// The planner's velocity as this arbitration uses it: p_T itself (paper), or (agreement)
    /// p_T at the operator's pace and, the faster the operator moves, the more along its own
    /// direction (see the module doc); within the speed limit. Non-finite input gives a
    /// non-finite result, which [`blend`] refuses.
    #[inline]
    pub fn shaped_plan(&self, user: DVec3, planned: DVec3) -> DVec3 {
        let limit = self.cfg.speed_limit;
        if !planned.is_finite() {
            return planned;
        }
        if self.cfg.arbitration == ArbitrationKind::Paper {
            return clamp_speed(planned, limit);
        }
        let user = clamp_speed(user, limit);
        let (own, user_speed) = (planned.length(), user.length());
        if own <= 0.0 {
            return DVec3::ZERO;
        }
        // At the largest of the plan's speed, `lead_ratio` times the operator's and (near
        // the goal, where the plan itself is slow) the approach speed, and at most
        // `pace_ratio` times the larger of the operator's and that approach speed.
        let near = self.cfg.near_speed == 0.0 || own <= self.cfg.near_speed;
        let floor = if near {
            user_speed.max(self.cfg.approach_speed)
        } else {
            user_speed
        };
        // (A NaN clearance fails the test: no lead.)
        let lead = if self.clearance >= self.cfg.lead_clearance {
            self.cfg.lead_ratio
        } else {
            1.0
        };
        let mut pace = own.max(floor).max(user_speed * lead);
        if self.cfg.pace_ratio > 0.0 {
            pace = pace.min(floor * self.cfg.pace_ratio);
        }
        let paced = planned * (pace / own);
        if user_speed < self.cfg.min_speed {
            return clamp_speed(paced, limit);
        }
        // Along the operator's line at least its speed (never a brake); across it, the
        // whole plan when the operator is slow, `fast_lateral` of it when fast.
        let dir = user / user_speed;
        let along = paced.dot(dir).max(user_speed);
        let across = paced - dir * paced.dot(dir);
        clamp_speed(dir * along + across * self.lateral_share(), limit)
    }

    /// One step of `dt` s: u (the operator's command), p_T (the plan towards the most
    /// probable goal; zero without one) and the prediction in, u* and α out. The result is
    /// always finite and within the speed limit; a non-finite plan or confidence gives
    /// α = 0.
    #[inline]
    pub fn step(
        &mut self,
        user: DVec3,
        planned: DVec3,
        prediction: Prediction,
        dt: f64,
    ) -> Arbitrated {
        self.step_gated(user, planned, prediction, dt, 1.0)
    }

    /// [`Arbitration::step`] with an outside gate in [0, 1] that scales the authority
    /// further (the study's none-of-these-goals detector, which needs the model and so
    /// lives beside the predictors).
    #[inline]
    pub fn step_gated(
        &mut self,
        user: DVec3,
        planned: DVec3,
        prediction: Prediction,
        dt: f64,
        outside_gate: f64,
    ) -> Arbitrated {
        self.clearance = prediction.clearance;
        if self.cfg.arbitration == ArbitrationKind::Agreement {
            self.update_gate(user, planned, dt);
            let speed = user.length();
            if speed.is_finite() && dt.is_finite() && dt > 0.0 {
                self.speed += (speed - self.speed) * (dt / SPEED_TIME_S).min(1.0);
            }
        }
        let shaped = self.shaped_plan(user, planned);
        let outside = if outside_gate.is_finite() {
            outside_gate.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let gated = AssistConfig {
            alpha_max: self.cfg.alpha_max * self.gate * outside,
            ..self.cfg
        };
        let b = blend(&gated, user, shaped, prediction.confidence);
        Arbitrated {
            velocity: b.velocity,
            alpha: b.alpha,
            plan: shaped,
        }
    }

    fn update_gate(&mut self, user: DVec3, planned: DVec3, dt: f64) {
        if !(user.is_finite() && planned.is_finite() && dt.is_finite() && dt > 0.0) {
            return;
        }
        let (user_speed, plan_speed) = (user.length(), planned.length());
        // (A length that overflows carries no usable direction: no evidence.)
        if !(user_speed.is_finite() && plan_speed.is_finite()) {
            return;
        }
        if user_speed < self.cfg.min_speed || plan_speed <= 0.0 {
            return;
        }
        let w = (user_speed * dt / self.cfg.agreement_length_m).min(1.0);
        self.user_mean += (user - self.user_mean) * w;
        self.plan_mean += (planned - self.plan_mean) * w;
        self.evidence = (self.evidence + w).min(1.0);
        let (us, ps) = (self.user_mean.length(), self.plan_mean.length());
        if !(us > 0.0 && ps > 0.0) {
            return;
        }
        // atan2 rather than acos: accurate for small angles.
        let angle = self
            .user_mean
            .cross(self.plan_mean)
            .length()
            .atan2(self.user_mean.dot(self.plan_mean));
        if !angle.is_finite() {
            return;
        }
        let (on, off) = (self.cfg.angle_on, self.cfg.angle_off);
        let verdict = ((off - angle) / (off - on)).clamp(0.0, 1.0);
        self.gate = 1.0 - self.evidence * (1.0 - verdict);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The agreement arbitration without a lead and with the approach floor everywhere (the
    /// behaviour most tests below are about; `leads_and_closes_in_only_near_the_goal` has
    /// the rest).
    fn agreement() -> AssistConfig {
        AssistConfig {
            arbitration: ArbitrationKind::Agreement,
            near_speed: 0.0,
            lead_ratio: 1.0,
            ..AssistConfig::default()
        }
    }

    #[test]
    fn leads_and_closes_in_only_near_the_goal() {
        let cfg = AssistConfig {
            arbitration: ArbitrationKind::Agreement,
            near_speed: 0.1,
            lead_ratio: 1.5,
            ..AssistConfig::default()
        };
        let a = Arbitration::new(cfg);
        // A moving operator: the plan along its line at lead_ratio × its speed.
        let u = DVec3::new(0.0, 0.2, 0.0);
        let led = a.shaped_plan(u, DVec3::new(0.0, 0.1, 0.0));
        assert!((led - DVec3::new(0.0, 0.3, 0.0)).length() < 1e-12, "{led}");
        // A still operator near the goal (the plan slower than near_speed): the approach
        // speed.
        let near = a.shaped_plan(DVec3::ZERO, DVec3::new(0.0, 0.01, 0.0));
        assert!((near.length() - cfg.approach_speed).abs() < 1e-12, "{near}");
        // A still operator far from it (the plan faster than near_speed): nothing.
        let far = a.shaped_plan(DVec3::ZERO, DVec3::new(0.0, 0.3, 0.0));
        assert_eq!(far, DVec3::ZERO);
        // pace_ratio still bounds the lead.
        let bounded = Arbitration::new(AssistConfig {
            lead_ratio: 5.0,
            ..cfg
        });
        let b = bounded.shaped_plan(u * 0.5, DVec3::new(0.0, 0.1, 0.0));
        assert!((b.length() - cfg.pace_ratio * 0.1).abs() < 1e-12, "{b}");
    }

    /// The lead only where the predicted goal stands apart from the others: a goal 7 cm
    /// from its neighbour gets the operator's pace, one 30 cm away the lead.
    #[test]
    fn no_lead_towards_a_goal_among_crowded_goals() {
        let cfg = AssistConfig {
            arbitration: ArbitrationKind::Agreement,
            lead_ratio: 3.0,
            lead_clearance: 0.15,
            ..AssistConfig::default()
        };
        let (u, p) = (DVec3::new(0.0, 0.1, 0.0), DVec3::new(0.0, 0.2, 0.0));
        let mut a = Arbitration::new(cfg);
        a.step(u, p, Prediction::new(1.0, 0.07), 0.02);
        assert!(
            (a.shaped_plan(u, p).length() - 0.2).abs() < 1e-12,
            "its own speed"
        );
        a.step(u, p, Prediction::new(1.0, 0.3), 0.02);
        assert!(
            (a.shaped_plan(u, p).length() - 0.3).abs() < 1e-12,
            "3 × the operator's"
        );
        a.step(u, p, Prediction::new(1.0, f64::NAN), 0.02);
        assert!(
            (a.shaped_plan(u, p).length() - 0.2).abs() < 1e-12,
            "NaN: no lead"
        );
        a.reset();
        assert!(
            (a.shaped_plan(u, p).length() - 0.3).abs() < 1e-12,
            "reset: a goal alone"
        );
        let mut out = [0.0; 3];
        let goals = [DVec3::ZERO, DVec3::X * 0.07, DVec3::X * 0.3];
        goal_clearances(&goals, &mut out);
        assert_eq!(out, [0.07, 0.07, 0.3 - 0.07]);
        let mut lone = [0.0];
        goal_clearances(&goals[..1], &mut lone);
        assert_eq!(lone, [f64::INFINITY]);
    }

    #[test]
    fn paper_arbitration_is_the_plain_blend() {
        let cfg = AssistConfig {
            arbitration: ArbitrationKind::Paper,
            ..AssistConfig::default()
        };
        let mut a = Arbitration::new(cfg);
        for (u, p, c) in [
            (DVec3::X * 0.2, DVec3::Y * 0.1, 0.9),
            (DVec3::NEG_X * 0.3, DVec3::Y * 0.1, 0.4),
        ] {
            let (got, want) = (
                a.step(u, p, Prediction::new(c, f64::INFINITY), 0.02),
                blend(&cfg, u, p, c),
            );
            assert_eq!((got.velocity, got.alpha), (want.velocity, want.alpha));
            assert_eq!(got.plan, p);
        }
        assert_eq!(a.gate(), 1.0);
    }

    #[test]
    fn hands_back_when_the_operator_disagrees_and_returns_when_it_agrees() {
        let mut a = Arbitration::new(agreement());
        let p = DVec3::Y * 0.2;
        // Agreeing: full α(1) = α_max.
        let b = a.step(DVec3::Y * 0.2, p, Prediction::new(1.0, f64::INFINITY), 0.02);
        assert!((b.alpha - agreement().alpha_max).abs() < 1e-12);
        // One sample 90° away is no verdict yet ...
        a.step(DVec3::X * 0.2, p, Prediction::new(1.0, f64::INFINITY), 0.02);
        assert!(a.gate() > 0.9, "{}", a.gate());
        // ... steering 90° away for a while is: the gate closes.
        for _ in 0..100 {
            a.step(DVec3::X * 0.2, p, Prediction::new(1.0, f64::INFINITY), 0.02);
        }
        assert_eq!(a.gate(), 0.0);
        assert_eq!(
            a.step(DVec3::X * 0.2, p, Prediction::new(1.0, f64::INFINITY), 0.02)
                .alpha,
            0.0
        );
        // Agreeing again: it opens.
        for _ in 0..100 {
            a.step(DVec3::Y * 0.2, p, Prediction::new(1.0, f64::INFINITY), 0.02);
        }
        assert_eq!(a.gate(), 1.0);
        // A still hand carries no direction: the gate holds.
        a.step(DVec3::ZERO, p, Prediction::new(1.0, f64::INFINITY), 0.02);
        assert_eq!(a.gate(), 1.0);
        a.reset();
        assert_eq!(a.gate(), 1.0);
    }

    #[test]
    fn the_plan_follows_the_operators_pace_and_never_brakes_it() {
        let mut a = Arbitration::new(agreement());
        let p = DVec3::new(0.0, 0.1, 0.0);
        // At rest (smoothed speed 0): the whole plan, at least at the approach speed.
        let fast = a.shaped_plan(DVec3::new(0.0, 0.3, 0.0), p);
        assert!((fast - DVec3::new(0.0, 0.3, 0.0)).length() < 1e-12);
        assert_eq!(a.shaped_plan(DVec3::ZERO, p), p);
        let slow_plan = a.shaped_plan(DVec3::ZERO, p * 0.1);
        assert!(
            (slow_plan - DVec3::new(0.0, 0.06, 0.0)).length() < 1e-12,
            "{slow_plan}"
        );
        assert_eq!(a.shaped_plan(DVec3::ZERO, DVec3::ZERO), DVec3::ZERO);
        // Within the speed limit, even for a command beyond it.
        assert!(a.shaped_plan(DVec3::X * 10.0, p).length() <= agreement().speed_limit);
        // A fast operator: the plan acts along its line only, at least at its speed.
        for _ in 0..50 {
            a.step(
                DVec3::new(0.1, 0.3, 0.0),
                DVec3::new(0.0, 0.4, 0.0),
                Prediction::new(1.0, f64::INFINITY),
                0.02,
            );
        }
        let u = DVec3::new(0.1, 0.3, 0.0);
        let shaped = a.shaped_plan(u, DVec3::new(0.0, 0.4, 0.0));
        assert!(shaped.cross(u).length() < 1e-9, "{shaped}");
        assert!(shaped.length() >= u.length() - 1e-12);
        // A still operator: the plan at most pace_ratio × approach_speed, however fast the
        // model would go (`a` moved fast, so read the bound off a fresh one).
        let still = Arbitration::new(agreement());
        let far = still.shaped_plan(DVec3::ZERO, DVec3::new(0.0, 0.45, 0.0));
        let bound = agreement().pace_ratio * agreement().approach_speed;
        assert!((far.length() - bound).abs() < 1e-12, "{far}");
        let unbounded = Arbitration::new(AssistConfig {
            pace_ratio: 0.0,
            ..agreement()
        });
        assert_eq!(
            unbounded.shaped_plan(DVec3::ZERO, DVec3::new(0.0, 0.45, 0.0)),
            DVec3::new(0.0, 0.45, 0.0)
        );
        // Behind the operator: still never a brake.
        let behind = a.shaped_plan(u, DVec3::new(0.0, -0.4, 0.0));
        assert!(behind.dot(u) >= u.length_squared() - 1e-12);
        // Huge commands whose lengths overflow leave the gate as it was (found by
        // tests/integration/reliability_props.rs: the gate became NaN, and so did α).
        let mut a = Arbitration::new(agreement());
        a.step(
            DVec3::splat(1e300),
            DVec3::new(f64::MAX, 1e300, 1e300),
            Prediction::new(1.0, f64::INFINITY),
            0.02,
        );
        assert_eq!(a.gate(), 1.0);
        // Non-finite input: α = 0 and u passes.
        let mut a = Arbitration::new(agreement());
        let b = a.step(
            DVec3::X * 0.1,
            DVec3::splat(f64::NAN),
            Prediction::new(1.0, f64::INFINITY),
            0.02,
        );
        assert_eq!(b.alpha, 0.0);
        assert_eq!(b.velocity, DVec3::X * 0.1);
    }
}
