//! The robot `actuate` drives: a point that follows every command exactly, or the Franka
//! Panda (`shared_intent_core::arm`) stepped at 1 kHz within its joint limits. Both are
//! bounded by the configured workspace box, both stop when commands stop — the point at
//! once, the arm in a controlled stop within its acceleration and jerk limits — and both
//! keep the figures the report gives: tracking error of the commanded path, limit
//! saturations, clipped commands and every stop's time and distance to standstill.
//!
//! The simulation is lazy: it is run up to the present whenever the stage wakes (a command,
//! a deadline, a tick while stopping), in fixed control steps, so the arm's motion does not
//! depend on when the stage happens to run.

use glam::DVec3;
use hdrhistogram::Histogram;
use ipc_types::{joint_flags, JointState, MAX_JOINTS};
use shared_intent_core::arm::{
    arm_for, ArmStep, Clip, SimulatedArm, Workspace, CONTROL_STEP_S, JOINTS,
};

use super::config::{ActuateConfig, RobotKind};
use super::robot_report::{RobotReport, StopRecord, STOP_RECORD_CAP};
use crate::assist::Obstacles;

/// The arm's control step, ns.
const CONTROL_STEP_NS: u64 = (CONTROL_STEP_S * 1e9) as u64;

/// Tracking error histogram: 1 µm to 10 m.
const MAX_TRACKING_UM: u64 = 10_000_000;

/// What a robot could not be set up from.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("actuate.workspace: {0}")]
    Workspace(#[from] shared_intent_core::arm::WorkspaceError),
    #[error("actuate.robot = \"panda\": {0}")]
    Arm(#[from] shared_intent_core::arm::ArmError),
    #[error("the tracking-error histogram: {0}")]
    Histogram(#[from] hdrhistogram::CreationError),
}

enum Body {
    Point {
        position: [f64; 3],
        velocity: [f64; 3],
    },
    Arm(Box<SimulatedArm>),
}

struct StopInProgress {
    started_ns: u64,
    speed: f64,
    distance: f64,
}

/// The robot and its bookkeeping.
pub struct Robot {
    kind: RobotKind,
    body: Body,
    workspace: Option<Workspace>,
    /// What the fixture holds every command out of (after the workspace).
    obstacles: Obstacles,
    /// The command held, as received (the workspace bounds it step by step).
    command: [f64; 3],
    /// Simulated up to here; `None` before the first call.
    sim_ns: Option<u64>,
    started_ns: Option<u64>,
    stop: Option<StopInProgress>,
    stopped: bool,
    /// The commanded path: the held command integrated within the workspace (as the point
    /// would move), re-anchored at the hand after a stop.
    reference: [f64; 3],
    tracking: Histogram<u64>,
    /// A limit acted since the last joint state.
    limited_since_state: bool,
    /// The current command was clipped at least once.
    command_clipped: bool,
    /// The current command was held back by an obstacle at least once.
    command_held: bool,
    report: RobotReport,
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    norm([a[0] - b[0], a[1] - b[1], a[2] - b[2]])
}

/// Counts a command the workspace clipped, once per command, and keeps the first wall.
fn note_clip(report: &mut RobotReport, this_command: &mut bool, clip: Clip) {
    if !*this_command {
        *this_command = true;
        report.clipped_commands += 1;
        report.first_clip.get_or_insert_with(|| clip.describe());
    }
}

impl Robot {
    pub fn new(cfg: &ActuateConfig) -> Result<Self, RobotError> {
        let workspace = cfg.workspace.as_ref().map(|w| w.build()).transpose()?;
        let body = match arm_for(cfg.robot, cfg.start, cfg.arm_centre, cfg.arm_yaw)? {
            None => Body::Point {
                position: cfg.start,
                velocity: [0.0; 3],
            },
            Some(arm) => Body::Arm(Box::new(arm)),
        };
        let mut robot = Self {
            kind: cfg.robot,
            body,
            workspace,
            obstacles: Obstacles::none(),
            command: [0.0; 3],
            sim_ns: None,
            started_ns: None,
            stop: None,
            stopped: true,
            reference: cfg.start,
            tracking: Histogram::new_with_bounds(1, MAX_TRACKING_UM, 3)?,
            limited_since_state: false,
            command_clipped: false,
            command_held: false,
            report: RobotReport {
                robot: cfg.robot.name().into(),
                ..RobotReport::default()
            },
        };
        robot.check_joints();
        Ok(robot)
    }

    /// Holds every command out of `obstacles`' margins (their fixture; none by default).
    pub fn with_obstacles(mut self, obstacles: Obstacles) -> Self {
        self.obstacles = obstacles;
        self
    }

    /// Replaces the obstacles the commands are held out of (a new set on the topic).
    pub fn set_obstacles(&mut self, obstacles: Obstacles) {
        self.obstacles = obstacles;
    }

    /// `command` at `position` as the robot may execute it: bounded by the workspace box,
    /// then held out of the obstacles' margins. Returns the wall and the obstacle that
    /// changed it, if any did.
    fn bounded(
        &self,
        position: [f64; 3],
        command: [f64; 3],
    ) -> ([f64; 3], Option<Clip>, Option<usize>) {
        let (v, clip) = match &self.workspace {
            Some(w) => w.clip(position, command),
            None => (command, None),
        };
        if self.obstacles.is_empty() {
            return (v, clip, None);
        }
        let (v, held) = self
            .obstacles
            .fixture(DVec3::from_array(position), DVec3::from_array(v));
        (v.to_array(), clip, held)
    }

    /// Counts a command the obstacles held back, once per command, and keeps the first.
    fn note_held(&mut self, held: Option<usize>) {
        if let (Some(k), false) = (held, self.command_held) {
            self.command_held = true;
            self.report.obstacle_held_commands += 1;
            self.report.first_obstacle.get_or_insert(k);
        }
    }

    pub fn kind(&self) -> RobotKind {
        self.kind
    }

    /// Runs the robot up to `now_ns` under the command it holds (or its stop). At most
    /// `max_dt_ns` of lag is simulated, so a stalled process does not make the arm jump.
    pub fn advance(&mut self, now_ns: u64, max_dt_ns: u64) {
        self.started_ns.get_or_insert(now_ns);
        let sim = *self.sim_ns.get_or_insert(now_ns);
        let from = sim.max(now_ns.saturating_sub(max_dt_ns));
        match &mut self.body {
            Body::Point { position, velocity } => {
                let dt = now_ns.saturating_sub(from) as f64 * 1e-9;
                for (p, v) in position.iter_mut().zip(*velocity) {
                    *p += v * dt;
                }
                if self.stop.is_none() && !self.stopped {
                    for (r, v) in self.reference.iter_mut().zip(*velocity) {
                        *r += v * dt;
                    }
                }
                self.sim_ns = Some(now_ns);
            }
            Body::Arm(_) => {
                let mut t = from;
                while t + CONTROL_STEP_NS <= now_ns {
                    self.arm_step();
                    t += CONTROL_STEP_NS;
                }
                self.sim_ns = Some(t);
            }
        }
        if self.stop.is_some() && self.at_rest() {
            self.finish_stop(now_ns);
        }
    }

    fn arm_step(&mut self) {
        let Body::Arm(arm) = &self.body else {
            return;
        };
        let (before, dt) = (arm.position(), arm.dt());
        let moving = self.stop.is_none() && !self.stopped;
        // The command as the workspace and the obstacles bound it where the arm is, and
        // where the commanded path is (what the point would do): an arm that lags at a wall
        // must not leave the path running on past it.
        let bounded = moving.then(|| {
            let (v, clip, held) = self.bounded(before, self.command);
            (v, clip, held, self.bounded(self.reference, self.command).0)
        });
        if let Some((_, clip, held, at_reference)) = bounded {
            if let Some(c) = clip {
                note_clip(&mut self.report, &mut self.command_clipped, c);
            }
            self.note_held(held);
            for (r, vi) in self.reference.iter_mut().zip(at_reference) {
                *r += vi * dt;
            }
        }
        let Body::Arm(arm) = &mut self.body else {
            return;
        };
        let step: ArmStep = match bounded {
            Some((v, ..)) => arm.follow(v),
            None => arm.stop(),
        };
        let after = arm.position();
        self.report.steps += 1;
        if let Some(s) = self.stop.as_mut() {
            // A stop is limited by design (it decelerates at the limits): not counted.
            s.distance += distance(before, after);
        } else if !self.stopped {
            let r = &mut self.report;
            r.velocity_saturated_steps += step.velocity_scaled as u64;
            r.dynamics_limited_steps += step.dynamics_limited as u64;
            r.position_limited_steps += step.position_limited as u64;
            r.singular_steps += step.damped as u64;
            self.limited_since_state |=
                step.velocity_scaled || step.dynamics_limited || step.position_limited;
            self.record_tracking(after);
        }
        self.check_joints();
    }

    fn record_tracking(&mut self, hand: [f64; 3]) {
        let um = (distance(self.reference, hand) * 1e6).round() as u64;
        // Saturates at the histogram's top rather than failing: 10 m is off any table.
        self.tracking
            .saturating_record(um.clamp(1, MAX_TRACKING_UM));
    }

    fn check_joints(&mut self) {
        let Body::Arm(arm) = &self.body else { return };
        let l = &arm.model().limits;
        let q = arm.joint_positions();
        let v = arm.joint_velocities();
        let mut margin = f64::INFINITY;
        for i in 0..JOINTS {
            margin = margin.min(q[i] - l.lower[i]).min(l.upper[i] - q[i]);
            if v[i].abs() > l.velocity[i] * (1.0 + 1e-9) {
                self.report.limit_violations += 1;
            }
        }
        if margin < 0.0 {
            self.report.limit_violations += 1;
        }
        let m = &mut self.report.min_joint_margin_rad;
        *m = Some(m.map_or(margin, |old| old.min(margin)));
    }

    /// Takes a new command at `now_ns` (after running up to it under the old one). Returns
    /// the wall the workspace clipped it at, if it did at once.
    pub fn command(&mut self, velocity: [f64; 3], now_ns: u64, max_dt_ns: u64) -> Option<Clip> {
        self.advance(now_ns, max_dt_ns);
        if self.stopped || self.stop.is_some() {
            // Moving again after a stop: the commanded path starts at the hand.
            self.reference = self.position();
            if self.stop.is_some() {
                self.finish_stop(now_ns);
            }
        }
        self.stopped = false;
        self.command = velocity;
        self.command_clipped = false;
        self.command_held = false;
        let (bounded, clip, held) = self.bounded(self.position(), velocity);
        self.note_held(held);
        if let Body::Point {
            velocity: v,
            position,
        } = &mut self.body
        {
            // The point holds the bounded command until the next one; the arm bounds the
            // held command again at every control step (`arm_step`).
            *v = bounded;
            self.report.steps += 1;
            let hand = *position;
            self.record_tracking(hand);
        }
        if let Some(c) = clip {
            note_clip(&mut self.report, &mut self.command_clipped, c);
        }
        clip
    }

    /// Commands stopped arriving: begins a stop at `now_ns`.
    pub fn begin_stop(&mut self, now_ns: u64, max_dt_ns: u64) {
        self.advance(now_ns, max_dt_ns);
        if self.stopped {
            return;
        }
        self.stopped = true;
        self.command = [0.0; 3];
        let speed = norm(self.velocity());
        self.stop = Some(StopInProgress {
            started_ns: now_ns,
            speed,
            distance: 0.0,
        });
        if let Body::Point { velocity, .. } = &mut self.body {
            *velocity = [0.0; 3];
            self.finish_stop(now_ns);
        }
    }

    fn finish_stop(&mut self, now_ns: u64) {
        let Some(s) = self.stop.take() else { return };
        let at = s
            .started_ns
            .saturating_sub(self.started_ns.unwrap_or(s.started_ns));
        let record = StopRecord {
            at_s: at as f64 * 1e-9,
            speed: s.speed,
            time_s: now_ns.saturating_sub(s.started_ns) as f64 * 1e-9,
            distance_m: s.distance,
        };
        if self.report.stops.len() < STOP_RECORD_CAP {
            self.report.stops.push(record);
        } else {
            self.report.stops_not_listed += 1;
        }
    }

    /// Commands the workspace clipped so far.
    pub fn report_clips(&self) -> u64 {
        self.report.clipped_commands
    }

    /// A stop is under way (the arm still moving towards standstill).
    pub fn stopping(&self) -> bool {
        self.stop.is_some()
    }

    /// Holding: stopped, at standstill or on the way.
    pub fn stopped(&self) -> bool {
        self.stopped
    }

    pub fn at_rest(&self) -> bool {
        match &self.body {
            Body::Point { velocity, .. } => velocity.iter().all(|v| *v == 0.0),
            Body::Arm(a) => a.at_rest(),
        }
    }

    pub fn position(&self) -> [f64; 3] {
        match &self.body {
            Body::Point { position, .. } => *position,
            Body::Arm(a) => a.position(),
        }
    }

    pub fn velocity(&self) -> [f64; 3] {
        match &self.body {
            Body::Point { velocity, .. } => *velocity,
            Body::Arm(a) => a.velocity(),
        }
    }

    /// The joints, for an arm; resets the "limited since the last state" flag.
    pub fn joint_state(&mut self, seq: u64, stamp_ns: u64) -> Option<JointState> {
        let Body::Arm(a) = &self.body else {
            return None;
        };
        let mut j = JointState {
            seq,
            stamp_ns,
            count: JOINTS as u32,
            ..JointState::default()
        };
        const _: () = assert!(JOINTS <= MAX_JOINTS);
        j.position[..JOINTS].copy_from_slice(&a.joint_positions());
        j.velocity[..JOINTS].copy_from_slice(&a.joint_velocities());
        if self.stop.is_some() {
            j.flags |= joint_flags::STOPPING;
        }
        if std::mem::take(&mut self.limited_since_state) {
            j.flags |= joint_flags::LIMITED;
        }
        Some(j)
    }

    /// The figures so far (a stop still under way is not listed).
    pub fn report(&self) -> RobotReport {
        let mut r = self.report.clone();
        let mm = |q: f64| self.tracking.value_at_quantile(q) as f64 * 1e-3;
        if !self.tracking.is_empty() {
            r.tracking_p50_mm = mm(0.5);
            r.tracking_p99_mm = mm(0.99);
            r.tracking_max_mm = self.tracking.max() as f64 * 1e-3;
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services::config::WorkspaceConfig;

    const MS: u64 = 1_000_000;

    fn cfg(robot: RobotKind) -> ActuateConfig {
        ActuateConfig {
            robot,
            start: [0.1, -0.4, 0.02],
            workspace: Some(WorkspaceConfig {
                min: [-0.5, -0.6, -0.1],
                max: [0.5, 0.4, 0.5],
            }),
            ..ActuateConfig::default()
        }
    }

    #[test]
    fn the_arm_follows_commands_and_stops_within_its_limits() {
        let mut r = Robot::new(&cfg(RobotKind::Panda)).unwrap();
        let mut t = 1_000 * MS;
        r.advance(t, 100 * MS);
        for _ in 0..50 {
            t += 20 * MS;
            r.command([0.0, 0.25, 0.0], t, 100 * MS);
        }
        let y = r.position()[1];
        assert!((y - (-0.4 + 0.25)).abs() < 0.01, "{y}");
        r.begin_stop(t + 100 * MS, 100 * MS);
        assert!(r.stopping());
        let mut wakes = 0;
        while r.stopping() {
            t += 10 * MS;
            r.advance(t + 100 * MS, 100 * MS);
            wakes += 1;
            assert!(wakes < 100, "the stop never ended");
        }
        let rep = r.report();
        assert_eq!(rep.limit_violations, 0);
        assert_eq!(rep.stops.len(), 1);
        let s = rep.stops[0];
        assert!(s.time_s > 0.0 && s.time_s < 0.5, "{s:?}");
        assert!(s.distance_m > 0.0 && s.distance_m < 0.05, "{s:?}");
        // A step from rest to 0.25 m/s: the joints need ~50 ms to get there within their
        // acceleration limits, and the hand falls up to the reference's 1 cm behind.
        assert!(
            rep.tracking_p50_mm < 2.0 && rep.tracking_max_mm < 11.0,
            "{rep:?}"
        );
        assert!(rep.dynamics_limited_steps < 200, "{rep:?}");
        let j = r.joint_state(1, 2).unwrap();
        assert_eq!(j.count, 7);
        assert_eq!(j.velocity, [0.0; MAX_JOINTS]);
    }

    #[test]
    fn a_command_out_of_the_workspace_is_clipped_and_counted() {
        for kind in [RobotKind::Point, RobotKind::Panda] {
            let mut r = Robot::new(&cfg(kind)).unwrap();
            let mut t = 1_000 * MS;
            r.advance(t, 100 * MS);
            // Down through the table: z min is -0.1.
            for _ in 0..200 {
                t += 20 * MS;
                r.command([0.0, 0.0, -0.25], t, 100 * MS);
            }
            let z = r.position()[2];
            assert!(z >= -0.1 - 1e-3, "{kind:?}: {z}");
            let rep = r.report();
            assert!(rep.clipped_commands > 100, "{kind:?}: {rep:?}");
            assert_eq!(rep.first_clip.as_deref(), Some("velocity.z towards min.z"));
        }
    }

    #[test]
    fn a_command_into_an_obstacle_stops_at_its_margin_and_is_counted() {
        use crate::assist::Sphere;
        // 10 cm ahead of the start along +y, 4 cm across, inflated by 2 cm.
        let sphere = Sphere {
            center: [0.1, -0.3, 0.02],
            radius: 0.04,
        };
        let obstacles = Obstacles::new(&[sphere], 0.02, 10.0).unwrap();
        for kind in [RobotKind::Point, RobotKind::Panda] {
            let mut r = Robot::new(&cfg(kind)).unwrap().with_obstacles(obstacles);
            let mut t = 1_000 * MS;
            r.advance(t, 100 * MS);
            // 1.5 s at 0.25 m/s: 4 cm to the margin, then pressing against it.
            for _ in 0..75 {
                t += 20 * MS;
                r.command([0.0, 0.25, 0.0], t, 100 * MS);
                let d = distance(r.position(), sphere.center);
                // The arm lags its commanded path by a few millimetres at most.
                assert!(
                    d > sphere.radius + 0.02 - 0.005,
                    "{kind:?}: {d} m from the centre"
                );
            }
            let rep = r.report();
            assert!(rep.obstacle_held_commands > 40, "{kind:?}: {rep:?}");
            assert_eq!(rep.first_obstacle, Some(0));
            assert!(rep.table().contains("obstacles:"), "{}", rep.table());
        }
    }

    #[test]
    fn the_point_stops_at_once() {
        let mut r = Robot::new(&cfg(RobotKind::Point)).unwrap();
        r.command([0.1, 0.0, 0.0], 10 * MS, 100 * MS);
        r.begin_stop(30 * MS, 100 * MS);
        assert!(!r.stopping() && r.at_rest());
        let rep = r.report();
        assert_eq!(rep.stops.len(), 1);
        assert_eq!((rep.stops[0].time_s, rep.stops[0].distance_m), (0.0, 0.0));
        assert!(r.joint_state(0, 1).is_none());
    }
}
