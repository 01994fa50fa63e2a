"""Robustness, the thesis's definition (issue 22.4): each law on >= 200 plants drawn within stated ranges.

The law and its estimator are designed on the nominal ``upgraded`` rig; each run simulates one
drawn plant (:mod:`ipb_control.robustness`: motor constants and armature resistance +-20 %,
masses +-10 %, pivot friction x0.5-2, command delay 0-8 ms, dead band 0-0.5 V, each range with
its source in ``RANGES``) in the lockstep closed loop without ROS
(:func:`ipb_control.closed_loop.run_closed_loop`: one control period per sample, so the
machine's load does not matter).  Upright laws start at rest ``--theta0`` deg from upright,
``swingup`` from hanging (3 deg off, at rest).  A run is stable when it lasts without a trip and
its last 2 s stay within 2 deg of upright (:func:`ipb_control.robustness.is_stable`).

Prints, per law and estimator, the stable fraction (with a 95 % Wilson interval) and the 5 / 50 /
95 % points of the KPIs over the stable runs: settling time, peak cart excursion, and the chatter
after settling (RMS voltage, total variation, sign changes per second, copper loss with the drawn
R_a).  Any law registered as ``mpc`` (:func:`ipb_control.plugin.registered_names`) is included.

Usage: ``python benchmarks/control_robustness.py [--n 200] [--laws lqr pid swingup]
[--estimators kalman filtered_difference] [--json OUT]``.
"""
import argparse
import json
import math
import sys
import time

import numpy as np

from ipb_control.closed_loop import run_closed_loop
from ipb_control.kpi import recovery_kpis, settled_effort_kpis
from ipb_control.plugin import registered_names
from ipb_control.robustness import RANGES, Actuator, draw_plants, is_stable
from ipb_msgs.rig import load_rig

RATE = 500.0
#: Laws the MPC helper may register; included by name when the plug-in registry has them.
OPTIONAL_LAWS = ("mpc",)
KPI_KEYS = ("settling_time_s", "peak_cart_excursion_m", "rms_voltage_v", "voltage_tv_per_s",
            "sign_changes_per_s", "copper_loss_w")


def case_for(law, theta0, duration):
    """``(run_closed_loop keyword arguments, duration)`` of a law's robustness case."""
    if law == "swingup":
        return {"state0": [0.0, math.radians(3.0), 0.0, 0.0]}, max(duration, 15.0)
    return {"theta0_deg": theta0}, duration


def parse_estimator(spec):
    """``kalman:process_noise_v=0.5,pivot_noise=0.1`` -> ``("kalman", {...})``."""
    name, _, opts = spec.partition(":")
    options = {}
    for item in filter(None, opts.split(",")):
        key, _, value = item.partition("=")
        options[key] = float(value)
    return name, options


def run_one(nominal, law, estimator, draw, theta0, duration):
    kwargs, duration = case_for(law, theta0, duration)
    name, options = parse_estimator(estimator)
    run = run_closed_loop(nominal, law, {}, duration=duration, rate=RATE, estimator=name, estimator_options=options,
                          plant_rig=draw.rig, actuator=Actuator(draw.delay_s, draw.deadband_v, 1.0 / RATE),
                          **kwargs)
    stable, reason = is_stable(run, duration)
    out = {"plant": draw.index, "stable": stable, "reason": reason}
    if stable:
        k = recovery_kpis(run.t, run.state[:, 1], run.state[:, 0])
        e = settled_effort_kpis(run.t, run.u, run.state[:, 0], run.state[:, 1], draw.rig.actuator["resistance"])
        out.update({key: k.get(key, e.get(key)) for key in KPI_KEYS})
        out.update({key: e[key] for key in KPI_KEYS if key in e})
        if law == "swingup":  # from hanging: the recovery KPIs are the swing's, not a settling
            out["settling_time_s"] = out["peak_cart_excursion_m"] = None
    return out


def wilson(k, n, z=1.96):
    """95 % Wilson score interval of a proportion ``k / n``."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def percentiles(rows, key):
    v = np.array([r[key] for r in rows if r.get(key) is not None], dtype=float)
    return None if v.size == 0 else np.percentile(v, [5, 50, 95])


def fmt(p, spec):
    return "—" if p is None else " / ".join(format(x, spec) for x in p)


def summary_row(law, estimator, rows):
    """The Markdown row of one law and estimator over every plant."""
    k = sum(r["stable"] for r in rows)
    lo, hi = wilson(k, len(rows))
    stable = [r for r in rows if r["stable"]]
    return (f"| {law} | {estimator} | {k}/{len(rows)} ({100 * k / len(rows):.1f} %) | {100 * lo:.1f}–{100 * hi:.1f} % "
            f"| {fmt(percentiles(stable, 'settling_time_s'), '.2f')} "
            f"| {fmt(percentiles(stable, 'peak_cart_excursion_m'), '.3f')} "
            f"| {fmt(percentiles(stable, 'rms_voltage_v'), '.2f')} | {fmt(percentiles(stable, 'voltage_tv_per_s'), '.0f')} "
            f"| {fmt(percentiles(stable, 'sign_changes_per_s'), '.0f')} "
            f"| {fmt(percentiles(stable, 'copper_loss_w'), '.3f')} |")


def summarise(paths):
    """The table of the runs in ``--jsonl`` files (e.g. of runs stopped before the end)."""
    groups = {}
    for path in paths:
        with open(path) as fh:
            for line in fh:
                r = json.loads(line)
                groups.setdefault((r["law"], r["estimator"]), {})[r["plant"]] = r  # one result per plant
    groups = {key: [runs[i] for i in sorted(runs)] for key, runs in groups.items()}
    print("| law | estimator | stable | 95 % interval | settling [s] | cart peak [m] | RMS V | TV [V/s] "
          "| sign changes [1/s] | copper loss [W] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for (law, estimator), rows in groups.items():
        print(summary_row(law, estimator, rows))
    for (law, estimator), rows in groups.items():
        for r in rows:
            if not r["stable"]:
                print(f"{law}/{estimator} unstable: plant #{r['plant']} {r['reason']} (" + ", ".join(
                    f"{n} {r[n]:.3g}" for n in RANGES) + ")")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="plants drawn (default 200)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--first", type=int, default=0,
                    help="start at this plant (several processes can share one sample; --summarise merges)")
    ap.add_argument("--laws", nargs="+", default=None,
                    help="laws (default lqr pid swingup, and mpc when registered)")
    ap.add_argument("--estimators", nargs="+", default=["kalman"],
                    help="estimators, NAME or NAME:key=value,... (default kalman with the node's noises)")
    ap.add_argument("--theta0", type=float, default=5.0, help="upright laws' initial lean [deg] (default 5)")
    ap.add_argument("--duration", type=float, default=8.0, help="seconds per run (swing-up: at least 15)")
    ap.add_argument("--json", metavar="OUT", help="write every run's result as JSON")
    ap.add_argument("--jsonl", metavar="OUT", help="append each run's result as one JSON line as it finishes")
    ap.add_argument("--summarise", metavar="JSONL", nargs="+",
                    help="only print the table of runs already written with --jsonl")
    args = ap.parse_args(argv)
    if args.summarise:
        return summarise(args.summarise)
    laws = args.laws or ["lqr", "pid", "swingup"] + [n for n in OPTIONAL_LAWS if n in registered_names()]
    nominal = load_rig("upgraded")
    draws = draw_plants(nominal, args.n, args.seed)
    print(f"{args.n} plants (seed {args.seed}) around the upgraded rig; ranges:")
    for name, (lo, hi, how, what, source) in RANGES.items():
        print(f"- {name}: {lo:g} .. {hi:g} {how}, {what}; source: {source}")
    results = {}
    t_start = time.monotonic()
    print()
    print("| law | estimator | stable | 95 % interval | settling [s] | cart peak [m] | RMS V | TV [V/s] "
          "| sign changes [1/s] | copper loss [W] |")
    print("|---|---|---|---|---|---|---|---|---|---|", flush=True)
    for law in laws:
        for estimator in args.estimators:
            rows = []
            for i, draw in enumerate(draws[args.first:], start=args.first):
                rows.append(run_one(nominal, law, estimator, draw, args.theta0, args.duration))
                if args.jsonl:
                    with open(args.jsonl, "a") as fh:
                        fh.write(json.dumps({"law": law, "estimator": estimator, **draw.factors, **rows[-1]}) + "\n")
                if (i + 1) % 25 == 0:
                    print(f"  {law}/{estimator}: {i + 1}/{len(draws)} plants, "
                          f"{sum(r['stable'] for r in rows)} stable, {time.monotonic() - t_start:.0f} s",
                          file=sys.stderr, flush=True)
            results[f"{law}/{estimator}"] = rows
            print(summary_row(law, estimator, rows), flush=True)
    print("(KPI cells: 5 % / 50 % / 95 % over the stable runs)")
    factors = {d.index: d.factors for d in draws}
    for key, rows in results.items():
        failed = [r for r in rows if not r["stable"]]
        if failed:
            print(f"{key} unstable plants: " + "; ".join(
                f"#{r['plant']} {r['reason']} (" + ", ".join(f"{n} {v:.3g}" for n, v in factors[r['plant']].items())
                + ")" for r in failed[:8]) + (" ..." if len(failed) > 8 else ""))
    print(f"({time.monotonic() - t_start:.0f} s)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"draws": [{"index": d.index, **d.factors} for d in draws], "results": results}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
