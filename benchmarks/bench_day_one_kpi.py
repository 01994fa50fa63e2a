"""Issue 23: the LQR designed on the identified rig against the rig file's guess, on the same hidden motor.

    python benchmarks/bench_day_one_kpi.py out/day_one.json [--delay 5]
    python benchmarks/bench_day_one_kpi.py --motors weak,strong,thesis [--delay 5]

For each identification draw of ``bench_day_one.py`` (hidden motor constants
``motor_seed=S`` and a dead band), the identified rig is rebuilt from the
fitted combinations (:func:`ipb_sim.identify.split.split`, the rig file's Ra,
Kb = Kt) and the LQR is designed on it and, separately, on the rig file
(``upgraded``).  Both loops run in lockstep (``ipb_control.loop.ControlLoop``
against ``ipb_sim.bench.SimulatedBench`` on the *true* rig with its dead band,
``--delay`` samples of command latency as the serial graph has) from 2 deg
off upright for 6 s.  KPIs as the thesis (section 2.6.2): settled (within
5 % of the initial deviation, ``ipb_control.kpi``) in <= 2 s, cart excursion <= 0.10 m;
also the RMS of the command over the last 3 s (chatter) [V].

``--motors`` plays the identification itself on the emulator for named hidden
motors (:data:`MOTORS`): the two corners of the +-30 % draw that move the
drive's force per volt and damping furthest from the rig file's, and the
thesis's own measured 70:1 motor (thesis table 3.4) behind a rig file that
says ``upgraded``; and the reverse, the ``upgraded`` motor on a bench whose rig file still gives
the thesis's motor (``upgraded_behind_thesis_file``).
"""
import argparse
import json
import math
import os

import numpy as np

from ipb_control.closed_loop import initial_state
from ipb_control.kpi import recovery_kpis
from ipb_control.loop import ControlLoop
from ipb_msgs.rig import load_rig
from ipb_sim.bench import SimulatedBench
from ipb_sim.daq_emulator_faults import FaultSpec, parse_faults
from ipb_sim.identify.model_quantities import combinations
from ipb_sim.identify.report import identified_rig
from ipb_sim.identify.split import split


#: name -> hidden motor constants, as factors of the rig file's (``upgraded``) or absolute (``thesis``).
MOTORS = {
    "weak": {"torque_constant": 0.7, "resistance": 1.3, "back_emf_constant": 1.3, "inertia": 1.3, "damping": 1.3},
    "strong": {"torque_constant": 1.3, "resistance": 0.7, "back_emf_constant": 0.7, "inertia": 0.7, "damping": 0.7},
    "thesis": "thesis",
    "upgraded_behind_thesis_file": {k: 1.0 for k in ("torque_constant", "resistance", "back_emf_constant",
                                                     "inertia", "damping")},
}
#: name -> the motor the rig file claims (else the rig file's own): a lab that fitted the stronger
#: motor but kept the rig file of the thesis's 70:1 motor.
FILE_MOTOR = {"upgraded_behind_thesis_file": "thesis"}


def hidden_motor(name, base):
    """The motor override dict of ``MOTORS[name]`` for rig ``base``."""
    spec = MOTORS[name]
    if spec == "thesis":
        act = load_rig("thesis").actuator
        return {k: act[k] for k in ("torque_constant", "back_emf_constant", "resistance", "inertia", "damping")}
    return {k: base.actuator[k] * f for k, f in spec.items()}


def run(design, true, delay, rate=500.0, seconds=6.0, theta0=2.0, estimator="filtered_difference"):
    bench = SimulatedBench(true, rate=rate, initial_state=initial_state(theta0), compiled=True)
    loop = ControlLoop(design, "lqr", {}, rate, estimator=estimator)  # a Kalman filter is designed on `design` too
    sample = bench._sample(0.0)
    pending = [0.0] * delay
    t, th, x, u = [], [], [], []
    for _ in range(int(seconds * rate)):
        loop.on_state(sample.t, sample.position, sample.velocity)
        loop.on_limits(sample.limit_left, sample.limit_right)
        pending.append(loop.tick(sample.t))
        u.append(pending[0])
        bench.command(pending.pop(0), sample.t)
        sample = bench.advance()
        t.append(sample.t)
        th.append(bench.state[1])
        x.append(bench.state[0])
    k = recovery_kpis(np.array(t), np.array(th), np.array(x))
    k["chatter_rms_v"] = float(np.sqrt(np.mean(np.square(u[-int(3 * rate):]))))
    return k


def row_of(seed, ident, base, true, delay, estimator="filtered_difference"):
    row = {"seed": seed}
    for name, rig in (("identified", ident), ("rig file", base)):
        k = run(rig, true, delay, estimator=estimator)
        row[name] = {"fell": bool(k["fallen"]), "settling_s": k["settling_time_s"],
                     "cart_m": k["peak_cart_excursion_m"], "chatter_rms_v": k["chatter_rms_v"]}
    print(row, flush=True)
    return row


def named_motors(names, delay, deadband=0.5, write="", estimator="filtered_difference"):
    """Rows for hidden motors :data:`MOTORS` ``names``: identified on the emulator, then both designs.

    ``write``: a directory for ``NAME_identified.yaml`` and ``NAME_fault.yaml`` (the emulator's
    ``--fault`` file of that hidden motor), for ``ipb bringup hil`` runs of the same bench.
    """
    from bench_day_one import emulate_identify  # noqa: E402 (the sibling benchmark script)
    from ipb_sim.identify.pipeline import identify
    upgraded = load_rig("upgraded")
    rows = []
    for name in names:
        base = upgraded  # the rig file the lab has
        if name in FILE_MOTOR:
            base = upgraded.with_overrides({f"actuator.{k}": v for k, v in hidden_motor(FILE_MOTOR[name], upgraded).items()})
        spec = FaultSpec(motor=hidden_motor(name, upgraded), deadband=deadband)
        true = spec.true_rig(base).with_overrides({"effects": [{"name": "voltage_deadzone", "threshold": deadband}]})
        steps, bench_s, _, _ = emulate_identify(base, spec)
        doc, ident, _, _ = identify(steps, base, log=lambda _l: None)
        truth = combinations(true, deadband=deadband)
        print(name, {k: f"{100 * (doc['combinations'][k]['value'] / truth[k] - 1):+.2f} %"
                     for k in ("b", "c", "M_r", "t_mech", "u0")}, f"rig file's b {100 * (combinations(base)['b'] / truth['b'] - 1):+.0f} %,"
              f" c {100 * (combinations(base)['c'] / truth['c'] - 1):+.0f} %, M_r {100 * (combinations(base)['M_r'] / truth['M_r'] - 1):+.0f} %")
        rows.append(row_of(name, ident, base, true, delay, estimator))
        if write:
            import yaml
            os.makedirs(write, exist_ok=True)
            ident.save(os.path.join(write, f"{name}_identified.yaml"), header=f"identified on the emulator: {name}")
            with open(os.path.join(write, f"{name}_fault.yaml"), "w") as f:
                yaml.safe_dump({"motor": spec.motor, "deadband": deadband}, f)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="?", default="")
    ap.add_argument("--delay", type=int, default=5)
    ap.add_argument("--motors", default="", help=f"comma-separated names of {', '.join(MOTORS)}")
    ap.add_argument("--estimator", default="filtered_difference", choices=["filtered_difference", "kalman"],
                    help="the LQR's estimator (kalman: the controller node's default, designed on the same rig)")
    ap.add_argument("--write", default="", metavar="DIR", help="with --motors: write the identified rigs and fault files")
    args = ap.parse_args()
    if args.motors:
        summarise(named_motors(args.motors.split(","), args.delay, write=args.write, estimator=args.estimator))
        return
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
        rows.append(row_of(d["seed"], ident, base, true, args.delay, args.estimator))
    summarise(rows)


def summarise(rows):
    for name in ("identified", "rig file"):
        ok = [r for r in rows if not r[name]["fell"] and (r[name]["settling_s"] or math.inf) <= 2.0
              and (r[name]["cart_m"] or math.inf) <= 0.10]
        print(f"{name}: {len(ok)}/{len(rows)} meet settle <= 2 s and cart <= 0.10 m; median settle "
              f"{np.median([r[name]['settling_s'] or np.inf for r in rows]):.3f} s")


if __name__ == "__main__":
    main()
