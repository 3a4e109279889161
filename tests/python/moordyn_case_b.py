"""Flies a MoorDyn model of validation case B and writes its trajectory and timing as JSON.

    moordyn_case_b.py INPUT.txt OUT.json [--duration 120] [--sample 1.0] [--repeat 1]

INPUT.txt is a MoorDyn v2 input file (benches/moordyn.rs and tests/flight_validation.rs
write it from the twin's case B parameters): point 1 the radio, point 2 the balloon, both
free, joined by line 1, started at rest as the file places them (no initial-condition
solve). MoorDyn prints its own banner on stdout, so the result goes to OUT.json.
The timing is the best of --repeat runs, for creating and initialising the system and for
the integration alone, with perf_counter.
"""

import argparse
import importlib.metadata
import json
import time

import moordyn


def fly(path, duration, sample):
    t0 = time.perf_counter()
    system = moordyn.Create(path)
    moordyn.Init_NoIC(system, [], [])
    t1 = time.perf_counter()
    radio = moordyn.GetPoint(system, 1)
    balloon = moordyn.GetPoint(system, 2)
    samples = []
    steps = round(duration / sample)
    t = 0.0
    for k in range(steps):
        moordyn.Step(system, [], [], t, sample)
        t = (k + 1) * sample
        samples.append(
            [t]
            + list(moordyn.GetPointPos(radio))
            + list(moordyn.GetPointPos(balloon))
            + list(moordyn.GetPointVel(balloon))
        )
    t2 = time.perf_counter()
    moordyn.Close(system)
    return t1 - t0, t2 - t1, samples


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("input")
    ap.add_argument("out")
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--sample", type=float, default=1.0)
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args()
    best = None
    for _ in range(max(1, a.repeat)):
        init_s, run_s, samples = fly(a.input, a.duration, a.sample)
        if best is None or init_s + run_s < best[0] + best[1]:
            best = (init_s, run_s)
    result = {
        "moordyn_version": importlib.metadata.version("moordyn"),
        "init_s": best[0],
        "run_s": best[1],
        "columns": ["t", "radio_x", "radio_y", "radio_z", "ball_x", "ball_y", "ball_z",
                    "ball_vx", "ball_vy", "ball_vz"],
        "samples": samples,
    }
    with open(a.out, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main()
