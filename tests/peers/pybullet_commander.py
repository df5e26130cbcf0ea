"""A stand-in for the blend stage, for `tests/integration/pybullet_panda.rs`: publishes `PREFIX/command`
through the official iceoryx2 binding (notifying the topic's event service after each send,
as every publisher of the pipeline does) at a fixed rate, then stops sending, so the robot
at the other end has to time out and stop by itself.

    python pybullet_commander.py --prefix P --rate 50 --seconds 2 --velocity 0,0.1,0 --nan-at 25

`--nan-at N` replaces the velocity of the N-th command with NaN in x (the robot must refuse
it and keep the previous command). The last line on stdout is a JSON summary: commands sent,
the seq and CLOCK_MONOTONIC send time of the last valid one, the NaN command's seq.
"""

import argparse
import json
import math
import os
import sys
import time

import iceoryx2 as iox2

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
sys.path.insert(0, os.path.join(ROOT, "examples", "python"))

from shared_intent_ipc import Command, service_name  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--rate", type=float, default=50.0)
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--velocity", default="0,0.1,0", help="vx,vy,vz in m/s, pipeline frame")
    ap.add_argument("--nan-at", type=int, default=0, help="the N-th command carries NaN (0: none)")
    args = ap.parse_args()
    velocity = [float(v) for v in args.velocity.split(",")]
    if len(velocity) != 3 or not (args.rate > 0 and args.seconds > 0):
        ap.error("--velocity needs 3 values, --rate and --seconds must be positive")

    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    node = (iox2.NodeBuilder.new()
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc))
    name = iox2.ServiceName.new(service_name(args.prefix, "command"))
    # The pipeline's quality of service (runtime/src/iceoryx/ports.rs).
    svc = (node.service_builder(name).publish_subscribe(Command)
           .max_publishers(4).max_subscribers(16).subscriber_max_buffer_size(512)
           .history_size(0).enable_safe_overflow(True).open_or_create())
    event = node.service_builder(name).event().max_notifiers(4).max_listeners(16).open_or_create()
    publisher = svc.publisher_builder().create()
    notifier = event.notifier_builder().create()

    count = int(round(args.seconds * args.rate))
    period = 1.0 / args.rate
    last_seq, last_sent_ns, nan_seq = 0, 0, None
    next_due = time.monotonic()
    for i in range(count):
        seq = i + 1
        stamp = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
        cmd = Command(seq=seq, stamp_ns=stamp, sent_ns=stamp, alpha=0.0, goal_id=0xFFFF_FFFF, flags=0)
        if seq == args.nan_at:
            cmd.velocity[:] = [math.nan, velocity[1], velocity[2]]
            nan_seq = seq
        else:
            cmd.velocity[:] = velocity
            cmd.user_velocity[:] = velocity
        publisher.loan_uninit().write_payload(cmd).send()
        notifier.notify()
        if seq != args.nan_at:
            last_seq, last_sent_ns = seq, stamp
        next_due += period
        time.sleep(max(0.0, next_due - time.monotonic()))
    print(json.dumps({"sent": count, "last_seq": last_seq, "last_sent_ns": last_sent_ns,
                      "nan_seq": nan_seq}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
