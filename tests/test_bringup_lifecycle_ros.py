"""No node outlives ``ipb bringup``'s launcher, however it ends (issue 21).

Runs the scenarios of benchmarks/launcher_kills.py once each: SIGKILL of
the launcher (nothing of the graph left 1 s later), SIGTERM to the launcher
alone, SIGINT to its process group then SIGTERM 2 s later, and the output folder removed mid-run then
SIGINT (nothing left 6 s later: the 4.5 s stop budget and a margin).  On
``hil`` the emulator must have seen the motor braked (the bridge's BRAKE, or
the firmware watchdog's when the bridge was reaped before it could send one;
how often which: benchmarks/launcher_kills.py).  The waits are polls
bounded by those deadlines (the issue's targets), not sleeps.
"""
import importlib.util
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

_SPEC = importlib.util.spec_from_file_location(
    "launcher_kills", Path(__file__).resolve().parents[1] / "benchmarks" / "launcher_kills.py")
kills = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(kills)

slow = pytest.mark.slow
CASES = [("sim", "sigkill"), ("hil", "sigkill"), pytest.param("sim-view", "sigkill", marks=slow),
         ("sim", "sigterm"), pytest.param("hil", "sigterm", marks=slow),
         ("sim", "int-term"), pytest.param("hil", "int-term", marks=slow),
         pytest.param("sim-view", "int-term", marks=slow),
         ("sim", "rm-output"), pytest.param("hil", "rm-output", marks=slow)]
LAUNCHER_EXIT = {"sigkill": -9, "sigterm": 130, "int-term": 130, "rm-output": 130}


@pytest.mark.parametrize("mode, scenario", CASES)
def test_no_node_outlives_the_launcher(mode, scenario, tmp_path, ros_env):
    r = kills.run_once(mode, scenario, tmp_path, ros_env)
    assert r["started"], r["stderr"]
    assert {"recorder", "controller"} <= set(r["nodes"])
    assert r["left"] == [], f"left after {r['seconds']:.2f} s: {r['left']}"
    assert not r["traceback"], r["stderr"]
    assert r["launcher_exit"] == LAUNCHER_EXIT[scenario], r["stderr"]
    if scenario == "rm-output":
        assert "no bag written" in r["stderr"]
    if mode == "hil" and scenario != "rm-output":  # (its stats went with the folder)
        # braked by the bridge's BRAKE or, if the bridge was reaped first, by the firmware watchdog
        assert r["motor_braked"], "the emulator's motor driver was not braked at its exit"
