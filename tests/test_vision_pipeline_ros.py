"""Plant -> synthetic camera (injected lag) -> tracker -> recorder -> ``ipb compare`` finds the lag."""
import argparse
import json
import subprocess
import sys
import time

import pytest

from ipb_vision import cli_compare

pytestmark = [pytest.mark.ros, pytest.mark.slow]

LAG = 0.1  # [s]


def _start(env, *cmd):
    return subprocess.Popen([sys.executable, "-m", *cmd], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def _stop(procs):
    for p in procs:
        p.send_signal(2)  # SIGINT: the recorder finishes the bag
    for p in procs:
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def test_compare_recovers_the_camera_lag_from_a_recorded_run(tmp_path, ros_env):
    out = tmp_path / "run.mcap"
    others = [_start(ros_env, "ipb_bringup.nodes.recorder_node", "--ros-args", "-p", f"output:={out}",
                     "-p", "prefixes:=['/ipb/joint_states', '/ipb/vision/']"),
              _start(ros_env, "ipb_vision.nodes.tracker_node"),
              _start(ros_env, "ipb_sim.camera.camera_node", "--ros-args", "-p", f"lag:={LAG}")]
    time.sleep(3.0)  # discovery before the swing starts
    plant = _start(ros_env, "ipb_sim.nodes.plant_node", "--ros-args", "-p", "initial_state:=[0.0, 2.0, 0.0, 0.0]")
    time.sleep(10.0)
    _stop([plant, *others[1:]])
    _stop(others[:1])
    parser = argparse.ArgumentParser()
    cli_compare.add_arguments(parser)
    summary_path = tmp_path / "s.json"
    assert cli_compare.main(parser.parse_args([str(out), "--json", str(summary_path)])) == 0
    summary = json.loads(summary_path.read_text())
    assert summary["counts"]["vision_samples"] > 40  # of 600 frames: a loaded 2-core machine drops many
    assert summary["lag_s"]["used"] == pytest.approx(LAG, abs=1.0 / 60.0)
    assert summary["angle_error_deg"]["compensated"]["p95"] < 0.8
