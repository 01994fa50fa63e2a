"""Emulator + bridge through a pseudo-terminal, over loopback DDS: the serial link in the loop."""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import spin_until

pytestmark = pytest.mark.ros


def start_emulator(link, env, log, initial=("0", "0.3", "0", "0")):
    proc = subprocess.Popen([sys.executable, "-m", "ipb_sim.daq_emulator_main", "--link", link,
                             "--initial-state", *initial, "--duration", "60"],
                            env=env, stdout=log, stderr=subprocess.STDOUT)
    end = time.monotonic() + 20
    while not os.path.islink(link) and time.monotonic() < end and proc.poll() is None:
        time.sleep(0.05)
    assert os.path.islink(link), "emulator did not create its pty link"
    return proc


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    return proc.returncode


def test_bridge_publishes_emulated_bench_obeys_voltage_and_reconnects(tmp_path, ros_env, ros_node):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Float64
    from ipb_msgs import contract, qos

    link = str(tmp_path / "daq")
    emu_log = open(tmp_path / "emulator.log", "w")
    bridge_log = open(tmp_path / "bridge.log", "w")
    states, limits, diags = [], [], []
    ros_node.create_subscription(
        JointState, contract.JOINT_STATES,
        lambda m: states.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, time.time(),
                                 list(m.name), m.position[0], m.position[1])), qos.SENSOR)
    ros_node.create_subscription(Bool, contract.LIMIT_LEFT, lambda m: limits.append(m.data), qos.LATCHED)
    ros_node.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: diags.extend({kv.key: kv.value for kv in s.values} for s in m.status
                               if s.name == "/ipb/daq_bridge: serial link"), 10)
    pub = ros_node.create_publisher(Float64, contract.MOTOR_VOLTAGE, qos.COMMAND)

    emu = start_emulator(link, ros_env, emu_log)
    bridge = subprocess.Popen([sys.executable, "-m", "ipb_daq.nodes.bridge_node", "--ros-args",
                               "-p", f"port:={link}", "-p", "reconnect_period:=0.2"],
                              env=ros_env, stdout=bridge_log, stderr=subprocess.STDOUT)
    try:
        assert spin_until(ros_node, lambda: len(states) > 1000, timeout=30.0), \
            f"{len(states)} joint states; bridge exited {bridge.poll()}"
        stamp, arrival, names, x0, th = states[-1]
        assert names == ["cart", "pendulum"]
        # stamped on the host clock (not the firmware's microseconds), never from the future;
        # how fresh is the machine's business (a loaded machine delays delivery, issue 11)
        assert stamp <= arrival + 0.005 and arrival - stamp < 30.0
        stamps = np.array([s[0] for s in states[-500:]])
        # in order, and never faster than the firmware's 1 kHz (slower when the emulated
        # firmware slips behind the wall clock on a loaded machine: 2.9 ms under stress-ng)
        assert np.all(np.diff(stamps) > 0) and np.median(np.diff(stamps)) >= 0.9e-3
        assert np.ptp([s[4] for s in states]) > 0.1              # the pendulum swings, in rad
        assert limits and limits[-1] is False

        # +6 V through the pty: the cart moves to +x (kept up until it has moved 3 mm, at most
        # 10 s: on a loaded machine the emulated firmware may run slower than real time)
        assert spin_until(ros_node, lambda: pub.get_subscription_count() > 0, timeout=10.0)
        x0 = states[-1][3]
        end = time.monotonic() + 10.0
        while time.monotonic() < end and states[-1][3] <= x0 + 3e-3:
            pub.publish(Float64(data=6.0))
            spin_until(ros_node, lambda: False, timeout=0.01)
        assert states[-1][3] > x0 + 3e-3

        # commands stopped: the bridge goes stale and the firmware watchdog brakes
        assert spin_until(ros_node, lambda: diags and diags[-1].get("commands_stale") == "True"
                          and "watchdog" in diags[-1].get("flags", ""), timeout=20.0), diags[-1:]
        d = diags[-1]
        assert int(d["parser_bad_crc"]) == 0
        # a loaded CI machine may stall the emulator past its catch-up burst: a few gaps at most
        assert int(d["parser_frames_lost"]) < 0.05 * int(d["parser_frames_ok"])

        # unplug: the emulator goes away, comes back on the same path, samples resume
        stop(emu)
        time.sleep(0.5)
        n = len(states)
        emu = start_emulator(link, ros_env, emu_log)
        assert spin_until(ros_node, lambda: len(states) > n + 500, timeout=20.0)
    finally:
        stop(emu)
        stop(bridge)
        emu_log.close()
        bridge_log.close()
    text = (tmp_path / "bridge.log").read_text()
    assert "lost" in text and text.count("DAQ connected") >= 2, text
