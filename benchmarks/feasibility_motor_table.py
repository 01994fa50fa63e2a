"""Motor-sizing table (README): per motor and LQR weights, the KPIs from 1-15 deg and the cart-travel floor.

For each row (a 37D motor of the catalogue, a supply, a weight set) and each
KPI case it prints, from the nonlinear in-process closed loop
(:func:`ipb_control.feasibility_search.run_case`: simulated bench with
quantised encoders, saturation, the controller's envelope, the command
applied at once and 2 samples late), the peak cart excursion, settling
time, overshoot and peak cart speed of the worse of the two delays, and
the least cart travel any controller needs from that lean within the supply
(:func:`ipb_control.feasibility_bound.min_cart_travel`, linear model, 5 ms
hold).  Prints Markdown.

Usage: ``python benchmarks/feasibility_motor_table.py [--duration 6]``.
"""
import argparse
import os

from ipb_control import feasibility as fz, feasibility_search as fs
from ipb_control.feasibility_bound import min_cart_travel
from ipb_msgs.rig import load_rig

#: (ratio, supply [V], Bryson x_max [m], theta_max [rad]; None = the law's default weights).
ROWS = ((70.0, 12.0, None, None), (6.25, 12.0, None, None), (6.25, 12.0, 0.1, 0.02),
        (6.25, 24.0, 0.1, 0.02), (6.25, 24.0, 0.1, 0.01), (10.0, 24.0, 0.1, 0.02))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=6.0, help="simulated time per case [s]")
    args = parser.parse_args()
    base = load_rig("thesis")
    print(f"load average at start: {os.getloadavg()[0]:.2f}\n")
    print("| motor | supply | Q (R) | θ0 | floor [m] | cart peak [m] | settling [s] | overshoot [°] "
          "| peak speed [m/s] | targets (delay 0 and 2 samples) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for ratio, volts, x_max, theta_max in ROWS:
        rig = fz.scaled_motor_rig(base, ratio, volts)
        params = {} if x_max is None else fs.lqr_weights(x_max, theta_max, volts)
        weights = params or {"Q": [100.0, 400.0, 0.0, 0.0], "R": 1 / 144}
        label = f"diag({', '.join(f'{q:g}' for q in weights['Q'])}) (1/{1 / weights['R']:.0f})"
        for theta0 in fz.KPI_CASES_DEG:
            floor = min_cart_travel(rig, theta0).peak_cart_m
            res = fs.run_case(rig, "lqr", params, theta0, args.duration)
            k = res["kpis"]
            settle = "never" if k["settling_time_s"] is None else f"{k['settling_time_s']:.2f}"
            verdict = "met" if res["targets_met"] else f"no (delay {res['delay']}: {'; '.join(res['reasons'])})"
            print(f"| {ratio:g}:1 | {volts:g} V | {label} | {theta0:g}° | "
                  f"{'none' if floor is None else f'{floor:.3f}'} | {k['peak_cart_excursion_m']:.3f} | {settle} | "
                  f"{'fell' if k['fallen'] else format(k['overshoot_deg'], '.2f')} | "
                  f"{res['peaks']['speed_mps']:.3f} | {verdict} |", flush=True)
    print(f"\nload average at end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
