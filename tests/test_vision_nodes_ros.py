"""The camera and tracker nodes over loopback DDS: estimates, injected lag, diagnostics."""
import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import spin_until

pytestmark = pytest.mark.ros

LAG = 0.05


def truth(t):
    w = 2 * math.pi * 0.8
    return [0.2 * math.sin(0.7 * t), 0.9 * math.sin(w * t), 0.14 * math.cos(0.7 * t), 0.9 * w * math.cos(w * t)]


def _start(env, *cmd):
    return subprocess.Popen([sys.executable, "-m", *cmd], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)


def _stop(procs):
    for p in procs:
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


@pytest.mark.parametrize("encoding", ["bgr8", "yuv422_yuy2"])
def test_camera_to_tracker_estimates_with_injected_lag(ros_node, ros_env, encoding):
    from sensor_msgs.msg import Image, JointState
    from std_msgs.msg import Float64

    from ipb_msgs import contract, qos
    from ipb_msgs.convert import joint_state_to_arrays, make_joint_state

    pub = ros_node.create_publisher(JointState, contract.SIM_TRUE_JOINT_STATES, qos.SENSOR)
    vision, latency = [], []
    ros_node.create_subscription(JointState, contract.VISION_JOINT_STATES,
                                 lambda m: vision.append(joint_state_to_arrays(m)[:2]), qos.SENSOR)
    ros_node.create_subscription(Float64, "/ipb/vision/latency", lambda m: latency.append(m.data), qos.SENSOR)
    overlays = []
    ros_node.create_subscription(Image, "/ipb/vision/overlay", lambda m: overlays.append(m.width), qos.SENSOR)
    clock = {"t": 0.0}

    def tick():  # simulated time advancing 5 ms per call, as a plant would stamp it
        clock["t"] += 0.005
        st = truth(clock["t"])
        pub.publish(make_joint_state(clock["t"], st[:2], st[2:]))
    ros_node.create_timer(0.005, tick)
    procs = [_start(ros_env, "ipb_sim.camera.camera_node", "--ros-args", "-p", f"lag:={LAG}",
                    "-p", f"encoding:={encoding}"),
             _start(ros_env, "ipb_vision.nodes.tracker_node", "--ros-args", "-p", "overlay_every:=10")]
    try:
        ok = spin_until(ros_node, lambda: len(vision) >= 40 and overlays, timeout=60.0)
    finally:
        _stop(procs)
    assert ok, f"{len(vision)} estimates; stderr: {[p.stderr.read()[-500:] for p in procs]}"
    t = np.array([v[0] for v in vision])
    est = np.array([v[1] for v in vision])
    # Stamps are capture times on the 60 fps grid of the plant's clock.
    assert np.all(np.abs(t * 60.0 - np.round(t * 60.0)) < 1e-6)
    shown = np.array([truth(ti - LAG)[1] for ti in t])
    stamped = np.array([truth(ti)[1] for ti in t])
    assert np.degrees(np.abs(est[:, 1] - shown)).mean() < 0.3
    assert np.degrees(np.abs(est[:, 1] - stamped)).mean() > 3.0  # the lag really is in the images
    assert latency and all(v > 0 for v in latency)
    assert overlays[0] == 1280


def test_tracker_reports_bad_and_empty_frames(ros_node, ros_env):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import Image, JointState

    from ipb_msgs import contract, qos
    from ipb_sim.camera.image_msg import frame_to_image

    pub = ros_node.create_publisher(Image, "/ipb/camera/image_raw", qos.SENSOR)
    diags, vision = [], []
    ros_node.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: diags.extend((s.level, s.message) for s in m.status), 10)
    ros_node.create_subscription(JointState, contract.VISION_JOINT_STATES, vision.append, qos.SENSOR)
    blank = frame_to_image(np.zeros((720, 1280, 3), np.uint8), 1.0)
    mono = frame_to_image(np.zeros((720, 1280, 3), np.uint8), 1.0)
    mono.encoding = "mono8"
    count = {"n": 0}

    def send():
        count["n"] += 1
        pub.publish(blank if count["n"] % 2 else mono)
    ros_node.create_timer(0.1, send)
    proc = _start(ros_env, "ipb_vision.nodes.tracker_node")
    try:
        seen = lambda: {m.split(":")[0] for _, m in diags} >= {"marker lost", "bad frame"}  # noqa: E731
        ok = spin_until(ros_node, seen, timeout=40.0)
    finally:
        _stop([proc])
    assert ok, diags[:5]
    levels = {m.split(":")[0]: lvl for lvl, m in diags}
    assert levels["bad frame"] == b"\x02" and levels["marker lost"] == b"\x01"
    assert vision == []


def test_tracker_tracks_a_video_file_in_process(tmp_path, ros_node, ros_env):
    """source:=<file>: the node's capture thread plays the file at its frame rate (looped) and
    publishes estimates stamped with each frame's time; no image goes over DDS."""
    import cv2
    from sensor_msgs.msg import JointState

    from ipb_msgs import contract, qos
    from ipb_msgs.convert import joint_state_to_arrays
    from ipb_sim.camera import model, render

    angles = 0.3 + 0.1 * np.arange(12)  # one distinct angle per frame identifies the frame
    cam = render.BenchRenderer(model.load_setup(), seed=3)
    clip = str(tmp_path / "clip.avi")
    writer = cv2.VideoWriter(clip, cv2.VideoWriter_fourcc(*"MJPG"), 60.0, (1280, 720))
    writer.set(cv2.VIDEOWRITER_PROP_QUALITY, 95)
    for a in angles:
        writer.write(cam.render([0.1, a, 0.0, 0.0], t=0.0)[0])
    writer.release()
    vision = []
    ros_node.create_subscription(JointState, contract.VISION_JOINT_STATES,
                                 lambda m: vision.append(joint_state_to_arrays(m)[:2]), qos.SENSOR)
    proc = _start(ros_env, "ipb_vision.nodes.tracker_node", "--ros-args", "-p", f"source:={clip}",
                  "-p", "loop:=true")
    try:
        ok = spin_until(ros_node, lambda: len(vision) >= 30, timeout=60.0)
    finally:
        _stop([proc])
    assert ok, f"{len(vision)} estimates; stderr: {proc.stderr.read()[-500:]}"
    t = np.array([v[0] for v in vision])
    theta = np.array([v[1][1] for v in vision])
    err = np.abs(theta[:, None] - angles[None, :]).min(axis=1)
    assert np.degrees(err).max() < 0.5
    assert np.all(np.abs(np.diff(t) * 60.0 - np.round(np.diff(t) * 60.0)) < 0.06)  # on the 60 fps grid
    assert np.all(np.diff(t) > 0)
