"""``ipb simulate --closed-loop``: a recording's own law against a model, from the command line."""
import json

import numpy as np
import pytest

from conftest import ipb_command
from ipb_control.closed_loop import run_closed_loop
from ipb_control.excitation import Excitation
from ipb_control.replay import recording_from_run
from ipb_msgs import bag
from ipb_sim.loop_recording import save_loop_recording
from ipb_msgs.rig import load_rig


@pytest.fixture(scope="module")
def run():
    ex = Excitation(levels=[0.04, -0.04], hold=0.5, dither=1.0, seed=1)
    return run_closed_loop(load_rig("upgraded"), "lqr", {}, theta0_deg=2.0, duration=1.5, excitation=ex,
                           stop_on_trip=False)


@pytest.fixture(scope="module")
def recorded(run, tmp_path_factory):
    path = tmp_path_factory.mktemp("cl") / "rec.mcap"
    save_loop_recording(recording_from_run(run), path)
    return path


@pytest.fixture(scope="module")
def no_law(run, tmp_path_factory):
    rec = recording_from_run(run)
    rec.statuses = [(0.0, json.dumps({"controller": "lqr", "reason": "ok", "latched": None, "error": ""}))]
    path = tmp_path_factory.mktemp("cl") / "nolaw.mcap"
    save_loop_recording(rec, path)
    return path


def test_closed_loop_simulation_reproduces_the_recording(recorded, run, tmp_path):
    out = tmp_path / "sim.mcap"
    proc = ipb_command("simulate", "--closed-loop", str(recorded), "--rig", "upgraded", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "(recorded); command 0 sample(s) after its state, law vs recorded commands 0 V RMS" in proc.stdout
    t, pos, _ = bag.read_joint_states(out)
    np.testing.assert_allclose(t, run.t, atol=1e-9)
    np.testing.assert_allclose(pos, run.measured, atol=1e-9)
    _, u = bag.read_float64(out)
    np.testing.assert_allclose(u, run.u, atol=1e-6)


def test_no_law_info_is_one_clear_line(no_law, tmp_path):
    proc = ipb_command("simulate", "--closed-loop", str(no_law), "--rig", "upgraded",
                       "--out", str(tmp_path / "x.mcap"))
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ipb simulate: error: nolaw.mcap has no law record")
    assert "--controller NAME" in lines[0] and not (tmp_path / "x.mcap").exists()


def test_law_on_the_command_line(no_law, tmp_path):
    out = tmp_path / "sim.mcap"
    proc = ipb_command("simulate", "--closed-loop", str(no_law), "--rig", "upgraded", "--controller", "lqr",
                       "--law-param", "K=[-60, 338.4, -75.1, 52.36]", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "(command line)" in proc.stdout and "K = [-60, 338.4, -75.1, 52.36]" in proc.stdout
    _, pos, _ = bag.read_joint_states(out)
    assert np.all(np.abs(np.unwrap(pos[:, 1]) - np.pi) < np.radians(5))   # it balances


@pytest.mark.parametrize("args, message", [
    (["--controller", "nosuchlaw"], "unknown controller 'nosuchlaw'"),
    (["--controller", "lqr", "--law-param", "gain"], "use KEY=VALUE"),
    (["--controller", "lqr", "--law-param", "bogus=1"], "unknown parameter 'bogus'"),
    (["--law-param", "K=1"], "--law-param needs --controller"),
])
def test_bad_law_arguments(no_law, tmp_path, args, message):
    proc = ipb_command("simulate", "--closed-loop", str(no_law), "--rig", "upgraded", *args,
                       "--out", str(tmp_path / "x.mcap"))
    assert proc.returncode == 2 and message in proc.stderr and len(proc.stderr.strip().splitlines()) == 1


def test_input_and_closed_loop_exclude_each_other(recorded, tmp_path):
    proc = ipb_command("simulate", "--closed-loop", str(recorded), "--input", str(recorded),
                       "--out", str(tmp_path / "x.mcap"))
    assert proc.returncode == 2 and "exactly one of --input" in proc.stderr
