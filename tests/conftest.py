"""Shared fixtures: loopback DDS for every ROS process a test starts.

The test session gets its own ``ROS_DOMAIN_ID`` (from its PID, in 101..215,
clear of the default 0) and the project's Fast DDS profile, applied to this
process before any test imports rclpy and passed to every child process.
"""
import os
import socket
from pathlib import Path
import subprocess
import sys
import time

import pytest

from ipb_msgs.dds import apply_loopback_env

SESSION_DOMAIN_ID = 101 + os.getpid() % 115
#: ``ipb bringup hil`` as on a bench PC (docs/control.md, real-time priority): the emulated firmware,
#: the DAQ bridge and the controller under SCHED_FIFO, so a balancing run holds beside other work
HIL_REALTIME = ("--param", "emulator:realtime_priority=30", "--param", "bridge:realtime_priority=20",
                "--param", "controller:realtime_priority=20")
apply_loopback_env(SESSION_DOMAIN_ID)


@pytest.fixture(scope="session")
def ros_env():
    """Environment for child processes that create ROS nodes."""
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.fixture
def ros_node():
    """An rclpy node in this process (rclpy initialised for the test, shut down after)."""
    import rclpy

    rclpy.init()
    node = rclpy.create_node(f"ipb_test_{os.getpid()}")
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def spin_until(node, predicate, timeout):
    """Spin ``node`` until ``predicate()`` is true or ``timeout`` [s] passes; returns the predicate."""
    import rclpy

    end = time.monotonic() + timeout
    while True:
        # one evaluation decides: a second call could differ (a ``ros2`` listing that flickers)
        result = predicate()
        if result or time.monotonic() >= end:
            return result
        rclpy.spin_once(node, timeout_sec=0.05)


def ipb_command(*args, env=None, timeout=120, check=False):
    """Run the ``ipb`` CLI in a subprocess (``python -m ipb_bringup.cli``)."""
    proc = subprocess.run([sys.executable, "-m", "ipb_bringup.cli", *args], env=env,
                          capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        raise AssertionError(f"ipb {' '.join(args)} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def non_loopback_sockets(pids):
    """``[(pid, family, address)]`` of inet sockets of ``pids`` bound or sending off loopback."""
    import psutil

    bad = []
    for pid in pids:
        try:
            conns = psutil.Process(pid).net_connections(kind="inet")
        except psutil.NoSuchProcess:
            continue
        for c in conns:
            for addr in (c.laddr, c.raddr):
                if not addr:
                    continue
                ip = addr.ip
                loop = ip.startswith("127.") or ip == "::1"
                if not loop:
                    bad.append((pid, socket.AddressFamily(c.family).name, f"{ip}:{addr.port}"))
    return bad


#: The real MultiArm free-swing recording (in ../shared next to the repository; tests skip without it).
REAL_MULTIARM = Path(__file__).resolve().parents[2] / "shared/data/real/multiarm-single-pendulum"


def import_real_multiarm(out):
    """Import the MultiArm recording to the bag ``out`` as the README shows; returns the message count."""
    from ipb_sim import importers

    table = importers.read_table(REAL_MULTIARM / "SinglePendulumDataForParameterEstimation.mat")
    rec = importers.build_recording(table, importers.ColumnSpec(
        time="Time_id+Time_vad", theta="Y_id[0]+Y_vad[0]", theta_dot="Y_id[1]+Y_vad[1]",
        theta_zero="upright", x="0", voltage="0"))
    return importers.write_bag(out, rec)


def install_entry_point(tmp_path, monkeypatch, group, line, dist_name="ep_demo"):
    """Make ``line`` (``name = module:attr``) an installed entry point of ``group`` for one test."""
    dist = tmp_path / f"{dist_name}-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {dist_name.replace('_', '-')}\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(f"[{group}]\n{line}\n")
    monkeypatch.syspath_prepend(str(tmp_path))
