//! The simulated operator in the loop, modelled on human motor control (the profiles and
//! their sources: `config/operators/*.toml`, `docs/operators.md`). Unlike
//! [`super::sim_user::SimulatedUser`], which moves its hand as if the robot were not there,
//! the operator looks at the robot and steers it towards its goal through the device, so it
//! sees (and fights) the assistance. It is deliberately **not** the behaviour model: its
//! reaches are minimum-jerk movements, so the learned f̂ approximates its average style and
//! never reproduces a reach exactly.
//!
//! Per step the operator
//! - sees the robot as it was one reaction delay τ ago, and predicts where it is now by
//!   adding the commands it *intended* since then (an efference copy: the motor noise, the
//!   tremor and a corrupted device are not in it; they show only through vision, late);
//! - re-plans every Δ s (Δ = 0: every step) and executes the plan open-loop in between
//!   (intermittent control, van de Kamp et al. 2013). A plan is a reach: a quintic from the
//!   believed state to the goal (the minimum-jerk profile of Flash & Hogan 1985) plus the
//!   jerk-minimal bump through a via point beside the straight line, which carries the
//!   operator's style (a sideways bias, the same every time, plus a per-trial deviation).
//!   A reach lasts what Fitts' law says, MT = a + b·log2(D/W + 1). A re-plan during a reach
//!   keeps its end time and starts from the believed position with the plan's velocity and
//!   acceleration (so a robot that is ahead is driven more gently, one that lags harder);
//!   once a reach is over and the robot is not within W/2, a new, straight corrective
//!   submovement follows, again lasting what Fitts' law says for the remaining distance;
//! - adds signal-dependent motor noise (per axis SD = k·‖u‖, low-pass below 2 Hz) and
//!   physiological tremor (band 8–12 Hz, a position amplitude, so its velocity is what the
//!   hand's finite differences see);
//! - corrects what the assistance did against it, as the study's first operator did: the
//!   sideways and backwards part of the difference between the robot's motion and the
//!   command that caused it is integrated into a correction that pushes back (the forward
//!   part, help towards the goal, is accepted);
//! - on a degraded device, holds its previous command with `hold_probability` per step, and
//!   suffers a Markov corruption (on with `corruption_on_probability`, off with
//!   `corruption_off_probability` per step) during which the command's direction is random
//!   at the same speed;
//! - holds still (dwells) once it sees the robot within W/2 of the goal, and lets go after
//!   `dwell_s`; it steers back if it sees the robot leave;
//! - steers round the scene's obstacles ([`Operator::with_obstacles`]): where a reach's
//!   straight line passes closer than [`OBSTACLE_CLEARANCE_M`] to a sphere's surface, its
//!   via point moves out, away from the centre (on the style's side when the line goes
//!   through it), far enough that the bumped path clears it where the line passes it. A
//!   person plans round what they see; nothing of the assistance's margin is in it.
//!
//! Device mappings: in position control the hand's velocity is the command (the hand path is
//! ∫u); in velocity control the hand's deflection from a home point is the command, and the
//! hand reaches a new deflection with a first-order lag. Seeded and reproducible; a step
//! allocates nothing (the delay lines are allocated once).

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::assist::{clamp_speed, Obstacles};

/// How far outside an obstacle's surface the operator plans to pass, m.
pub const OBSTACLE_CLEARANCE_M: f64 = 0.04;

/// Where along a reach (fraction of the straight line) a via point can still move its path:
/// near either end the bump vanishes, and an obstacle there is left to the fixture.
const VIA_REACH: std::ops::RangeInclusive<f64> = 0.1..=0.9;

/// How the operator's hand maps to the robot command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DeviceMapping {
    /// u = the hand's velocity (a tracked hand, a haptic device in position mode).
    Position,
    /// u = gain × the hand's deflection from home (a joystick, a SpaceMouse).
    Velocity,
}

/// The built-in profiles, in report order.
pub const PROFILES: [&str; 3] = ["expert", "novice", "degraded"];

const EXPERT_TOML: &str = include_str!("../../config/operators/expert.toml");
const NOVICE_TOML: &str = include_str!("../../config/operators/novice.toml");
const DEGRADED_TOML: &str = include_str!("../../config/operators/degraded.toml");

/// Low-pass cut-off of the motor noise, Hz: 98.9 % of voluntary-movement power lies below
/// 2 Hz (Riviere, Rader & Khosla 1997).
const NOISE_CUTOFF_HZ: f64 = 2.0;

/// A re-plan closer than this to the end of a reach keeps the plan: a quintic over a
/// vanishing time would ask for unbounded speed, and people do not re-aim the last instant
/// of a movement either (they follow it with a corrective submovement).
const MIN_REPLAN_S: f64 = 0.15;

/// The operator's parameters. Distances in metres, times in seconds. The fields of the
/// issue's profile table come first; the rest are the loop's and have the same value for
/// every built-in profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OperatorConfig {
    /// The profile's name (reports use it).
    pub name: String,
    /// How old the robot state the operator reacts to is (visual-motor delay τ).
    pub reaction_delay_s: f64,
    /// Interval Δ between re-plans; 0 re-plans every step (continuous control).
    pub replan_interval_s: f64,
    /// k: per-axis SD of the motor noise as a fraction of the commanded speed.
    pub motor_noise: f64,
    /// Fitts' law intercept a, s.
    pub fitts_a_s: f64,
    /// Fitts' law slope b, s per bit.
    pub fitts_b_s_per_bit: f64,
    /// Target width W of Fitts' law; the operator settles within W/2 of the goal.
    pub target_width_m: f64,
    /// RMS of the physiological tremor of the hand (all three axes together), m.
    pub tremor_rms_m: f64,
    /// The tremor's band [low, high], Hz; each trial draws its frequency per axis from it.
    pub tremor_hz: [f64; 2],
    /// The via point's sideways offset from the straight line, the same every reach (the
    /// operator's style: its approaches curve the same way), m. Positive: to the left of the
    /// direction of motion seen from above (+z).
    pub style_bias_m: f64,
    /// Per-trial SD of the via point's offset, sideways and vertically, m.
    pub style_spread_m: f64,
    /// Probability per step that the device repeats its previous command.
    pub hold_probability: f64,
    /// Probability per step that the Markov corruption turns on (while off).
    pub corruption_on_probability: f64,
    /// Probability per step that it turns off (while on).
    pub corruption_off_probability: f64,
    pub mapping: DeviceMapping,
    /// Samples per second of the loop.
    pub rate_hz: f64,
    /// The fastest it commands (the assistance's speed limit: the device command is clamped
    /// to it anyway), m/s.
    pub max_speed: f64,
    /// Gain (1/s) of the correction against the assistance's sideways or backwards pull.
    pub correction_gain: f64,
    /// Time constant (s) with which an unneeded correction fades.
    pub correction_time_s: f64,
    /// Once the robot is within W/2 of the goal the operator holds still for this long,
    /// then lets go (the trial's success criterion uses the same dwell).
    pub dwell_s: f64,
    /// Velocity control: m/s of command per metre of deflection.
    pub velocity_gain: f64,
    /// Velocity control: time constant of the hand reaching a deflection, s.
    pub hand_lag_s: f64,
    pub seed: u64,
}

impl Default for OperatorConfig {
    /// The `novice` profile's values (the profile the default arbitration was chosen on).
    fn default() -> Self {
        Self {
            name: "novice".into(),
            reaction_delay_s: 0.15,
            replan_interval_s: 0.35,
            motor_noise: 0.3,
            fitts_a_s: 1.07,
            fitts_b_s_per_bit: 0.51,
            target_width_m: 0.02,
            tremor_rms_m: 50e-6,
            tremor_hz: [8.0, 12.0],
            style_bias_m: 0.04,
            style_spread_m: 0.02,
            hold_probability: 0.0,
            corruption_on_probability: 0.0,
            corruption_off_probability: 0.1,
            mapping: DeviceMapping::Position,
            rate_hz: 50.0,
            max_speed: 0.5,
            correction_gain: 4.0,
            correction_time_s: 1.0,
            dwell_s: 0.5,
            velocity_gain: 2.5,
            hand_lag_s: 0.08,
            seed: 1,
        }
    }
}

/// Why an operator configuration cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_name}: operator.{field}: {reason}")]
pub struct OperatorConfigError {
    /// The file (or built-in profile) the value came from.
    pub source_name: String,
    pub field: &'static str,
    pub reason: String,
}

impl OperatorConfig {
    /// One of [`PROFILES`].
    pub fn builtin(name: &str) -> Result<Self, OperatorConfigError> {
        let text = match name {
            "expert" => EXPERT_TOML,
            "novice" => NOVICE_TOML,
            "degraded" => DEGRADED_TOML,
            other => {
                return Err(OperatorConfigError {
                    source_name: format!("operator {other:?}"),
                    field: "name",
                    reason: format!("unknown profile (built in: {})", PROFILES.join(", ")),
                })
            }
        };
        Self::from_toml(text, &format!("built-in profile {name}"))
    }

    /// Parses and validates a profile file's text; `origin` names it in errors. Fields left
    /// out keep [`OperatorConfig::default`]'s values.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, OperatorConfigError> {
        let de = toml::Deserializer::new(text);
        let cfg: Self = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            OperatorConfigError {
                source_name: origin.to_string(),
                field: "(file)",
                reason: format!("at {path}: {}", e.into_inner().message().trim()),
            }
        })?;
        cfg.validate().map_err(|e| OperatorConfigError {
            source_name: origin.to_string(),
            ..e
        })?;
        Ok(cfg)
    }

    /// A profile by built-in name or from a TOML file.
    pub fn load(name_or_path: &str) -> Result<Self, OperatorConfigError> {
        if PROFILES.contains(&name_or_path) {
            return Self::builtin(name_or_path);
        }
        let path = std::path::Path::new(name_or_path);
        let text = std::fs::read_to_string(path).map_err(|e| OperatorConfigError {
            source_name: path.display().to_string(),
            field: "(file)",
            reason: format!(
                "cannot read it ({e}); a profile is a built-in name ({}) or a TOML file",
                PROFILES.join(", ")
            ),
        })?;
        let mut cfg = Self::from_toml(&text, &path.display().to_string())?;
        if cfg.name.is_empty() {
            cfg.name = path
                .file_stem()
                .map_or_else(|| "operator".into(), |s| s.to_string_lossy().into_owned());
        }
        Ok(cfg)
    }

    /// Refuses values that make the model meaningless, naming the field.
    pub fn validate(&self) -> Result<(), OperatorConfigError> {
        let prob = |v: f64| (0.0..=1.0).contains(&v);
        let checks: [(&'static str, f64, bool); 20] = [
            (
                "reaction_delay_s",
                self.reaction_delay_s,
                (0.0..=2.0).contains(&self.reaction_delay_s),
            ),
            (
                "replan_interval_s",
                self.replan_interval_s,
                (0.0..=5.0).contains(&self.replan_interval_s),
            ),
            (
                "motor_noise",
                self.motor_noise,
                (0.0..=2.0).contains(&self.motor_noise),
            ),
            (
                "fitts_a_s",
                self.fitts_a_s,
                self.fitts_a_s > 0.0 && self.fitts_a_s <= 30.0,
            ),
            (
                "fitts_b_s_per_bit",
                self.fitts_b_s_per_bit,
                (0.0..=10.0).contains(&self.fitts_b_s_per_bit),
            ),
            (
                "target_width_m",
                self.target_width_m,
                self.target_width_m > 0.0 && self.target_width_m <= 1.0,
            ),
            (
                "tremor_rms_m",
                self.tremor_rms_m,
                (0.0..=0.01).contains(&self.tremor_rms_m),
            ),
            ("tremor_hz", self.tremor_hz[0], self.tremor_hz[0] > 0.0),
            (
                "tremor_hz",
                self.tremor_hz[1],
                self.tremor_hz[1] >= self.tremor_hz[0],
            ),
            (
                "style_bias_m",
                self.style_bias_m,
                self.style_bias_m.abs() <= 1.0,
            ),
            (
                "style_spread_m",
                self.style_spread_m,
                (0.0..=1.0).contains(&self.style_spread_m),
            ),
            (
                "hold_probability",
                self.hold_probability,
                prob(self.hold_probability) && self.hold_probability < 1.0,
            ),
            (
                "corruption_on_probability",
                self.corruption_on_probability,
                prob(self.corruption_on_probability),
            ),
            (
                "corruption_off_probability",
                self.corruption_off_probability,
                prob(self.corruption_off_probability)
                    && (self.corruption_off_probability > 0.0
                        || self.corruption_on_probability == 0.0),
            ),
            (
                "rate_hz",
                self.rate_hz,
                self.rate_hz > 0.0 && self.rate_hz <= 10_000.0,
            ),
            ("max_speed", self.max_speed, self.max_speed > 0.0),
            (
                "correction_gain",
                self.correction_gain,
                self.correction_gain >= 0.0,
            ),
            (
                "correction_time_s",
                self.correction_time_s,
                self.correction_time_s > 0.0,
            ),
            (
                "dwell_s",
                self.dwell_s,
                (0.0..=60.0).contains(&self.dwell_s),
            ),
            (
                "velocity_gain",
                self.velocity_gain,
                self.velocity_gain > 0.0,
            ),
        ];
        for (field, v, ok) in checks {
            if !(v.is_finite() && ok) {
                return Err(OperatorConfigError {
                    source_name: self.name.clone(),
                    field,
                    reason: format!("out of range: {v}"),
                });
            }
        }
        if !(self.hand_lag_s.is_finite() && self.hand_lag_s >= 0.0) {
            return Err(OperatorConfigError {
                source_name: self.name.clone(),
                field: "hand_lag_s",
                reason: format!("out of range: {}", self.hand_lag_s),
            });
        }
        if self.tremor_hz[1] * 2.0 > self.rate_hz && self.tremor_rms_m > 0.0 {
            return Err(OperatorConfigError {
                source_name: self.name.clone(),
                field: "tremor_hz",
                reason: format!(
                    "{} Hz is above the loop's Nyquist frequency ({} Hz at rate_hz {})",
                    self.tremor_hz[1],
                    self.rate_hz / 2.0,
                    self.rate_hz
                ),
            });
        }
        Ok(())
    }

    /// The reaction delay in whole samples.
    pub fn delay_steps(&self) -> usize {
        (self.reaction_delay_s * self.rate_hz).round() as usize
    }

    /// The re-plan interval in whole samples (at least 1).
    pub fn replan_steps(&self) -> usize {
        ((self.replan_interval_s * self.rate_hz).round() as usize).max(1)
    }

    /// Fitts' law: the duration of a reach over `distance`.
    pub fn movement_time(&self, distance: f64) -> f64 {
        self.fitts_a_s + self.fitts_b_s_per_bit * (distance / self.target_width_m + 1.0).log2()
    }

    /// Where the operator counts the robot as at the goal: W/2.
    pub fn settle_radius(&self) -> f64 {
        self.target_width_m / 2.0
    }
}

/// The jerk-minimal lateral bump through a via point at mid-time (Flash & Hogan 1985): zero
/// position, velocity and acceleration at both ends, 1 at τ = 1/2, a quintic on each half
/// (continuous up to the fourth derivative). Returns (y, dy/dτ).
fn via_bump(tau: f64) -> (f64, f64) {
    let left = |t: f64| {
        let t2 = t * t;
        (
            (160.0 * t2 * t - 400.0 * t2 * t2 + 256.0 * t2 * t2 * t) / 3.0,
            (480.0 * t2 - 1600.0 * t2 * t + 1280.0 * t2 * t2) / 3.0,
        )
    };
    if !(0.0..=1.0).contains(&tau) {
        (0.0, 0.0)
    } else if tau <= 0.5 {
        left(tau)
    } else {
        let (y, dy) = left(1.0 - tau);
        (y, -dy)
    }
}

/// The minimum-jerk position fraction at time fraction τ (from rest to rest).
fn min_jerk(tau: f64) -> f64 {
    tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)
}

/// The time fraction at which a minimum-jerk movement has covered `fraction` of its way
/// (bisection: the profile is monotone).
fn min_jerk_time(fraction: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if min_jerk(mid) < fraction {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// A quintic from (p0, v0, a0) to (goal, 0, 0) over `duration`: minimum jerk with the
/// initial state of an ongoing movement.
#[derive(Debug, Clone, Copy)]
struct Quintic {
    c: [DVec3; 6],
}

impl Quintic {
    fn new(p0: DVec3, v0: DVec3, a0: DVec3, goal: DVec3, t: f64) -> Self {
        let d = goal - p0;
        let (t2, t3) = (t * t, t * t * t);
        Self {
            c: [
                p0,
                v0,
                a0 * 0.5,
                (d * 20.0 - v0 * (12.0 * t) - a0 * (3.0 * t2)) / (2.0 * t3),
                (d * -30.0 + v0 * (16.0 * t) + a0 * (3.0 * t2)) / (2.0 * t3 * t),
                (d * 12.0 - v0 * (6.0 * t) - a0 * t2) / (2.0 * t3 * t2),
            ],
        }
    }

    /// Position, velocity and acceleration at `s` s from its start.
    fn at(&self, s: f64) -> (DVec3, DVec3, DVec3) {
        let c = &self.c;
        let p = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))));
        let v = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])));
        let a = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]));
        (p, v, a)
    }
}

/// A reach in progress: a straight quintic (re-planned as the operator sees the robot) plus
/// the style's via-point bump, fixed when the reach began.
#[derive(Debug, Clone, Copy)]
struct Reach {
    /// The step the reach began at and its duration.
    begun: usize,
    duration: f64,
    /// The step the straight part was last planned at, and the plan.
    based: usize,
    base: Quintic,
    /// The via point's offset from the straight line (zero for a corrective submovement).
    via: DVec3,
}

impl Reach {
    /// The planned hand velocity and the straight part's velocity and acceleration at step
    /// `k`, or `None` once the reach is over.
    fn at(&self, k: usize, dt: f64) -> Option<(DVec3, DVec3, DVec3)> {
        let s = (k - self.begun) as f64 * dt;
        if s >= self.duration {
            return None;
        }
        let (_, v, a) = self.base.at((k - self.based) as f64 * dt);
        let dy = via_bump(s / self.duration).1;
        Some((v + self.via * (dy / self.duration), v, a))
    }

    fn bump(&self, k: usize, dt: f64) -> DVec3 {
        let s = (k - self.begun) as f64 * dt;
        self.via * via_bump(s / self.duration).0
    }

    fn remaining(&self, k: usize, dt: f64) -> f64 {
        self.duration - (k - self.begun) as f64 * dt
    }
}

/// What the operator does in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OperatorOutput {
    /// The device command u (m/s): what the robot does without assistance.
    pub command: DVec3,
    /// Where the hand (the tracked device) is: the pose a recorder or the pipeline sees.
    pub hand: DVec3,
    /// The goal the operator currently wants.
    pub target: DVec3,
    /// Holding still at the goal.
    pub dwelling: bool,
    /// The dwell is over: the operator has let go.
    pub done: bool,
}

/// The operator steering a robot towards `target`.
#[derive(Debug, Clone)]
pub struct Operator {
    cfg: OperatorConfig,
    rng: ChaCha8Rng,
    target: DVec3,
    change: Option<(usize, DVec3)>,
    /// Robot positions seen, the commands intended (efference copy) and the commands sent,
    /// for the last `delay + 2` steps.
    seen: Vec<DVec3>,
    intended: Vec<DVec3>,
    sent: Vec<DVec3>,
    step: usize,
    reach: Option<Reach>,
    last_plan: Option<usize>,
    /// This trial's deviation of the via point (sideways, vertical), drawn once.
    deviation: (f64, f64),
    noise: [DVec3; 2],
    tremor_freq: DVec3,
    tremor_phase: DVec3,
    tremor_amp: f64,
    tremor_prev: DVec3,
    corrupted: bool,
    correction: DVec3,
    /// Velocity control: the lagged deflection's command, without the tremor.
    lagged: DVec3,
    command: DVec3,
    hand: DVec3,
    home: DVec3,
    dwell_since: Option<usize>,
    done: bool,
    /// What it steers round.
    obstacles: Obstacles,
}

impl Operator {
    /// An operator whose hand starts at `start` (position control: the robot's start; velocity
    /// control: the home point) and who wants the robot at `target`.
    pub fn new(start: DVec3, target: DVec3, cfg: OperatorConfig) -> Self {
        let cap = cfg.delay_steps() + 2;
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
        let mut g = || -> f64 { StandardNormal.sample(&mut rng) };
        let deviation = (g() * cfg.style_spread_m, g() * cfg.style_spread_m);
        let [lo, hi] = cfg.tremor_hz;
        let mut band = || if hi > lo { rng.gen_range(lo..=hi) } else { lo };
        let tremor_freq = DVec3::new(band(), band(), band());
        let tau = std::f64::consts::TAU;
        let tremor_phase = DVec3::new(
            rng.gen_range(0.0..tau),
            rng.gen_range(0.0..tau),
            rng.gen_range(0.0..tau),
        );
        // Per-axis amplitude of a sinusoid whose three axes together have the RMS asked for.
        let tremor_amp = cfg.tremor_rms_m * (2.0f64 / 3.0).sqrt();
        let tremor_prev = tremor_phase.to_array().map(f64::sin);
        Self {
            rng,
            target,
            change: None,
            seen: vec![start; cap],
            intended: vec![DVec3::ZERO; cap],
            sent: vec![DVec3::ZERO; cap],
            step: 0,
            reach: None,
            last_plan: None,
            deviation,
            noise: [DVec3::ZERO; 2],
            tremor_freq,
            tremor_phase,
            tremor_amp,
            tremor_prev: DVec3::from_array(tremor_prev) * tremor_amp,
            corrupted: false,
            correction: DVec3::ZERO,
            lagged: DVec3::ZERO,
            command: DVec3::ZERO,
            hand: start,
            home: start,
            dwell_since: None,
            done: false,
            obstacles: Obstacles::none(),
            cfg,
        }
    }

    /// The operator steers round `obstacles` (see the module's docs).
    pub fn with_obstacles(mut self, obstacles: Obstacles) -> Self {
        self.obstacles = obstacles;
        self
    }

    /// At sample `step` the operator changes its mind and heads for `target` instead.
    pub fn change_mind_at(mut self, step: usize, target: DVec3) -> Self {
        self.change = Some((step, target));
        self
    }

    pub fn config(&self) -> &OperatorConfig {
        &self.cfg
    }

    pub fn target(&self) -> DVec3 {
        self.target
    }

    fn gauss3(&mut self) -> DVec3 {
        let mut g = || -> f64 { StandardNormal.sample(&mut self.rng) };
        DVec3::new(g(), g(), g())
    }

    /// The via point's offset for a reach from `from` to the target: the style's sideways
    /// bias plus this trial's deviation, perpendicular to the line.
    fn via_offset(&self, from: DVec3) -> DVec3 {
        let line = self.target - from;
        let Some(dir) = line.try_normalize() else {
            return DVec3::ZERO;
        };
        let side = DVec3::Z.cross(dir).try_normalize().unwrap_or(DVec3::X);
        let up = dir.cross(side);
        side * (self.cfg.style_bias_m + self.deviation.0) + up * self.deviation.1
    }

    /// `via` for a reach from `from` to the target, moved out so that the path passes every
    /// obstacle by [`OBSTACLE_CLEARANCE_M`] where its straight line comes closest to it.
    fn round_obstacles(&self, from: DVec3, mut via: DVec3) -> DVec3 {
        let line = self.target - from;
        let len2 = line.length_squared();
        if len2 <= 0.0 || !len2.is_finite() {
            return via;
        }
        for o in self.obstacles.spheres() {
            let c = DVec3::from_array(o.center);
            let along = (c - from).dot(line) / len2;
            if !VIA_REACH.contains(&along) {
                continue;
            }
            // The bump's height where the straight part passes the obstacle.
            let bump = via_bump(min_jerk_time(along)).0;
            let passing = from + line * along;
            let off = passing - c;
            let dist = off.length();
            let dir = if dist > 1e-6 {
                off / dist
            } else {
                // Straight through the centre: round it on the style's side.
                via.try_normalize()
                    .or_else(|| DVec3::Z.cross(line).try_normalize())
                    .unwrap_or(DVec3::X)
            };
            let needed = (o.radius + OBSTACLE_CLEARANCE_M - dist) / bump;
            let have = via.dot(dir);
            if have < needed {
                via += dir * (needed - have);
            }
        }
        via
    }

    /// A new reach from `from` (at rest, or with the plan's `v0`, `a0`) at step `k`.
    fn new_reach(&mut self, k: usize, from: DVec3, v0: DVec3, a0: DVec3, primary: bool) {
        let duration = self.cfg.movement_time(from.distance(self.target));
        let via = if primary {
            self.via_offset(from)
        } else {
            DVec3::ZERO
        };
        let via = self.round_obstacles(from, via);
        self.reach = Some(Reach {
            begun: k,
            duration,
            based: k,
            base: Quintic::new(from, v0, a0, self.target, duration),
            via,
        });
    }

    /// Re-plans at step `k` from the believed robot position.
    fn replan(&mut self, k: usize, believed: DVec3, settled: bool) {
        let dt = 1.0 / self.cfg.rate_hz;
        self.last_plan = Some(k);
        if settled {
            self.reach = None;
            return;
        }
        match self.reach {
            Some(r) if r.remaining(k, dt) >= MIN_REPLAN_S => {
                if let Some((_, v, a)) = r.at(k, dt) {
                    // The straight part starts again from where the robot is believed to be
                    // (less the bump it is meant to be on), keeping the reach's end time.
                    let from = believed - r.bump(k, dt);
                    self.reach = Some(Reach {
                        based: k,
                        base: Quintic::new(from, v, a, self.target, r.remaining(k, dt)),
                        ..r
                    });
                }
            }
            Some(r) if r.at(k, dt).is_some() => {}
            _ => self.new_reach(k, believed, DVec3::ZERO, DVec3::ZERO, false),
        }
    }

    /// The motor noise's low-pass state, unit variance per axis: two first-order sections
    /// at the cut-off.
    fn motor_noise(&mut self, dt: f64) -> DVec3 {
        let rho = (-std::f64::consts::TAU * NOISE_CUTOFF_HZ * dt).exp();
        let white = self.gauss3();
        self.noise[0] = self.noise[0] * rho + white * (1.0 - rho * rho).sqrt();
        self.noise[1] = self.noise[1] * rho + self.noise[0] * (1.0 - rho);
        // Var of the second section with a unit-variance first: (1 + ρ²) / (1 + ρ)².
        self.noise[1] * ((1.0 + rho) / (1.0 + rho * rho).sqrt())
    }

    /// The tremor's position offset at step `k`.
    fn tremor(&self, k: usize, dt: f64) -> DVec3 {
        let t = k as f64 * dt;
        let arg = self.tremor_freq * (std::f64::consts::TAU * t) + self.tremor_phase;
        DVec3::from_array(arg.to_array().map(f64::sin)) * self.tremor_amp
    }

    /// One sample: the operator sees the robot now at `robot` (it reacts to the state one
    /// delay ago) and emits the device command. Never allocates.
    pub fn step(&mut self, robot: DVec3) -> OperatorOutput {
        let cap = self.seen.len();
        let k = self.step;
        let dt = 1.0 / self.cfg.rate_hz;
        let mut changed = false;
        if let Some((at, t)) = self.change {
            if at == k {
                self.target = t;
                self.dwell_since = None;
                changed = true;
            }
        }
        self.seen[k % cap] = robot;
        let delay = self.cfg.delay_steps();
        let d = delay.min(k);
        // What is on the operator's screen, and the motion it saw.
        let observed = self.seen[(k - d) % cap];
        let seen_motion = if k > d {
            (observed - self.seen[(k - d - 1) % cap]) / dt
        } else {
            DVec3::ZERO
        };
        // The command that produced that motion, and those intended since (efference copy).
        let caused_by = if k > d {
            self.sent[(k - d - 1) % cap]
        } else {
            seen_motion
        };
        let mut in_flight = DVec3::ZERO;
        for j in (k - d)..k {
            in_flight += self.intended[j % cap] * dt;
        }
        let believed = observed + in_flight;

        let radius = self.cfg.settle_radius();
        let settled =
            observed.distance(self.target) <= radius && believed.distance(self.target) <= radius;
        if settled && self.dwell_since.is_none() {
            self.dwell_since = Some(k);
        }
        if !settled && observed.distance(self.target) > radius {
            // Pushed off the goal while holding still: steer back, then dwell again.
            self.dwell_since = None;
        }
        if let Some(s) = self.dwell_since {
            if (k - s) as f64 * dt >= self.cfg.dwell_s {
                self.done = true;
            }
        }
        let reacting = k >= delay;
        if reacting {
            if changed && !settled {
                // A change of mind is the operator's own: it re-aims at once, from the
                // motion it is making.
                let (v, a) = match self.reach.and_then(|r| r.at(k, dt)) {
                    Some((vel, _, acc)) => (vel, acc),
                    None => (DVec3::ZERO, DVec3::ZERO),
                };
                self.last_plan = Some(k);
                self.new_reach(k, believed, v, a, true);
            } else if self.last_plan.is_none() {
                self.last_plan = Some(k);
                if !settled {
                    self.new_reach(k, believed, DVec3::ZERO, DVec3::ZERO, true);
                }
            } else if self.cfg.replan_interval_s == 0.0
                || self
                    .last_plan
                    .is_some_and(|p| k - p >= self.cfg.replan_steps())
            {
                self.replan(k, believed, settled);
            }
        }
        let planned = self
            .reach
            .and_then(|r| r.at(k, dt))
            .map_or(DVec3::ZERO, |(v, _, _)| v);

        // Correction: the part of the unexpected motion that went sideways or backwards.
        let to_goal = self.target - believed;
        let deviation = seen_motion - caused_by;
        let dir = to_goal.try_normalize().unwrap_or(DVec3::ZERO);
        let along = deviation.dot(dir);
        let against = deviation - dir * along.max(0.0);
        let leak = (dt / self.cfg.correction_time_s).min(1.0);
        self.correction =
            self.correction * (1.0 - leak) - against * (self.cfg.correction_gain * dt);
        self.correction = clamp_speed(self.correction, self.cfg.max_speed);
        let dwelling = self.dwell_since.is_some();
        let noise = self.motor_noise(dt);
        let tremor = self.tremor(k + 1, dt);
        let tremor_velocity = (tremor - self.tremor_prev) / dt;
        self.tremor_prev = tremor;
        let intended = if dwelling || !reacting {
            // Holding still at the goal, or not yet reacting to the start of the trial.
            self.correction = DVec3::ZERO;
            DVec3::ZERO
        } else {
            clamp_speed(planned + self.correction, self.cfg.max_speed)
        };
        let noisy = clamp_speed(
            intended + noise * (self.cfg.motor_noise * planned.length()),
            self.cfg.max_speed,
        );
        // The device: the Markov corruption and the held command.
        if self.corrupted {
            if self.rng.gen_bool(self.cfg.corruption_off_probability) {
                self.corrupted = false;
            }
        } else if self.cfg.corruption_on_probability > 0.0
            && self.rng.gen_bool(self.cfg.corruption_on_probability)
        {
            self.corrupted = true;
        }
        let held = self.cfg.hold_probability > 0.0 && self.rng.gen_bool(self.cfg.hold_probability);
        let fresh = if self.corrupted {
            let random = self.gauss3().try_normalize().unwrap_or(DVec3::X);
            random * noisy.length()
        } else {
            noisy
        };
        match self.cfg.mapping {
            DeviceMapping::Position => {
                let u = if held {
                    self.command
                } else {
                    fresh + tremor_velocity
                };
                self.command = u;
                self.hand += u * dt;
            }
            DeviceMapping::Velocity => {
                if !held {
                    let a = if self.cfg.hand_lag_s > 0.0 {
                        (dt / self.cfg.hand_lag_s).min(1.0)
                    } else {
                        1.0
                    };
                    // The hand's deflection follows the wanted command with a lag; the
                    // tremor shakes the deflection, so it is in the command.
                    self.lagged += (fresh - self.lagged) * a;
                    self.command = self.lagged + tremor * self.cfg.velocity_gain;
                }
                self.hand = self.home + self.command / self.cfg.velocity_gain;
            }
        }
        self.intended[k % cap] = intended;
        self.sent[k % cap] = self.command;
        self.step += 1;
        OperatorOutput {
            command: self.command,
            hand: self.hand,
            target: self.target,
            dwelling,
            done: self.done,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs the loop with a robot that executes `u + push(robot)`; returns the robot path.
    pub(crate) fn run(
        op: &mut Operator,
        start: DVec3,
        push: impl Fn(DVec3) -> DVec3,
        steps: usize,
    ) -> (Vec<DVec3>, Vec<OperatorOutput>) {
        let dt = 1.0 / op.config().rate_hz;
        let mut x = start;
        let mut path = vec![x];
        let mut outs = Vec::new();
        for _ in 0..steps {
            let o = op.step(x);
            outs.push(o);
            if o.done {
                break;
            }
            x += (o.command + push(x)) * dt;
            path.push(x);
        }
        (path, outs)
    }

    fn profile(name: &str) -> OperatorConfig {
        OperatorConfig::builtin(name).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn the_operator_steers_round_a_ball_on_its_straight_line() {
        let (start, goal) = (DVec3::new(0.0, -0.55, 0.05), DVec3::new(0.0, -0.15, 0.05));
        let ball = crate::assist::Sphere {
            center: [0.0, -0.35, 0.05],
            // Wider than the style's own 4 cm curve, so a reach blind to it goes through.
            radius: 0.07,
        };
        let obstacles = Obstacles::new(&[ball], 0.02, 10.0).unwrap_or_else(|e| panic!("{e}"));
        let centre = DVec3::from_array(ball.center);
        for seed in 0..10 {
            let cfg = OperatorConfig {
                seed,
                ..profile("expert")
            };
            // Blind to it, the reach goes through the ball; seeing it, it goes round.
            let (blind, _) = run(
                &mut Operator::new(start, goal, cfg.clone()),
                start,
                |_| DVec3::ZERO,
                1000,
            );
            let mut seeing = Operator::new(start, goal, cfg).with_obstacles(obstacles);
            let (round, _) = run(&mut seeing, start, |_| DVec3::ZERO, 1000);
            let closest = |p: &[DVec3]| {
                p.iter()
                    .map(|x| x.distance(centre))
                    .fold(f64::INFINITY, f64::min)
            };
            assert!(
                closest(&blind) < ball.radius,
                "seed {seed}: the blind reach missed it"
            );
            assert!(
                closest(&round) > ball.radius + 0.01,
                "seed {seed}: {}",
                closest(&round)
            );
            let end = round.last().copied().unwrap_or(start);
            assert!(end.distance(goal) < 0.01, "seed {seed}: ended at {end}");
        }
    }

    #[test]
    fn via_bump_is_smooth_and_passes_the_via_point() {
        assert_eq!(via_bump(0.0), (0.0, 0.0));
        assert!((via_bump(0.5).0 - 1.0).abs() < 1e-12);
        assert!(via_bump(0.5).1.abs() < 1e-12);
        assert!(via_bump(1.0).0.abs() < 1e-12 && via_bump(1.0).1.abs() < 1e-12);
        // The velocity is the derivative of the position.
        for tau in [0.1, 0.3, 0.49, 0.7, 0.95] {
            let h = 1e-6;
            let num = (via_bump(tau + h).0 - via_bump(tau - h).0) / (2.0 * h);
            assert!((num - via_bump(tau).1).abs() < 1e-5, "{tau}");
        }
    }

    #[test]
    fn quintic_meets_its_boundary_conditions() {
        let q = Quintic::new(
            DVec3::new(0.1, 0.2, 0.0),
            DVec3::new(0.3, -0.1, 0.0),
            DVec3::new(-1.0, 0.5, 0.2),
            DVec3::new(0.5, 0.5, 0.1),
            1.3,
        );
        let (p, v, a) = q.at(0.0);
        assert!((p - DVec3::new(0.1, 0.2, 0.0)).length() < 1e-12);
        assert!((v - DVec3::new(0.3, -0.1, 0.0)).length() < 1e-12);
        assert!((a - DVec3::new(-1.0, 0.5, 0.2)).length() < 1e-12);
        let (p, v, a) = q.at(1.3);
        assert!((p - DVec3::new(0.5, 0.5, 0.1)).length() < 1e-9);
        assert!(v.length() < 1e-9 && a.length() < 1e-8);
    }

    #[test]
    fn builtin_profiles_load_and_bad_files_name_the_field() {
        for name in PROFILES {
            let p = profile(name);
            assert_eq!(p.name, name);
        }
        assert_eq!(profile("novice"), OperatorConfig::default());
        let e = OperatorConfig::from_toml("motor_noise = -1.0\n", "my.toml")
            .err()
            .unwrap_or_else(|| panic!("accepted"));
        assert_eq!(e.field, "motor_noise");
        assert!(
            e.to_string().starts_with("my.toml: operator.motor_noise"),
            "{e}"
        );
        let e = OperatorConfig::from_toml("motor_nois = 0.1\n", "my.toml")
            .err()
            .unwrap_or_else(|| panic!("accepted"));
        assert!(e.to_string().contains("motor_nois"), "{e}");
        let e = OperatorConfig::from_toml("mapping = \"joystick\"\n", "x.toml")
            .err()
            .unwrap_or_else(|| panic!("accepted"));
        assert!(e.to_string().contains("mapping"), "{e}");
        assert!(OperatorConfig::load("no-such-profile").is_err());
    }

    #[test]
    fn reach_lasts_what_fitts_law_says_and_dwells_at_the_goal() {
        let start = DVec3::new(0.1, -0.45, 0.05);
        let goal = DVec3::new(0.0, 0.0, 0.05);
        for name in ["expert", "novice"] {
            let cfg = OperatorConfig {
                motor_noise: 0.0,
                tremor_rms_m: 0.0,
                ..profile(name)
            };
            let mut a = Operator::new(start, goal, cfg.clone());
            let (pa, oa) = run(&mut a, start, |_| DVec3::ZERO, 2000);
            let last = oa.last().copied().unwrap_or_else(|| panic!("no output"));
            assert!(last.done, "{name} never let go");
            assert!(pa
                .last()
                .is_some_and(|p| p.distance(goal) <= cfg.settle_radius()));
            // Without noise the primary reach arrives: it dwells from about τ + MT.
            let first_dwell = oa.iter().position(|o| o.dwelling).unwrap_or(usize::MAX);
            let mt = cfg.movement_time(start.distance(goal));
            let expected = cfg.reaction_delay_s + mt;
            let got = first_dwell as f64 / cfg.rate_hz;
            assert!(
                got < expected + 0.1 + cfg.replan_interval_s,
                "{name}: {got} vs {expected}"
            );
            assert!(got > expected - 0.4 * mt, "{name}: {got} vs {expected}");
            // The via point: the path bulges to the left of the straight line.
            let dir = (goal - start).normalize();
            let left = DVec3::Z.cross(dir);
            let bulge = pa
                .iter()
                .map(|p| (*p - start).dot(left))
                .fold(f64::MIN, f64::max);
            assert!(bulge > 0.5 * cfg.style_bias_m, "{name}: {bulge}");
        }
    }

    #[test]
    fn seeded_reproducible_and_noise_makes_corrections() {
        let start = DVec3::new(0.1, -0.45, 0.05);
        let goal = DVec3::new(0.0, 0.0, 0.05);
        let cfg = profile("novice");
        let mut a = Operator::new(start, goal, cfg.clone());
        let mut b = Operator::new(start, goal, cfg.clone());
        let (pa, oa) = run(&mut a, start, |_| DVec3::ZERO, 3000);
        let (pb, _) = run(&mut b, start, |_| DVec3::ZERO, 3000);
        assert_eq!(pa, pb);
        assert!(oa.last().is_some_and(|o| o.done));
        let mut c = Operator::new(start, goal, OperatorConfig { seed: 2, ..cfg });
        let (pc, _) = run(&mut c, start, |_| DVec3::ZERO, 3000);
        assert_ne!(pa, pc);
    }

    #[test]
    fn motor_noise_is_unit_variance_and_slow() {
        let mut op = Operator::new(DVec3::ZERO, DVec3::X, profile("novice"));
        let n = 50_000;
        let mut sum2 = 0.0;
        let mut lag1 = 0.0;
        let mut prev = 0.0;
        for _ in 0..n {
            let x = op.motor_noise(0.02).x;
            sum2 += x * x;
            lag1 += x * prev;
            prev = x;
        }
        let var = sum2 / n as f64;
        assert!((var - 1.0).abs() < 0.1, "{var}");
        // Correlated over a step at 50 Hz (a 2 Hz low-pass), unlike white noise.
        assert!(lag1 / sum2 > 0.6, "{}", lag1 / sum2);
    }

    #[test]
    fn degraded_device_holds_and_corrupts() {
        let start = DVec3::new(0.0, -0.45, 0.05);
        let goal = DVec3::new(0.0, 0.0, 0.05);
        let mut op = Operator::new(start, goal, profile("degraded"));
        let (_, outs) = run(&mut op, start, |_| DVec3::ZERO, 600);
        let repeats = outs
            .windows(2)
            .filter(|w| w[0].command == w[1].command && w[0].command != DVec3::ZERO)
            .count();
        let moving = outs.iter().filter(|o| o.command != DVec3::ZERO).count();
        assert!(
            repeats as f64 > 0.6 * moving as f64,
            "{repeats} of {moving}"
        );
        // Corrupted commands point away from the goal now and then.
        let backwards = outs.iter().filter(|o| o.command.y < -0.01).count();
        assert!(backwards > 5, "{backwards}");
    }

    #[test]
    fn corrects_when_pulled_sideways() {
        let start = DVec3::new(0.0, -0.45, 0.05);
        let goal = DVec3::new(0.0, 0.0, 0.05);
        let cfg = OperatorConfig {
            motor_noise: 0.0,
            tremor_rms_m: 0.0,
            style_bias_m: 0.0,
            style_spread_m: 0.0,
            ..profile("expert")
        };
        let pull = |x: DVec3| {
            if x.y < -0.1 {
                DVec3::new(0.08, 0.0, 0.0)
            } else {
                DVec3::ZERO
            }
        };
        let mut op = Operator::new(start, goal, cfg.clone());
        let (path, outs) = run(&mut op, start, pull, 2000);
        assert!(
            outs.last().is_some_and(|o| o.done),
            "never reached the goal"
        );
        assert!(path
            .last()
            .is_some_and(|p| p.distance(goal) <= cfg.settle_radius()));
        let later = &outs[30..outs.len().min(80)];
        let mean_x: f64 = later.iter().map(|o| o.command.x).sum::<f64>() / later.len() as f64;
        assert!(mean_x < -0.03, "{mean_x}");
    }

    #[test]
    fn changes_mind_and_velocity_mapping_works() {
        let start = DVec3::new(0.0, -0.45, 0.05);
        let g1 = DVec3::new(0.2, 0.0, 0.05);
        let g2 = DVec3::new(-0.2, 0.0, 0.05);
        for mapping in [DeviceMapping::Position, DeviceMapping::Velocity] {
            let cfg = OperatorConfig {
                mapping,
                ..profile("expert")
            };
            let mut op = Operator::new(start, g1, cfg.clone()).change_mind_at(40, g2);
            let (path, outs) = run(&mut op, start, |_| DVec3::ZERO, 3000);
            assert!(outs.last().is_some_and(|o| o.done), "{mapping:?}");
            assert!(
                path.last()
                    .is_some_and(|p| p.distance(g2) <= 2.0 * cfg.settle_radius()),
                "{mapping:?}"
            );
            assert_eq!(outs[39].target, g1);
            assert_eq!(outs[40].target, g2);
        }
    }
}
