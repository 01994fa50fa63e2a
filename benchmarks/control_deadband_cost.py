"""What the dead-band compensation costs and buys in the lockstep simulation (ipb_control.deadband).

    python benchmarks/control_deadband_cost.py [--deadband 0.5] [--delay 5] [--seconds 6]

The true plant is the ``upgraded`` rig with a drive dead band (``voltage_deadzone``); the LQR is
designed once on the rig without the effect (no compensation) and once on the rig with it
(compensated, as a rig written by ``ipb identify motor``), for each estimator.  Closed loop
without ROS (:func:`ipb_control.closed_loop.run_closed_loop`, 500 Hz, ``--delay`` samples of command
latency as the serial graph has), 2 deg from upright; over the last half of the run: the measured
deviation's RMS and peak [deg], the command's RMS [V] and total variation per second [V/s].
"""
import argparse

import numpy as np

from ipb_control.closed_loop import run_closed_loop
from ipb_msgs.rig import load_rig


def run(design, true, estimator, delay, seconds, rate=500.0):
    r = run_closed_loop(design, "lqr", theta0_deg=2.0, duration=seconds, rate=rate, command_delay=delay,
                        estimator=estimator, plant_rig=true)
    half = len(r.t) // 2
    d, u = np.degrees(r.measured[half:, 1] - np.pi), r.u[half:]
    return {"dev_rms_deg": float(np.sqrt(np.mean(d ** 2))), "dev_peak_deg": float(np.abs(d).max()),
            "v_rms": float(np.sqrt(np.mean(u ** 2))), "tv_v_per_s": float(np.abs(np.diff(u)).sum() / (seconds / 2))}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--deadband", type=float, default=0.5, help="the drive's dead band [V]")
    ap.add_argument("--delay", type=int, default=5, help="command latency [samples]")
    ap.add_argument("--seconds", type=float, default=6.0)
    args = ap.parse_args()
    base = load_rig("upgraded")
    true = base.with_overrides({"effects": [{"name": "voltage_deadzone", "threshold": args.deadband}]})
    print("estimator            design                 dev RMS deg  dev peak deg  V RMS  TV V/s")
    for estimator in ("kalman", "filtered_difference"):
        for label, design in (("no dead band (no comp.)", base), ("with dead band (comp.)", true)):
            k = run(design, true, estimator, args.delay, args.seconds)
            print(f"{estimator:20s} {label:23s} {k['dev_rms_deg']:11.4f} {k['dev_peak_deg']:13.3f} "
                  f"{k['v_rms']:6.3f} {k['tv_v_per_s']:7.1f}")


if __name__ == "__main__":
    main()
