"""An independent acceleration flagger on the node's live telemetry (eclipse-zenoh + rosbags).

    flag_live.py --connect tcp/127.0.0.1:7447 --count 60 --timeout 30 --out flags.jsonl \
        [--threshold 4.9] [--topic /radiosonde/telemetry]

Flags a frame when the GNSS velocity changed by more than `threshold` m/s^2 times the frames'
spacing since the previous frame it received (what a ground station can see). Writes one JSON
line per received frame: {"frame": N, "flag": bool}, in arrival order. Exits 0 once `count`
frames arrived, 2 on timeout.
"""

import argparse
import math
import sys
import time

import zenoh

from peers import dds_type_name, log, typestore

TYPE = "radiosonde_msgs/msg/Telemetry"


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--connect", default="tcp/127.0.0.1:7447")
    ap.add_argument("--topic", default="/radiosonde/telemetry")
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--count", type=int, default=60)
    ap.add_argument("--timeout", type=float, default=30.0)
    ap.add_argument("--threshold", type=float, default=4.9)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    store = typestore()
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", f'["{a.connect}"]')
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    key = f"{a.domain}/{a.topic.strip('/')}/{dds_type_name(TYPE)}/*"
    got = 0
    previous = None
    with zenoh.open(conf) as s, open(a.out, "w") as out:
        sub = s.declare_subscriber(key)
        deadline = time.monotonic() + a.timeout
        while got < a.count and time.monotonic() < deadline:
            sample = sub.try_recv()
            if sample is None:
                time.sleep(0.005)
                continue
            m = store.deserialize_cdr(sample.payload.to_bytes(), TYPE)
            v = (m.velocity_east_mps, m.velocity_north_mps, m.velocity_up_mps)
            flag = False
            if previous is not None and m.frame_number > previous[0]:
                dt = float(m.frame_number - previous[0])
                dv = math.sqrt(sum((x - y) ** 2 for x, y in zip(v, previous[1])))
                flag = dv / dt > a.threshold
            previous = (m.frame_number, v)
            out.write(f'{{"frame": {m.frame_number}, "flag": {"true" if flag else "false"}}}\n')
            out.flush()
            got += 1
    log(f"flag_live: {got}/{a.count} frames on {key}")
    sys.exit(0 if got >= a.count else 2)


if __name__ == "__main__":
    main()
