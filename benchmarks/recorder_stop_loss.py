"""How many of the DAQ bridge's JointStates miss the bag of a short HIL run under load?

Runs the HIL test's command N times (``ipb bringup hil --duration 5`` with
the emulator, the bridge and the controller at real-time priority, the
recorder at normal priority) beside ``stress-ng --cpu 2``, and compares the
bridge's published stamps with the bag (:func:`ipb_bringup.delivery.compare_stamps`):
samples lost, in how many gaps, and whether the last gap ends the recording
(a loss at the stop) or lies inside it (a receive queue that overflowed).

It drives only the CLI, so the same script measures an older checkout.

Usage: ``python benchmarks/recorder_stop_loss.py [-n 12] [--no-stress] [--profile PATH]``
(``--profile``: another Fast DDS profile, as ``IPB_DDS_PROFILE``).
"""
import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np

HIL = ("bringup", "hil", "--duration", "5", "--quiet", "--param", "emulator:realtime_priority=30",
       "--param", "bridge:realtime_priority=20", "--param", "controller:realtime_priority=20")


def one_run(folder, k, env):
    """One HIL run; returns its delivery counts (``compare_stamps``) plus where the last gap is."""
    from ipb_bringup.delivery import compare_stamps, read_stats
    from ipb_msgs import bag

    out = os.path.join(folder, f"run{k}.mcap")
    proc = subprocess.run([sys.executable, "-m", "ipb_bringup.cli", *HIL, "--record", out],
                          capture_output=True, text=True, timeout=180, env=env)
    if proc.returncode != 0:
        return {"error": (proc.stdout + proc.stderr).strip().splitlines()[-1]}
    t, _, _ = bag.read_joint_states(out)
    stamps = read_stats(os.path.join(folder, f"run{k}_logs"))["bridge"]["stamps"]
    c = compare_stamps(stamps, t)
    sent = np.asarray(stamps, dtype=float)
    # a loss at the stop: the bridge's last stamp is not in the bag
    c["lost_at_end"] = bool(len(sent) and not np.any(np.isclose(t, sent[-1], atol=1e-6, rtol=0)))
    return c


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=12, help="runs (default 12)")
    ap.add_argument("--no-stress", action="store_true", help="without stress-ng beside it")
    ap.add_argument("--profile", default=None, help="Fast DDS profile to use instead of the shipped one")
    ap.add_argument("--domain-id", type=int, default=150 + os.getpid() % 60)
    args = ap.parse_args(argv)
    env = dict(os.environ, PYTHONUNBUFFERED="1", ROS_DOMAIN_ID=str(args.domain_id))
    if args.profile:
        env["IPB_DDS_PROFILE"] = os.path.abspath(args.profile)
    stress = None if args.no_stress else subprocess.Popen(
        ["stress-ng", "--cpu", "2", "--quiet"], start_new_session=True)
    rows = []
    try:
        with tempfile.TemporaryDirectory(prefix="ipb_stop_loss_") as folder:
            for k in range(args.n):
                t0 = time.monotonic()
                row = one_run(folder, k, env)
                rows.append(row)
                if "error" in row:
                    print(f"run {k + 1}/{args.n}: failed: {row['error']}", flush=True)
                    continue
                recorded = row["sent"] - row["before_recording"]
                print(f"run {k + 1}/{args.n}: {row['lost']} of {recorded} lost in {row['gaps']} gaps "
                      f"(longest {1e3 * row['longest_gap_s']:.0f} ms{', one at the end' if row['lost_at_end'] else ''}),"
                      f" load {os.getloadavg()[0]:.1f}, {time.monotonic() - t0:.0f} s", flush=True)
    finally:
        if stress is not None:
            os.killpg(stress.pid, signal.SIGTERM)
            stress.wait(10)
    done = [r for r in rows if "error" not in r]
    lossy = [r for r in done if r["lost"]]
    print(f"\n{len(done)} runs: {len(lossy)} with a loss ({sum(r['lost_at_end'] for r in lossy)} at the stop), "
          f"lost {sum(r['lost'] for r in done)} of {sum(r['sent'] - r['before_recording'] for r in done)}; "
          f"worst run {max((r['lost'] for r in done), default=0)}; failed runs {len(rows) - len(done)}")
    return 0 if len(done) == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
