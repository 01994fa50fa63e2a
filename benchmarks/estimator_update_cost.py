"""CPU per estimator update in one process: filtered difference against Kalman, and the machine's floor.

Each estimator's ``update`` runs on the same recorded-like samples (quantised positions of a
2 Hz, 1 deg oscillation about upright, 500 Hz) ``--n`` times, alternating the estimators
``--repeat`` times; reported: the median time per call and its ratio to the filtered
difference, and to the machine's floor (a Python function call returning its argument).

Usage: ``python benchmarks/estimator_update_cost.py [--n 20000] [--repeat 5]``.
"""
import argparse
import math
import statistics
import time

from ipb_control.estimators import make_estimator
from ipb_msgs.rig import load_rig


def per_call(fn, samples):
    t0 = time.perf_counter()
    for t, pos in samples:
        fn(t, pos)
    return (time.perf_counter() - t0) / len(samples)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    rig = load_rig("upgraded")
    step = 2 * math.pi / rig.encoders["counts_per_rev"]
    samples = [(k / 500.0, (0.0, math.pi + step * round(math.radians(1.0) * math.sin(4 * math.pi * k / 500.0) / step)))
               for k in range(args.n)]
    nan2 = (math.nan, math.nan)
    times = {"floor": [], "filtered_difference": [], "kalman": []}
    for _ in range(args.repeat):
        times["floor"].append(per_call(lambda t, pos: pos, samples))
        for name in ("filtered_difference", "kalman"):
            est = make_estimator(name, rig, 500.0)
            times[name].append(per_call(lambda t, pos, e=est: e.update(t, pos, nan2, 0.5), samples))
    med = {k: statistics.median(v) for k, v in times.items()}
    for k, v in med.items():
        print(f"{k}: {1e6 * v:.2f} us per call ({v / med['floor']:.0f}x the floor, "
              f"{v / med['filtered_difference']:.2f}x the filtered difference)")


if __name__ == "__main__":
    main()
