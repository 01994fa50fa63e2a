"""Per-cycle cost of the mpc law against the lqr law, measured side by side on one core.

Usage::

    python benchmarks/control_mpc_cost.py [--theta0 2 10 15] [--duration 5] [--repeats 3] [--json out.json]

Each case first runs the closed loop in lockstep (:func:`ipb_control.closed_loop.run_closed_loop`,
``upgraded`` rig, 500 Hz) with each law, then replays that run's measured samples into a fresh
:class:`~ipb_control.loop.ControlLoop` of the same law and times every ``tick`` (law, envelope,
excitation: the controller node's whole per-cycle logic): its CPU time (``thread_time``, what the
cycle costs the one core it runs on: OSQP is single-threaded) and its wall time (``perf_counter``,
which on a shared machine also counts the time the process was descheduled).  The laws alternate
within each repeat, so both see the same machine load; the process is pinned to one core.  The
LQR's cycle is the machine's floor: the MPC is reported against it as a ratio, next to the 2 ms
budget of 500 Hz and the OSQP iterations (which do not depend on the load).
"""
import argparse
import json
import os
import time

import numpy as np
import osqp

from ipb_control.closed_loop import run_closed_loop
from ipb_control.loop import ControlLoop
from ipb_msgs.rig import load_rig

BUDGET_S = 1.0 / 500.0  # the bench's control period


def replay_costs(rig, law, run, rate=500.0, params=None):
    """CPU and wall time [s] of each ``ControlLoop.tick`` ((n, 2)), the OSQP solutions met and the law."""
    loop = ControlLoop(rig, law, params or {}, rate)
    solutions = []
    solve = getattr(loop.controller, "qp", None)
    if solve is not None:
        original = solve.solve
        solve.solve = lambda s: solutions.append(original(s)) or solutions[-1]
    costs = np.empty((run.t.size, 2))
    for k, t in enumerate(run.t):
        loop.on_state(t, run.measured[k], run.velocity[k])
        c0, w0 = time.thread_time_ns(), time.perf_counter_ns()
        loop.tick(t)
        costs[k] = time.thread_time_ns() - c0, time.perf_counter_ns() - w0
    return costs * 1e-9, solutions, loop.controller


def pct(values, qs=(50, 90, 99, 100)):
    return [float(v) for v in np.percentile(values, qs)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--theta0", type=float, nargs="+", default=[2.0, 10.0, 15.0])
    ap.add_argument("--duration", type=float, default=5.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    core = min(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    rig = load_rig("upgraded")
    print(f"# mpc vs lqr cycle cost, one core (cpu {core}), load average {os.getloadavg()[0]:.1f}", flush=True)
    rows = []
    for theta0 in args.theta0:
        runs = {law: run_closed_loop(rig, law, {}, theta0, args.duration) for law in ("lqr", "mpc")}
        costs = {"lqr": [], "mpc": []}
        for _ in range(args.repeats):
            for law in ("lqr", "mpc"):
                c, solutions, ctrl = replay_costs(rig, law, runs[law])
                costs[law].append(c)
                if law == "mpc":
                    iters = [s.iterations for s in solutions]
                    osqp_ms = [1e3 * s.solve_time for s in solutions]
                    fallbacks = ctrl.fallbacks()
        lqr, mpc = np.concatenate(costs["lqr"]), np.concatenate(costs["mpc"])
        row = {"theta0_deg": theta0, "cycles": int(mpc.shape[0]), "horizon": ctrl.horizon, "dt": ctrl.dt,
               "iterations": pct(iters), "osqp_ms": pct(osqp_ms), "fallbacks": int(fallbacks)}
        for i, clock in enumerate(("cpu", "wall")):
            row[f"lqr_{clock}_us"] = [1e6 * v for v in pct(lqr[:, i])]
            row[f"mpc_{clock}_us"] = [1e6 * v for v in pct(mpc[:, i])]
            row[f"ratio_{clock}_p50"] = float(np.median(mpc[:, i]) / np.median(lqr[:, i]))
            row[f"over_budget_{clock}"] = float(np.mean(mpc[:, i] > BUDGET_S))
        rows.append(row)
        print(f"{theta0:g} deg: " + "; ".join(
            f"{clock} lqr p50/p90/p99/max " + "/".join(f"{v:.0f}" for v in row[f"lqr_{clock}_us"])
            + " us, mpc " + "/".join(f"{v:.0f}" for v in row[f"mpc_{clock}_us"])
            + f" us (x{row[f'ratio_{clock}_p50']:.0f} at p50, {100 * row[f'over_budget_{clock}']:.2f} % > 2 ms)"
            for clock in ("cpu", "wall"))
            + "; OSQP iterations p50/p90/p99/max " + "/".join(f"{v:.0f}" for v in row["iterations"])
            + f"; fallbacks {fallbacks} of {len(iters)}", flush=True)
    print()
    print("| start | LQR cycle CPU p50 / p99 [us] | MPC cycle CPU p50 / p90 / p99 / max [us] | MPC / LQR CPU (p50) | "
          "MPC cycles > 2 ms CPU / wall | rate at MPC CPU p50 / p99 [Hz] | OSQP iterations p50 / p99 / max | "
          "fallbacks |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        m, lq = r["mpc_cpu_us"], r["lqr_cpu_us"]
        print(f"| {r['theta0_deg']:g} deg | {lq[0]:.0f} / {lq[2]:.0f} | "
              f"{m[0]:.0f} / {m[1]:.0f} / {m[2]:.0f} / {m[3]:.0f} | {r['ratio_cpu_p50']:.0f} | "
              f"{100 * r['over_budget_cpu']:.2f} % / {100 * r['over_budget_wall']:.2f} % | "
              f"{1e6 / m[0]:.0f} / {1e6 / m[2]:.0f} | "
              f"{r['iterations'][0]:.0f} / {r['iterations'][2]:.0f} / {r['iterations'][3]:.0f} | "
              f"{r['fallbacks']} of {r['cycles'] // args.repeats} |")
    print(f"\nhorizon {rows[0]['horizon']} x {rows[0]['dt']:g} s; OSQP {osqp.__version__}; "
          f"load average at the end {os.getloadavg()[0]:.1f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
