"""HIL: emulator (upgraded rig) -> pty -> bridge -> DDS -> LQR controller -> bridge -> pty.

The whole graph with the serial link in the loop and no hardware; the
emulated pendulum is held at 0.05 rad from upright until the first voltage
arrives (processes start seconds apart), then it must stay up.  The three run
real-time, as on a bench PC (docs/control.md), so the loop holds beside other work.
"""
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import spin_until

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONTROLLER = "from ipb_control.nodes.controller_node import main; main()"


def test_lqr_keeps_the_upgraded_rig_upright_through_the_serial_link(tmp_path, ros_env, ros_node):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    from ipb_msgs import contract, qos

    link = str(tmp_path / "daq")
    logs = {name: open(tmp_path / f"{name}.log", "w") for name in ("emulator", "bridge", "controller")}
    states, volts = [], []
    ros_node.create_subscription(JointState, contract.JOINT_STATES,
                                 lambda m: states.append((time.monotonic(), *m.position)), qos.SENSOR)
    ros_node.create_subscription(Float64, contract.MOTOR_VOLTAGE,
                                 lambda m: volts.append(time.monotonic()), qos.COMMAND)
    procs = [subprocess.Popen([sys.executable, "-m", "ipb_sim.daq_emulator_main", "--link", link,
                               "--rig", "upgraded", "--initial-state", "0", str(math.pi - 0.05), "0", "0",
                               "--hold-until-command", "--duration", "120", "--realtime-priority", "30"],
                              env=ros_env, stdout=logs["emulator"], stderr=subprocess.STDOUT)]
    try:
        end = time.monotonic() + 20
        while not os.path.islink(link) and time.monotonic() < end:
            time.sleep(0.05)
        procs.append(subprocess.Popen([sys.executable, "-m", "ipb_daq.nodes.bridge_node", "--ros-args",
                                       "-p", f"port:={link}", "-p", "rig:=upgraded", "-p", "realtime_priority:=20"],
                                      env=ros_env, stdout=logs["bridge"], stderr=subprocess.STDOUT))
        procs.append(subprocess.Popen([sys.executable, "-c", CONTROLLER, "--ros-args",
                                       "-p", "rig:=upgraded", "-p", "controller:=lqr", "-p", "realtime_priority:=20"],
                                      env=ros_env, stdout=logs["controller"], stderr=subprocess.STDOUT))
        assert spin_until(ros_node, lambda: len(volts) > 100, timeout=60.0), "no voltages"
        t_on = volts[0]
        spin_until(ros_node, lambda: False, timeout=10.0)
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
        for p in reversed(procs):
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                p.kill()
        for f in logs.values():
            f.close()
    a = np.array(states)
    late = a[a[:, 0] > t_on + 6.0]
    assert len(late) > 1000
    assert np.max(np.abs(late[:, 2] - math.pi)) < 0.1, "pendulum fell"
    assert np.max(np.abs(late[:, 1])) < 0.3, "cart ran away"
