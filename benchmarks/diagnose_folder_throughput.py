"""Throughput of ``ipb diagnose DIR --out OUT`` on a LocalCluster of 2 workers against 1 (issue 24 point 2).

Usage::

    python benchmarks/diagnose_folder_throughput.py [--recordings 20] [--duration 4] [--folder DIR]
        [--effects NAME ...] [--no-discover] [--runs 1 2]

Writes ``--recordings`` suite recordings (every catalogue effect in turn and
nulls, ``--duration`` s each) into ``DIR/runs``, diagnoses the folder with 1
worker and then with 2 (fresh output folders), checks that both give the same
JSON (timings aside), and prints per run the wall time, the jobs' CPU time
and the load average, then two ratios:

* measured: wall(1 worker) / wall(2 workers), on this machine as it is (shared);
* CPU-time-based: the 1-worker run's total job CPU over the 2-worker run's
  busiest worker's job CPU: the ratio if each worker had a core to itself
  (what the machine's other load takes away is left out, the split of work
  between the workers and the per-job overhead are kept).
"""
import argparse
import json
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path


def _cases(n, duration):
    from ipb_sim.diagnose import suite
    effects = [[], [{"name": "pendulum_coulomb_friction", "torque": 5e-4}],
               [{"name": "cart_coulomb_friction", "force": 10.0}], [{"name": "input_delay", "delay": 0.02}],
               [{"name": "track_tilt", "angle": 0.01}]]
    return [suite.Case(f"rec_{k:02d}", effects[k % len(effects)], "steps_swing", 100 + k, duration=duration)
            for k in range(n)]


def _run(paths, out, workers, rig, settings):
    from ipb_sim.diagnose import batch
    load0 = os.getloadavg()[0]
    t0 = time.monotonic()
    rows = batch.run_folder(paths, out, rig, settings, workers=workers,
                            say=lambda m: print(f"  [{workers}w] {m}", file=sys.stderr, flush=True))
    wall = time.monotonic() - t0
    per_worker = defaultdict(float)
    for r in rows:
        per_worker[r["worker"]] += r["cpu_seconds"]
    return {"workers": workers, "wall": wall, "cpu": sum(per_worker.values()),
            "busiest_worker_cpu": max(per_worker.values()), "load_start": load0, "load_end": os.getloadavg()[0],
            "rows": rows}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--recordings", type=int, default=20)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--folder", help="work folder (default: a temporary one)")
    parser.add_argument("--json", help="write the measures here")
    parser.add_argument("--effects", nargs="+", help="only try these effects (as ipb diagnose --effects)")
    parser.add_argument("--no-discover", action="store_true", help="no term search (as ipb diagnose)")
    parser.add_argument("--runs", nargs="+", type=int, default=[1, 2],
                        help="worker counts to measure, each into DIR/out_N (default: 1 2)")
    args = parser.parse_args(argv)
    from ipb_msgs.rig import load_rig
    from ipb_sim.diagnose import batch, suite
    folder = Path(args.folder or tempfile.mkdtemp(prefix="ipb-throughput-"))
    runs = folder / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    for case in _cases(args.recordings, args.duration):
        if not (runs / f"{case.name}.mcap").exists():
            suite.write_case(case, runs)
    paths = batch.expand([str(runs)])
    rig = load_rig("thesis")
    settings = batch.Settings(0.7, tuple(args.effects) if args.effects else None, False if args.no_discover else None)
    runs = {n: _run(paths, folder / f"out_{n}", n, rig, settings) for n in args.runs}
    for run in runs.values():
        print(f"{run['workers']} worker(s): {len(paths)} recordings of {args.duration:g} s in {run['wall']:.1f} s wall, "
              f"jobs' CPU {run['cpu']:.1f} s (busiest worker {run['busiest_worker_cpu']:.1f} s), load average "
              f"{run['load_start']:.1f} -> {run['load_end']:.1f} on {os.cpu_count()} cores")
    same = True
    if 1 in runs and 2 in runs:
        one, two = runs[1], runs[2]
        same = all(batch.without_timings(json.loads((folder / "out_1" / r["recording"] / batch.RESULT).read_text()))
                   == batch.without_timings(json.loads((folder / "out_2" / r["recording"] / batch.RESULT).read_text()))
                   for r in one["rows"])
        print(f"throughput ratio 2 workers / 1, measured (wall): {one['wall'] / two['wall']:.2f}x")
        print(f"throughput ratio 2 workers / 1, CPU-time-based: {one['cpu'] / two['busiest_worker_cpu']:.2f}x")
        print(f"same JSON as 1 worker (timings aside): {same}")
    if args.json:
        Path(args.json).write_text(json.dumps({"runs": runs, "same_json": same}, indent=2))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
