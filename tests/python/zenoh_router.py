"""A Zenoh router from eclipse-zenoh, standing in for rmw_zenohd / zenohd on loopback.

    zenoh_router.py --listen tcp/127.0.0.1:7447 [--timeout 300]

Multicast scouting off; runs until killed or the timeout (a bound, so a lost test never leaves
it behind for long).
"""

import argparse
import time

import zenoh

from peers import log


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--listen", default="tcp/127.0.0.1:7447")
    ap.add_argument("--timeout", type=float, default=300.0)
    a = ap.parse_args()
    conf = zenoh.Config()
    conf.insert_json5("mode", '"router"')
    conf.insert_json5("listen/endpoints", f'["{a.listen}"]')
    conf.insert_json5("connect/endpoints", "[]")
    conf.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(conf) as s:
        log(f"zenoh_router: {s.zid()} on {a.listen}")
        time.sleep(a.timeout)


if __name__ == "__main__":
    main()
