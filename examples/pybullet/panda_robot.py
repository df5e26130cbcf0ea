#!/usr/bin/env python3
"""An independent robot for the pipeline: PyBullet's Franka Panda in place of `actuate`.

Why it exists: every robot the Rust side models was written here, so an error shared by the
model and its tests would go unnoticed. This one is a physics engine's arm loaded from the
URDF PyBullet ships (`pybullet_data/franka_panda/panda.urdf`, no download), driven by a
controller written for this file alone in Python/numpy. It speaks only the documented
contract (docs/interfaces.md) through the official iceoryx2 Python binding:

* reads `PREFIX/command` (the blended Cartesian velocity u*, pipeline frame);
* runs the physics at 1 kHz paced to wall time, following the last command with Jacobian
  damped-least-squares velocity control (orientation held at the start orientation), the
  joint velocity targets within Franka's velocity and acceleration limits;
* when no command arrived for `--timeout-ms` it brings the arm to a controlled stop (joint
  velocity targets ramped to zero within the acceleration limits, IEC 60204-1 stop
  category 1) and flags STOPPING;
* publishes `PREFIX/robot_state` (the hand from the physics, pipeline frame) and
  `PREFIX/joint_state` (the 7 joints) after every command it takes and at least every 10 ms;
* refuses commands that do not validate (non-finite, or faster than 10 m/s), naming the
  field on stderr, and keeps the previous command;
* writes a JSON summary on exit, on SIGINT and SIGTERM too (`--summary PATH`);
* with `--log PATH`, logs every command it takes as `actuate`'s command log does (the same
  CSV columns; the position is the hand's when the command was taken), so that what the
  pipeline did with this arm is measured as it is with `actuate` (`study --pipeline N
  --robot pybullet`);
* with `--ready PATH`, writes that file once the arm is at its start and its ports exist.

    python3 examples/pybullet/panda_robot.py --prefix shared_intent --start 0.1,-0.4,0.02
    python3 examples/pybullet/panda_robot.py --start 0.1,-0.4,0.02 --centre 0,-0.2,0.1

Needs `pip install pybullet==3.2.7 numpy iceoryx2==0.10.0`. The control law (`PandaArm`) needs
only pybullet and numpy, so `tests/peers/pybullet_fk.py` imports it from here: one law for
the robot and for the cross-check against the Rust arm.
"""

import argparse
import json
import math
import os
import signal
import sys
import time

import numpy as np
import pybullet as p
import pybullet_data

# The contract's ctypes mirrors live beside the Python client.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))

# Franka's published limits ("Limits for Panda", frankaemika.github.io/docs/control_parameters.html).
# PyBullet's URDF allows wider positions (e.g. ±2.9671 for joint 1); the controller of a real
# Panda enforces these, so this robot keeps to them and reports any excess.
Q_LOWER = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
Q_UPPER = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
QD_LIMIT = np.array([2.175] * 4 + [2.61] * 3)
QDD_LIMIT = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])
# The joint torques the URDF declares: the most the velocity motors may use.
TORQUE_LIMIT = [87.0] * 4 + [12.0] * 3

# The home configuration (the Rust `PANDA.home`): elbow up, hand pointing down.
HOME = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, math.pi / 4]
END_EFFECTOR = b"panda_grasptarget"

# Path error fed back, 1/s: the acceleration limits act joint by joint, so each change of
# command leaves the hand a little off the commanded path; without feedback those offsets
# would add up over a session.
PATH_GAIN = 10.0
# The reference the feedback pulls towards is kept this close to the hand, m: where a limit
# holds the arm back, the reference waits instead of running away (and then yanking the arm).
MAX_PATH_ERROR = 0.01
# Orientation error → angular velocity, 1/s, and its cap, rad/s: the DLS solution holds the
# orientation only to first order, this turns the drift back.
ORIENTATION_GAIN = 5.0
MAX_ANGULAR_SPEED = 1.0
# Damping of the least-squares solution, m: small against the Panda's singular values in its
# working range (≳ 0.1), so it changes the solution there by under 1 % (the path feedback
# takes that out) while keeping joint speeds finite near a singularity.
DAMPING = 0.01
# Joints are braked into their position limits at this fraction of their deceleration, with
# this margin inside them, so the braking the acceleration rate limit allows is always enough.
LIMIT_BRAKING = 0.5
LIMIT_MARGIN = 0.005
# Standstill: every velocity target zero and every joint slower than this, rad/s.
STANDSTILL = 1e-3
# At standstill the joints are held where they stopped, gain 1/s and at most this fast, rad/s:
# under gravity PyBullet's velocity motors creep (~0.2 mm/s of the hand at home), which a
# real arm's position hold does not.
HOLD_GAIN = 10.0
HOLD_SPEED = 0.05
# A state is published at least this often (besides one after every command taken), s.
PUBLISH_PERIOD_S = 0.008
# The real-time priority the Rust actuator takes under `wait = "auto"` (50 + its place in the
# chain, runtime/src/scheduling.rs): this robot stands in for it.
ACTUATE_PRIORITY = 51
# The physics falls behind wall time by at most this much before its schedule is moved, s.
RESYNC_S = 1.0
# Commands faster than this are refused as corrupt (the contract's plausibility bound).
MAX_COMMAND_SPEED = 10.0
# Velocity towards a workspace wall at most this times the distance left, 1/s (the pipeline's
# WORKSPACE_APPROACH_GAIN).
WORKSPACE_GAIN = 10.0


def rot_z(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def quat_mul(a, b):
    """Hamilton product of quaternions (x, y, z, w), PyBullet's order."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])


def rotation_vector(q):
    """The rotation vector (axis × angle, rad) of unit quaternion q = (x, y, z, w)."""
    q = np.asarray(q, dtype=float)
    if q[3] < 0:
        q = -q
    s = np.linalg.norm(q[:3])
    if s < 1e-12:
        return 2.0 * q[:3]
    return q[:3] * (2.0 * math.atan2(s, q[3]) / s)


class PandaArm:
    """PyBullet's Panda with its base placed so the hand starts at `start` (pipeline frame,
    m) with the base turned by `yaw` about z; the base frame is PyBullet's world frame, and
    pipeline = origin + R_z(yaw) · base (as the Rust `SimulatedArm::at_home` places its arm).

    `follow(v)` and `stop()` each run one control step and one physics step of `dt`.
    """

    def __init__(self, start=(0.0, 0.0, 0.0), yaw=math.pi / 2, dt=1e-3):
        self.dt = dt
        self.client = p.connect(p.DIRECT)
        p.setTimeStep(dt, physicsClientId=self.client)
        # The motors carry the arm's weight, as a real arm's gravity compensation does.
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        urdf = os.path.join(pybullet_data.getDataPath(), "franka_panda", "panda.urdf")
        self.body = p.loadURDF(urdf, useFixedBase=True, physicsClientId=self.client)
        movable, self.ee = [], None
        for j in range(p.getNumJoints(self.body, physicsClientId=self.client)):
            info = p.getJointInfo(self.body, j, physicsClientId=self.client)
            if info[2] != p.JOINT_FIXED:
                movable.append(j)
            if info[12] == END_EFFECTOR:
                self.ee = j
        if self.ee is None or len(movable) < 7:
            raise RuntimeError(f"{urdf}: no {END_EFFECTOR.decode()} link or fewer than 7 joints")
        # The arm's 7 joints come first; the 2 fingers follow (and the Jacobian needs them all).
        self.joints = movable[:7]
        self.movable = movable
        self.set_joints(HOME)
        self.turn = rot_z(yaw)
        hand, _, self.hold = self._hand()
        self.origin = np.asarray(start, dtype=float) - self.turn @ hand
        self.target = np.zeros(7)  # the joint velocity targets last given to the motors
        self.reference = hand.copy()  # feedback reference, base frame, within MAX_PATH_ERROR
        self.path = hand.copy()  # the commanded path integrated, not clamped, base frame
        self.limited = False  # a limit held the arm back since the flag was last cleared

    def drive_to(self, target, max_s=20.0):
        """Drives the hand to `target` (pipeline frame, m) under its own control law and brings
        it to rest there, as a real arm drives to a trial's start: a proportional approach at
        most 0.25 m/s, then the controlled stop. Raises when it ends more than 1 mm away (out
        of reach from this placement). The Rust arm does the same (`SimulatedArm::centred`)."""
        target = np.asarray(target, dtype=float)
        steps = int(max_s / self.dt)
        for _ in range(steps):
            error = target - self.hand()[0]
            # On the distance alone: `at_rest` holds only once `stop` has brought the arm to
            # a standstill (`follow` releases the hold), so asking it here ran the whole
            # `max_s` of simulated time, ~5 s of wall time, before every trial. The stop
            # below brings the arm to rest.
            if np.linalg.norm(error) < 1e-5:
                break
            v = error * 5.0
            speed = np.linalg.norm(v)
            if speed > 0.25:
                v *= 0.25 / speed
            self.follow(v)
        for _ in range(steps):
            if self.stop():
                break
        miss = float(np.linalg.norm(target - self.hand()[0]))
        if miss > 1e-3:
            raise RuntimeError(f"the hand cannot reach {target.tolist()} from this placement: "
                               f"it stopped {miss * 1e3:.1f} mm away")
        self.restart_path()

    def set_joints(self, q):
        """Puts the arm at rest at joint positions `q` (rad), held there; the fingers are left
        open."""
        for j, qi in zip(self.joints, q):
            p.resetJointState(self.body, j, qi, 0.0, physicsClientId=self.client)
        self.target = np.zeros(7)
        self.held = np.array(q, dtype=float)
        # The stop under way: the per-step decrement of the velocity targets, steps left.
        self.ramp = None

    def joint_states(self):
        """Joint positions (rad) and velocities (rad/s) from the physics."""
        states = p.getJointStates(self.body, self.joints, physicsClientId=self.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def _hand(self):
        """Hand position, linear velocity (base frame) and orientation quaternion."""
        s = p.getLinkState(self.body, self.ee, computeLinkVelocity=1, computeForwardKinematics=1,
                           physicsClientId=self.client)
        return np.array(s[4]), np.array(s[6]), np.array(s[5])

    def base_position(self):
        """The hand's position in the base frame, m."""
        return self._hand()[0]

    def hand(self):
        """The hand's position (m) and velocity (m/s), pipeline frame."""
        pos, vel, _ = self._hand()
        return self.origin + self.turn @ pos, self.turn @ vel

    def tracking_error(self):
        """Distance between the commanded path (integrated, not clamped) and the hand, m."""
        return float(np.linalg.norm(self.path - self._hand()[0]))

    def restart_path(self):
        """The commanded path starts again from the hand (after a stop, or at the first command)."""
        hand = self._hand()[0]
        self.path = hand.copy()
        self.reference = hand.copy()

    def path_position(self):
        """Where the commanded path is, pipeline frame, m."""
        return self.origin + self.turn @ self.path

    def follow(self, velocity, path_velocity=None):
        """One step following `velocity` (m/s, pipeline frame) with the hand; the commanded
        path moves by `path_velocity` (default: the same), so that a workspace wall can bound
        the path where the path is and the hand where the hand is."""
        self.held = None
        self.ramp = None
        v = self.turn.T @ np.asarray(velocity, dtype=float)
        pv = v if path_velocity is None else self.turn.T @ np.asarray(path_velocity, dtype=float)
        hand, _, orientation = self._hand()
        self.path += pv * self.dt
        self.reference += v * self.dt
        error = self.reference - hand
        norm = np.linalg.norm(error)
        if norm > MAX_PATH_ERROR:
            self.reference = hand + error * (MAX_PATH_ERROR / norm)
        linear = v + PATH_GAIN * (self.reference - hand)
        # Turn back towards the held orientation: hold = err · current.
        angular = ORIENTATION_GAIN * rotation_vector(
            quat_mul(self.hold, orientation * np.array([-1.0, -1.0, -1.0, 1.0])))
        speed = np.linalg.norm(angular)
        if speed > MAX_ANGULAR_SPEED:
            angular *= MAX_ANGULAR_SPEED / speed
        q_all = [s[0] for s in p.getJointStates(self.body, self.movable, physicsClientId=self.client)]
        columns = [self.movable.index(j) for j in self.joints]
        zeros = [0.0] * len(q_all)
        jl, ja = p.calculateJacobian(self.body, self.ee, [0.0, 0.0, 0.0], q_all, zeros, zeros,
                                     physicsClientId=self.client)
        jac = np.vstack([np.asarray(jl)[:, columns], np.asarray(ja)[:, columns]])
        twist = np.concatenate([linear, angular])
        qd = jac.T @ np.linalg.solve(jac @ jac.T + DAMPING ** 2 * np.eye(6), twist)
        self._drive(qd, np.array(q_all)[columns])

    def stop(self):
        """One step of a controlled stop, then of holding the joints where they came to a
        standstill; True once standing still.

        The stop ramps every joint's velocity target to zero in the same time, the time the
        joint with the least acceleration to spare needs: the joint velocities keep their
        proportions, so the hand decelerates along the path it was on. Ramping each joint
        as fast as its own limit allows would end the fast joints first and swing the hand
        off its path, even faster than commanded for a while (measured: 0.29 m/s in a stop
        from 0.25 m/s along y, 28 mm to standstill)."""
        if self.held is None:
            if self.ramp is None:
                steps = max(1, math.ceil(np.max(np.abs(self.target) / (QDD_LIMIT * self.dt)) - 1e-9))
                self.ramp = (self.target / steps, steps)
            decrement, left = self.ramp
            desired = self.target - decrement if left > 1 else np.zeros(7)
            # The position guard of `_drive` may have braked a joint harder: never past zero.
            desired[np.sign(desired) != np.sign(self.target)] = 0.0
            self.ramp = (decrement, left - 1)
            self._drive(desired)
            q, qd = self.joint_states()
            if not self.target.any() and bool(np.all(np.abs(qd) < STANDSTILL)):
                self.held = q
        else:
            q, _ = self.joint_states()
            self._drive(np.clip(HOLD_GAIN * (self.held - q), -HOLD_SPEED, HOLD_SPEED), q)
        self.reference = self._hand()[0]
        return self.held is not None

    def at_rest(self):
        """The arm came to a standstill (and is held there)."""
        return self.held is not None

    def _drive(self, desired, q=None):
        """Gives the motors `desired` joint velocities within the limits, then steps the
        physics: scaled as a whole to the velocity limits (the direction kept), braked
        into the position limits, rate-limited to the acceleration limits."""
        scale = np.max(np.abs(desired) / QD_LIMIT)
        limited = False
        if scale > 1.0:
            desired = desired / scale
            limited = True
        if q is None:
            q, _ = self.joint_states()
        room_up = np.maximum(Q_UPPER - LIMIT_MARGIN - q, 0.0)
        room_down = np.maximum(q - (Q_LOWER + LIMIT_MARGIN), 0.0)
        cap_up = np.sqrt(2.0 * LIMIT_BRAKING * QDD_LIMIT * room_up)
        cap_down = -np.sqrt(2.0 * LIMIT_BRAKING * QDD_LIMIT * room_down)
        braked = np.clip(desired, cap_down, cap_up)
        limited |= bool(np.any(braked != desired))
        step = QDD_LIMIT * self.dt
        target = self.target + np.clip(braked - self.target, -step, step)
        limited |= bool(np.any(np.abs(target - braked) > 1e-12))
        self.limited |= limited
        self.target = target
        p.setJointMotorControlArray(self.body, self.joints, p.VELOCITY_CONTROL,
                                    targetVelocities=target.tolist(), forces=TORQUE_LIMIT,
                                    physicsClientId=self.client)
        p.stepSimulation(physicsClientId=self.client)


class Workspace:
    """The box commands are bounded by, pipeline frame: anywhere inside, and towards a wall at
    most WORKSPACE_GAIN times the distance left, so the hand slows into the wall instead of
    crossing it (the contract of `[actuate] workspace`, docs/interfaces.md)."""

    def __init__(self, bounds):
        self.min, self.max = np.asarray(bounds[:3], dtype=float), np.asarray(bounds[3:], dtype=float)

    def clip(self, position, velocity):
        """The velocity bounded at `position`, and whether the box changed it."""
        up = np.maximum(self.max - position, 0.0) * WORKSPACE_GAIN
        down = np.maximum(position - self.min, 0.0) * WORKSPACE_GAIN
        v = np.clip(velocity, -down, up)
        return v, bool(np.any(v != velocity))


def parse_box(text):
    try:
        v = [float(x) for x in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 6 or not all(math.isfinite(x) for x in v) or not all(v[k] < v[k + 3] for k in range(3)):
        raise argparse.ArgumentTypeError(
            f"expected min_x,min_y,min_z,max_x,max_y,max_z, finite, each min below its max; got {text!r}")
    return v


def limit_excess(q):
    """(joint index, position, limit, excess) of the joint furthest beyond Franka's position
    limits, or None when all are inside."""
    over = np.maximum(q - Q_UPPER, Q_LOWER - q)
    i = int(np.argmax(over))
    if over[i] <= 0:
        return None
    limit = Q_UPPER[i] if q[i] > Q_UPPER[i] else Q_LOWER[i]
    return i, float(q[i]), float(limit), float(over[i])


def validate(cmd):
    """Why the command's velocity is refused (naming the field), or None."""
    for axis, value in zip("xyz", cmd.velocity):
        if not math.isfinite(value):
            return f"velocity.{axis} = {value} is not finite"
        if abs(value) > MAX_COMMAND_SPEED:
            return f"velocity.{axis} = {value:g} m/s above {MAX_COMMAND_SPEED:g} m/s"
    speed = math.hypot(*cmd.velocity)
    if speed > MAX_COMMAND_SPEED:
        return f"velocity: |velocity| = {speed:g} m/s above {MAX_COMMAND_SPEED:g} m/s"
    return None


def parse_point(text):
    parts = [float(v) for v in text.split(",")]
    if len(parts) != 3 or not all(math.isfinite(v) for v in parts):
        raise argparse.ArgumentTypeError(f"expected x,y,z with finite values, got {text!r}")
    return tuple(parts)


def percentile(values, q):
    return float(np.percentile(np.asarray(values), q)) if values else None


def now_ns():
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


class Robot:
    """The arm on the pipeline: the command subscriber, the state publishers, the timeout
    policy and what the summary reports."""

    def __init__(self, args):
        import iceoryx2 as iox2
        from shared_intent_ipc import (JOINT_LIMITED, JOINT_STOPPING, Command, JointState, RobotState,
                                       service_name)

        self.args = args
        self.workspace = Workspace(args.workspace) if args.workspace is not None else None
        self.clipped = 0  # commands the workspace changed, each counted once
        self.command_clipped = False
        # Home at the scene's middle (`--centre`), then driven to the start, as `actuate` places
        # its arm with `arm_centre`; else home at the start.
        self.arm = PandaArm(args.centre if args.centre is not None else args.start, args.yaw)
        if args.centre is not None:
            self.arm.drive_to(args.start)
        self.JointState, self.RobotState = JointState, RobotState
        self.flag_stopping, self.flag_limited = JOINT_STOPPING, JOINT_LIMITED
        iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
        # This process owns SIGINT/SIGTERM (to write the summary), not the binding.
        self.node = (iox2.NodeBuilder.new()
                     .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
                     .create(iox2.ServiceType.Ipc))

        def topic(name, payload):
            # The pipeline's own quality of service (runtime/src/iceoryx/ports.rs), so that
            # whichever process comes first creates a topic the others can join.
            svc_name = iox2.ServiceName.new(service_name(args.prefix, name))
            pubsub = (self.node.service_builder(svc_name).publish_subscribe(payload)
                      .max_publishers(4).max_subscribers(16).subscriber_max_buffer_size(512)
                      .history_size(0).enable_safe_overflow(True).open_or_create())
            event = (self.node.service_builder(svc_name).event()
                     .max_notifiers(4).max_listeners(16).open_or_create())
            return pubsub, event

        command_svc, _ = topic("command", Command)
        state_svc, state_event = topic("robot_state", RobotState)
        joint_svc, joint_event = topic("joint_state", JointState)
        self.command_sub = command_svc.subscriber_builder().create()
        self.state_pub = state_svc.publisher_builder().create()
        self.state_notifier = state_event.notifier_builder().create()
        self.joint_pub = joint_svc.publisher_builder().create()
        self.joint_notifier = joint_event.notifier_builder().create()

        # actuate's command log (`[actuate] log`): the same columns, so one reader measures both.
        self.log = None
        if args.log is not None:
            self.log = open(args.log, "w", buffering=1 << 16)
            self.log.write("seq,stamp_ns,received_ns,vx,vy,vz,ux,uy,uz,px,py,pz,alpha,goal_id,flags,x,y,z\n")
        self.velocity = np.zeros(3)  # the command held
        self.seq = 0
        self.following = False  # a command is being followed (else stopping or at rest)
        self.stopping = False  # flagged from a timeout until the next command
        # The stop under way: its start (physics time s), the hand there, and how long no
        # command had come when it began (wall time s).
        self.stop_started = None
        # When the last command was taken, wall time (monotonic s): the command timeout is a
        # watchdog on the wall's clock, as a real arm's is, so a stop begins within it even
        # while the physics makes up for late steps.
        self.last_command_wall = None
        self.taken = 0
        self.refused = []
        self.stops = []
        self.errors = []
        self.worst_excess = None
        self.steps = 0
        self.scheduling = "SCHED_OTHER"
        self.max_lag_s = 0.0
        self.resyncs = 0

    def publish(self):
        pos, vel = self.arm.hand()
        stamp = now_ns()
        state = self.RobotState(seq=self.seq, stamp_ns=stamp)
        state.position[:] = pos.tolist()
        state.velocity[:] = vel.tolist()
        self.state_pub.loan_uninit().write_payload(state).send()
        self.state_notifier.notify()
        q, qd = self.arm.joint_states()
        flags = 0
        if self.stopping:
            flags |= self.flag_stopping
        if self.arm.limited:
            flags |= self.flag_limited
        self.arm.limited = False
        joints = self.JointState(seq=self.seq, stamp_ns=stamp, count=7, flags=flags)
        joints.position[:7] = q.tolist()
        joints.velocity[:7] = qd.tolist()
        self.joint_pub.loan_uninit().write_payload(joints).send()
        self.joint_notifier.notify()

    def take_commands(self, t):
        """Takes the newest valid command waiting; True if one was taken."""
        taken = False
        while (sample := self.command_sub.receive()) is not None:
            cmd = sample.payload().contents
            why = validate(cmd)
            if why is not None:
                self.refused.append({"seq": int(cmd.seq), "why": why})
                print(f"panda_robot: refused command seq {cmd.seq}: {why}; holding the previous command",
                      file=sys.stderr, flush=True)
                continue
            self.velocity = np.array(cmd.velocity[:])
            if self.log is not None:
                self.log_row(cmd)
            self.command_clipped = False
            self.seq = int(cmd.seq)
            self.taken += 1
            taken = True
        if taken:
            self.last_command_wall = time.monotonic()
            if not self.following:
                if self.stop_started is not None:
                    self.end_stop(t, completed=False)
                self.arm.restart_path()
                self.following = True
            self.stopping = False
        return taken

    def log_row(self, cmd):
        """One row of the command log: the command, when it was taken, and where the hand was."""
        x, y, z = self.arm.hand()[0].tolist()
        v, u, pl = cmd.velocity, cmd.user_velocity, cmd.planned_velocity
        self.log.write(f"{cmd.seq},{cmd.stamp_ns},{now_ns()},{v[0]!r},{v[1]!r},{v[2]!r},"
                       f"{u[0]!r},{u[1]!r},{u[2]!r},{pl[0]!r},{pl[1]!r},{pl[2]!r},{cmd.alpha!r},"
                       f"{cmd.goal_id},{cmd.flags},{x!r},{y!r},{z!r}\n")

    def end_stop(self, t, completed):
        t0, start, after = self.stop_started
        end = self.arm.hand()[0]
        self.stops.append({"at_s": round(t0, 6), "after_last_command_s": round(after, 6),
                           "time_s": round(t - t0, 6), "distance_m": float(np.linalg.norm(end - start)),
                           "completed": completed})
        self.stop_started = None

    def step(self, t):
        """One 1 ms cycle at time t (s since start, the physics' clock); True when a state is
        due now (a command was taken, or a stop began)."""
        due = self.take_commands(t)
        quiet = time.monotonic() - self.last_command_wall if self.following else 0.0
        if quiet > self.args.timeout_ms * 1e-3:
            due = True
            self.following = False
            self.stopping = True
            self.stop_started = (t, self.arm.hand()[0], quiet)
        if self.following:
            self.errors.append(self.arm.tracking_error())
            if self.workspace is None:
                self.arm.follow(self.velocity)
            else:
                v, clipped = self.workspace.clip(self.arm.hand()[0], self.velocity)
                path_v, _ = self.workspace.clip(self.arm.path_position(), self.velocity)
                if clipped and not self.command_clipped:
                    self.command_clipped = True
                    self.clipped += 1
                self.arm.follow(v, path_v)
        elif self.arm.stop() and self.stop_started is not None:
            self.end_stop(t + self.arm.dt, completed=True)
        excess = limit_excess(self.arm.joint_states()[0])
        if excess is not None and (self.worst_excess is None or excess[3] > self.worst_excess[3]):
            self.worst_excess = excess
        self.steps += 1
        return due

    def run(self, stop_requested):
        dt = self.arm.dt
        start = time.monotonic()
        # States go out at least every 10 ms of wall time (what readers wait by), also while
        # the physics makes up for late steps: due after PUBLISH_PERIOD_S, which leaves the
        # room a loaded machine's late wake-ups take.
        last_publish = time.monotonic()
        k = 0
        self.publish()
        if self.args.ready is not None:
            with open(self.args.ready, "w") as f:
                f.write("ready\n")
        while not stop_requested():
            t = k * dt
            if self.args.duration is not None and t >= self.args.duration:
                break
            due = self.step(t)
            if due or time.monotonic() - last_publish >= PUBLISH_PERIOD_S:
                self.publish()
                last_publish = time.monotonic()
            k += 1
            # Paced to wall time: steps that ran late are made up by running the next ones
            # back to back, so the arm's time (and so the distance a command moves it) stays
            # the wall's on a loaded machine. Only a lag beyond RESYNC_S (a stalled machine,
            # a stopped process) moves the schedule instead, rather than replaying it in one
            # burst; the summary counts those.
            delay = start + k * dt - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                self.max_lag_s = max(self.max_lag_s, -delay)
                if -delay > RESYNC_S:
                    self.resyncs += 1
                    start -= delay
        if self.stop_started is not None:
            self.end_stop(k * dt, completed=False)

    def summary(self):
        excess = None
        if self.worst_excess is not None:
            i, q, limit, over = self.worst_excess
            excess = {"joint": i + 1, "position": q, "limit": limit, "beyond_rad": over}
        return {
            "robot": "pybullet_panda",
            "commands_taken": self.taken,
            "commands_refused": len(self.refused),
            "clipped_commands": self.clipped,
            "refusals": self.refused[:20],
            "last_seq": self.seq,
            "stops": self.stops,
            "joint_limit_excess": excess,
            "tracking_error_m": {"samples": len(self.errors), "p50": percentile(self.errors, 50),
                                 "p99": percentile(self.errors, 99),
                                 "max": max(self.errors) if self.errors else None},
            "steps": self.steps,
            "max_lag_ms": round(self.max_lag_s * 1e3, 3),
            "resyncs": self.resyncs,
            "scheduling": self.scheduling,
            "start": list(self.args.start),
            "yaw": self.args.yaw,
            "base_origin": self.arm.origin.tolist(),
            "final_position": self.arm.hand()[0].tolist(),
        }


def settle_scheduling(priority):
    """Asks for SCHED_FIFO `priority` for the control loop; says what it got. A 1 kHz loop at
    an ordinary priority loses its core to competing work for whole time slices (several ms
    on a loaded 2-core machine), which a robot's controller must not; without the privilege it
    runs on, with a warning."""
    if priority <= 0:
        return "SCHED_OTHER"
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return f"SCHED_FIFO {priority}"
    except (OSError, AttributeError) as e:
        print(f"warning: panda_robot: cannot use SCHED_FIFO priority {priority}: {e}",
              file=sys.stderr, flush=True)
        return f"SCHED_OTHER (SCHED_FIFO {priority} refused: {e})"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="shared_intent")
    ap.add_argument("--start", type=parse_point, default=(0.0, 0.0, 0.0),
                    help="where the hand starts, pipeline frame, x,y,z in m")
    ap.add_argument("--centre", type=parse_point, default=None,
                    help="place the base so that the home pose puts the hand here (the scene's "
                         "middle, as [actuate] arm_centre), then drive to --start; "
                         "default: home at --start")
    ap.add_argument("--workspace", type=parse_box, default=None,
                    help="bound every command by this box, pipeline frame, m: "
                         "min_x,min_y,min_z,max_x,max_y,max_z (as [actuate.workspace]); default: none")
    ap.add_argument("--yaw", type=float, default=math.pi / 2, help="the base's turn about z, rad")
    ap.add_argument("--timeout-ms", type=float, default=100.0, help="command timeout")
    ap.add_argument("--duration", type=float, default=None, help="seconds to run (else until a signal)")
    ap.add_argument("--summary", default=None, help="write a JSON summary here on exit")
    ap.add_argument("--log", default=None,
                    help="log every command taken here, as actuate's command log (CSV)")
    ap.add_argument("--ready", default=None,
                    help="write this file once the arm is at its start and its ports exist")
    ap.add_argument("--realtime-priority", type=int, default=ACTUATE_PRIORITY,
                    help="SCHED_FIFO priority of the control loop where granted (0: none)")
    args = ap.parse_args()
    if not (math.isfinite(args.yaw) and args.timeout_ms > 0):
        ap.error("--yaw must be finite and --timeout-ms positive")

    requested = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: requested.append(signum))
    robot = Robot(args)
    robot.scheduling = settle_scheduling(args.realtime_priority)
    print(f"panda_robot: up on {args.prefix}, hand at {list(args.start)}, base at "
          f"{robot.arm.origin.round(4).tolist()} turned {args.yaw:.4f} rad", file=sys.stderr, flush=True)
    try:
        robot.run(lambda: bool(requested))
    finally:
        if robot.log is not None:
            robot.log.close()
        summary = robot.summary()
        if args.summary:
            with open(args.summary, "w") as f:
                json.dump(summary, f, indent=1)
        print(json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
