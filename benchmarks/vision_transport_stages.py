"""Benchmark: where the capture-stamp -> publish time of a 1280x720 Image goes, stage by stage.

This process publishes pre-rendered synthetic frames (bgr8, 2.7 MB) at 60 fps
on a private loopback domain, each stamped with the wall time just before
``publish``; a subscriber subprocess (``--role sub``) does what the tracker
node does and times each stage of every frame:

* ``publish``: the ``publish()`` call in the camera process (rclpy message
  conversion, CDR serialisation, Fast DDS write);
* ``dds``: write (DDS source timestamp) -> the reader has the whole sample
  (DDS reception timestamp): transport, fragment reassembly;
* ``executor``: reception -> the Python callback starts (wait set, take,
  conversion to a Python object);
* ``track``: parsing + :class:`MarkerTracker` ``process``;
* ``total``: stamp -> the JointState is published (what the 5 ms target is about).

Also frames published vs received (best-effort loss).  Variants: ``--profile``
(a Fast DDS XML, default the shipped loopback one), ``--no-raw`` (build the
Python Image instead of reading the serialised bytes), ``--executor events``
(rclpy.experimental.EventsExecutor instead of the SingleThreadedExecutor).

    python benchmarks/vision_transport_stages.py [--seconds 10] [--profile X.xml] [--json out.json]
"""

import argparse
import json
import os
import random
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

from ipb_msgs.dds import apply_loopback_env, loopback_env

FPS = 60.0
NAN = float("nan")


def _percentiles(values_s):
    v = np.asarray(values_s, float) * 1e3
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    return {"p50": round(float(np.percentile(v, 50)), 3), "p99": round(float(np.percentile(v, 99)), 3),
            "max": round(float(v.max()), 3)}


def run_subscriber(seconds, out_path, raw, executor_kind):
    """The tracker's work with a timestamp at each stage boundary; writes JSON to ``out_path``."""
    import rclpy
    import rclpy.executors
    from sensor_msgs.msg import Image, JointState

    from ipb_msgs import contract, qos
    from ipb_msgs.convert import make_joint_state
    from ipb_vision.config import load_config
    from ipb_vision.frames import image_to_frame, parse_image_cdr
    from ipb_vision.tracker import MarkerTracker

    rclpy.init()
    node = rclpy.create_node("stage_probe_sub")
    tracker = MarkerTracker(load_config(None))
    pub = node.create_publisher(JointState, contract.VISION_JOINT_STATES, qos.SENSOR)
    rows = []

    def on_image(msg, info=None):
        t_cb = time.time()
        frame, encoding, stamp = parse_image_cdr(msg) if raw else image_to_frame(msg)
        res = tracker.process(frame, encoding, stamp)
        t_tracked = time.time()
        if res.ok:
            pub.publish(make_joint_state(stamp, [res.x, res.theta]))
        t_pub = time.time()
        src, rcv = (info["source_timestamp"] * 1e-9, info["received_timestamp"] * 1e-9) if info else (NAN, NAN)
        rows.append((stamp, src, rcv, t_cb, t_tracked, t_pub, bool(res.ok)))

    # The events executor (Jazzy) fails on callbacks taking message info: no dds/executor split there.
    callback = (lambda msg: on_image(msg)) if executor_kind == "events" else (lambda msg, info: on_image(msg, info))
    node.create_subscription(Image, "/ipb/camera/image_raw", callback, qos.SENSOR, raw=raw)
    if executor_kind == "events":
        from rclpy.experimental import EventsExecutor
        executor = EventsExecutor()
    else:
        executor = rclpy.executors.SingleThreadedExecutor()
    executor.add_node(node)
    end = time.time() + seconds
    while time.time() < end:
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown()
    with open(out_path, "w") as fh:
        json.dump(rows, fh)


def run_publisher(seconds, warmup, raw_publish, encoding):
    """Publish frames at 60 fps for ``warmup + seconds``; returns stamps and publish() durations."""
    import rclpy
    from sensor_msgs.msg import Image

    from ipb_msgs import qos
    from ipb_msgs.units import seconds_to_stamp
    from ipb_sim.camera import model, render
    from ipb_sim.camera.image_msg import bgr_to_yuyv, frame_to_image

    cam = render.BenchRenderer(model.load_setup(), seed=5)
    frames = [cam.render([0.1, 0.5 + 0.02 * k, 0.0, 0.0], t=k / FPS)[0] for k in range(8)]
    if encoding != "bgr8":
        frames = [bgr_to_yuyv(f) for f in frames]
    msgs = [frame_to_image(f, 0.0, encoding=encoding) for f in frames]
    if raw_publish:  # serialised once; only the stamp (CDR bytes 4..12) changes per frame
        from rclpy.serialization import serialize_message
        msgs = [bytearray(serialize_message(m)) for m in msgs]
    rclpy.init()
    node = rclpy.create_node("stage_probe_pub")
    pub = node.create_publisher(Image, "/ipb/camera/image_raw", qos.SENSOR)
    sent = []  # (stamp, publish duration)
    t_start = time.time()
    k = 0
    while time.time() - t_start < warmup + seconds:
        due = t_start + k / FPS
        rclpy.spin_once(node, timeout_sec=max(0.0, due - time.time()))
        if time.time() < due:
            continue
        msg = msgs[k % len(msgs)]
        stamp = time.time()
        if raw_publish:
            struct.pack_into("<iI", msg, 4, *seconds_to_stamp(stamp))
            pub.publish(bytes(msg))
        else:
            msg.header.stamp.sec, msg.header.stamp.nanosec = seconds_to_stamp(stamp)
            pub.publish(msg)
        if stamp - t_start > warmup:
            sent.append((stamp, time.time() - stamp))
        k += 1
    node.destroy_node()
    rclpy.shutdown()
    return sent


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--role", choices=("pub", "sub"), default="pub")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--warmup", type=float, default=4.0, help="discovery time before timing [s]")
    ap.add_argument("--profile", default=None, help="Fast DDS XML profile (IPB_DDS_PROFILE) for both processes")
    ap.add_argument("--no-raw", action="store_true", help="subscriber builds the Python Image message")
    ap.add_argument("--executor", choices=("single", "events"), default="single",
                    help="subscriber's executor: rclpy SingleThreadedExecutor or rclpy.experimental.EventsExecutor")
    ap.add_argument("--raw-publish", action="store_true",
                    help="publish pre-serialised CDR bytes (stamp patched in) instead of an Image object")
    ap.add_argument("--encoding", choices=("bgr8", "yuv422_yuy2"), default="bgr8")
    ap.add_argument("--out", help=argparse.SUPPRESS)
    ap.add_argument("--json", help="write the numbers here")
    args = ap.parse_args()
    if args.role == "sub":
        apply_loopback_env()
        return run_subscriber(args.seconds, args.out, not args.no_raw, args.executor)
    if args.profile:
        os.environ["IPB_DDS_PROFILE"] = os.path.abspath(args.profile)
    domain = random.randint(100, 200)
    env = loopback_env(domain_id=domain)
    apply_loopback_env(domain_id=domain)
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "sub.json")
        cmd = [sys.executable, __file__, "--role", "sub", "--seconds", str(args.warmup + args.seconds + 3.0),
               "--out", out, "--executor", args.executor] + (["--no-raw"] if args.no_raw else [])
        sub = subprocess.Popen(cmd, env=env)
        try:
            time.sleep(1.0)  # let the subscriber import and create its reader
            sent = run_publisher(args.seconds, args.warmup, args.raw_publish, args.encoding)
            sub.wait(timeout=args.seconds + 60)
        finally:
            if sub.poll() is None:
                sub.kill()
        rows = json.load(open(out)) if os.path.exists(out) else []
    stamps = {round(s, 6) for s, _ in sent}
    rows = [r for r in rows if round(r[0], 6) in stamps]
    r = np.array(rows, float).reshape(-1, 7)
    result = {
        "profile": args.profile or "shipped loopback", "raw": not args.no_raw, "executor": args.executor, "raw_publish": args.raw_publish, "encoding": args.encoding,
        "publication_mode": os.environ.get("RMW_FASTRTPS_PUBLICATION_MODE", "rmw default"),
        "frames_sent": len(sent), "frames_received": len(rows),
        "stage_ms": {
            "publish": _percentiles([d for _, d in sent]),
            "dds": _percentiles(r[:, 2] - r[:, 1]),
            "stamp_to_source": _percentiles(r[:, 1] - r[:, 0]),
            "executor": _percentiles(r[:, 3] - r[:, 2]),
            "track": _percentiles(r[:, 4] - r[:, 3]),
            "publish_estimate": _percentiles(r[:, 5] - r[:, 4]),
            "total": _percentiles(r[:, 5] - r[:, 0]),
        },
        "cpu_count": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2),
    }
    print(json.dumps(result, indent=2))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main() or 0)
