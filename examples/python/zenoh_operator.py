"""An operator station in Python over Zenoh: publishes a goal set and hand poses to a robot
side started with `shared-intent run --side robot` (or `shared-intent bridge`), and reads
the commands and intents that come back. It uses only the official binding
(`pip install eclipse-zenoh==1.10.2`) and the byte layouts of docs/interfaces.md ("Message layouts"):
little-endian, keys KEY_PREFIX/<topic>, encoding application/octet-stream;shared_intent::<Type>.

    python3 examples/python/zenoh_operator.py --connect tcp/127.0.0.1:7447 --poses 1000

The hand moves at constant velocity from START toward goal --toward, so every command's
user velocity is known; --json prints what was sent and what came back, and the checks.
"""

import argparse
import json
import math
import struct
import sys
import threading
import time

import zenoh

POSE = struct.Struct("<QQ3d4dII")  # HandPose, 80 bytes
MAX_GOALS = 128
GOALS = struct.Struct(f"<QII{MAX_GOALS}I{3 * MAX_GOALS}d")  # GoalSet, 3600 bytes
INTENT = struct.Struct(f"<QQQQIId{MAX_GOALS}d3dIIII")  # Intent, 1112 bytes (… method, flags, model_version, model_approaches)
COMMAND = struct.Struct("<QQQ3d3d3ddII")  # Command, 112 bytes
assert (POSE.size, GOALS.size, INTENT.size, COMMAND.size) == (80, 3600, 1112, 112)

NONE = 0xFFFFFFFF
ENCODING = "application/octet-stream;shared_intent::"
GOAL_POSITIONS = [(0.2, 0.0, 0.1), (-0.2, 0.0, 0.1)]  # the default two-bins scene
GOAL_IDS = [10, 20]
START = (0.0, 0.3, 0.1)


def now_ns():
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def goal_set(version):
    ids = GOAL_IDS + [0] * (MAX_GOALS - len(GOAL_IDS))
    pos = [c for p in GOAL_POSITIONS for c in p] + [0.0] * (3 * (MAX_GOALS - len(GOAL_POSITIONS)))
    return GOALS.pack(version, len(GOAL_IDS), 0, *ids, *pos)


def open_session(endpoint, timeout_s):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"client"')
    conf.insert_json5("connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    until = time.monotonic() + timeout_s
    while True:
        try:
            return zenoh.open(conf)
        except Exception as e:  # the robot side may not listen yet
            if time.monotonic() > until:
                raise SystemExit(f"cannot reach the robot side at {endpoint}: {e}")
            time.sleep(0.2)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--connect", default="tcp/127.0.0.1:7447")
    ap.add_argument("--key-prefix", default="shared_intent")
    ap.add_argument("--poses", type=int, default=1000)
    ap.add_argument("--rate", type=float, default=200.0)
    ap.add_argument("--toward", type=int, default=0, help="index of the goal the hand approaches")
    ap.add_argument("--speed", type=float, default=0.05, help="hand speed, m/s")
    ap.add_argument("--warmup-s", type=float, default=30.0)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()

    session = open_session(a.connect, 20.0)
    key = lambda t: f"{a.key_prefix}/{t}"
    enc = lambda name: zenoh.Encoding(ENCODING + name)
    pub_pose = session.declare_publisher(key("hand_pose"), encoding=enc("HandPose"))
    pub_goals = session.declare_publisher(key("goals"), encoding=enc("GoalSet"))

    lock = threading.Lock()
    commands = {}  # seq -> decoded command
    intents = 0
    bad = []

    def on_command(sample):
        b = sample.payload.to_bytes()
        if len(b) != COMMAND.size or str(sample.encoding) != ENCODING + "Command":
            bad.append(f"command of {len(b)} bytes, encoding {sample.encoding}")
            return
        f = COMMAND.unpack(b)
        c = dict(seq=f[0], stamp_ns=f[1], sent_ns=f[2], velocity=f[3:6], user=f[6:9],
                 planned=f[9:12], alpha=f[12], goal_id=f[13], flags=f[14], arrived_ns=now_ns())
        with lock:
            commands.setdefault(c["seq"], c)

    def on_intent(sample):
        nonlocal intents
        if len(sample.payload.to_bytes()) == INTENT.size:
            intents += 1

    sub_c = session.declare_subscriber(key("command"), on_command)
    sub_i = session.declare_subscriber(key("intent"), on_intent)

    gx, gy, gz = GOAL_POSITIONS[a.toward]
    d = (gx - START[0], gy - START[1], gz - START[2])
    n = math.sqrt(sum(x * x for x in d))
    v = tuple(a.speed * x / n for x in d)
    t0 = now_ns()
    period = 1.0 / a.rate

    stamps = {}  # seq -> capture stamp, ns

    def pose(seq):
        t = now_ns()
        stamps[seq] = t
        dt = (t - t0) * 1e-9
        p = tuple(s + vi * dt for s, vi in zip(START, v))
        return POSE.pack(seq, t, *p, 0.0, 0.0, 0.0, 1.0, 0, 0)

    # Warm-up: poses (and the goal set) until the robot side answers one, so the counted
    # poses do not fall into the robot's start-up.
    seq = 0
    until = time.monotonic() + a.warmup_s
    next_goals = 0.0
    while True:
        if time.monotonic() >= next_goals:
            pub_goals.put(goal_set(1))
            next_goals = time.monotonic() + 0.5
        pub_pose.put(pose(seq))
        seq += 1
        time.sleep(period)
        with lock:
            if commands:
                break
        if time.monotonic() > until:
            raise SystemExit(f"no command came back within {a.warmup_s} s of warm-up")
    first = seq
    # The counted poses, at the rate, on a schedule (not sleep-after-send, which drifts),
    # and never closer than half a period: woken late on a loaded host, this process catches
    # up on the schedule over the next poses instead of sending a burst (a pose within a
    # quarter period of the one before gets a floored time step on the robot side, below).
    start = time.monotonic()
    last = None
    for i in range(a.poses):
        target = start + i * period
        if last is not None:
            target = max(target, last + period / 2)
        delay = target - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        if time.monotonic() >= next_goals:
            pub_goals.put(goal_set(1))
            next_goals = time.monotonic() + 0.5
        last = time.monotonic()  # as the pose's capture stamp
        pub_pose.put(pose(seq))
        seq += 1
    sent_s = time.monotonic() - start
    time.sleep(1.0)  # the last answers
    with lock:
        counted = {s: c for s, c in commands.items() if first <= s < seq}
    finite = all(all(math.isfinite(x) for x in c["velocity"] + c["user"] + c["planned"])
                 and math.isfinite(c["alpha"]) for c in counted.values())
    # A pose captured within a quarter period of the previous one (this process sending late,
    # then catching up) gets a floored time step on the robot side by design (runtime's
    # stamps.rs), so its user velocity is not the hand's; those are counted apart.
    burst = {s for s in counted
             if s - 1 in stamps and stamps[s] - stamps[s - 1] < period * 1e9 / 4}
    user_ok = sum(1 for s, c in counted.items() if s not in burst
                  and all(abs(u - vi) < 1e-6 for u, vi in zip(c["user"], v)))
    # How far off the others are, relative to the hand's speed: the robot side puts this
    # host's stamps on its own clock by a base (offset + best one-way delay) that steps by
    # microseconds when a faster message arrives, and a step inside one pose interval scales
    # that pose's finite difference (bridges/zenoh/src/transport.rs, restamp).
    speed = math.sqrt(sum(x * x for x in v))
    rel_by_seq = {s: math.sqrt(sum((u - vi) ** 2 for u, vi in zip(c["user"], v))) / speed
                  for s, c in counted.items() if s not in burst}
    rel = sorted(rel_by_seq.values())
    worst = sorted(rel_by_seq.items(), key=lambda kv: -kv[1])[:5]
    ids_ok = all(c["goal_id"] in GOAL_IDS + [NONE] for c in counted.values())
    alpha_ok = all(0.0 <= c["alpha"] <= 1.0 for c in counted.values())
    toward = GOAL_IDS[a.toward]
    last = [counted[s] for s in sorted(counted)[-100:]]
    # The poses no command came back for, as runs [first, last] of seq − first: where in
    # the run the answers went missing (a burst of them is a stalled link or sender).
    missing = []
    for s in range(first, seq):
        if s in counted:
            continue
        if missing and missing[-1][1] == s - first - 1:
            missing[-1][1] = s - first
        else:
            missing.append([s - first, s - first])
    out = dict(
        sent=a.poses, first_seq=first, last_seq=seq - 1, seconds=sent_s,
        answered=len(counted), intents=intents, bad=bad[:5], finite=finite,
        user_velocity_matches=user_ok, user_velocity_checked=len(counted) - len(burst),
        bursts=len(burst), goal_ids_known=ids_ok, alpha_in_range=alpha_ok,
        unanswered_runs=missing[:10],
        user_velocity_rel_error_max=rel[-1] if rel else None,
        user_velocity_within_1_percent=sum(1 for e in rel if e <= 0.01),
        # The five worst: [seq − first, relative error, ms since the previous pose's capture].
        user_velocity_worst=[[s - first, e, (stamps[s] - stamps.get(s - 1, stamps[s])) * 1e-6]
                             for s, e in worst],
        last_100_predict_target=sum(1 for c in last if c["goal_id"] == toward),
        last_100_assisted=sum(1 for c in last if c["flags"] & 1),
        # INTENT_STALE: the robot side passed the hand through without an intent (a late
        # intent on a loaded host); such commands name no goal by design.
        last_100_with_intent=sum(1 for c in last if not c["flags"] & 2),
    )
    sub_c.undeclare()
    sub_i.undeclare()
    session.close()
    if a.json:
        print(json.dumps(out))
    else:
        print(f"{out['answered']} of {a.poses} poses answered with a command; "
              f"{intents} intents; last 100: {out['last_100_predict_target']} named goal {toward}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
