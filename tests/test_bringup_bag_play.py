"""`ipb bag play`: a recorded bag replayed into the graph, contents untouched."""
import subprocess
import sys

import pytest

from conftest import spin_until
from ipb_msgs import bag

pytestmark = pytest.mark.ros


def test_play_republishes_every_message(tmp_path, ros_env, ros_node):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    from ipb_msgs import qos

    path = tmp_path / "rec.mcap"
    with bag.BagWriter(path) as w:
        for k in range(300):
            w.write_joint_state("/ipb/joint_states", 50.0 + k * 0.002, [k * 1e-3, 0.5])
            if k % 10 == 0:
                w.write_float64("/ipb/motor/voltage", 50.0 + k * 0.002, float(k))
    got_js, got_v = [], []
    # sensor QoS as played, but a queue deep enough for the whole bag
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    deep_best_effort = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
    ros_node.create_subscription(JointState, "/ipb/joint_states",
                                 lambda m: got_js.append(m), deep_best_effort)
    ros_node.create_subscription(Float64, "/ipb/motor/voltage", lambda m: got_v.append(m.data),
                                 QoSProfile(depth=1000))
    proc = subprocess.Popen([sys.executable, "-m", "ipb_bringup.cli", "bag", "play", str(path),
                             "--rate", "2", "--wait-for-subscribers", "1"], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        spin_until(ros_node, lambda: proc.poll() is not None, timeout=60)
        spin_until(ros_node, lambda: len(got_js) >= 300, timeout=3)
    finally:
        proc.kill()
    out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert "played 330/330" in out
    # voltages are reliable: all of them; JointStates are best effort (sensor QoS, as
    # recorded), so a busy subscriber may miss one - but nothing is invented or reordered
    assert got_v == [float(k) for k in range(0, 300, 10)]
    assert len(got_js) >= 290
    stamps = [round((m.header.stamp.sec - 50) * 1000 + m.header.stamp.nanosec * 1e-6) for m in got_js]
    assert stamps == sorted(stamps) and set(stamps) <= set(range(0, 600, 2))
    assert all(m.position[0] == pytest.approx(s / 2 * 1e-3) for m, s in zip(got_js, stamps))


def test_play_errors(tmp_path, ros_env):
    from conftest import ipb_command
    proc = ipb_command("bag", "play", str(tmp_path / "missing.mcap"), env=ros_env)
    assert proc.returncode == 2 and proc.stderr.startswith("ipb bag play: error:")
