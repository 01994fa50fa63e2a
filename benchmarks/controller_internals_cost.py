"""CPU of the controller node with its typed internals published every N cycles.

Usage::

    python benchmarks/controller_internals_cost.py [--every 0 1 5] [--seconds 10]

For each ``internals_every`` value: the plant and an LQR controller (upgraded rig, 500 Hz) run
as separate processes on loopback DDS (own domain); after 12 s of start-up the CPU time of each
process over ``--seconds`` is reported as a percentage of one core.  The machine's load is
printed too: the numbers only compare the settings within one run.
"""
import argparse
import os
import time

import psutil

from ipb_bringup.graph import Graph, NodeSpec


def cpu(p):
    t = p.cpu_times()
    return t.user + t.system + sum(c.cpu_times().user + c.cpu_times().system for c in p.children(recursive=True))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--every", type=int, nargs="+", default=[0, 1, 5])
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args()
    domain = 150 + os.getpid() % 50
    print(f"load average {os.getloadavg()[0]:.1f}")
    for every in args.every:
        nodes = [NodeSpec("ipb_sim", "plant", {"rig": "upgraded", "initial_state": [0.0, 3.19, 0.0, 0.0]}),
                 NodeSpec("ipb_control", "controller", {"rig": "upgraded", "controller": "lqr",
                                                        "internals_every": every})]
        with Graph(nodes, domain_id=domain, log_dir=None) as graph:
            time.sleep(12.0)
            procs = {s.executable: psutil.Process(p.pid) for s, p, _ in graph.procs}
            c0, t0 = {k: cpu(p) for k, p in procs.items()}, time.monotonic()
            time.sleep(args.seconds)
            c1, dt = {k: cpu(p) for k, p in procs.items()}, time.monotonic() - t0
        print(f"internals_every={every}: " + ", ".join(
            f"{k} {100 * (c1[k] - c0[k]) / dt:.0f} % of a core" for k in procs), flush=True)


if __name__ == "__main__":
    main()
