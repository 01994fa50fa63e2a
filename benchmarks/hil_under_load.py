"""Does ``ipb bringup hil`` hold the pendulum with CPU load beside it (issue 11, point 3)?

Starts ``stress-ng --cpu N`` (default 2, the machine's core count here),
measures the machine floor under that load (missed periods of a do-nothing
1 kHz sleep loop, no ROS, from ``control_latency.machine_floor``), then runs
``ipb bringup hil --controller lqr --rig upgraded --theta0 3 --duration D``
and reports from its bag and node counts: the largest deviation from
upright after the first second, whether it fell, watchdog trips while
commanding, emulator slips, frames and JointStates lost, the load average
sampled during the run, and the 1 kHz floor's missed fraction for scale.

Usage: ``python benchmarks/hil_under_load.py [--duration 300] [--cpu 2] [--json out.json]``.
"""
import argparse
import json
import os
import subprocess
import sys
import threading
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from control_latency import machine_floor  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=300.0, help="HIL run [s] (default 300)")
    ap.add_argument("--cpu", type=int, default=2, help="stress-ng --cpu workers (0: none)")
    ap.add_argument("--out", default="out/hil_under_load.mcap")
    ap.add_argument("--json", default=None)
    ap.add_argument("--domain-id", type=int, default=150 + os.getpid() % 60,
                    help="ROS_DOMAIN_ID of the run (default: from the PID, clear of 0)")
    args = ap.parse_args(argv)
    from ipb_bringup.delivery import compare_stamps, read_stats
    from ipb_msgs import bag

    stress = None
    if args.cpu:
        stress = subprocess.Popen(["stress-ng", "--cpu", str(args.cpu), "--timeout",
                                   f"{int(args.duration + 120)}s"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    loads, done = [], threading.Event()

    def sample_load():
        while not done.wait(5.0):
            loads.append(os.getloadavg()[0])

    threading.Thread(target=sample_load, daemon=True).start()
    try:
        time.sleep(3.0)
        floor_missed, floor_longest, _ = machine_floor(1000.0, 10.0)
        t0 = time.monotonic()
        proc = subprocess.run([sys.executable, "-m", "ipb_bringup.cli", "bringup", "hil", "--controller",
                               "lqr", "--rig", "upgraded", "--theta0", "3", "--duration",
                               str(args.duration), "--record", args.out, "--quiet", "--domain-id",
                               str(args.domain_id)],
                              capture_output=True, text=True, timeout=args.duration + 300)
        wall = time.monotonic() - t0
    finally:
        done.set()
        if stress is not None:
            stress.terminate()
            stress.wait(10)
    print(proc.stdout[-3000:])
    t, pos, _ = bag.read_joint_states(args.out)
    dev = np.degrees(np.abs(np.remainder(pos[:, 1], 2 * np.pi) - np.pi))
    stats = read_stats(os.path.splitext(os.path.abspath(args.out))[0] + "_logs")
    emu, bridge = stats.get("emulator", {}), stats.get("bridge", {})
    c = compare_stamps(bridge["stamps"], t) if "stamps" in bridge else {}
    result = {
        "exit_code": proc.returncode, "wall_s": wall, "recorded_s": float(t[-1] - t[0]),
        "stress_cpu_workers": args.cpu, "cpu_count": os.cpu_count(),
        "load_avg_during_run": {"min": min(loads, default=float("nan")), "median": float(np.median(loads)) if loads else None,
                                "max": max(loads, default=float("nan"))},
        "floor_1khz_missed_fraction": floor_missed / 10000.0, "floor_longest_gap_ms": floor_longest,
        "max_deviation_after_1s_deg": float(dev[t > t[0] + 1.0].max()),
        "final_deviation_deg": float(dev[-1]), "fell": bool(dev.max() > 30.0),
        "watchdog_trips_while_commanding": bridge.get("watchdog_trips_while_commanding"),
        "emulator_realtime_factor": emu.get("realtime_factor"), "emulator_slips": emu.get("slips"),
        "emulator_slipped_s": emu.get("slipped_s"), "serial_frames_lost": bridge.get("frames_lost"),
        "commands_received_by_bridge": bridge.get("commands_received"),
        "joint_states_lost_before_bag": c.get("lost"), "joint_states_published": c.get("sent"),
    }
    for k, v in result.items():
        print(f"{k:32s} {v}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return 0 if proc.returncode == 0 and not result["fell"] else 1


if __name__ == "__main__":
    sys.exit(main())
