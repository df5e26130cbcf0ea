#!/usr/bin/env python3
"""Reads an MCAP recording of `shared-intent log` with two independent readers: the `mcap`
package (the container: schemas, channels, messages) and `rosbags` (decodes each message's CDR
as the ROS 2 Jazzy type its schema names, and parses the ros2msg schema text). Prints one JSON
summary: messages per topic, how many decoded, the first failures, the schemas' names, and
each recorded obstacle set (a MarkerArray read as RViz would: spheres after the last
DELETEALL, as [x, y, z, radius]).
Channels that are not CDR (the Foxglove channels `log --mcap` writes beside the ROS 2 ones
when built with the `view` feature: tests/peers/foxglove_mcap.py reads those) are listed
under "other_channels" with their encodings, not decoded here.

    python read_mcap.py FILE.mcap
"""

import json
import math
import sys

from mcap.reader import make_reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore


def main(path):
    store = get_typestore(Stores.ROS2_JAZZY)
    topics = {}
    failures = []
    schemas = {}
    finite = True
    others = {}
    obstacle_sets = []
    with open(path, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != "cdr":
                o = others.setdefault(
                    channel.topic,
                    {"messages": 0, "encoding": channel.message_encoding, "type": schema.name if schema else None},
                )
                o["messages"] += 1
                continue
            t = topics.setdefault(channel.topic, {"messages": 0, "decoded": 0, "type": schema.name})
            t["messages"] += 1
            if schema.name not in schemas:
                text = schema.data.decode()
                main_part = text.split("=" * 80)[0]
                try:
                    get_types_from_msg(main_part, schema.name)
                    schemas[schema.name] = {"encoding": schema.encoding, "parses": True}
                except Exception as e:  # noqa: BLE001 - reported, not hidden
                    schemas[schema.name] = {"encoding": schema.encoding, "parses": False, "error": str(e)}
            try:
                msg = store.deserialize_cdr(message.data, schema.name)
                t["decoded"] += 1
                if schema.name == "geometry_msgs/msg/TwistStamped":
                    v = msg.twist.linear
                    finite &= all(math.isfinite(x) for x in (v.x, v.y, v.z))
                if schema.name == "visualization_msgs/msg/MarkerArray":
                    spheres = {}
                    for m in msg.markers:
                        if m.action == 3:  # DELETEALL
                            spheres.clear()
                        elif m.action == 2:  # DELETE
                            spheres.pop((m.ns, m.id), None)
                        elif m.type == 2:  # SPHERE, ADD
                            p = m.pose.position
                            spheres[(m.ns, m.id)] = [p.x, p.y, p.z, m.scale.x / 2]
                    obstacle_sets.append(list(spheres.values()))
            except Exception as e:  # noqa: BLE001 - counted and reported
                if len(failures) < 5:
                    failures.append(f"{channel.topic}: {e}")
        summary = reader.get_summary()
    print(json.dumps({
        "topics": topics,
        "schemas": schemas,
        "failures": failures,
        "other_channels": others,
        "commands_finite": finite,
        "obstacle_sets": obstacle_sets,
        "message_count": summary.statistics.message_count if summary and summary.statistics else None,
    }))


if __name__ == "__main__":
    main(sys.argv[1])
