"""Two controllers on one bench: the plant and the DAQ bridge brake and name both, then recover."""
import os
import signal
import time

import numpy as np
import pytest

from conftest import spin_until
from ipb_bringup.graph import Graph, NodeSpec

pytestmark = pytest.mark.ros

STEP = NodeSpec("ipb_control", "controller", {
    "rig": "thesis", "controller": "profile", "profile.kind": "step", "profile.amplitude": 6.0,
    "deviation_cutoff_deg": 360.0})


def wait_for_log(path, text, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if path.exists() and text in path.read_text():
            return True
        time.sleep(0.1)
    return False


def test_plant_brakes_while_two_controllers_publish_and_obeys_the_one_left(tmp_path, ros_node):
    from sensor_msgs.msg import JointState
    from ipb_msgs import contract, qos

    xs = []
    ros_node.create_subscription(JointState, contract.SIM_TRUE_JOINT_STATES,
                                 lambda m: xs.append(m.position[0]), qos.SENSOR)
    plant = NodeSpec("ipb_sim", "plant", {"rig": "thesis", "initial_state": [0.0, 0.5, 0.0, 0.0]})
    log = tmp_path / "logs"
    graph = Graph([plant, STEP], log_dir=str(log)).start()
    second = Graph([STEP], log_dir=str(tmp_path / "second")).start()
    try:
        assert wait_for_log(log / "plant.log", "2 publishers on /ipb/motor/voltage (/ipb_controller x2)", 60), \
            (log / "plant.log").read_text()
        assert "braking until only one commander is left" in (log / "plant.log").read_text()
        n = len(xs)
        assert spin_until(ros_node, lambda: len(xs) > n + 500, timeout=30.0)  # 1 s of plant time
        braked = np.ptp(xs[n:n + 500])
        os.killpg(second.procs[0][1].pid, signal.SIGINT)
        assert wait_for_log(log / "plant.log", "one commander again on /ipb/motor/voltage (/ipb_controller)", 30)
        n = len(xs)
        assert spin_until(ros_node, lambda: len(xs) > n + 500, timeout=30.0)
        driven = xs[n + 499] - xs[n]
    finally:
        second.stop()
        graph.stop()
    assert driven > 1e-3               # +6 V from the one controller moves the cart to +x again
    assert braked < 0.1 * driven       # while two published, 0 V: the cart stood (pendulum reaction only)


def test_bridge_brakes_and_its_diagnostics_name_both_controllers(tmp_path, ros_env, ros_node):
    from diagnostic_msgs.msg import DiagnosticArray

    link = str(tmp_path / "daq")
    emulator = NodeSpec("ipb_daq", "emulator", {"link": link, "rig": "thesis"})
    bridge = NodeSpec("ipb_daq", "bridge", {"port": link, "rig": "thesis", "reconnect_period": 0.2})
    diags = []
    ros_node.create_subscription(DiagnosticArray, "/ipb/daq/diagnostics",
                                 lambda m: diags.append((m.status[0].level, m.status[0].message)), 10)
    log = tmp_path / "logs"
    with Graph([emulator, bridge, STEP, STEP], log_dir=str(log)):
        found = spin_until(ros_node, lambda: any("2 commanders" in d[1] for d in diags), timeout=60.0)
    assert found, diags[-3:]
    level, text = next(d for d in diags if "2 commanders" in d[1])
    assert level == b"\x02" and text == "2 commanders on /ipb/motor/voltage: /ipb_controller x2: braked"
    assert "2 publishers on /ipb/motor/voltage (/ipb_controller x2)" in (log / "bridge.log").read_text()
