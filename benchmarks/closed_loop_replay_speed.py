"""Closed-loop replay cost: ``ipb simulate --closed-loop`` on a balancing run, against the run itself.

Usage: python benchmarks/closed_loop_replay_speed.py [--seconds 40] [--repeats 3]

Makes one in-process LQR balancing run of the ``upgraded`` rig at 500 Hz with
cart set-point steps (+-8 cm every 3 s) and a +-1.5 V dither
(:func:`ipb_control.closed_loop.run_closed_loop`), then replays it
(:func:`ipb_control.replay.closed_loop_replay`: the law on the recorded
measurements, then the closed loop against the model) ``--repeats`` times.
Prints the wall time of each and the median ratio replay / run: both step
the same plant and law once per sample, so the ratio is what the replay adds
and does not depend on the machine's load the way seconds do.  Also checks
that the replay reproduced the run (largest position difference).
"""
import argparse
import statistics
import time

import numpy as np

from ipb_control.closed_loop import run_closed_loop
from ipb_control.excitation import Excitation
from ipb_control.replay import closed_loop_replay, recording_from_run
from ipb_msgs.rig import load_rig


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=40.0, help="length of the balancing run [s]")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    rig = load_rig("upgraded")
    ex = Excitation(levels=[0.08, -0.08], hold=3.0, dither=1.5, dither_hold=0.02, seed=0)
    run_closed_loop(rig, "lqr", {}, duration=0.1)  # numba compile and LQR design outside the timing
    runs, replays, worst = [], [], 0.0
    for _ in range(args.repeats):
        start = time.perf_counter()
        run = run_closed_loop(rig, "lqr", {}, theta0_deg=2.0, duration=args.seconds, excitation=ex,
                              stop_on_trip=False)
        runs.append(time.perf_counter() - start)
        rec = recording_from_run(run)
        start = time.perf_counter()
        tr = closed_loop_replay(rec, rig)
        replays.append(time.perf_counter() - start)
        worst = max(worst, float(np.abs(tr.q_sim - run.measured).max()))
    print(f"{args.seconds:g} s at 500 Hz ({run.t.size} samples), {args.repeats} repeats")
    print(f"  in-process run: {', '.join(f'{s:.2f}' for s in runs)} s")
    print(f"  replay:         {', '.join(f'{s:.2f}' for s in replays)} s")
    print(f"  median ratio replay / run: {statistics.median(r / s for r, s in zip(replays, runs)):.2f}")
    print(f"  largest |replay - run| position: {worst:.3g} (m or rad)")


if __name__ == "__main__":
    main()
