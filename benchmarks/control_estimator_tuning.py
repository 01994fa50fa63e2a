"""Retuning table (issue 22.3): LQR weights and Kalman noises against settling, cart excursion, chatter.

Every row is the lockstep closed loop without ROS (:func:`ipb_control.closed_loop.run_closed_loop`:
the controller node's :class:`~ipb_control.loop.ControlLoop` against the simulated bench, one
control period per sample, so the machine's load does not matter) on the ``upgraded`` rig at
500 Hz, from 2 and 10 deg, 8 s each.  KPIs on the true state (:mod:`ipb_control.kpi`): settling
time (5 %), peak cart excursion; chatter after settling from 2 deg
(:func:`ipb_control.kpi.settled_effort_kpis`, R_a of the rig).  ``--delay N`` adds N samples of
command delay (the graph's transport).  Prints a Markdown table.

``--swingup`` instead runs the swing-up law from hanging (3 deg off, 15 s) with each estimator:
the time it first comes within 5 deg of upright, and the command's RMS and total variation over
its last 3 s (the hand-over between the estimators is on that path).

Usage: ``python benchmarks/control_estimator_tuning.py [--delay 0] [--quick] [--swingup]``.
"""
import argparse
import itertools
import math
import sys
import time

import numpy as np

from ipb_control.closed_loop import run_closed_loop
from ipb_control.kpi import effort_kpis, recovery_kpis, settled_effort_kpis
from ipb_msgs.rig import load_rig

#: LQR weights tried: the rig's preset (Bryson 0.2 m / 0.05 rad / 12 V), the law's generic default
#: (0.1 m / 0.05 rad) and the motor search's pick (0.1 m / 0.02 rad), and two input weights.
WEIGHTS = [("preset Q=[25,400,0,0] R=1/144", {}),
           ("Q=[25,400,0,0] R=1/36", {"Q": [25.0, 400.0, 0.0, 0.0], "R": 1.0 / 36.0}),
           ("Q=[100,400,0,0] R=1/144", {"Q": [100.0, 400.0, 0.0, 0.0]}),
           ("Q=[100,2500,0,0] R=1/144", {"Q": [100.0, 2500.0, 0.0, 0.0]})]
PROCESS_V = (0.1, 0.5, 2.0)
PIVOT = (0.03, 0.1, 0.3, 1.0)


def case(rig, params, estimator, options, theta0, delay):
    run = run_closed_loop(rig, "lqr", params, theta0, 8.0, command_delay=delay, estimator=estimator,
                          estimator_options=options)
    k = recovery_kpis(run.t, run.state[:, 1], run.state[:, 0])
    e = settled_effort_kpis(run.t, run.u, run.state[:, 0], run.state[:, 1], rig.actuator["resistance"])
    return k, e


def swingup(rig):
    print("| estimator | first within 5° of upright [s] | max deviation, last 2 s [°] | RMS V, last 3 s "
          "| TV [V/s], last 3 s |")
    print("|---|---|---|---|---|")
    for estimator in ("filtered_difference", "kalman"):
        run = run_closed_loop(rig, "swingup", {}, state0=[0.0, math.radians(3.0), 0.0, 0.0], duration=15.0,
                              estimator=estimator)
        dev = np.degrees(np.remainder(run.state[:, 1], 2 * math.pi) - math.pi)
        up = np.flatnonzero(np.abs(dev) < 5.0)
        tail = run.t >= run.t[-1] - 3.0
        e = effort_kpis(run.t[tail], run.u[tail])
        print(f"| {estimator} | {fmt(run.t[up[0]] if up.size else None, '.2f')} "
              f"| {np.max(np.abs(dev[run.t >= run.t[-1] - 2.0])):.3f} | {e['rms_voltage_v']:.3f} "
              f"| {e['voltage_tv_per_s']:.1f} |", flush=True)
    return 0


def fmt(v, spec):
    return "—" if v is None else format(v, spec)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--delay", type=int, default=0, help="extra samples of command delay (default 0)")
    ap.add_argument("--quick", action="store_true", help="the preset weights only")
    ap.add_argument("--swingup", action="store_true", help="the swing-up from hanging with each estimator")
    args = ap.parse_args(argv)
    rig = load_rig("upgraded")
    if args.swingup:
        return swingup(rig)
    rows = [(w, p, "filtered_difference", {}) for w, p in WEIGHTS]
    rows += [(w, p, "kalman", {"process_noise_v": sv, "pivot_noise": sp})
             for (w, p), sv, sp in itertools.product(WEIGHTS, PROCESS_V, PIVOT)]
    if args.quick:
        rows = [r for r in rows if not r[1]]
    print(f"upgraded rig, 500 Hz, command delay {args.delay} samples; {len(rows)} rows")
    print("| LQR weights | estimator | σ_u [V] | σ_p [rad/s²] | settling 2° [s] | settling 10° [s] "
          "| cart 2° [m] | cart 10° [m] | RMS V | TV [V/s] | sign changes [1/s] | copper loss [W] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    t0 = time.monotonic()
    for weights, params, estimator, options in rows:
        k2, e2 = case(rig, params, estimator, options, 2.0, args.delay)
        k10, _ = case(rig, params, estimator, options, 10.0, args.delay)
        settle = [("fell" if k["fallen"] else fmt(k["settling_time_s"], ".2f")) for k in (k2, k10)]
        print(f"| {weights} | {estimator} | {options.get('process_noise_v', '—')} | {options.get('pivot_noise', '—')} "
              f"| {settle[0]} | {settle[1]} | {k2['peak_cart_excursion_m']:.3f} | {k10['peak_cart_excursion_m']:.3f} "
              f"| {fmt(e2['rms_voltage_v'], '.3f')} | {fmt(e2['voltage_tv_per_s'], '.1f')} "
              f"| {fmt(e2['sign_changes_per_s'], '.1f')} | {fmt(e2['copper_loss_w'], '.4f')} |", flush=True)
    print(f"({time.monotonic() - t0:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
