"""Issue 23: the LQR designed on the identified rig against the rig file's guess, on the same hidden motor.

    python benchmarks/bench_day_one_kpi.py out/day_one.json [--delay 5]

For each identification draw of ``bench_day_one.py`` (hidden motor constants
``motor_seed=S`` and a dead band), the identified rig is rebuilt from the
fitted combinations (:func:`ipb_sim.identify.split.split`, the rig file's Ra,
Kb = Kt) and the LQR is designed on it and, separately, on the rig file
(``upgraded``).  Both loops run in lockstep (``ipb_control.loop.ControlLoop``
against ``ipb_sim.bench.SimulatedBench`` on the *true* rig with its dead band,
``--delay`` samples of command latency as the serial graph has) from 2 deg
off upright for 6 s.  KPIs as the thesis (section 2.6.2): settled (within
5 % of the initial deviation, ``ipb_control.kpi``) in <= 2 s, cart excursion <= 0.10 m.
"""
import argparse
import json
import math

import numpy as np

from ipb_control.closed_loop import initial_state
from ipb_control.kpi import recovery_kpis
from ipb_control.loop import ControlLoop
from ipb_msgs.rig import load_rig
from ipb_sim.bench import SimulatedBench
from ipb_sim.daq_emulator_faults import parse_faults
from ipb_sim.identify.report import identified_rig
from ipb_sim.identify.split import split


def run(design, true, delay, rate=500.0, seconds=6.0, theta0=2.0):
    bench = SimulatedBench(true, rate=rate, initial_state=initial_state(theta0), compiled=True)
    loop = ControlLoop(design, "lqr", {}, rate)
    sample = bench._sample(0.0)
    pending = [0.0] * delay
    t, th, x = [], [], []
    for _ in range(int(seconds * rate)):
        loop.on_state(sample.t, sample.position, sample.velocity)
        loop.on_limits(sample.limit_left, sample.limit_right)
        pending.append(loop.tick(sample.t))
        bench.command(pending.pop(0), sample.t)
        sample = bench.advance()
        t.append(sample.t)
        th.append(bench.state[1])
        x.append(bench.state[0])
    k = recovery_kpis(np.array(t), np.array(th), np.array(x))
    return k


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results")
    ap.add_argument("--delay", type=int, default=5)
    args = ap.parse_args()
    draws = json.load(open(args.results))["identify"]
    base = load_rig("upgraded")
    rows = []
    for d in sorted(draws, key=lambda r: r["seed"]):
        u0 = d["u0"]["truth"]
        true = parse_faults(f"motor_seed={d['seed']}").true_rig(base).with_overrides(
            {"effects": [{"name": "voltage_deadzone", "threshold": u0}]})
        q = {k: d[k]["value"] for k in ("b", "c", "M_r", "u0", "g")}
        consts, _ = split(q, base)
        ident = identified_rig(base, consts, q["u0"])
        row = {"seed": d["seed"]}
        for name, rig in (("identified", ident), ("rig file", base)):
            k = run(rig, true, args.delay)
            row[name] = {"fell": bool(k["fallen"]), "settling_s": k["settling_time_s"],
                         "cart_m": k["peak_cart_excursion_m"]}
        rows.append(row)
        print(row, flush=True)
    for name in ("identified", "rig file"):
        ok = [r for r in rows if not r[name]["fell"] and (r[name]["settling_s"] or math.inf) <= 2.0
              and (r[name]["cart_m"] or math.inf) <= 0.10]
        print(f"{name}: {len(ok)}/{len(rows)} meet settle <= 2 s and cart <= 0.10 m; median settle "
              f"{np.median([r[name]['settling_s'] or np.inf for r in rows]):.3f} s")


if __name__ == "__main__":
    main()
