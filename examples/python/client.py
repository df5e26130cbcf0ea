#!/usr/bin/env python3
"""A foreign-language client of a running shared-intent pipeline.

It takes the place of `shared-intent publish`: it publishes the goal set and a stream of
hand poses moving towards one goal (notifying each topic's event service after sending, as
every publisher of the pipeline does), and prints the blended commands it receives back on
`PREFIX/command`. With `--obstacle X,Y,Z,R` (repeatable) it also publishes those spheres
on `PREFIX/obstacles` and reports how close the robot (`PREFIX/robot_state`) came to their
surfaces. The last line is a JSON summary; the exit code is 1 when no command came back for
any of its poses.

    python3 examples/python/client.py --prefix shared_intent --count 200

Needs the official binding matching the crate: `pip install iceoryx2==0.10.0`.
"""

import argparse
import json
import math
import sys
import time

import iceoryx2 as iox2

from shared_intent_ipc import (
    COMMAND_ASSISTED,
    MAX_GOALS,
    MAX_OBSTACLES,
    Command,
    GoalSet,
    HandPose,
    Intent,
    ObstacleSet,
    RobotState,
    service_name,
)


def parse_point(text: str) -> tuple:
    parts = [float(v) for v in text.split(",")]
    if len(parts) not in (2, 3) or not all(math.isfinite(v) for v in parts):
        raise argparse.ArgumentTypeError(f"expected x,y[,z] with finite values, got {text!r}")
    return tuple(parts + [0.0] * (3 - len(parts)))


def parse_sphere(text: str) -> tuple:
    parts = [float(v) for v in text.split(",")]
    if len(parts) != 4 or not all(math.isfinite(v) for v in parts) or parts[3] <= 0:
        raise argparse.ArgumentTypeError(f"expected x,y,z,radius with a positive radius, got {text!r}")
    return tuple(parts)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", default="shared_intent")
    ap.add_argument("--rate", type=float, default=100.0, help="poses per second")
    ap.add_argument("--count", type=int, default=200, help="poses to publish")
    ap.add_argument("--start", type=parse_point, default=(0.0, -0.5, 0.1))
    ap.add_argument("--goal", type=parse_point, action="append",
                    help="a goal x,y[,z]; repeat for several (default: two bins)")
    ap.add_argument("--target", type=int, default=0, help="index of the goal the hand moves to")
    ap.add_argument("--linger", type=float, default=1.0, help="seconds to wait for the last commands")
    ap.add_argument("--quiet", action="store_true", help="print only the summary")
    ap.add_argument("--obstacle", type=parse_sphere, action="append", default=[],
                    help="x,y,z,radius of a sphere the robot must not enter (repeatable)")
    args = ap.parse_args()
    goals = args.goal or [(-0.2, 0.0, 0.0), (0.2, 0.0, 0.0)]
    if not 2 <= len(goals) <= MAX_GOALS or not 0 <= args.target < len(goals):
        ap.error(f"need 2..{MAX_GOALS} goals and a target index among them")
    if not (args.rate > 0 and args.count > 0):
        ap.error("--rate and --count must be positive")
    if len(args.obstacle) > MAX_OBSTACLES:
        ap.error(f"at most {MAX_OBSTACLES} obstacles")

    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    node = (iox2.NodeBuilder.new()
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc))

    def topic(name, payload, history=0):
        svc_name = iox2.ServiceName.new(service_name(args.prefix, name))
        builder = node.service_builder(svc_name).publish_subscribe(payload)
        if history:
            builder = builder.history_size(history)
        pubsub = builder.open_or_create()
        event = node.service_builder(svc_name).event().open_or_create()
        return pubsub, event

    goals_svc, goals_event = topic("goals", GoalSet, history=1)
    pose_svc, pose_event = topic("hand_pose", HandPose)
    command_svc, _ = topic("command", Command)
    intent_svc, _ = topic("intent", Intent)
    goals_pub = goals_svc.publisher_builder().create()
    goals_notifier = goals_event.notifier_builder().create()
    pose_pub = pose_svc.publisher_builder().create()
    pose_notifier = pose_event.notifier_builder().create()
    command_sub = command_svc.subscriber_builder().create()
    intent_sub = intent_svc.subscriber_builder().create()
    state_svc, _ = topic("robot_state", RobotState)
    state_sub = state_svc.subscriber_builder().create()
    if args.obstacle:
        obstacles_svc, obstacles_event = topic("obstacles", ObstacleSet, history=1)
        obstacles = ObstacleSet(version=int(time.time()), count=len(args.obstacle))
        for i, (x, y, z, r) in enumerate(args.obstacle):
            obstacles.centers[i][:] = (x, y, z)
            obstacles.radii[i] = r
        obstacles_pub = obstacles_svc.publisher_builder().create()
        obstacles_pub.loan_uninit().write_payload(obstacles).send()
        obstacles_event.notifier_builder().create().notify()
    # The robot's closest approach to a sphere's surface (negative: it went in).
    closest = math.inf

    goal_set = GoalSet(version=int(time.time()), count=len(goals))
    for i, g in enumerate(goals):
        goal_set.ids[i] = i + 1
        goal_set.positions[i][:] = g
    goals_pub.loan_uninit().write_payload(goal_set).send()
    goals_notifier.notify()

    period = 1.0 / args.rate
    start, target = args.start, goals[args.target]
    sent_seqs, answered, assisted = set(), set(), 0
    first_seq = 1

    # What the intents said about our goal set: how many answered it, with how many goals,
    # and the largest deviation of their probabilities' sum from 1.
    intents = {"count": 0, "goals": set(), "worst_sum_error": 0.0}

    def drain():
        nonlocal assisted, closest
        while (sample := state_sub.receive()) is not None:
            at = sample.payload().contents.position
            for (x, y, z, r) in args.obstacle:
                closest = min(closest, math.dist(at, (x, y, z)) - r)
        while (sample := intent_sub.receive()) is not None:
            it = sample.payload().contents
            if it.goal_set_version == goal_set.version:
                intents["count"] += 1
                intents["goals"].add(it.count)
                total = sum(it.probabilities[:it.count])
                intents["worst_sum_error"] = max(intents["worst_sum_error"], abs(total - 1.0))
        while (sample := command_sub.receive()) is not None:
            cmd = sample.payload().contents
            if cmd.seq in sent_seqs:
                answered.add(cmd.seq)
                assisted += bool(cmd.flags & COMMAND_ASSISTED)
            if not args.quiet:
                v = ", ".join(f"{c:+.3f}" for c in cmd.velocity)
                print(f"command seq={cmd.seq} u*=({v}) alpha={cmd.alpha:.2f} goal={cmd.goal_id} flags={cmd.flags:#x}")

    next_due = time.monotonic()
    for i in range(args.count):
        s = min(1.0, i / max(1, args.count - 1))
        # A smooth (minimum-jerk) approach, so the finite-difference velocity is realistic.
        blend = 10 * s**3 - 15 * s**4 + 6 * s**5
        pose = HandPose(seq=first_seq + i, stamp_ns=time.clock_gettime_ns(time.CLOCK_MONOTONIC))
        pose.position[:] = [a + blend * (b - a) for a, b in zip(start, target)]
        pose.orientation[:] = (0.0, 0.0, 0.0, 1.0)
        pose_pub.loan_uninit().write_payload(pose).send()
        pose_notifier.notify()
        sent_seqs.add(pose.seq)
        drain()
        next_due += period
        time.sleep(max(0.0, next_due - time.monotonic()))
    deadline = time.monotonic() + args.linger
    while time.monotonic() < deadline and len(answered) < len(sent_seqs):
        drain()
        time.sleep(0.005)

    summary = {"poses_sent": len(sent_seqs), "commands_for_our_poses": len(answered), "assisted": assisted,
               "intents_on_our_goals": intents["count"], "intent_goal_counts": sorted(intents["goals"]),
               "worst_probability_sum_error": intents["worst_sum_error"]}
    if args.obstacle:
        summary["closest_to_obstacle_surface_m"] = closest
    print(json.dumps(summary))
    return 0 if answered else 1


if __name__ == "__main__":
    sys.exit(main())
