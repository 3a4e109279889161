"""Receives ROS 2 messages in rmw_zenoh format with eclipse-zenoh and decodes them with rosbags.

    sub_zenoh.py --connect tcp/127.0.0.1:7447 --topic /radiosonde/telemetry \
        --type radiosonde_msgs/msg/Telemetry --count 3 --timeout 20 --out out.jsonl \
        [--domain 0] [--liveliness-out tokens.json] [--liveliness-seen seen.json] \
        [--ready-file ready]

Subscribes to `<domain>/<topic>/<dds type>/*` so that a publisher with any type hash is seen;
each line holds the key, the attachment (hex) and the decoded message. With --liveliness-out,
the `@ros2_lv/<domain>/**` tokens alive when the subscriber is done are written as a JSON list;
with --liveliness-seen, every token that appeared while it ran (for publishers that are gone by
then). --ready-file is written once the subscriber is declared.
Exits 0 once `count` samples arrived, 2 on timeout.
"""

import argparse
import sys
import time

import zenoh

from peers import dds_type_name, dumps, log, plain, typestore


def session(connect):
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("connect/endpoints", f'["{connect}"]')
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--connect", default="tcp/127.0.0.1:7447")
    ap.add_argument("--topic", required=True)
    ap.add_argument("--type", required=True)
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--count", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--out", default="-")
    ap.add_argument("--liveliness-out", default=None)
    ap.add_argument("--liveliness-seen", default=None)
    ap.add_argument("--ready-file", default=None)
    a = ap.parse_args()

    store = typestore()
    key = f"{a.domain}/{a.topic.strip('/')}/{dds_type_name(a.type)}/*"
    out = sys.stdout if a.out == "-" else open(a.out, "w")
    got = 0
    with session(a.connect) as s:
        sub = s.declare_subscriber(key)
        seen = set()
        if a.liveliness_seen:
            def on_token(sample):
                if sample.kind == zenoh.SampleKind.PUT:
                    seen.add(str(sample.key_expr))
            lv_sub = s.liveliness().declare_subscriber(  # noqa: F841 (kept alive to the end)
                f"@ros2_lv/{a.domain}/**", history=True, handler=on_token)
        if a.ready_file:
            open(a.ready_file, "w").close()
        deadline = time.monotonic() + a.timeout
        while got < a.count and time.monotonic() < deadline:
            sample = sub.try_recv()
            if sample is None:
                time.sleep(0.01)
                continue
            payload = sample.payload.to_bytes()
            attachment = sample.attachment.to_bytes() if sample.attachment is not None else b""
            record = {"key": str(sample.key_expr), "attachment": attachment.hex(),
                      "payload": payload.hex()}
            try:
                record["message"] = plain(store.deserialize_cdr(payload, a.type))
            except Exception as e:  # report, do not stop: the test decides
                record["decode_error"] = repr(e)
            out.write(dumps(record) + "\n")
            out.flush()
            got += 1
        if a.liveliness_out:
            tokens = [str(r.ok.key_expr) for r in s.liveliness().get(f"@ros2_lv/{a.domain}/**", timeout=5.0)
                      if r.ok is not None]
            with open(a.liveliness_out, "w") as f:
                f.write(dumps(sorted(tokens)) + "\n")
        if a.liveliness_seen:
            with open(a.liveliness_seen, "w") as f:
                f.write(dumps(sorted(seen)) + "\n")
    log(f"sub_zenoh: {got}/{a.count} samples on {key}")
    sys.exit(0 if got >= a.count else 2)


if __name__ == "__main__":
    main()
