"""The viewer node over loopback DDS: started before or after the publishers, a client reads it."""
import json
import math
import subprocess
import sys

import pytest

from chromium_cdp import free_port
from conftest import spin_until
from viewer_client import FoxgloveClient

pytestmark = pytest.mark.ros


def _start_viewer(env, port, http_port):
    return subprocess.Popen([sys.executable, "-m", "ipb_bringup.cli", "run", "ipb_bringup", "viewer", "--ros-args",
                             "-p", f"port:={port}", "-p", f"http_port:={http_port}"],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def _stop(proc):
    proc.terminate()
    try:
        return proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait(timeout=5)


def _connect(port, proc):
    import time

    deadline = time.monotonic() + 40
    while time.monotonic() < deadline:
        try:
            return FoxgloveClient(f"ws://127.0.0.1:{port}")
        except OSError:
            assert proc.poll() is None, proc.stderr.read()[-2000:]
            time.sleep(0.3)
    raise AssertionError("viewer did not open its WebSocket")


@pytest.mark.parametrize("viewer_first", [True, False])
def test_viewer_serves_the_graph_topics(ros_node, ros_env, viewer_first):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Float64, String

    from ipb_bringup.viewer import feed
    from ipb_msgs import contract, qos
    from ipb_msgs.convert import make_joint_state

    port, http_port = free_port(), free_port()
    proc = _start_viewer(ros_env, port, http_port) if viewer_first else None
    js = ros_node.create_publisher(JointState, contract.JOINT_STATES, qos.SENSOR)
    volts = ros_node.create_publisher(Float64, contract.MOTOR_VOLTAGE, qos.COMMAND)
    limit = ros_node.create_publisher(Bool, contract.LIMIT_LEFT, qos.LATCHED)
    status = ros_node.create_publisher(String, feed.CONTROL_STATUS, qos.LATCHED)
    limit.publish(Bool(data=True))  # published once, before the viewer may exist: latched
    status.publish(String(data=json.dumps({"controller": "lqr", "reason": "limit_left", "latched": True})))
    if proc is None:
        proc = _start_viewer(ros_env, port, http_port)
    try:
        client = _connect(port, proc)
        topics = [contract.JOINT_STATES, contract.MOTOR_VOLTAGE, contract.LIMIT_LEFT, feed.CONTROL_STATUS, feed.SCENE]
        assert client.pump(20, lambda: all(t in client.channels for t in topics))
        client.subscribe(topics)
        k = {"n": 0}

        def send():
            k["n"] += 1
            t = k["n"] / 100.0
            js.publish(make_joint_state(t, [0.2 * math.sin(t), math.pi]))
            volts.publish(Float64(data=0.5))

        ros_node.create_timer(0.01, send)

        def have_all():
            spin_until(ros_node, lambda: False, 0.05)
            client.pump(0.05)
            return all(client.messages.get(t) for t in topics)
        ok = spin_until(ros_node, have_all, 60.0)
        assert ok, {t: len(client.messages.get(t, [])) for t in topics}
        assert client.messages[contract.LIMIT_LEFT][-1][1] == {"pressed": True}
        assert "TRIP LATCHED" in client.messages[feed.CONTROL_STATUS][-1][1]["words"]
        scene = client.messages[feed.SCENE][-1][1]
        assert {e.id for e in scene.entities} >= {"track", "switches", "cart", "pendulum"}
        client.close()
        assert proc.poll() is None  # a client that left does not stop it
    finally:
        code = _stop(proc)
    assert code in (0, -15), proc.stderr.read()[-2000:]
