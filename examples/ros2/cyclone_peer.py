#!/usr/bin/env python3
"""An independent ROS 2 peer for the bridge, without ROS: Cyclone DDS (PyPI `cyclonedds`, the
DDS of rmw_cyclonedds_cpp) with the ROS 2 message types declared as IDL structs under their DDS
names, on the topics `rt/<name>` as ROS 2 lays them out.

    python cyclone_peer.py run --domain 0 --count 1000 --rate 200
    python cyclone_peer.py bad --domain 0

`run` publishes 4 goals (reliable, transient local), with `--obstacle x,y,z,r` an obstacle
set (a MarkerArray of SPHERE markers, reliable, transient local; `--bad-obstacles` sends a
CUBE array halfway, which the bridge must refuse and keep the set in force), and `--count`
PoseStamped at `--rate` Hz (best effort) along a path towards one goal, reads /shared_intent/command, intent, markers
and /diagnostics meanwhile and for `--tail` s after, and prints one JSON summary of what it
checked. `bad` sends malformed input between good poses and reports what came back. The test
(tests/integration/ros2.rs) judges the summaries; this script only measures.
"""

import argparse
import json
import math
import statistics
import sys
import time
from dataclasses import dataclass, field

from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
import cyclonedds.idl.types as t
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    w: float = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class PoseArray(IdlStruct, typename="geometry_msgs::msg::dds_::PoseArray_"):
    header: Header = field(default_factory=Header)
    poses: t.sequence[Pose] = field(default_factory=list)


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TwistStamped_"):
    header: Header = field(default_factory=Header)
    twist: Twist = field(default_factory=Twist)


@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str = ""
    size: t.uint32 = 0
    stride: t.uint32 = 0


@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: t.sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: t.uint32 = 0


@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: t.sequence[float] = field(default_factory=list)


@dataclass
class ColorRGBA(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: t.float32 = 0.0
    g: t.float32 = 0.0
    b: t.float32 = 0.0
    a: t.float32 = 0.0


@dataclass
class CompressedImage(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: t.sequence[t.uint8] = field(default_factory=list)


@dataclass
class UVCoordinate(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: t.float32 = 0.0
    v: t.float32 = 0.0


@dataclass
class MeshFile(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str = ""
    data: t.sequence[t.uint8] = field(default_factory=list)


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Marker(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header = field(default_factory=Header)
    ns: str = ""
    id: t.int32 = 0
    type: t.int32 = 0
    action: t.int32 = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: t.sequence[Point] = field(default_factory=list)
    colors: t.sequence[ColorRGBA] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: t.sequence[UVCoordinate] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False


@dataclass
class MarkerArray(IdlStruct, typename="visualization_msgs::msg::dds_::MarkerArray_"):
    markers: t.sequence[Marker] = field(default_factory=list)


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: t.byte = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: t.sequence[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header = field(default_factory=Header)
    status: t.sequence[DiagnosticStatus] = field(default_factory=list)


# The contract's capacity (ipc_types::MAX_GOALS); the bridge refuses larger goal arrays.
MAX_GOALS = 128
GOALS = [(0.4, 0.3, 0.2), (-0.4, 0.3, 0.2), (0.4, -0.3, 0.2), (-0.4, -0.3, 0.2)]
TARGET = 1


def stamp_of(ns):
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def seconds(s):
    return s.sec + s.nanosec * 1e-9


def level_of(b):
    return b if isinstance(b, int) else int.from_bytes(b, "little")


class Peer:
    def __init__(self, domain, ns):
        self.dp = DomainParticipant(domain)
        best_effort = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5))
        latched = Qos(
            Policy.Reliability.Reliable(duration(milliseconds=100)),
            Policy.Durability.TransientLocal,
            Policy.History.KeepLast(1),
        )
        reader_qos = Qos(
            Policy.Reliability.Reliable(duration(milliseconds=100)),
            Policy.History.KeepLast(2000),
        )

        def topic(name, ty):
            return Topic(self.dp, "rt" + name, ty)

        self.poses = DataWriter(self.dp, topic(ns + "/hand_pose", PoseStamped), best_effort)
        self.twists = DataWriter(self.dp, topic(ns + "/hand_twist", TwistStamped), best_effort)
        self.goals = DataWriter(self.dp, topic(ns + "/goals", PoseArray), latched)
        self.obstacles = DataWriter(self.dp, topic(ns + "/obstacles", MarkerArray), latched)
        self.commands = DataReader(self.dp, topic(ns + "/command", TwistStamped), reader_qos)
        self.intents = DataReader(self.dp, topic(ns + "/intent", Float64MultiArray), reader_qos)
        self.markers = DataReader(self.dp, topic(ns + "/markers", MarkerArray), reader_qos)
        self.diags = DataReader(self.dp, topic("/diagnostics", DiagnosticArray), reader_qos)
        self.got = {"command": [], "intent": [], "markers": [], "diagnostics": []}

    def send_goals(self, goals, frame="world"):
        poses = [Pose(position=Point(*g)) for g in goals]
        self.goals.write(PoseArray(header=Header(stamp_of(time.time_ns()), frame), poses=poses))

    def send_obstacles(self, spheres, shape=2, frame="world"):
        """`spheres` as (x, y, z, r): SPHERE markers (type 2) with the diameter as scale."""
        header = Header(stamp_of(time.time_ns()), frame)
        markers = [
            Marker(header=header, ns="obstacles", id=i, type=shape, action=0,
                   pose=Pose(position=Point(x, y, z)), scale=Vector3(2 * r, 2 * r, 2 * r))
            for i, (x, y, z, r) in enumerate(spheres)
        ]
        self.obstacles.write(MarkerArray(markers=markers))

    def pose(self, p, frame="world", stamp_ns=None):
        ns = time.time_ns() if stamp_ns is None else stamp_ns
        m = PoseStamped(header=Header(stamp_of(ns), frame), pose=Pose(position=Point(*p)))
        self.poses.write(m)
        return m.header.stamp

    def drain(self):
        now = time.monotonic()
        for key, r in (
            ("command", self.commands),
            ("intent", self.intents),
            ("markers", self.markers),
            ("diagnostics", self.diags),
        ):
            for s in r.take(N=500):
                self.got[key].append((now, s))

    def wait_for_bridge(self, timeout):
        """Until the bridge's reader of hand poses and its command writer are matched."""
        until = time.monotonic() + timeout
        while time.monotonic() < until:
            if self.poses.get_matched_subscriptions() and self.commands.get_matched_publications():
                time.sleep(0.5)  # let the reverse direction of discovery settle too
                return True
            time.sleep(0.05)
        return False


def path(i, count):
    """From near the origin towards goal TARGET, reaching 80 % of the way at the end."""
    g = GOALS[TARGET]
    f = 0.8 * i / max(count - 1, 1)
    return (0.02 + f * g[0], f * g[1], 0.05 + f * (g[2] - 0.05))


def finite_twist(tw):
    v = [tw.twist.linear.x, tw.twist.linear.y, tw.twist.linear.z,
         tw.twist.angular.x, tw.twist.angular.y, tw.twist.angular.z]
    return all(math.isfinite(x) for x in v)


def is_zero(c):
    v = c.twist
    return all(x == 0 for x in (v.linear.x, v.linear.y, v.linear.z, v.angular.x, v.angular.y, v.angular.z))


def summarize_outputs(peer, sent_stamps):
    sent = {(s.sec, s.nanosec) for s in sent_stamps}
    cmds = [s for _, s in peer.got["command"]]
    answered = {(c.header.stamp.sec, c.header.stamp.nanosec) for c in cmds} & sent
    foreign = [c for c in cmds if (c.header.stamp.sec, c.header.stamp.nanosec) not in sent]
    # A zero twist stamped by the bridge itself is its stop when commands ceased.
    stops = [c for c in foreign if is_zero(c)]
    intents = [s for _, s in peer.got["intent"]]
    by_stamp = {}
    for i in intents:
        by_stamp[round(i.data[-1], 6)] = i
    agree = disagree = unpaired = ties = 0
    goal_positions_ok = True
    for _, m in peer.got["markers"]:
        spheres = [k for k in m.markers if k.ns == "goals"]
        if not spheres:
            continue
        for k in spheres:
            g = GOALS[k.id] if 0 <= k.id < len(GOALS) else None
            p = (k.pose.position.x, k.pose.position.y, k.pose.position.z)
            if g is None or max(abs(a - b) for a, b in zip(g, p)) > 1e-9:
                goal_positions_ok = False
        i = by_stamp.get(round(seconds(spheres[0].header.stamp), 6))
        if i is None:
            unpaired += 1
            continue
        n = len(i.data) - 4
        probs = list(i.data[:n])
        top = sorted(probs, reverse=True)
        if n < 2 or top[0] - top[1] < 1e-6:
            ties += 1
            continue
        biggest = max(spheres, key=lambda k: k.scale.x)
        if biggest.id == int(i.data[n + 1]):
            agree += 1
        else:
            disagree += 1
    diag_times = [t for t, _ in peer.got["diagnostics"]]
    gaps = [b - a for a, b in zip(diag_times, diag_times[1:])]
    names = sorted({st.name for _, d in peer.got["diagnostics"] for st in d.status})
    last_best = None
    if intents:
        n = len(intents[-1].data) - 4
        last_best = int(intents[-1].data[n + 1])
    return {
        "commands": len(cmds),
        "answered": len(answered),
        "foreign_stamps": len(foreign) - len(stops),
        "safe_stops": len(stops),
        "all_finite": all(finite_twist(c) for c in cmds),
        "angular_zero": all(
            c.twist.angular.x == 0 and c.twist.angular.y == 0 and c.twist.angular.z == 0
            for c in cmds
        ),
        "frames": sorted({c.header.frame_id for c in cmds}),
        "intents": len(intents),
        "intent_layout_ok": all(
            len(i.data) == len(GOALS) + 4 and i.layout.dim[0].size == len(GOALS) + 4 for i in intents
        ),
        "intent_goal_counts": sorted({len(i.data) - 4 for i in intents}),
        "last_best": last_best,
        "markers": len(peer.got["markers"]),
        "markers_agree": agree,
        "markers_disagree": disagree,
        "markers_unpaired": unpaired,
        "markers_ties": ties,
        "marker_goal_positions_ok": goal_positions_ok,
        "diagnostics": len(diag_times),
        "diagnostics_gap_median_s": statistics.median(gaps) if gaps else None,
        "diagnostics_names": names,
        "diagnostics_levels": [
            [level_of(st.level) for st in d.status] for _, d in peer.got["diagnostics"]
        ],
    }


def run(args):
    peer = Peer(args.domain, args.namespace)
    if not peer.wait_for_bridge(args.discovery):
        print(json.dumps({"error": "the bridge was not discovered"}))
        return 1
    peer.send_goals(GOALS)
    if args.obstacle:
        peer.send_obstacles(args.obstacle)
    time.sleep(0.3)
    period = 1.0 / args.rate
    start = time.monotonic()
    stamps = []
    for i in range(args.count):
        if args.bad_obstacles and i == args.count // 2:
            peer.send_obstacles([(0.0, 0.0, 0.0, 0.05)], shape=1)
        due = start + i * period
        while True:
            now = time.monotonic()
            if now >= due:
                break
            peer.drain()
            time.sleep(min(due - now, 0.001))
        stamps.append(peer.pose(path(i, args.count)))
    sent_s = time.monotonic() - start
    until = time.monotonic() + args.tail
    while time.monotonic() < until:
        peer.drain()
        time.sleep(0.005)
    out = summarize_outputs(peer, stamps)
    out.update({"poses_sent": len(stamps), "send_seconds": sent_s, "target": TARGET})
    print(json.dumps(out))
    return 0


def expected_x(stamps, v=0.1, home=0.0, lo=-1.0, hi=1.0, max_step=0.1, reset=1.0):
    """The virtual hand's x as the bridge documents it: integrated by the stamps' spacing,
    at most max_step s per step, back home after more than reset s of silence, in the box."""
    x = home
    for a, b in zip(stamps, stamps[1:]):
        gap = seconds(b) - seconds(a)
        if gap > reset:
            x = home
        else:
            x = min(max(x + v * min(max(gap, 0.0), max_step), lo), hi)
    return x


def twist(args):
    """A velocity device: TwistStamped at --rate towards goal TARGET at 0.1 m/s from the
    virtual hand's home; reports the commands and the hand the markers show."""
    peer = Peer(args.domain, args.namespace)
    until = time.monotonic() + args.discovery
    while time.monotonic() < until and not (
        peer.twists.get_matched_subscriptions() and peer.commands.get_matched_publications()
    ):
        time.sleep(0.05)
    if not peer.twists.get_matched_subscriptions():
        print(json.dumps({"error": "the bridge was not discovered"}))
        return 1
    time.sleep(0.5)
    peer.send_goals(GOALS)
    time.sleep(0.3)
    stamps = []
    v = (0.1, 0.0, 0.0)
    for _ in range(args.count):
        ns = time.time_ns()
        m = TwistStamped(header=Header(stamp_of(ns), "world"), twist=Twist(linear=Vector3(*v)))
        peer.twists.write(m)
        stamps.append(m.header.stamp)
        peer.drain()
        time.sleep(1.0 / args.rate)
    until = time.monotonic() + args.tail
    while time.monotonic() < until:
        peer.drain()
        time.sleep(0.005)
    out = summarize_outputs(peer, stamps)
    hands = [
        (k.pose.position.x, k.pose.position.y, k.pose.position.z)
        for _, m in peer.got["markers"] for k in m.markers if k.ns == "hand"
    ]
    out.update({
        "twists_sent": len(stamps),
        "hand_first": hands[0] if hands else None,
        "hand_last": hands[-1] if hands else None,
        "expected_x": expected_x(stamps),
    })
    print(json.dumps(out))
    return 0


def bad(args):
    peer = Peer(args.domain, args.namespace)
    if not peer.wait_for_bridge(args.discovery):
        print(json.dumps({"error": "the bridge was not discovered"}))
        return 1
    peer.send_goals(GOALS)
    time.sleep(0.3)
    # A writer of another type on the hand pose topic, from a second participant (one
    # participant holds one type per topic name).
    other = DomainParticipant(args.domain)
    wrong = DataWriter(other, Topic(other, "rt" + args.namespace + "/hand_pose", Vector3))
    good = []
    kinds = {"nan": 0, "frame": 0, "past": 0, "future": 0, "zero": 0}
    n = args.count
    for i in range(n):
        p = path(i, n)
        k = i % 6
        if k == 1:
            peer.pose((float("nan"), p[1], p[2]))
            kinds["nan"] += 1
        elif k == 2:
            peer.pose(p, frame="map")
            kinds["frame"] += 1
        elif k == 3:
            peer.pose(p, stamp_ns=time.time_ns() - 30_000_000_000)
            kinds["past"] += 1
        elif k == 4:
            peer.pose(p, stamp_ns=time.time_ns() + 30_000_000_000)
            kinds["future"] += 1
        elif k == 5 and kinds["zero"] < 5:
            peer.pose(p, stamp_ns=0)
            kinds["zero"] += 1
        else:
            good.append(peer.pose(p))
        wrong.write(Vector3(1.0, 2.0, 3.0))
        if i == n // 2:
            peer.send_goals([(0.1 * j, 0.0, 0.2) for j in range(MAX_GOALS + 1)])
            kinds["too_many_goals"] = 1
            time.sleep(0.05)
            peer.send_goals(GOALS)
        peer.drain()
        time.sleep(1.0 / args.rate)
    # The peer stops publishing: the bridge must stop the robot.
    last_pose = time.monotonic()
    until = last_pose + args.tail
    while time.monotonic() < until:
        peer.drain()
        time.sleep(0.005)
    out = summarize_outputs(peer, good)
    out.update({
        "good_sent": len(good),
        "bad_sent": kinds,
        "last_levels": out["diagnostics_levels"][-1] if out["diagnostics_levels"] else None,
    })
    print(json.dumps(out))
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=["run", "bad", "twist"])
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--namespace", default="/shared_intent")
    ap.add_argument("--count", type=int, default=1000)
    ap.add_argument("--rate", type=float, default=200.0)
    ap.add_argument("--tail", type=float, default=2.5, help="seconds to read after the last pose")
    ap.add_argument("--discovery", type=float, default=20.0, help="seconds to wait for the bridge")
    ap.add_argument("--obstacle", action="append", default=[],
                    type=lambda v: tuple(float(x) for x in v.split(",")),
                    help="run mode: an obstacle sphere x,y,z,r (repeatable)")
    ap.add_argument("--bad-obstacles", action="store_true",
                    help="run mode: halfway, an obstacle array of a CUBE (refused by the bridge)")
    ap.add_argument("--grid", action="store_true",
                    help="run mode: a goal set at the contract's capacity, a 16 x 8 grid at 5 cm")
    args = ap.parse_args()
    if args.grid:
        global GOALS, TARGET
        GOALS = [(-0.375 + 0.05 * (i % 16), 0.2 + 0.05 * (i // 16), 0.2) for i in range(MAX_GOALS)]
        TARGET = 72
    return {"run": run, "bad": bad, "twist": twist}[args.mode](args)


if __name__ == "__main__":
    sys.exit(main())
