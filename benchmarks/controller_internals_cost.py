"""CPU of the controller node per setting: internals published every N cycles, and the estimator.

Usage::

    python benchmarks/controller_internals_cost.py [--every 0 1 5] [--seconds 10]
    python benchmarks/controller_internals_cost.py --every 5 --estimators filtered_difference kalman --repeat 3

For each (``internals_every``, ``estimator``) pair: the plant and an LQR controller (upgraded rig,
500 Hz) run as separate processes on loopback DDS (own domain); ``--warmup`` s after the start,
the CPU time of each process over ``--seconds`` is reported as a percentage of one core and, for
the controller, as CPU per control cycle at the nominal rate.  ``--repeat`` alternates the settings that many times, so
a change of the machine's load hits both alike; the end line gives each setting's median and
the ratio to the first.  The machine's load is printed too: the numbers only compare the
settings within one run.
"""
import argparse
import itertools
import os
import statistics
import time

import psutil

from ipb_bringup.graph import Graph, NodeSpec

RATE = 500.0


def cpu(p):
    t = p.cpu_times()
    return t.user + t.system + sum(c.cpu_times().user + c.cpu_times().system for c in p.children(recursive=True))


def measure(every, estimator, seconds, domain, warmup=12.0):
    """``{executable: share of a core}`` of the plant and the controller over ``seconds``."""
    nodes = [NodeSpec("ipb_sim", "plant", {"rig": "upgraded", "initial_state": [0.0, 3.19, 0.0, 0.0]}),
             NodeSpec("ipb_control", "controller", {"rig": "upgraded", "controller": "lqr", "rate": RATE,
                                                    "internals_every": every, "estimator": estimator})]
    with Graph(nodes, domain_id=domain, log_dir=None) as graph:
        time.sleep(warmup)
        procs = {s.executable: psutil.Process(p.pid) for s, p, _ in graph.procs}
        c0, t0 = {k: cpu(p) for k, p in procs.items()}, time.monotonic()
        time.sleep(seconds)
        c1, dt = {k: cpu(p) for k, p in procs.items()}, time.monotonic() - t0
    return {k: (c1[k] - c0[k]) / dt for k in procs}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--every", type=int, nargs="+", default=[0, 1, 5])
    ap.add_argument("--estimators", nargs="+", default=["filtered_difference"])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--warmup", type=float, default=12.0,
                    help="seconds from start before measuring (more on a loaded machine: the controller's "
                         "start-up took 16 s at load 35)")
    args = ap.parse_args()
    domain = 150 + os.getpid() % 50
    print(f"load average {os.getloadavg()[0]:.1f}, {os.cpu_count()} cores")
    settings = list(itertools.product(args.every, args.estimators))
    shares = {s: [] for s in settings}
    for r in range(args.repeat):
        for every, estimator in settings:
            share = measure(every, estimator, args.seconds, domain, args.warmup)
            ctrl = next(v for k, v in share.items() if "control" in k)
            shares[(every, estimator)].append(ctrl)
            print(f"[{r + 1}] internals_every={every} estimator={estimator}: " + ", ".join(
                f"{k} {100 * v:.0f} % of a core" for k, v in share.items())
                + f"; controller {1e6 * ctrl / RATE:.0f} us CPU per cycle, load {os.getloadavg()[0]:.1f}",
                flush=True)
    first = statistics.median(shares[settings[0]])
    for s in settings:
        med = statistics.median(shares[s])
        print(f"median internals_every={s[0]} estimator={s[1]}: {1e6 * med / RATE:.0f} us per cycle, "
              f"{med / first:.2f}x the first setting")


if __name__ == "__main__":
    main()
