"""A peer written to the first contract, which held 16 goals: its `GoalSet` is the old
464-byte struct under the old type name `shared_intent::GoalSet`. Used by
`tests/integration/old_layout_refused.rs` to show that such a peer is refused, not misread.

    python sixteen_goal_client.py --prefix P open           # join P/goals: must be refused
    python sixteen_goal_client.py --prefix P hold --seconds S  # create P/goals first, hold it

`open` prints one JSON line {"refused": bool, "error": str} and exits 0 when refused, 1 when
the old layout was accepted. `hold` prints "holding" once the topic exists.
"""

import argparse
import ctypes
import json
import sys
import time

import iceoryx2 as iox2

OLD_MAX_GOALS = 16


class OldGoalSet(ctypes.Structure):
    _fields_ = [
        ("version", ctypes.c_uint64),
        ("count", ctypes.c_uint32),
        ("_pad", ctypes.c_uint32),
        ("ids", ctypes.c_uint32 * OLD_MAX_GOALS),
        ("positions", (ctypes.c_double * 3) * OLD_MAX_GOALS),
    ]

    @staticmethod
    def type_name() -> str:
        return "shared_intent::GoalSet"


assert ctypes.sizeof(OldGoalSet) == 464


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("mode", choices=["open", "hold"])
    args = ap.parse_args()
    iox2.set_log_level_from_env_or(iox2.LogLevel.Warn)
    node = (iox2.NodeBuilder.new()
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc))
    name = iox2.ServiceName.new(f"{args.prefix}/goals")
    builder = node.service_builder(name).publish_subscribe(OldGoalSet).history_size(1)
    if args.mode == "open":
        try:
            svc = builder.open_or_create()
            svc.publisher_builder().create()
        except Exception as e:  # the binding raises its own error types; report any
            print(json.dumps({"refused": True, "error": f"{type(e).__name__}: {e}"}), flush=True)
            return 0
        print(json.dumps({"refused": False, "error": ""}), flush=True)
        return 1
    svc = builder.open_or_create()
    publisher = svc.publisher_builder().create()
    print("holding", flush=True)
    end = time.monotonic() + args.seconds
    while time.monotonic() < end:
        time.sleep(0.05)
    del publisher, svc
    return 0


if __name__ == "__main__":
    sys.exit(main())
