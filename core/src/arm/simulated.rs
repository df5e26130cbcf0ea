//! An arm that follows Cartesian velocity commands in fixed control steps within its
//! limits: the model `actuate` runs for `robot = "panda"`, and the study's in-process robot.
//!
//! Frames: the pipeline's frame (goals, hand poses, commands) and the arm's base frame
//! differ by a placement — the base's origin in the pipeline's frame and a turn about z.
//! Everything this type takes and gives is in the pipeline's frame; only joint values are
//! the arm's own.

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::kinematics::JOINTS;
use super::limits::{step_joint, JointMotion};
use super::panda::ArmModel;
use super::servo::{resolve, ServoConfig};

/// Why an arm could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArmError {
    #[error("{arm} joint {joint} starts at {value} rad, outside its limits [{lower}, {upper}]")]
    JointOutsideLimits {
        arm: &'static str,
        joint: usize,
        value: f64,
        lower: f64,
        upper: f64,
    },
    #[error("arm placement {field} = {value} is not finite")]
    Placement { field: &'static str, value: f64 },
    #[error("arm control step {0} s must be in (0, 0.01]")]
    Step(f64),
    #[error("{arm}: the start {start:?} is out of reach from the arm's placement (the hand stopped {miss_m:.3} m short)")]
    Unreachable {
        arm: &'static str,
        start: [f64; 3],
        miss_m: f64,
    },
}

/// Where the arm's base stands in the pipeline's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// The base's origin, metres.
    pub origin: [f64; 3],
    /// The base's turn about the pipeline's z axis, rad: at π/2 the arm reaches along +y.
    pub yaw: f64,
}

impl Placement {
    /// The placement that puts `model`'s hand at `hand` (pipeline frame) in its home
    /// configuration with the base turned by `yaw`: how `actuate` places its arm (at `start`,
    /// or at `arm_centre` when given) and so how a viewer places the joints it reads.
    pub fn home_at(model: &ArmModel, hand: [f64; 3], yaw: f64) -> Self {
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
        let at = turn * model.chain.forward(&model.home).position;
        let origin = Vector3::from(hand) - at;
        Self {
            origin: [origin.x, origin.y, origin.z],
            yaw,
        }
    }

    /// A point of the arm's base frame in the pipeline's frame.
    pub fn to_pipeline(&self, p: Vector3<f64>) -> [f64; 3] {
        let turn = Rotation3::from_axis_angle(&Vector3::z_axis(), self.yaw);
        let q = Vector3::from(self.origin) + turn * p;
        [q.x, q.y, q.z]
    }
}

/// What held the arm back during one or more control steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ArmStep {
    /// The joint velocity the command needs was scaled to the velocity limits.
    pub velocity_scaled: bool,
    /// A joint's acceleration or jerk limit kept it from the velocity it was given.
    pub dynamics_limited: bool,
    /// A joint braked to stay able to stop before its position limit.
    pub position_limited: bool,
    /// The servo damped its solution near a singularity.
    pub damped: bool,
}

impl ArmStep {
    fn merge(&mut self, o: ArmStep) {
        self.velocity_scaled |= o.velocity_scaled;
        self.dynamics_limited |= o.dynamics_limited;
        self.position_limited |= o.position_limited;
        self.damped |= o.damped;
    }

    /// Any limit or the singularity damping acted.
    pub fn any(&self) -> bool {
        self.velocity_scaled || self.dynamics_limited || self.position_limited || self.damped
    }
}

/// A simulated arm.
#[derive(Debug, Clone)]
pub struct SimulatedArm {
    model: ArmModel,
    servo: ServoConfig,
    dt: f64,
    placement: Placement,
    /// Base frame → pipeline frame.
    turn: Matrix3<f64>,
    origin: Vector3<f64>,
    joints: [JointMotion; JOINTS],
    /// The hand's orientation at the start, held throughout (base frame).
    hold: Matrix3<f64>,
    position: Vector3<f64>,
    velocity: Vector3<f64>,
    /// Where the commanded velocities, integrated, would have taken the hand (base frame),
    /// kept within [`MAX_PATH_ERROR`] of the hand.
    reference: Vector3<f64>,
    /// The stop under way, if any (a command ends it).
    stop: Option<StopRamp>,
}

/// A synchronised stop: every joint's velocity target falls along the same ramp from its
/// value when the stop began, so all joints come to rest together and the hand keeps its
/// direction while it slows down. Why not each joint braking on its own at its limits
/// (quicker for some joints): joints that stop at different moments swing the hand off its
/// path and can speed it up — from 0.25 m/s the hand peaked at 0.274 m/s that way, which
/// is not a controlled stop. Every target still goes through [`step_joint`], so the guard
/// that keeps each joint inside its position limits is untouched.
#[derive(Debug, Clone, Copy)]
struct StopRamp {
    from: [f64; JOINTS],
    duration_s: f64,
    elapsed_s: f64,
}

/// The share of each joint's acceleration limit the stop ramp may use: the rest absorbs the
/// jerk-limited start of the deceleration (a few ms at Franka's limits), so no joint lags
/// its ramp and the joints stay together.
const STOP_ACCELERATION_SHARE: f64 = 0.9;

impl StopRamp {
    fn new(joints: &[JointMotion; JOINTS], limits: &super::limits::JointLimits) -> Self {
        let from = joints.map(|m| m.v);
        let duration_s = (0..JOINTS)
            .map(|i| from[i].abs() / (STOP_ACCELERATION_SHARE * limits.acceleration[i]))
            .fold(0.0, f64::max);
        Self {
            from,
            duration_s,
            elapsed_s: 0.0,
        }
    }

    /// The joints' velocity targets now, and the ramp moved on by `dt`.
    fn next(&mut self, dt: f64) -> [f64; JOINTS] {
        let share = if self.duration_s > 0.0 {
            (1.0 - self.elapsed_s / self.duration_s).max(0.0)
        } else {
            0.0
        };
        self.elapsed_s += dt;
        self.from.map(|v| v * share)
    }
}

/// Path error fed back, 1/s: the joints' acceleration and jerk limits act joint by joint,
/// so without feedback every change of command would leave the hand a little off the
/// commanded path, and the offsets would add up.
const PATH_GAIN: f64 = 10.0;

/// The reference is held at most this far from the hand, metres: where a limit stops the
/// arm, the reference waits instead of running away.
const MAX_PATH_ERROR: f64 = 0.01;

impl SimulatedArm {
    /// The arm at rest in `q`, its base placed as given, stepping every `dt` seconds.
    pub fn new(
        model: ArmModel,
        servo: ServoConfig,
        placement: Placement,
        q: [f64; JOINTS],
        dt: f64,
    ) -> Result<Self, ArmError> {
        if !(dt > 0.0 && dt <= 0.01) {
            return Err(ArmError::Step(dt));
        }
        let fields = [
            ("origin.x", placement.origin[0]),
            ("origin.y", placement.origin[1]),
            ("origin.z", placement.origin[2]),
            ("yaw", placement.yaw),
        ];
        if let Some(&(field, value)) = fields.iter().find(|(_, v)| !v.is_finite()) {
            return Err(ArmError::Placement { field, value });
        }
        if let Some((joint, value)) = model.limits.outside(&q) {
            return Err(ArmError::JointOutsideLimits {
                arm: model.name,
                joint: joint + 1,
                value,
                lower: model.limits.lower[joint],
                upper: model.limits.upper[joint],
            });
        }
        let turn = *Rotation3::from_axis_angle(&Vector3::z_axis(), placement.yaw).matrix();
        let pose = model.chain.forward(&q);
        let mut joints = [JointMotion::default(); JOINTS];
        for (m, &qi) in joints.iter_mut().zip(&q) {
            m.q = qi;
        }
        let origin = Vector3::from(placement.origin);
        Ok(Self {
            model,
            servo,
            dt,
            placement,
            turn,
            origin,
            joints,
            hold: pose.rotation,
            position: origin + turn * pose.position,
            velocity: Vector3::zeros(),
            reference: pose.position,
            stop: None,
        })
    }

    /// The arm at rest in its home configuration, its base placed so that the hand is at
    /// `start` (pipeline frame) with the base turned by `yaw`.
    pub fn at_home(
        model: ArmModel,
        servo: ServoConfig,
        start: [f64; 3],
        yaw: f64,
        dt: f64,
    ) -> Result<Self, ArmError> {
        let placement = Placement::home_at(&model, start, yaw);
        Self::new(model, servo, placement, model.home, dt)
    }

    /// The arm placed so that its home configuration puts the hand at `centre` (the middle
    /// of the scene it works in), then moved to `start` under its own control law and
    /// brought to rest there — as a real arm drives to a trial's start before the trial.
    pub fn centred(
        model: ArmModel,
        servo: ServoConfig,
        centre: [f64; 3],
        start: [f64; 3],
        yaw: f64,
        dt: f64,
    ) -> Result<Self, ArmError> {
        let mut arm = Self::at_home(model, servo, centre, yaw, dt)?;
        let target = Vector3::from(start);
        let max_steps = (20.0 / dt) as usize;
        for _ in 0..max_steps {
            let e = target - arm.position;
            // On the distance alone: following never leaves the joints exactly still, so
            // asking `at_rest` here ran all 20 s of control steps before every trial (PyBullet's
            // arm, which did the same, spent ~5 s of wall time on it). The stop below brings
            // the arm to rest.
            if e.norm() < 1e-5 {
                break;
            }
            let mut v = e * 5.0;
            if v.norm() > 0.25 {
                v *= 0.25 / v.norm();
            }
            arm.follow([v.x, v.y, v.z]);
        }
        for _ in 0..max_steps {
            if arm.at_rest() {
                break;
            }
            arm.stop();
        }
        let miss_m = (target - arm.position).norm();
        if miss_m > 1e-3 {
            return Err(ArmError::Unreachable {
                arm: model.name,
                start,
                miss_m,
            });
        }
        arm.reference = arm.turn.transpose() * (arm.position - arm.origin);
        Ok(arm)
    }

    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    pub fn placement(&self) -> Placement {
        self.placement
    }

    /// The control step, seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// One control step following `velocity` (m/s, pipeline frame) with the hand.
    pub fn follow(&mut self, velocity: [f64; 3]) -> ArmStep {
        let v = Vector3::from(velocity);
        let v = if v.iter().all(|c| c.is_finite()) {
            v
        } else {
            Vector3::zeros()
        };
        self.stop = None;
        let q = self.joint_positions();
        let v = self.turn.transpose() * v;
        let hand = self.turn.transpose() * (self.position - self.origin);
        self.reference += v * self.dt;
        let error = self.reference - hand;
        if error.norm() > MAX_PATH_ERROR {
            self.reference = hand + error * (MAX_PATH_ERROR / error.norm());
        }
        let s = resolve(
            &self.model.chain,
            &self.model.limits,
            &self.servo,
            &q,
            v + (self.reference - hand) * PATH_GAIN,
            &self.hold,
        );
        let mut out = ArmStep {
            velocity_scaled: s.velocity_scaled,
            damped: s.damped,
            ..ArmStep::default()
        };
        out.merge(self.move_joints(&s.joint_velocity));
        out
    }

    /// One control step of a controlled stop: the joints decelerate together to zero
    /// ([`StopRamp`]) within their acceleration and jerk limits.
    pub fn stop(&mut self) -> ArmStep {
        let limits = &self.model.limits;
        let joints = &self.joints;
        let target = self
            .stop
            .get_or_insert_with(|| StopRamp::new(joints, limits))
            .next(self.dt);
        let out = self.move_joints(&target);
        self.reference = self.turn.transpose() * (self.position - self.origin);
        out
    }

    fn move_joints(&mut self, target: &[f64; JOINTS]) -> ArmStep {
        let mut out = ArmStep::default();
        for (i, m) in self.joints.iter_mut().enumerate() {
            let (next, limited) = step_joint(*m, target[i], &self.model.limits.axis(i), self.dt);
            *m = next;
            out.dynamics_limited |= limited.dynamics;
            out.position_limited |= limited.position;
        }
        let q = self.joint_positions();
        let (pose, j) = self.model.chain.jacobian(&q);
        let qd = nalgebra::SVector::<f64, JOINTS>::from(self.joint_velocities());
        let linear = (j * qd).fixed_rows::<3>(0).into_owned();
        self.position = self.origin + self.turn * pose.position;
        self.velocity = self.turn * linear;
        out
    }

    /// Every joint still, with no acceleration left.
    pub fn at_rest(&self) -> bool {
        self.joints.iter().all(|m| m.v == 0.0 && m.a == 0.0)
    }

    /// The hand's position, pipeline frame, metres.
    pub fn position(&self) -> [f64; 3] {
        [self.position.x, self.position.y, self.position.z]
    }

    /// The hand's velocity, pipeline frame, m/s.
    pub fn velocity(&self) -> [f64; 3] {
        [self.velocity.x, self.velocity.y, self.velocity.z]
    }

    pub fn joint_positions(&self) -> [f64; JOINTS] {
        self.joints.map(|m| m.q)
    }

    pub fn joint_velocities(&self) -> [f64; JOINTS] {
        self.joints.map(|m| m.v)
    }

    pub fn joint_accelerations(&self) -> [f64; JOINTS] {
        self.joints.map(|m| m.a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::panda::PANDA;

    fn arm() -> SimulatedArm {
        SimulatedArm::at_home(
            PANDA,
            ServoConfig::default(),
            [0.1, -0.4, 0.02],
            std::f64::consts::FRAC_PI_2,
            1e-3,
        )
        .unwrap()
    }

    #[test]
    fn home_puts_the_hand_at_the_start() {
        let a = arm();
        let p = a.position();
        for (k, s) in [0.1, -0.4, 0.02].iter().enumerate() {
            assert!((p[k] - s).abs() < 1e-12);
        }
    }

    #[test]
    fn a_skeleton_placed_as_the_arm_ends_at_its_hand() {
        // Moved away from home: the placement alone (from the start and the yaw, as a
        // viewer knows them) with the joints puts the skeleton's tip at the arm's hand.
        let mut a = arm();
        for _ in 0..500 {
            a.follow([0.05, 0.2, -0.03]);
        }
        let placement = Placement::home_at(&PANDA, [0.1, -0.4, 0.02], std::f64::consts::FRAC_PI_2);
        assert_eq!(placement, a.placement());
        let s = PANDA.chain.skeleton(&a.joint_positions());
        let tip = placement.to_pipeline(s[s.len() - 1]);
        let hand = a.position();
        for k in 0..3 {
            assert!((tip[k] - hand[k]).abs() < 1e-9, "{tip:?} vs {hand:?}");
        }
        assert_eq!(placement.to_pipeline(s[0]), placement.origin);
    }

    #[test]
    fn the_hand_follows_a_command_in_the_pipeline_frame() {
        let mut a = arm();
        let v = [0.05, 0.2, 0.0];
        for _ in 0..1000 {
            a.follow(v);
        }
        let p = a.position();
        // 1 s at the commanded velocity, less the start-up within the jerk limits.
        assert!((p[0] - 0.15).abs() < 0.005, "{p:?}");
        assert!((p[1] - (-0.2)).abs() < 0.005, "{p:?}");
        assert!(p[2].abs() - 0.02 < 0.005, "{p:?}");
        let vel = a.velocity();
        assert!((vel[1] - 0.2).abs() < 1e-3, "{vel:?}");
    }

    #[test]
    fn a_stop_slows_the_hand_along_its_path_and_never_speeds_it_up() {
        for (speed, dir) in [
            (0.1, [0.0, 1.0, 0.0]),
            (0.25, [0.0, 1.0, 0.0]),
            (0.25, [1.0, 0.0, 0.0]),
            (0.25, [0.0, 0.0, -1.0]),
        ] {
            let mut a = arm();
            let v = dir.map(|c: f64| c * speed);
            for _ in 0..1000 {
                a.follow(v);
            }
            let from = Vector3::from(a.position());
            let along = Vector3::from(dir);
            let (mut peak, mut off_path, mut steps) = (0.0f64, 0.0f64, 0);
            while !a.at_rest() {
                a.stop();
                steps += 1;
                assert!(steps < 2000, "no standstill from {speed} m/s along {dir:?}");
                peak = peak.max(Vector3::from(a.velocity()).norm());
                let d = Vector3::from(a.position()) - from;
                off_path = off_path.max((d - along * d.dot(&along)).norm());
            }
            assert!(
                peak <= speed * 1.02,
                "{speed} m/s along {dir:?}: peak {peak}"
            );
            assert!(
                off_path < 1e-3,
                "{speed} m/s along {dir:?}: {off_path} m off the path"
            );
        }
    }

    #[test]
    fn a_stop_comes_to_rest_and_stays() {
        let mut a = arm();
        for _ in 0..500 {
            a.follow([0.0, 0.25, 0.0]);
        }
        let mut steps = 0;
        while !a.at_rest() {
            a.stop();
            steps += 1;
            assert!(steps < 2000);
        }
        assert!(steps > 1);
        let p = a.position();
        a.stop();
        assert_eq!(p, a.position());
    }

    #[test]
    fn a_start_outside_the_limits_is_refused_with_the_joint() {
        let mut q = PANDA.home;
        q[3] = 0.5;
        let e = SimulatedArm::new(
            PANDA,
            ServoConfig::default(),
            Placement {
                origin: [0.0; 3],
                yaw: 0.0,
            },
            q,
            1e-3,
        )
        .unwrap_err();
        assert!(
            e.to_string().starts_with("panda joint 4 starts at 0.5 rad"),
            "{e}"
        );
    }
}

#[cfg(test)]
mod centred_tests {
    use super::*;
    use crate::arm::panda::PANDA;

    #[test]
    fn a_centred_arm_drives_to_its_start_and_then_follows() {
        let start = [0.05, -0.45, 0.02];
        let mut a = SimulatedArm::centred(
            PANDA,
            ServoConfig::default(),
            [0.1, -0.25, 0.05],
            start,
            std::f64::consts::FRAC_PI_2,
            1e-3,
        )
        .unwrap();
        let p = a.position();
        for k in 0..3 {
            assert!((p[k] - start[k]).abs() < 1e-4, "{p:?}");
        }
        assert!(a.at_rest());
        for _ in 0..1000 {
            a.follow([0.0, 0.2, 0.0]);
        }
        let p = a.position();
        assert!((p[1] - (-0.25)).abs() < 0.01, "{p:?}");
    }
}
