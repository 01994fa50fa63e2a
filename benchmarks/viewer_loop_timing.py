"""Benchmark: does the viewer slow the control loop?  One run, three phases, beside the machine floor.

Each phase is ``benchmarks/control_latency.py``'s measurement of the real
controller node (its own process, the Echo law, JointState -> voltage over
loopback DDS at ``--rate``): latency p50/p99/max, missed controller cycles,
the node's CPU.  (A) without a viewer; (B) with the viewer node running
(its own process, subscribed to every contract topic) and a Foxglove
WebSocket client (a third process) connected and subscribed to the joint
states, voltage, scene and transforms; (A') without again, so a drift of
the machine's load shows as A vs A'.  The floor is a do-nothing sleep loop.

    python benchmarks/viewer_loop_timing.py [--duration 10] [--rate 500]
"""
import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
import control_latency  # noqa: E402
from chromium_cdp import free_port  # noqa: E402

CLIENT = """
import sys, time
sys.path.insert(0, {tests!r})
from viewer_client import FoxgloveClient
for _ in range(300):
    try:
        c = FoxgloveClient("ws://127.0.0.1:{port}")
        break
    except OSError:
        time.sleep(0.1)
topics = ["/ipb/joint_states", "/ipb/motor/voltage", "/ipb/viewer/scene", "/tf"]
c.pump(30, lambda: all(t in c.channels for t in topics))
c.subscribe(topics)
try:
    c.pump({seconds})
except Exception:  # the viewer stopped: the phase is over
    pass
print({{t: len(c.messages.get(t, [])) for t in topics}}, flush=True)
c.close()
"""


def row(name, r):
    return (f"{name:<28} {r['p50_ms']:7.3f} {r['p99_ms']:7.3f} {r['max_ms']:8.2f} {r['missed_cycles']:7d} "
            f"{r['unanswered']:10d} {r['controller_cpu_percent']:7.1f}")


def measure(args):
    """One phase: the controller at ``args.rate`` (``args.realtime_priority``, 0 if absent)."""
    priority = getattr(args, "realtime_priority", 0)
    trigger = "state" if priority else "timer"  # the real-time path answers each state (docs/control.md)
    return control_latency.measure(args.rate, args.duration, args.domain_id, trigger, priority)


def floor_and_phase_a(args):
    """Print the load, the machine floor, the table's header and phase A (no viewer).

    The floor runs at the controller's priority (``args.realtime_priority``), as in
    ``benchmarks/control_latency.py``: a real-time loop is compared with a real-time floor.
    """
    priority = getattr(args, "realtime_priority", 0)
    print(f"load average {os.getloadavg()[0]:.2f}; controller at {args.rate:g} Hz, {args.duration:g} s per phase, "
          f"realtime_priority {priority}")
    control_latency.set_priority(priority)
    try:
        missed, longest, _ = control_latency.machine_floor(args.rate, args.duration)
    finally:
        control_latency.set_priority(0)
    print(f"machine floor: a do-nothing sleep loop missed {missed} periods, longest gap {longest:.1f} ms")
    print(f"{'phase':<28} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>8} {'missed':>7} {'unanswered':>10} {'CPU %':>7}")
    a = measure(args)
    print(row("A  no viewer", a), flush=True)
    return missed, a


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="seconds per phase (default 10)")
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--domain-id", type=int, default=150 + os.getpid() % 50)
    args = ap.parse_args()
    from ipb_msgs.dds import loopback_env

    floor_and_phase_a(args)
    env = loopback_env(domain_id=args.domain_id)
    port = free_port()
    viewer = subprocess.Popen([sys.executable, "-m", "ipb_bringup.cli", "run", "ipb_bringup", "viewer", "--ros-args",
                               "-p", f"port:={port}", "-p", f"http_port:={free_port()}"], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    client = subprocess.Popen([sys.executable, "-c", CLIENT.format(tests=str(HERE.parent / "tests"), port=port,
                                                                 seconds=args.duration + 25)],
                              stdout=subprocess.PIPE, text=True)
    time.sleep(5.0)  # viewer up, client connected
    import psutil
    proc = psutil.Process(viewer.pid)
    cpu0, t0 = sum(proc.cpu_times()[:2]), time.monotonic()
    b = measure(args)
    cpu = 100 * (sum(proc.cpu_times()[:2]) - cpu0) / (time.monotonic() - t0)
    print(row("B  viewer + client", b), flush=True)
    print(f"   the viewer process used {cpu:.1f} % of a core during B")
    viewer.terminate()
    viewer.wait(timeout=20)
    out, _ = client.communicate(timeout=60)
    print(f"   the client received {out.strip()}")
    print(row("A' no viewer", measure(args)), flush=True)


if __name__ == "__main__":
    main()
