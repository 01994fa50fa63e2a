"""Where the viewer node's CPU goes: cProfile of its executor with a 500 Hz graph and the page open.

A child process publishes what the controller and plant do at ``--rate`` (JointStates on the
measured, true and estimate topics, the voltage, law demand and envelope reason, as raw CDR);
the viewer node runs in this process under :mod:`cProfile` (its executor in the main thread,
so every subscription callback is profiled); with ``--browser`` Debian's headless chromium shows
the page with the token.  Prints the viewer's CPU share and the top functions by own time.

    python benchmarks/viewer_profile.py [--duration 10] [--rate 500] [--browser] [--top 25]
"""
import argparse
import cProfile
import os
import pstats
import subprocess
import sys
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
from chromium_cdp import Browser, free_port  # noqa: E402

TOKEN = "profile-token-0123456789"
PUBLISHER = """
import math, time, rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, UInt8
from ipb_msgs import contract, qos
from ipb_msgs.cdr import JointStateEncoder, encode_float64, encode_uint8
rclpy.init()
node = rclpy.create_node("viewer_profile_publisher")
joints = [node.create_publisher(JointState, t, qos.SENSOR) for t in
          (contract.JOINT_STATES, contract.SIM_TRUE_JOINT_STATES, contract.CONTROL_STATE_ESTIMATE)]
floats = [node.create_publisher(Float64, t, qos.SENSOR) for t in (contract.MOTOR_VOLTAGE, contract.CONTROL_LAW_DEMAND)]
reason = node.create_publisher(UInt8, contract.CONTROL_ENVELOPE_REASON, qos.SENSOR)
enc, period, t0 = JointStateEncoder(), 1.0 / {rate}, time.monotonic()
for k in range(int({seconds} / period)):
    if not rclpy.ok():
        break
    time.sleep(max(0.0, t0 + k * period - time.monotonic()))
    t = k * period
    msg = enc.encode(t, (0.1 * math.sin(t), math.pi + 0.02 * math.sin(3 * t)), (0.1 * math.cos(t), 0.06 * math.cos(3 * t)))
    for p in joints:
        p.publish(msg)
    for p in floats:
        p.publish(encode_float64(math.sin(5 * t)))
    reason.publish(encode_uint8(0))
    if k % int({rate}) == 0:
        print(f"publisher: {{k + 1}} cycles in {{time.monotonic() - t0:.1f}} s", flush=True)
"""


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--browser", action="store_true", help="chromium shows the page during the profile")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--domain-id", type=int, default=150 + os.getpid() % 50)
    args = ap.parse_args()
    from ipb_msgs.dds import apply_loopback_env, loopback_env

    apply_loopback_env(args.domain_id)
    os.environ["IPB_LAB_TOKEN"] = TOKEN
    import rclpy

    from ipb_bringup.nodes.viewer_node import ViewerNode

    http_port = free_port()
    sys.argv = [sys.argv[0], "--ros-args", "-p", f"port:={free_port()}", "-p", f"http_port:={http_port}",
                "-p", f"lab_dir:={Path(os.environ.get('TMPDIR', '/tmp')) / 'ipb_lab_profile'}"]
    rclpy.init(args=sys.argv)
    node = ViewerNode()
    publisher = subprocess.Popen([sys.executable, "-c", PUBLISHER.format(rate=args.rate, seconds=args.duration + 300)],
                                 env=loopback_env(domain_id=args.domain_id))
    browser, ready = [], threading.Event()

    def open_page():
        browser.append(Browser(f"http://127.0.0.1:{http_port}/?token={TOKEN}", free_port()))
        browser[0].wait_for("ipb.connected && ipb.lab.reachable", 60)
        ready.set()

    try:
        if args.browser:
            threading.Thread(target=open_page, daemon=True).start()
        else:
            ready.set()
        warm = time.monotonic() + 90
        while not ready.is_set() and time.monotonic() < warm:
            rclpy.spin_once(node, timeout_sec=0.1)
        settle = time.monotonic() + 3.0
        while time.monotonic() < settle:
            rclpy.spin_once(node, timeout_sec=0.1)
        samples, page0 = [0], (browser[0].evaluate("ipb.messages") if browser else 0)
        hook = "on_joint" if hasattr(node, "on_joint") else "on_message"  # (the viewer before its fast loop)
        served = getattr(node, hook)

        def counted(topic, *rest):
            samples[0] += topic == "/ipb/joint_states"
            return served(topic, *rest)
        setattr(node, hook, counted)
        profiler = cProfile.Profile()
        cpu0, t0 = time.process_time(), time.monotonic()
        end = t0 + args.duration
        profiler.enable()
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.1)
        profiler.disable()
        cpu = 100 * (time.process_time() - cpu0) / (time.monotonic() - t0)
        page = (browser[0].evaluate("ipb.messages") - page0) if browser else 0
        print(f"viewer process: {cpu:.1f} % of a core over {args.duration:g} s (all its threads); "
              f"{samples[0] / args.duration:.0f} measured JointStates/s taken, the page got {page / args.duration:.0f} "
              f"messages/s", flush=True)
        pstats.Stats(profiler).sort_stats("tottime").print_stats(args.top)
    finally:
        for b in browser:
            b.close()
        publisher.send_signal(2)
        publisher.wait(timeout=10)
        node.close()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
