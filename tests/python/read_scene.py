"""Decodes the scene topics of a recording with rosbags and prints them as JSON.

    read_scene.py FILE.mcap

Reads /tf, /tf_static and every topic ending in /imu, /markers or /state with `AnyReader`
(Jazzy typestore; the project's own types from the file's schemas) and prints one JSON object
{topic: [{"log_time": ns, "message": {...}}, ...]}.
"""

import sys
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from peers import dumps, plain

WANTED = ("/tf", "/tf_static")
SUFFIXES = ("/imu", "/markers", "/state")


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = {}
    with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic in WANTED or c.topic.endswith(SUFFIXES)]
        for c, t, raw in r.messages(connections=conns):
            out.setdefault(c.topic, []).append(
                {"log_time": t, "type": c.msgtype, "message": plain(r.deserialize(raw, c.msgtype))})
    print(dumps(out))


if __name__ == "__main__":
    main()
