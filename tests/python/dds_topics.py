"""Lists the DDS publications and subscriptions CycloneDDS discovers (its builtin topics).

    dds_topics.py --domain 57 --seconds 8 --out topics.json

Loopback only (peers.use_localhost_cyclonedds). Writes {"publications": [[topic, type], ...],
"subscriptions": [...]} with every pair seen while it ran, de-duplicated and sorted.
"""

import argparse
import json
import time

from peers import log, use_localhost_cyclonedds


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--domain", type=int, default=0)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    use_localhost_cyclonedds()
    from cyclonedds.builtin import (BuiltinDataReader, BuiltinTopicDcpsPublication,
                                    BuiltinTopicDcpsSubscription)
    from cyclonedds.domain import DomainParticipant

    dp = DomainParticipant(a.domain)
    readers = {"publications": BuiltinDataReader(dp, BuiltinTopicDcpsPublication),
               "subscriptions": BuiltinDataReader(dp, BuiltinTopicDcpsSubscription)}
    seen = {k: set() for k in readers}
    deadline = time.monotonic() + a.seconds
    while time.monotonic() < deadline:
        for kind, reader in readers.items():
            for s in reader.take(N=100):
                if getattr(s, "topic_name", None):
                    seen[kind].add((s.topic_name, s.type_name))
        time.sleep(0.05)
    with open(a.out, "w") as f:
        json.dump({k: sorted(v) for k, v in seen.items()}, f)
    log(f"dds_topics: {sum(len(v) for v in seen.values())} endpoints on domain {a.domain}")


if __name__ == "__main__":
    main()
