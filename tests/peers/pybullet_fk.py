"""PyBullet's Panda as the reference the Rust arm (`shared_intent_core::arm`) is checked
against, for `tests/integration/pybullet_panda.rs`. Reads JSON lines on stdin and answers each with one
JSON line on stdout:

    {"fk": [q1, ..., q7]}
        -> {"position": [x, y, z]}   panda_grasptarget in the base frame, m
    {"follow": {"start": [x, y, z], "yaw": r, "steps": [[vx, vy, vz], ...]}}
        -> {"position": [x, y, z]}   the hand after the steps, pipeline frame, m
    {"stop": {"start": ..., "yaw": ..., "steps": [...]}}
        -> {"position": ..., "time_s": t, "distance_m": d, "peak_speed": s}
           the steps, then a controlled stop to standstill: its time, the hand's distance
           from the stop's start and the hand's highest speed during it

`follow` runs one velocity per 1 ms step through `PandaArm` of examples/pybullet/panda_robot.py,
imported by path, so the cross-check exercises the very control law the robot runs. A line that
cannot be answered gets {"error": "..."} (the test then fails with it) instead of ending the
process, so one bad request does not hide the answers to the others.
"""

import importlib.util
import json
import math
import os
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")


def load_robot():
    path = os.path.join(ROOT, "examples", "pybullet", "panda_robot.py")
    spec = importlib.util.spec_from_file_location("panda_robot", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main():
    robot = load_robot()
    # One arm for all the forward kinematics: only its joint positions change.
    fk_arm = robot.PandaArm()
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        try:
            request = json.loads(line)
            if "fk" in request:
                q = [float(v) for v in request["fk"]]
                if len(q) != 7 or not all(math.isfinite(v) for v in q):
                    raise ValueError(f"fk needs 7 finite joint positions, got {request['fk']}")
                fk_arm.set_joints(q)
                answer = {"position": fk_arm.base_position().tolist()}
            elif "follow" in request:
                f = request["follow"]
                arm = robot.PandaArm(tuple(f["start"]), float(f["yaw"]))
                for v in f["steps"]:
                    arm.follow(v)
                answer = {"position": arm.hand()[0].tolist(), "steps": len(f["steps"])}
                robot.p.disconnect(physicsClientId=arm.client)
            elif "stop" in request:
                f = request["stop"]
                arm = robot.PandaArm(tuple(f["start"]), float(f["yaw"]))
                for v in f["steps"]:
                    arm.follow(v)
                start, _ = arm.hand()
                steps, peak = 0, 0.0
                while not arm.stop():
                    steps += 1
                    peak = max(peak, float(robot.np.linalg.norm(arm.hand()[1])))
                    if steps > 10_000:
                        raise RuntimeError("no standstill within 10 s of stopping")
                end, _ = arm.hand()
                answer = {"position": end.tolist(), "time_s": steps * arm.dt,
                          "distance_m": float(robot.np.linalg.norm(end - start)), "peak_speed": peak}
                robot.p.disconnect(physicsClientId=arm.client)
            else:
                raise ValueError(f"unknown request {sorted(request)}")
        except Exception as e:  # reported to the test, which fails with it
            answer = {"error": f"{type(e).__name__}: {e}"}
        print(json.dumps(answer), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
