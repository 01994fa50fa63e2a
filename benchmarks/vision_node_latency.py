"""Benchmark: tracker node at 60 fps, capture stamp -> publish latency (and accuracy) over ROS.

``--mode camera`` (default): this process publishes pre-rendered synthetic
frames (a 300 deg/s swing, distortion, blur, noise) on /ipb/camera/image_raw
at 60 fps, each stamped with the wall time just before it is published (the
message already built), like a camera driver stamping at the end of readout.  The tracker node runs as a
subprocess; its /ipb/vision/latency is then image transport + decoding +
tracking + publishing, what the 5 ms target is about.

``--mode sim``: end to end with the synthetic camera node: this process
publishes an analytic swing on /ipb/sim/true_joint_states at 500 Hz, the
camera node renders it (stamp = the state's time), the tracker tracks it.
Latency then also includes rendering (~2-5 ms) and the state stream; with
``--lag`` the camera shows the state ``lag`` seconds old, and the error is
taken against the truth at ``stamp - lag``.

``--mode video``: the in-process path (a camera or file read by the tracker
node itself, no image over DDS).  A 1 s clip of a 377 deg/s swing is
rendered to an MJPG AVI (decoding costs about what a UVC driver's YUYV/MJPG
conversion does) and the tracker node plays it in real time on a loop
(``source:=clip.avi loop:=true``); each frame is stamped with the time it is
due, so latency is waiting for the capture thread + decoding + tracking +
publishing.  The clip's phase is unknown here, so the error is taken at the
clip offset that fits best.

All run on a private ROS domain with loopback DDS and stop after
``--seconds``.  Reports estimates/s, latency p50/p99/max and the share of
frames published within 5 ms, angle/cart error, and the same latency figures
for a thread that does nothing but wake on the 60 fps grid (the floor).
A 1280x720 bgr8 frame is 2.7 MB: larger than Fast DDS's default 512 KB
shared-memory segment, so it travels as UDP fragments unless the profile
sets a larger ``segment_size`` (try ``IPB_DDS_PROFILE=/path/profile.xml``).

    python benchmarks/vision_node_latency.py [--mode camera|sim|video] [--encoding bgr8|yuv422_yuy2]
        [--seconds 10] [--json out.json]
"""

import argparse
import json
import math
import os
import random
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

from ipb_msgs.dds import apply_loopback_env, loopback_env

AMPLITUDE = math.radians(60.0)
OMEGA = 2.0 * math.pi * 0.8  # peak rate 60 deg * 5.03 rad/s = 302 deg/s
FPS = 60.0


def truth(t):
    """Analytic bench motion: ``[x, theta, x_dot, theta_dot]`` at ``t`` [s]."""
    return [0.3 * math.sin(0.5 * t), AMPLITUDE * math.sin(OMEGA * t),
            0.15 * math.cos(0.5 * t), AMPLITUDE * OMEGA * math.cos(OMEGA * t)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("camera", "sim", "video"), default="camera")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--json", help="write the numbers here")
    ap.add_argument("--lag", type=float, default=0.0, help="sim mode: the camera node's injected lag [s]")
    ap.add_argument("--encoding", choices=("bgr8", "yuv422_yuy2"), default="bgr8",
                    help="camera and sim modes: image encoding on the topic (YUYV: 1.8 MB instead of 2.7 MB)")
    args = ap.parse_args()
    domain = random.randint(100, 200)
    env = loopback_env(domain_id=domain)
    env["PYTHONUNBUFFERED"] = "1"
    cmds = [["ipb_vision.nodes.tracker_node"]]
    tmp = tempfile.TemporaryDirectory()
    if args.mode == "video":
        clip = os.path.join(tmp.name, "clip.avi")
        _write_clip(clip)
        cmds = [["ipb_vision.nodes.tracker_node", "--ros-args", "-p", f"source:={clip}", "-p", "loop:=true"]]
    if args.mode == "sim":
        cmds.append(["ipb_sim.camera.camera_node", "--ros-args", "-p", f"lag:={args.lag}",
                     "-p", f"encoding:={args.encoding}"])
    procs = [subprocess.Popen([sys.executable, "-m", *cmd], env=env) for cmd in cmds]
    try:
        result = _measure(domain, args.seconds, args.mode, args.lag, args.encoding)
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
        tmp.cleanup()
    result.update(mode=args.mode, encoding=args.encoding if args.mode != "video" else "bgr8 (MJPG file)", cpu_count=os.cpu_count(), load_average_1min=os.getloadavg()[0])
    print(json.dumps(result, indent=2))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)


def clip_truth(t):
    """The looped clip's motion (period 1 s): ``[x, theta, x_dot, theta_dot]`` at ``t`` [s]."""
    w = 2.0 * math.pi
    return [0.2 * math.sin(w * t), AMPLITUDE * math.sin(w * t),
            0.2 * w * math.cos(w * t), AMPLITUDE * w * math.cos(w * t)]


def _write_clip(path):
    """One period of :func:`clip_truth` at 60 fps as an MJPG AVI (quality 95)."""
    import cv2

    from ipb_sim.camera import model, render

    cam = render.BenchRenderer(model.load_setup(), seed=5)
    writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*"MJPG"), FPS, (1280, 720))
    writer.set(cv2.VIDEOWRITER_PROP_QUALITY, 95)
    for k in range(int(FPS)):
        writer.write(cam.render(clip_truth(k / FPS), t=k / FPS)[0])
    writer.release()


def _best_phase_truth(t):
    """Truth of the looped clip at stamps ``t`` [s], at the clip offset (frame) that fits best."""
    k = np.round((t - t[0]) * FPS).astype(int)
    return lambda j: np.array([clip_truth(((ki + j) % int(FPS)) / FPS)[:2] for ki in k])


class _SchedulingFloor(threading.Thread):
    """How late a thread that does nothing wakes on a 60 fps grid, during the measurement.

    The latency of any pipeline on this machine includes such waits; their
    percentiles are the floor under the tracker's numbers (on a loaded VM,
    vCPU stalls of tens of ms dominate the tail).
    """

    def __init__(self, seconds):
        super().__init__(daemon=True)
        self.seconds, self.late = seconds, []
        self.start()

    def run(self):
        t0 = time.time()
        for k in range(1, int(self.seconds * FPS)):
            wait = t0 + k / FPS - time.time()
            if wait > 0:
                time.sleep(wait)
            self.late.append(time.time() - (t0 + k / FPS))

    def summary(self):
        late = np.array(self.late) * 1e3
        return {"p50": float(np.percentile(late, 50)), "p99": float(np.percentile(late, 99)),
                "max": float(late.max()), "share_within_5ms": float(np.mean(late <= 5.0))}


def _prerender(n):
    """``n`` frames of the swing at 60 fps and their states."""
    from ipb_sim.camera import model, render

    cam = render.BenchRenderer(model.load_setup(), seed=5)
    states = [truth(k / FPS) for k in range(n)]
    return [cam.render(st, t=k / FPS)[0] for k, st in enumerate(states)], states


def _measure(domain, seconds, mode, lag, encoding):
    apply_loopback_env(domain_id=domain)
    import rclpy
    from sensor_msgs.msg import Image, JointState
    from std_msgs.msg import Float64

    from ipb_msgs import contract, qos
    from ipb_msgs.convert import joint_state_to_arrays, make_joint_state
    from ipb_msgs.units import seconds_to_stamp
    from ipb_sim.camera.image_msg import bgr_to_yuyv, frame_to_image

    rclpy.init()
    node = rclpy.create_node("vision_latency_bench")
    vision, latency = [], []
    node.create_subscription(JointState, contract.VISION_JOINT_STATES,
                             lambda m: vision.append(joint_state_to_arrays(m)[:2]), qos.SENSOR)
    node.create_subscription(Float64, "/ipb/vision/latency", lambda m: latency.append(m.data), qos.SENSOR)
    t0 = time.time()
    shown = {}  # capture stamp -> true state (camera mode)
    if mode == "camera":
        frames, states = _prerender(120)
        if encoding != "bgr8":
            frames = [bgr_to_yuyv(f) for f in frames]
        pub = node.create_publisher(Image, "/ipb/camera/image_raw", qos.SENSOR)
        count = [0]

        def publish_frame():
            k = count[0] % len(frames)
            msg = frame_to_image(frames[k], 0.0, encoding=encoding)
            # Stamped when the frame is in memory and about to be sent, as a driver stamps at readout.
            msg.header.stamp.sec, msg.header.stamp.nanosec = seconds_to_stamp(time.time())
            shown[msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9] = states[k]
            pub.publish(msg)
            count[0] += 1
        node.create_timer(1.0 / FPS, publish_frame)
    elif mode == "sim":
        pub = node.create_publisher(JointState, contract.SIM_TRUE_JOINT_STATES, qos.SENSOR)

        def publish_state():
            now = time.time()
            st = truth(now - t0)
            pub.publish(make_joint_state(now, st[:2], st[2:]))
        node.create_timer(0.002, publish_state)
    deadline = time.time() + 30.0  # discovery and first frames, bounded
    while not latency and time.time() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    vision.clear(), latency.clear()
    floor = _SchedulingFloor(seconds)
    start = time.time()
    while time.time() - start < seconds:
        rclpy.spin_once(node, timeout_sec=0.05)
    floor.join()
    published = count[0] if mode == "camera" else None
    node.destroy_node()
    rclpy.shutdown()
    if not latency:
        return {"error": "no vision estimates arrived"}
    lat = np.array(latency) * 1e3
    t = np.array([v[0] for v in vision])
    est = np.array([v[1] for v in vision])
    if mode == "camera":
        true = np.array([shown.get(round(ti, 9), [np.nan] * 4)[:2] for ti in t])
    elif mode == "video":
        at = _best_phase_truth(t)
        true = min((at(j) for j in range(int(FPS))), key=lambda tr: np.abs(est[:, 1] - tr[:, 1]).mean())
    else:
        true = np.array([truth(ti - t0 - lag)[:2] for ti in t])
    err_deg = np.degrees(np.abs(est[:, 1] - true[:, 1]))
    out = {
        "seconds": seconds, "estimates": len(t), "estimates_per_s": len(t) / seconds,
        "latency_ms": {"p50": float(np.percentile(lat, 50)), "p99": float(np.percentile(lat, 99)),
                       "max": float(lat.max()), "share_within_5ms": float(np.mean(lat <= 5.0))},
        "angle_error_deg": {"mean": float(np.nanmean(err_deg)), "p95": float(np.nanpercentile(err_deg, 95))},
        "cart_error_mm": {"mean": float(1e3 * np.nanmean(np.abs(est[:, 0] - true[:, 0])))},
        "scheduling_floor_ms": floor.summary(),
    }
    if published is not None:
        out["frames_published_total"] = published
    return out


if __name__ == "__main__":
    main()
