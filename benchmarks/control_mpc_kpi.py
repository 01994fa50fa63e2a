"""What the MPC's constraints buy: mpc against lqr from 2, 10 and 15 deg (lockstep, upgraded rig).

Usage::

    python benchmarks/control_mpc_kpi.py [--theta0 2 10 15] [--duration 6] [--json out.json]

Each case is the loop without ROS (:func:`ipb_control.closed_loop.run_closed_loop`: the controller
node's :class:`~ipb_control.loop.ControlLoop` against the simulated bench, one control period per
sample, so the machine's load does not matter).  Reported per law: the thesis KPIs
(:mod:`ipb_control.kpi`: 5 % settling time, peak cart excursion, peak voltage), whether they meet
the thesis targets, the share of saturated cycles, whether the MPC's cart soft limit (its
``x_max``, 0.20 m by default: the thesis's cart budget) was crossed, the MPC's fallbacks, and the
least cart travel ANY controller needs at this supply
(:func:`ipb_control.feasibility_bound.min_cart_travel`, the LP floor).  Extra rows run the MPC with
a tighter soft limit (``--tight``), to show the constraint pulling the excursion toward the floor.
"""
import argparse
import json

import numpy as np

from ipb_control.closed_loop import run_closed_loop
from ipb_control.feasibility_bound import min_cart_travel
from ipb_control.kpi import meets_targets, recovery_kpis
from ipb_control.plugin import make_controller
from ipb_msgs.rig import load_rig

from control_mpc_cost import replay_costs


def case(rig, law, params, theta0, duration):
    """KPIs and constraint figures of one closed-loop run."""
    run = run_closed_loop(rig, law, params, theta0, duration)
    k = recovery_kpis(run.t, run.state[:, 1], run.state[:, 0], run.t, run.u)
    ok, reasons = meets_targets(k)
    limit = rig.voltage_limit
    x_max = make_controller("mpc", rig, params if law == "mpc" else {}).x_max
    # the law's counters: replay the run's samples into the same loop (deterministic)
    fallbacks = replay_costs(rig, law, run, params=params)[2].fallbacks() if law == "mpc" else None
    return {"law": law, "params": params, "theta0_deg": theta0, "settling_s": k["settling_time_s"],
            "cart_m": k["peak_cart_excursion_m"], "peak_v": k["peak_voltage_v"], "fallen": k["fallen"],
            "meets": ok, "reasons": reasons, "saturated": float(np.mean(np.abs(run.u) >= limit - 1e-9)),
            "x_max": x_max, "soft_limit_crossed": bool(k["peak_cart_excursion_m"] > x_max),
            "tripped": run.reasons[-1] if run.reasons[-1] not in ("ok", "saturated") else "",
            "fallbacks": fallbacks, "cycles": int(run.t.size)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--theta0", type=float, nargs="+", default=[2.0, 10.0, 15.0])
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--tight", type=float, nargs="*", default=[0.15],
                    help="extra mpc rows with this cart soft limit [m]")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    rig = load_rig("upgraded")
    rows = []
    print("| start | law | settling [s] | cart excursion [m] | LP floor [m] | peak V | saturated cycles | "
          "soft limit crossed | MPC fallbacks | thesis targets |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for theta0 in args.theta0:
        floor = min_cart_travel(rig, theta0).peak_cart_m
        laws = [("lqr", {}), ("mpc", {})] + [("mpc", {"x_max": x}) for x in args.tight]
        for law, params in laws:
            r = case(rig, law, params, theta0, args.duration)
            r["floor_m"] = floor
            rows.append(r)
            name = law + (f" (x_max {params['x_max']:g} m)" if params else "")
            settle = "never" if r["settling_s"] is None else f"{r['settling_s']:.2f}"
            crossed = (f"yes ({r['cart_m'] - r['x_max']:+.3f} m over {r['x_max']:g})" if r["soft_limit_crossed"]
                       else f"no (<= {r['x_max']:g})")
            fb = "-" if r["fallbacks"] is None else f"{r['fallbacks']} of {r['cycles']}"
            verdict = "met" if r["meets"] else "; ".join(r["reasons"])
            if r["tripped"]:
                verdict += f"; ended by {r['tripped']}"
            print(f"| {theta0:g} deg | {name} | {settle} | {r['cart_m']:.3f} | {floor:.3f} | {r['peak_v']:.1f} | "
                  f"{100 * r['saturated']:.1f} % | {crossed} | {fb} | {verdict} |", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
