"""The independent reader of tests/integration/log_foxglove.rs: the Python `mcap` package reads a
recording of `log --mcap`, and Google's `protobuf` package decodes its Foxglove channels with
the FileDescriptorSet each schema record of the file carries (JSON channels as JSON).

    python foxglove_mcap.py FILE.mcap

Prints one JSON object: the channels (topic, schema name and encoding, message encoding),
the count of messages per topic, and per decoded message of the Foxglove channels what the
test checks (a scene frame's goal spheres, robot and arm; the intent frames; the stats;
the log lines; the field's entities). Exits 1 naming the message that does not decode.
"""

import json
import sys

from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory
from mcap.reader import make_reader


def message_class(schema):
    """The protobuf class of `schema` (encoding "protobuf": a FileDescriptorSet)."""
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    pending = list(fds.file)
    added = set()
    # Dependencies first, whatever order the set lists them in.
    while pending:
        ready = [f for f in pending if all(d in added for d in f.dependency)]
        if not ready:
            raise ValueError(f"{schema.name}: unresolvable dependencies in its FileDescriptorSet")
        for f in ready:
            pool.Add(f)
            added.add(f.name)
            pending.remove(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def meta(entity, key):
    for kv in entity.get("metadata", []):
        if kv.get("key") == key:
            return kv.get("value")
    return None


def point(p):
    return [p.get("x", 0.0), p.get("y", 0.0), p.get("z", 0.0)]


def scene_frame(msg, log_time):
    goals, robot, arm, hand = [], None, None, None
    for e in msg.get("entities", []):
        eid = e.get("id", "")
        if eid.startswith("goal/"):
            s = e["spheres"][0]
            goals.append(
                {
                    "id": int(meta(e, "goal_id")),
                    "size": s["size"]["x"],
                    "intent_seq": None if meta(e, "intent_seq") is None else int(meta(e, "intent_seq")),
                    "frame_id": e.get("frame_id"),
                }
            )
        elif eid == "robot":
            robot = point(e["cubes"][0]["pose"]["position"])
        elif eid == "hand":
            hand = point(e["spheres"][0]["pose"]["position"])
        elif eid == "arm":
            arm = [point(p) for p in e["lines"][0]["points"]]
    return {
        "log_time": log_time,
        "goals": goals,
        "robot": robot,
        "hand": hand,
        "arm": arm,
        "deletions": [d.get("id", "") for d in msg.get("deletions", [])],
        "ids": [e.get("id", "") for e in msg.get("entities", [])],
    }


def main(path):
    out = {"channels": [], "counts": {}, "scene": [], "intent": [], "stats": [], "log": [], "field": []}
    classes = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for ch in summary.channels.values():
            schema = summary.schemas.get(ch.schema_id)
            out["channels"].append(
                {
                    "topic": ch.topic,
                    "message_encoding": ch.message_encoding,
                    "schema_name": schema.name if schema else None,
                    "schema_encoding": schema.encoding if schema else None,
                }
            )
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            topic = channel.topic
            out["counts"][topic] = out["counts"].get(topic, 0) + 1
            if topic not in ("/scene", "/intent", "/stats", "/log", "/field"):
                continue
            try:
                if channel.message_encoding == "protobuf":
                    if schema.id not in classes:
                        classes[schema.id] = message_class(schema)
                    decoded = json_format.MessageToDict(
                        classes[schema.id].FromString(message.data),
                        preserving_proto_field_name=True,
                    )
                elif channel.message_encoding == "json":
                    decoded = json.loads(message.data)
                else:
                    raise ValueError(f"unexpected message encoding {channel.message_encoding}")
            except Exception as e:  # noqa: BLE001 - any failure names the message
                print(f"{topic} message at {message.log_time} does not decode: {e}", file=sys.stderr)
                sys.exit(1)
            t = message.log_time
            if topic == "/scene":
                out["scene"].append(scene_frame(decoded, t))
            elif topic == "/intent":
                decoded["log_time"] = t
                out["intent"].append(decoded)
            elif topic == "/stats":
                decoded["log_time"] = t
                out["stats"].append(decoded)
            elif topic == "/log":
                out["log"].append({"log_time": t, "level": decoded.get("level"), "message": decoded.get("message")})
            else:
                out["field"].append(
                    {
                        "log_time": t,
                        "entities": [
                            {"id": e.get("id"), "arrows": len(e.get("arrows", []))}
                            for e in decoded.get("entities", [])
                        ],
                    }
                )
    json.dump(out, sys.stdout)
    print()


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print("usage: foxglove_mcap.py FILE.mcap", file=sys.stderr)
        sys.exit(2)
    main(sys.argv[1])
