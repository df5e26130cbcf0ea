//! The figures of one trial, accumulated step by step. One place computes them, so the
//! in-process trials and those read back from the pipeline's command log are measured alike.
//!
//! Success is the robot within W/2 of the operator's final target for a whole dwell (1 cm
//! for 0.5 s on the built-in profiles; Javdani's ADA code uses 1 cm). The time to goal is
//! when that dwell began; path, effort, disagreement, α and submovements are counted up to
//! then; the placement error is the distance at the end of the dwell.

use glam::DVec3;

use super::scene::TrialSetup;

/// Below this speed (m/s) a command carries no direction (disagreement is not counted).
const MOVING: f64 = 0.01;

/// A speed peak counts as a submovement when it reaches this (m/s) ...
const PEAK_MIN: f64 = 0.01;
/// ... and the speed falls below this fraction of it before the next one rises.
const PEAK_DIP: f64 = 0.5;
/// Moving-average window of the speed the peaks are found in, samples (0.1 s at 50 Hz:
/// the tremor's 8–12 Hz makes no peaks of its own).
const SMOOTH: usize = 5;

/// What one step of a trial did, as the metrics need it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeterStep {
    /// The sample (pose seq).
    pub k: usize,
    /// The operator's command u and the executed u*.
    pub u: DVec3,
    pub u_star: DVec3,
    pub alpha: f64,
    /// The direction the assistance pulls in (p_T, or the hindsight action).
    pub pull: DVec3,
    /// The hand-back gate (1: not handing back).
    pub gate: f64,
    /// The robot before and after the step.
    pub from: DVec3,
    pub to: DVec3,
    /// The goal the operator wants in this step.
    pub target: DVec3,
    /// The posterior's most probable goal (index into the scene's goals) after this step's
    /// observation; `None` without a predictor or before it has one.
    pub best: Option<usize>,
}

/// What one trial measured.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialResult {
    /// The robot stayed within the success radius of the final target for a whole dwell,
    /// within the time limit.
    pub success: bool,
    /// When that dwell began, s; the time limit when it never did.
    pub time_to_goal_s: f64,
    /// Robot path until then, m.
    pub path_m: f64,
    /// ∫‖u‖dt until then, m (what the operator's hand did).
    pub effort_m: f64,
    /// Speed peaks of the operator's command after the first, until then.
    pub submovements: f64,
    /// Distance from the final target at the end of the dwell (at the time limit when it
    /// failed), m.
    pub placement_error_m: f64,
    /// Mean angle between u and u* over moving samples until then, rad.
    pub disagreement_rad: f64,
    /// The robot came within the success radius of a goal the operator did not want then,
    /// or the assistance pulled against the operator's command for longer than the limit.
    pub wrong_goal: bool,
    /// Longest run of assistance pulling against the operator, s.
    pub longest_push_against_s: f64,
    /// Mean α over the samples until the goal.
    pub mean_alpha: f64,
    /// Fraction of assisted samples in which the hand-back gate was below 1/2.
    pub handed_back: f64,
    /// The robot path (kept for the first trials only).
    pub path: Option<Vec<DVec3>>,
    /// The robot entered an obstacle (the sphere, not its margin) at some step.
    pub collided: bool,
    /// Steps in which the obstacles' fixture held the command back.
    pub fixture_holds: usize,
    /// Fraction of the steps until the goal in which the posterior's best goal was the one
    /// the operator wanted then; `None` without a predictor.
    pub prediction_accuracy: Option<f64>,
}

/// The running sums up to a step (snapshotted when a dwell may begin).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Sums {
    length: f64,
    effort: f64,
    angle_sum: f64,
    angle_n: usize,
    alpha_sum: f64,
    steps: usize,
    assisted: usize,
    handed: usize,
    peaks: usize,
    /// Steps whose best goal was the operator's.
    correct: usize,
}

/// Counts speed peaks with a dip between them (streaming, allocation-free).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct PeakCounter {
    ring: [f64; SMOOTH],
    filled: usize,
    armed_max: f64,
    falling_min: f64,
    falling: bool,
    peaks: usize,
}

impl PeakCounter {
    fn push(&mut self, speed: f64) {
        self.ring[self.filled % SMOOTH] = speed;
        self.filled += 1;
        let n = self.filled.min(SMOOTH);
        let s = self.ring[..n].iter().sum::<f64>() / n as f64;
        if !self.falling {
            self.armed_max = self.armed_max.max(s);
            if self.armed_max >= PEAK_MIN && s < PEAK_DIP * self.armed_max {
                self.peaks += 1;
                self.falling = true;
                self.falling_min = s;
            }
        } else {
            self.falling_min = self.falling_min.min(s);
            if s >= PEAK_MIN && s * PEAK_DIP > self.falling_min.max(PEAK_MIN * PEAK_DIP) {
                self.falling = false;
                self.armed_max = s;
            }
        }
    }

    /// Peaks so far, counting one still rising or at its top.
    fn count(&self) -> usize {
        self.peaks + usize::from(!self.falling && self.armed_max >= PEAK_MIN)
    }
}

/// The metrics of one trial.
#[derive(Debug, Clone)]
pub struct TrialMeter {
    dt: f64,
    radius: f64,
    dwell_steps: usize,
    max_time_s: f64,
    push_limit: usize,
    change_step: usize,
    final_target: DVec3,
    goals: Vec<DVec3>,
    assisted_condition: bool,
    sums: Sums,
    peaks: PeakCounter,
    /// The step the robot entered the success radius, and the sums before it.
    inside: Option<(usize, Sums)>,
    arrived: Option<(usize, Sums)>,
    placement: f64,
    last_position: DVec3,
    wrong_goal: bool,
    run: usize,
    longest: usize,
}

/// The settings of a trial's metrics.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeterSettings {
    pub rate_hz: f64,
    /// The robot is at a goal within this distance (W/2 of the operator's profile), m.
    pub radius: f64,
    /// It must stay for this long, s.
    pub dwell_s: f64,
    pub max_time_s: f64,
    /// A pull against the operator counts as a wrong-goal pull past this long, s.
    pub push_against_s: f64,
}

impl TrialMeter {
    /// For `setup` in a scene with `goals`; `assisted_condition`: a predictor runs (the
    /// hand-back fraction is counted over its samples).
    pub fn new(
        s: &MeterSettings,
        goals: &[DVec3],
        setup: &TrialSetup,
        assisted_condition: bool,
    ) -> Self {
        Self {
            dt: 1.0 / s.rate_hz,
            radius: s.radius,
            dwell_steps: (s.dwell_s * s.rate_hz).round() as usize,
            max_time_s: s.max_time_s,
            push_limit: (s.push_against_s * s.rate_hz).round() as usize,
            change_step: setup.last_change_step(),
            final_target: setup.final_target(),
            goals: goals.to_vec(),
            assisted_condition,
            sums: Sums::default(),
            peaks: PeakCounter::default(),
            inside: None,
            arrived: None,
            placement: f64::NAN,
            last_position: setup.start,
            wrong_goal: false,
            run: 0,
            longest: 0,
        }
    }

    /// The success dwell is complete: the trial can end.
    pub fn succeeded(&self) -> bool {
        self.arrived.is_some()
    }

    pub fn step(&mut self, s: &MeterStep) {
        if self.arrived.is_some() {
            return;
        }
        let dt = self.dt;
        let (u, u_star) = (s.u, s.u_star);
        let t = &mut self.sums;
        t.effort += u.length() * dt;
        t.alpha_sum += s.alpha;
        t.steps += 1;
        t.length += s.to.distance(s.from);
        if self.assisted_condition {
            t.assisted += 1;
            if s.gate < 0.5 {
                t.handed += 1;
            }
            let wanted = s.best.and_then(|b| self.goals.get(b));
            if wanted.is_some_and(|g| g.distance(s.target) <= 1e-9) {
                t.correct += 1;
            }
        }
        if u.length() > MOVING && u_star.length() > MOVING {
            // atan2 rather than acos: exact for equal vectors, accurate for small angles.
            t.angle_sum += u.cross(u_star).length().atan2(u.dot(u_star));
            t.angle_n += 1;
        }
        self.peaks.push(u.length());
        t.peaks = self.peaks.count();
        // Pulling against the operator: a noticeable assistance (α|p| above the moving
        // threshold) more than 90° from a moving command, on the way to the goal.
        let against =
            u.length() > MOVING && s.alpha * s.pull.length() > MOVING && s.pull.dot(u) < 0.0;
        self.run = if against { self.run + 1 } else { 0 };
        self.longest = self.longest.max(self.run);
        if self.push_limit > 0 && self.run > self.push_limit {
            self.wrong_goal = true;
        }
        for g in &self.goals {
            if g.distance(s.target) > 1e-9 && g.distance(s.to) <= self.radius {
                self.wrong_goal = true;
            }
        }
        self.last_position = s.to;
        let k = s.k + 1;
        let in_radius = k >= self.change_step && s.to.distance(self.final_target) <= self.radius;
        if !in_radius {
            self.inside = None;
            return;
        }
        let (since, before) = *self.inside.get_or_insert((k, self.sums));
        if k - since >= self.dwell_steps {
            self.arrived = Some((since, before));
            self.placement = s.to.distance(self.final_target);
        }
    }

    /// The trial's figures (no path: the caller keeps it if it wants).
    pub fn finish(&self) -> TrialResult {
        let dt = self.dt;
        let (at, sums) = match self.arrived {
            Some((k, s)) => (Some(k), s),
            None => (None, self.sums),
        };
        let placement = if at.is_some() {
            self.placement
        } else {
            self.last_position.distance(self.final_target)
        };
        TrialResult {
            success: at.is_some(),
            time_to_goal_s: at.map_or(self.max_time_s, |k| k as f64 * dt),
            path_m: sums.length,
            effort_m: sums.effort,
            submovements: sums.peaks.saturating_sub(1) as f64,
            placement_error_m: placement,
            disagreement_rad: if sums.angle_n > 0 {
                sums.angle_sum / sums.angle_n as f64
            } else {
                0.0
            },
            wrong_goal: self.wrong_goal,
            longest_push_against_s: self.longest as f64 * dt,
            mean_alpha: sums.alpha_sum / sums.steps.max(1) as f64,
            handed_back: if sums.assisted > 0 {
                sums.handed as f64 / sums.assisted as f64
            } else {
                0.0
            },
            path: None,
            collided: false,
            fixture_holds: 0,
            prediction_accuracy: self
                .assisted_condition
                .then(|| sums.correct as f64 / sums.assisted.max(1) as f64),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counter(speeds: &[f64]) -> usize {
        let mut c = PeakCounter::default();
        for &s in speeds {
            c.push(s);
        }
        c.count()
    }

    #[test]
    fn peaks_need_a_dip_between_them() {
        let bell = |n: usize, top: f64| -> Vec<f64> {
            (0..n)
                .map(|i| top * (std::f64::consts::PI * i as f64 / (n - 1) as f64).sin())
                .collect()
        };
        let one = bell(40, 0.3);
        assert_eq!(counter(&one), 1);
        let mut two = one.clone();
        two.extend(bell(30, 0.05));
        assert_eq!(counter(&two), 2);
        // A wobble on top of a reach is not a submovement.
        let wobbly: Vec<f64> = one
            .iter()
            .enumerate()
            .map(|(i, s)| s * (1.0 + 0.2 * (i as f64).sin()))
            .collect();
        assert_eq!(counter(&wobbly), 1);
        assert_eq!(counter(&[0.001; 50]), 0);
    }

    #[test]
    fn success_needs_the_whole_dwell_and_time_is_its_start() {
        let goal = DVec3::new(0.0, 0.1, 0.0);
        let setup = TrialSetup {
            start: DVec3::ZERO,
            target: goal,
            target_goal: Some(0),
            changes: Vec::new(),
            operator_seed: 1,
        };
        let settings = MeterSettings {
            rate_hz: 10.0,
            radius: 0.01,
            dwell_s: 0.5,
            max_time_s: 10.0,
            push_against_s: 0.3,
        };
        let mut m = TrialMeter::new(&settings, &[goal, DVec3::X], &setup, false);
        let mut x = DVec3::ZERO;
        let mut k = 0;
        let mut go = |m: &mut TrialMeter, to: DVec3, x: &mut DVec3| {
            m.step(&MeterStep {
                k,
                u: (to - *x) * 10.0,
                u_star: (to - *x) * 10.0,
                alpha: 0.0,
                pull: DVec3::ZERO,
                gate: 1.0,
                from: *x,
                to,
                target: goal,
                best: None,
            });
            *x = to;
            k += 1;
        };
        for i in 1..=10 {
            go(&mut m, DVec3::new(0.0, 0.0095 * i as f64, 0.0), &mut x);
        }
        // In at step 10 (0.095 m); out again, then in for good.
        go(&mut m, DVec3::new(0.0, 0.08, 0.0), &mut x);
        for _ in 0..8 {
            go(&mut m, DVec3::new(0.0, 0.099, 0.0), &mut x);
        }
        assert!(m.succeeded());
        let r = m.finish();
        assert!(r.success);
        assert!(
            (r.time_to_goal_s - 1.2).abs() < 1e-9,
            "{}",
            r.time_to_goal_s
        );
        assert!((r.placement_error_m - 0.001).abs() < 1e-9);
        assert!(!r.wrong_goal);
    }
}
