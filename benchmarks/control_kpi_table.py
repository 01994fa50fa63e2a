"""KPI table (README): thesis vs upgraded rig, LQR vs PID, small and large initial angles, chatter.

Each case runs the real multi-process graph, ``ipb bringup sim --controller C
--rig R --theta0 D --duration S --record case.mcap`` (plant, controller and
recorder as separate processes over loopback DDS), then evaluates the bag
with :func:`ipb_control.kpi.kpis_from_bag` (the measured
``/ipb/joint_states``).  The same case is also simulated in one process
(:func:`ipb_control.closed_loop.run_closed_loop`) for comparison, and the
run's timing health is reported: how often the controller saw a stale
input (its status topic) and the longest gap between recorded JointStates.
Beside the thesis KPIs, the chatter and effort after settling
(:func:`ipb_control.kpi.settled_effort_kpis`: RMS voltage, total variation
and sign changes of the command per second, copper loss V^2/R_a with the
rig's R_a).  ``--estimator`` sets the controller's state estimator (default:
the node's, ``kalman``).  Prints a Markdown table.

By default the graph runs ``--lockstep`` (each plant sample waits for the
command answering it, all nodes on the plant's sim time), so the table does
not depend on how loaded the machine is; ``--realtime`` runs it paced to the
wall clock instead, where a stalled process shows up as stale inputs.

Usage: ``python benchmarks/control_kpi_table.py [--out DIR] [--duration 8] [--realtime]
[--rigs thesis upgraded] [--estimator kalman|filtered_difference]``.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

from ipb_control.closed_loop import run_closed_loop
from ipb_control.kpi import kpis_from_bag, meets_targets, recovery_kpis, settled_effort_kpis
from ipb_msgs import bag as bags
from ipb_msgs.rig import load_rig

CASES = [(rig, ctrl, theta0) for rig in ("thesis", "upgraded") for ctrl in ("lqr", "pid")
         for theta0 in (2.0, 10.0)] + [(rig, "pid_thesis", 2.0) for rig in ("thesis", "upgraded")]


def run_graph(rig, controller, theta0, duration, out_dir, domain_id, lockstep=True, estimator=None):
    bag = os.path.join(out_dir, f"{rig}_{controller}_{theta0:g}deg_{estimator or 'default'}.mcap")
    cmd = [sys.executable, "-m", "ipb_bringup.cli", "bringup", "sim", "--controller", controller,
           "--rig", rig, "--theta0", str(theta0), "--duration", str(duration), "--record", bag,
           "--quiet", "--domain-id", str(domain_id)] + (["--lockstep"] if lockstep else []) \
        + (["--param", f"controller:estimator={estimator}"] if estimator else [])
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=20 * duration + 120)
    if proc.returncode != 0 or not os.path.exists(bag):
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stderr[-2000:]}")
    return bag


def timing(bag):
    """``(stale-state events, longest gap [ms] between recorded JointStates)`` of a run."""
    data = bags.read_bag(bag, ["/ipb/control/status", "/ipb/joint_states"])
    stale = sum(json.loads(m.data)["reason"] == "stale_state" for _, m in data.get("/ipb/control/status", []))
    log = np.array([t for t, _ in data["/ipb/joint_states"]])
    return stale, 1e3 * float(np.max(np.diff(log)))


def fmt(value, spec):
    return "—" if value is None else format(value, spec)


def row(k):
    if k["fallen"]:
        return "fell", "—", "—", fmt(k["peak_cart_excursion_m"], ".3f"), fmt(k["peak_voltage_v"], ".1f")
    return (fmt(k["rise_time_s"], ".3f"), fmt(k["settling_time_s"], ".2f"), fmt(k["overshoot_deg"], ".2f"),
            fmt(k["peak_cart_excursion_m"], ".3f"), fmt(k["peak_voltage_v"], ".1f"))


def effort(k):
    """RMS V / TV V/s / sign changes 1/s / copper loss W cells of a KPI dict."""
    return (fmt(k["rms_voltage_v"], ".3f"), fmt(k["voltage_tv_per_s"], ".1f"), fmt(k["sign_changes_per_s"], ".1f"),
            fmt(k["copper_loss_w"], ".4f"))


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=None, help="directory for the bags (default: a temp dir)")
    parser.add_argument("--duration", type=float, default=8.0, help="seconds per run (default 8)")
    parser.add_argument("--realtime", action="store_true",
                        help="pace the graph to the wall clock instead of --lockstep")
    parser.add_argument("--domain-id", type=int, default=100 + os.getpid() % 100)
    parser.add_argument("--rigs", nargs="+", default=["thesis", "upgraded"])
    parser.add_argument("--estimator", default=None, help="controller estimator (default: the node's)")
    args = parser.parse_args(argv)
    out_dir = args.out or tempfile.mkdtemp(prefix="ipb_kpi_")
    os.makedirs(out_dir, exist_ok=True)
    load = os.getloadavg()
    mode = "real time" if args.realtime else "lockstep"
    print(f"bags in {out_dir}; {mode}; load average at start {load[0]:.2f}")
    estimator = args.estimator or "kalman"  # the controller node's default
    print(f"controller estimator: {estimator}")
    print("| rig | law | θ0 | rise 10–90 % [s] | settling 5 % [s] | overshoot [°] | cart peak [m] "
          "| peak V | targets | after settling: RMS V / TV [V/s] / sign changes [1/s] / copper loss [W] "
          "| in-process sim: settling [s] / cart [m] / RMS V / TV [V/s] | stale events / longest input gap [ms] |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for rig_name, controller, theta0 in [c for c in CASES if c[0] in args.rigs]:
        rig = load_rig(rig_name)
        bag = run_graph(rig_name, controller, theta0, args.duration, out_dir, args.domain_id,
                        lockstep=not args.realtime, estimator=args.estimator)
        k = kpis_from_bag(bag, resistance=rig.actuator["resistance"])
        ok, reasons = meets_targets(k)
        run = run_closed_loop(rig, controller, {}, theta0, args.duration, estimator=estimator)
        ks = recovery_kpis(run.t, run.measured[:, 1], run.measured[:, 0], run.t, run.u)
        es = settled_effort_kpis(run.t, run.u, run.measured[:, 0], run.measured[:, 1])
        sim = "fell" if ks["fallen"] else (f"{fmt(ks['settling_time_s'], '.2f')} / "
                                           f"{ks['peak_cart_excursion_m']:.3f} / {fmt(es['rms_voltage_v'], '.3f')} / "
                                           f"{fmt(es['voltage_tv_per_s'], '.1f')}")
        verdict = "met" if ok else "; ".join(reasons)
        stale, gap = timing(bag)
        print(f"| {rig_name} | {controller} | {theta0:g}° | " + " | ".join(row(k))
              + f" | {verdict} | {' / '.join(effort(k))} | {sim} | {stale} / {gap:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
