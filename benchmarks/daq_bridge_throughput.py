"""DAQ bridge at 1 kHz over a pseudo-terminal: frames/s, sample -> publish latency, drops.

Usage::

    python benchmarks/daq_bridge_throughput.py [--duration 10] [--rate 1000] [--json out.json]

The firmware emulator (``ipb_sim.daq_emulator_main``) runs in a subprocess on a
pty; the bridge node runs in this process on its own ``ROS_DOMAIN_ID`` with
loopback DDS, spun by a single-threaded executor as ``ros2 run`` does, and
a separate process publishes /ipb/motor/voltage at ``--command-rate`` Hz
(like the controller node) so the command path is loaded too.  A hook on the
bridge's publish path records, for every JointState, the wall-clock time
just after ``publish()`` returned minus the frame's firmware timestamp.  The
emulator's firmware clock *is* wall-clock microseconds, so that difference
is the latency from sample to publish (emulator write lateness included; the
emulator reports its own lateness separately so the bridge's share is
visible), and the bridge's own share, from the moment its reader thread got
the bytes to the end of ``publish()``.  Drops: sequence numbers the bridge never saw, rejected chunks,
how far the emulator's clock slipped behind the wall clock, bytes it could not write into a full pty.
The first ``--warmup`` seconds are not counted.
"""
import argparse
import json
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np


# The controller stand-in: a separate process publishing a sine voltage.
DRIVER = """
import math, sys, time
from ipb_msgs.dds import apply_loopback_env
apply_loopback_env()
import rclpy
from std_msgs.msg import Float64
from ipb_msgs import contract, qos
rate, duration = float(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node("daq_bench_controller")
pub = node.create_publisher(Float64, contract.MOTOR_VOLTAGE, qos.COMMAND)
node.create_timer(1.0 / rate, lambda: pub.publish(Float64(data=2.0 * math.sin(time.monotonic()))))
end = time.monotonic() + duration
try:
    while time.monotonic() < end and rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)
except KeyboardInterrupt:
    pass
node.destroy_node()
rclpy.try_shutdown()
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="measured seconds")
    ap.add_argument("--warmup", type=float, default=2.0, help="seconds discarded first")
    ap.add_argument("--rate", type=float, default=1000.0, help="telemetry rate [Hz]")
    ap.add_argument("--command-rate", type=float, default=500.0, help="voltage messages [Hz]")
    ap.add_argument("--json", default="", help="write the results here")
    args = ap.parse_args()

    domain = random.randint(100, 200)
    from ipb_msgs.dds import apply_loopback_env
    env = apply_loopback_env(domain)
    tmp = Path(tempfile.mkdtemp(prefix="ipb_daq_bench"))
    link = str(tmp / "daq")
    total = args.warmup + args.duration
    emu = subprocess.Popen([sys.executable, "-m", "ipb_sim.daq_emulator_main", "--link", link,
                            "--rate", str(args.rate), "--duration", str(total + 30),
                            "--initial-state", "0", "0.3", "0", "0"],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    end = time.monotonic() + 30
    while not os.path.islink(link) and time.monotonic() < end and emu.poll() is None:
        time.sleep(0.05)
    if not os.path.islink(link):
        print("daq benchmark: error: emulator did not start", file=sys.stderr)
        return 2

    driver = subprocess.Popen([sys.executable, "-c", DRIVER, str(args.command_rate), str(total + 20)],
                              env=env)

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from ipb_daq.nodes.bridge_node import BridgeNode

    rclpy.init(args=["--ros-args", "-p", f"port:={link}"])
    bridge = BridgeNode()
    lat_us, bridge_us, lock = [], [], threading.Lock()
    t_start = [None]

    def on_publish(sample, arrival, publish_time):
        now = time.time()
        now_us = int(now * 1e6) & 0xFFFFFFFF
        with lock:
            if t_start[0] is None:
                t_start[0] = time.monotonic()
            if time.monotonic() - t_start[0] < args.warmup:
                return
            d = (now_us - sample.telemetry.t_us) & 0xFFFFFFFF
            lat_us.append(d - (1 << 32) if d >= 1 << 31 else d)
            bridge_us.append((now - arrival) * 1e6)  # bytes read -> this sample published

    bridge.on_publish = on_publish
    executor = SingleThreadedExecutor()
    executor.add_node(bridge)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    stats_before = None
    try:
        deadline = time.monotonic() + total + 30
        while time.monotonic() < deadline:
            time.sleep(0.1)
            if t_start[0] is not None:
                elapsed = time.monotonic() - t_start[0]
                if stats_before is None and elapsed >= args.warmup:
                    stats_before = dict(bridge.decoder.parser.stats.as_dict())
                if elapsed >= total:
                    break
        stats_after = dict(bridge.decoder.parser.stats.as_dict())
        commands_sent = bridge.policy.sent_commands
    finally:
        executor.shutdown(timeout_sec=2.0)
        spinner.join(2.0)
        bridge.close()
        bridge.destroy_node()
        rclpy.try_shutdown()
        driver.send_signal(signal.SIGINT)
        try:
            driver.wait(10)
        except subprocess.TimeoutExpired:
            driver.kill()
        emu.send_signal(signal.SIGINT)
        try:
            out, _ = emu.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            emu.kill()
            out, _ = emu.communicate()
    if stats_before is None or not lat_us:
        print("daq benchmark: error: no frames reached the bridge", file=sys.stderr)
        return 2
    delta = {k: stats_after[k] - stats_before[k] for k in stats_after}
    lat = np.array(lat_us, dtype=float)
    blat = np.array(bridge_us, dtype=float)
    m = re.search(r"(\d+) frames, ran at ([\d.]+)x real time \((\d+) stalls.*?([\d.]+) s slipped\), "
                  r"(\d+) bytes dropped.*p50 (\d+) us p99 (\d+) us", out)
    result = {
        "duration_s": args.duration, "rate_hz": args.rate, "command_rate_hz": args.command_rate,
        "frames_published": len(lat_us), "frames_per_s": len(lat_us) / args.duration,
        "latency_p50_us": float(np.percentile(lat, 50)), "latency_p99_us": float(np.percentile(lat, 99)),
        "latency_max_us": float(lat.max()),
        "bridge_read_to_publish_p50_us": float(np.percentile(blat, 50)),
        "bridge_read_to_publish_p99_us": float(np.percentile(blat, 99)),
        "commands_sent": commands_sent,
        "frames_lost": delta["frames_lost"], "seq_gaps": delta["seq_gaps"],
        "rejected_chunks": sum(delta[k] for k in ("truncated", "bad_crc", "bad_type", "bad_length",
                                                  "oversize")),
        "emulator_realtime_factor": float(m.group(2)) if m else None,
        "emulator_stalls": int(m.group(3)) if m else None,
        "emulator_slipped_s": float(m.group(4)) if m else None,
        "emulator_bytes_dropped_total": int(m.group(5)) if m else None,
        "emulator_write_lateness_p50_us": int(m.group(6)) if m else None,
        "emulator_write_lateness_p99_us": int(m.group(7)) if m else None,
        "cpu_count": os.cpu_count(), "load_avg_1min": os.getloadavg()[0],
    }
    for k, v in result.items():
        print(f"{k:32s} {v:.1f}" if isinstance(v, float) else f"{k:32s} {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
