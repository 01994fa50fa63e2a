"""Benchmark: how many ``ipb bringup sim --vision`` runs deliver camera frames to the tracker.

Runs the bringup ``--runs`` times (each on its own ROS domain, bounded by
``--duration`` and a subprocess timeout) and, per run, counts the vision
estimates in the bag and reads the camera's and tracker's final log counts.
A run "delivered" if the bag holds at least 5 ``/ipb/vision/joint_states``.

    python benchmarks/vision_bringup_delivery.py [--runs 6] [--duration 8] [--json out.json]
"""
import argparse
import json
import os
import random
import re
import subprocess
import sys
import tempfile
import time

from ipb_msgs import bag


def _last(pattern, path):
    try:
        text = open(path).read()
    except OSError:
        return None
    found = re.findall(pattern, text)
    return found[-1] if found else None


def one_run(tmp, k, duration, extra):
    out = os.path.join(tmp, f"run{k}.mcap")
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(100, 200)))
    cmd = [sys.executable, "-m", "ipb_bringup.cli", "bringup", "sim", "--vision", "--camera-lag", "0.05",
           "--controller", "zero", "--rig", "thesis", "--hanging", "25", "--duration", str(duration),
           "--record", out, "--quiet", *extra]
    t0 = time.time()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=duration + 150)
    counts = bag.topics(out) if os.path.exists(out) else {}
    logs = os.path.splitext(out)[0] + "_logs"
    return {"returncode": proc.returncode, "wall_s": round(time.time() - t0, 1),
            "vision_estimates": counts.get("/ipb/vision/joint_states", 0),
            "camera_log": _last(r"camera: (\d+ frames published.*)", os.path.join(logs, "camera.log")),
            "tracker_log": _last(r"tracker: (\{.*\})", os.path.join(logs, "tracker.log")),
            "load_average_1min": round(os.getloadavg()[0], 2)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=6)
    ap.add_argument("--duration", type=float, default=8.0)
    ap.add_argument("--param", action="append", default=[], help="passed to ipb bringup --param")
    ap.add_argument("--json")
    args = ap.parse_args()
    extra = [a for p in args.param for a in ("--param", p)]
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(min(args.runs, 20)):
            runs.append(one_run(tmp, k, args.duration, extra))
            print(json.dumps(runs[-1]), flush=True)
    delivered = sum(r["vision_estimates"] >= 5 for r in runs)
    result = {"runs": len(runs), "delivered": delivered, "per_run": runs,
              "cpu_count": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2)}
    print(json.dumps({k: v for k, v in result.items() if k != "per_run"}))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)


if __name__ == "__main__":
    main()
