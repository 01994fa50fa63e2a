"""CPU per control cycle in one process: filtered difference against Kalman, and the machine's floor.

Two measures, each run ``--repeat`` times alternating the estimators so a change of the machine's
load hits both alike, as process CPU time (``time.process_time``: what the cycle costs, not how
long it waited for a core):

* the estimator's ``update`` alone, on quantised positions of a 2 Hz, 1 deg oscillation about
  upright at 500 Hz;
* a whole cycle of the controller node's logic without ROS, ``ControlLoop.on_state`` + ``tick``
  with the ``lqr`` law on the upgraded rig (what the node runs per JointState besides DDS).

Reported: the median CPU per call, its ratio to the filtered difference, and to the machine's
floor (a Python call returning its argument).

Usage: ``python benchmarks/estimator_update_cost.py [--n 20000] [--repeat 5]``.
"""
import argparse
import math
import statistics
import time

from ipb_control.estimators import make_estimator
from ipb_control.loop import ControlLoop
from ipb_msgs.rig import load_rig

ESTIMATORS = ("filtered_difference", "kalman")


def per_call(fn, samples):
    t0 = time.process_time()
    for t, pos in samples:
        fn(t, pos)
    return (time.process_time() - t0) / len(samples)


def loop_cycle(loop):
    nan2 = [math.nan, math.nan]

    def cycle(t, pos):
        loop.on_state(t, pos, nan2)
        loop.tick(t)
    return cycle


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
    times = {"floor": []}
    times.update({f"update {n}": [] for n in ESTIMATORS})
    times.update({f"cycle {n}": [] for n in ESTIMATORS})
    for _ in range(args.repeat):
        times["floor"].append(per_call(lambda t, pos: pos, samples))
        for name in ESTIMATORS:
            est = make_estimator(name, rig, 500.0)
            times[f"update {name}"].append(per_call(lambda t, pos, e=est: e.update(t, pos, nan2, 0.5), samples))
            times[f"cycle {name}"].append(per_call(loop_cycle(ControlLoop(rig, "lqr", {}, 500.0, estimator=name)),
                                                   samples))
    med = {k: statistics.median(v) for k, v in times.items()}
    for k, v in med.items():
        base = med[f"{k.split()[0]} filtered_difference"] if k != "floor" else v
        print(f"{k}: {1e6 * v:.2f} us CPU per call ({v / med['floor']:.0f}x the floor, {v / base:.2f}x the "
              f"filtered difference's)")


if __name__ == "__main__":
    main()
