"""Plant simulation speed: simulated seconds per wall-clock second, one trajectory at 500 Hz.

Usage: python benchmarks/plant_speed.py [--seconds 600] [--rig thesis]

Runs one closed trajectory (a square-wave voltage on the thesis rig) with the
numba-compiled integrator (compile time reported separately) and a shorter one
with the plain-Python integrator, each repeated, and prints the median ratio.
Single-threaded: it measures one core.  Issue #2's target: >= 1000x real time.
"""
import argparse
import statistics
import time

import numpy as np

from ipb_sim.plant import Plant


def run(plant, seconds, rate):
    t = np.arange(0.0, seconds, 1.0 / rate)
    u = 6.0 * np.sign(np.sin(2 * np.pi * 0.5 * t))
    start = time.perf_counter()
    plant.simulate([0.0, 0.3, 0.0, 0.0], t, u)
    return seconds / (time.perf_counter() - start)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=600.0, help="simulated seconds per compiled run")
    ap.add_argument("--rig", default="thesis")
    ap.add_argument("--rate", type=float, default=500.0, help="sample rate [Hz]")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    start = time.perf_counter()
    plant = Plant(args.rig).compile()
    run(plant, 0.01, args.rate)
    compile_s = time.perf_counter() - start
    fast = [run(plant, args.seconds, args.rate) for _ in range(args.repeats)]
    slow_plant = Plant(args.rig, compiled=False)
    slow = [run(slow_plant, min(args.seconds, 20.0), args.rate) for _ in range(3)]
    print(f"rig {args.rig}, {args.rate:g} Hz, RK4 step {plant.max_step * 1e3:g} ms")
    print(f"numba compiled : {statistics.median(fast):8.0f}x real time "
          f"(min {min(fast):.0f}x, max {max(fast):.0f}x over {args.repeats} runs of {args.seconds:g} s; "
          f"first-call compile {compile_s:.1f} s)")
    print(f"plain Python   : {statistics.median(slow):8.1f}x real time (median of 3 runs)")
    print(f"speed-up       : {statistics.median(fast) / statistics.median(slow):8.0f}x")


if __name__ == "__main__":
    main()
