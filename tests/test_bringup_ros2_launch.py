"""``ros2 launch ipb_bringup sim.launch.py`` on a pip-only machine, as a ROS user runs it.

scripts/setup.sh installs ``ros2 launch`` and generates composition_interfaces'
Python half from ../shared/ros2 (scripts/prepare_ros2.py); the colcon
workspace is test_ros2_cli's ``ros2`` fixture.  With ../shared there, this
test runs (it skips only without the sources, and fails if setup did not
prepare launch_ros).  The launch runs 5 s after its recorder started, then
gets SIGINT on its process group (what Ctrl-C in a terminal sends: the
nodes get it from the terminal and again from ``ros2 launch``).
"""
import os
import re
import signal
import subprocess
import threading
import time

import pytest

from test_ros2_cli import ros2  # noqa: F401 - the colcon workspace fixture

pytestmark = pytest.mark.ros


def _sigterm_escalation(text):
    return re.search(r"sending signal 'SIG(TERM|KILL)'", text)


def test_launch_ros_is_importable_when_setup_prepared_it(ros2):  # noqa: F811
    res = subprocess.run(["python", "-c", "import launch_ros.actions, composition_interfaces.srv"], env=ros2,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr


def test_ros2_launch_sim_records_and_stops_cleanly_on_sigint(ros2, tmp_path):  # noqa: F811
    from ipb_msgs import bag

    record = tmp_path / "out" / "launch.mcap"  # out/ does not exist: the recorder makes it
    proc = subprocess.Popen(["ros2", "launch", "ipb_bringup", "sim.launch.py", f"record:={record}"], env=ros2,
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    try:
        end = time.monotonic() + 120
        while time.monotonic() < end and proc.poll() is None and not any("subscribers: starting" in x
                                                                         for x in list(lines)):
            time.sleep(0.1)
        assert proc.poll() is None and record.exists(), "the plant did not start:\n" + "".join(lines)
        time.sleep(5.0)  # the run's length, not a wait for a condition
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    reader.join(10)
    text = "".join(lines)
    assert "Traceback" not in text, text[-3000:]
    assert not _sigterm_escalation(text), "a node did not stop on SIGINT within launch's 5 s"
    assert not re.search(r"\bnan", text), text[-3000:]
    assert re.search(r"plant: \d+ samples", text)
    t, pos, _ = bag.read_joint_states(record)  # readable: the recorder closed it
    assert len(t) > 0 and pos.shape[1] == 2
