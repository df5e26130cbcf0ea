"""ctypes mirrors of the shared-intent shared-memory contract (crate `ipc_types`).

Field order, sizes and alignment must equal the Rust `#[repr(C)]` structs exactly, and
`type_name()` must return the string of the Rust `#[type_name(...)]` attribute: iceoryx2
refuses to connect ports whose type name, size or alignment differ. Units are SI (metres,
m/s, nanoseconds of CLOCK_MONOTONIC), as in ROS REP 103.
"""

import ctypes

# The goal set and the intent hold 128 goals; their type names carry the capacity, so a
# peer written for another one (the first contract held 16) is refused by iceoryx2.
MAX_GOALS = 128
NO_GOAL = 0xFFFF_FFFF

# Command.flags bits
COMMAND_ASSISTED = 1 << 0
COMMAND_INTENT_STALE = 1 << 1
COMMAND_SAFE_STOP = 1 << 2

# JointState: at most this many joints (the type name carries it), and its flags bits
MAX_JOINTS = 8
JOINT_STOPPING = 1 << 0
JOINT_LIMITED = 1 << 1

# ObstacleSet: at most this many spheres (the type name carries it)
MAX_OBSTACLES = 16

Vec3 = ctypes.c_double * 3


class HandPose(ctypes.Structure):
    """A hand pose at capture time; `seq` increases by one per pose."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("position", Vec3),
        ("orientation", ctypes.c_double * 4),  # x, y, z, w
        ("buttons", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "shared_intent::HandPose"


class GoalSet(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint64),
        ("count", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("ids", ctypes.c_uint32 * MAX_GOALS),
        ("positions", Vec3 * MAX_GOALS),
    ]

    @staticmethod
    def type_name() -> str:
        return "shared_intent::GoalSet[128]"


class Intent(ctypes.Structure):
    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("sent_ns", ctypes.c_uint64),
        ("goal_set_version", ctypes.c_uint64),
        ("count", ctypes.c_uint32),
        ("best", ctypes.c_uint32),
        ("confidence", ctypes.c_double),
        ("probabilities", ctypes.c_double * MAX_GOALS),
        ("planned_velocity", Vec3),
        ("method", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        # The behaviour model: 0 the one infer started with, +1 per online refit, and the
        # approaches it learned from online (0 without adaptation).
        ("model_version", ctypes.c_uint32),
        ("model_approaches", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        # .v2: the layout with the model fields (1112 bytes); the 1104-byte one before them
        # was "shared_intent::Intent[128]".
        return "shared_intent::Intent.v2[128]"


class Command(ctypes.Structure):
    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("sent_ns", ctypes.c_uint64),
        ("velocity", Vec3),
        ("user_velocity", Vec3),
        ("planned_velocity", Vec3),
        ("alpha", ctypes.c_double),
        ("goal_id", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        return "shared_intent::Command"


class RobotState(ctypes.Structure):
    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("position", Vec3),
        ("velocity", Vec3),
    ]

    @staticmethod
    def type_name() -> str:
        return "shared_intent::RobotState"


class JointState(ctypes.Structure):
    """The arm's joints after a command (published by arm robots only)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("stamp_ns", ctypes.c_uint64),
        ("count", ctypes.c_uint32),  # joints in use, 1..MAX_JOINTS
        ("flags", ctypes.c_uint32),  # JOINT_STOPPING | JOINT_LIMITED
        ("position", ctypes.c_double * MAX_JOINTS),  # rad
        ("velocity", ctypes.c_double * MAX_JOINTS),  # rad/s
    ]

    @staticmethod
    def type_name() -> str:
        return "shared_intent::JointState[8]"


class ObstacleSet(ctypes.Structure):
    """Spheres the robot must not enter (topic "obstacles", history 1), each inflated by the
    receivers' own margin; a new set replaces the one in force, an empty one clears it."""

    _fields_ = [
        ("version", ctypes.c_uint64),
        ("count", ctypes.c_uint32),  # spheres in use, 0..MAX_OBSTACLES
        ("_pad", ctypes.c_uint32),
        ("centers", Vec3 * MAX_OBSTACLES),  # m
        ("radii", ctypes.c_double * MAX_OBSTACLES),  # m, > 0
    ]

    @staticmethod
    def type_name() -> str:
        return "shared_intent::ObstacleSet[16]"


# Sizes the Rust side asserts too (ipc_types layout tests); checked here at import so a
# drifted mirror fails loudly instead of being refused by iceoryx2 with a vaguer message.
EXPECTED_SIZES = {HandPose: 80, GoalSet: 16 + 4 * MAX_GOALS + 24 * MAX_GOALS, Intent: 48 + 8 * MAX_GOALS + 40,
                  Command: 24 + 72 + 16, RobotState: 64, JointState: 24 + 16 * MAX_JOINTS,
                  ObstacleSet: 16 + 32 * MAX_OBSTACLES}
for _t, _size in EXPECTED_SIZES.items():
    assert ctypes.sizeof(_t) == _size, f"{_t.__name__}: {ctypes.sizeof(_t)} != {_size}"
    assert ctypes.alignment(_t) == 8, f"{_t.__name__}: alignment {ctypes.alignment(_t)}"


def service_name(prefix: str, topic: str) -> str:
    """`PREFIX/topic`, the name of both the publish-subscribe and the event service."""
    return f"{prefix}/{topic}"
