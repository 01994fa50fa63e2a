"""A recording made by the real graph (``ipb bringup sim --lockstep``) round-trips through
``ipb simulate --closed-loop``: the controller node recorded everything its law needs."""
import json

import numpy as np
import pytest

from conftest import ipb_command
from ipb_msgs import bag
from ipb_sim.loop_recording import load_loop_recording
from ipb_msgs.rig import load_rig
from ipb_sim.sensors import Encoders

pytestmark = pytest.mark.ros


def test_lockstep_recording_round_trips(tmp_path, ros_env):
    rec = tmp_path / "run.mcap"
    proc = ipb_command("bringup", "sim", "--lockstep", "--theta0", "3", "--duration", "2.5", "--record",
                       str(rec), "--quiet", "--param", "controller:excitation.levels=[0.05,-0.05]",
                       "--param", "controller:excitation.hold=1.0", "--param", "controller:excitation.dither=1.0",
                       "--param", "controller:excitation.seed=3", env=ros_env, timeout=240)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    loop = load_loop_recording(rec)
    law = json.loads(loop.statuses[-1][1])["law"]
    assert law["controller"] == "lqr" and law["trigger"] == "state" and law["rig"]["name"] == "upgraded"
    assert law["excitation"]["levels"] == [0.05, -0.05] and law["excitation"]["t0"] is not None
    out = tmp_path / "sim.mcap"
    proc = ipb_command("simulate", "--closed-loop", str(rec), "--rig", "upgraded", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "command 0 sample(s) after its state, law vs recorded commands 0 V RMS" in proc.stdout
    t_rec, q_rec, _ = bag.read_joint_states(rec)
    t_sim, q_sim, _ = bag.read_joint_states(out)
    # the sim has every sample; the recorder (best effort) may have missed a few
    idx = np.searchsorted(t_sim, t_rec - 1e-9)
    np.testing.assert_allclose(t_sim[idx], t_rec, atol=1e-9)
    assert np.ptp(q_rec[:, 0]) > 0.03                              # the set-point steps moved the cart
    # to the encoder resolution (exact when the recorder saw the first sample: same code, same numbers)
    enc = Encoders(load_rig("upgraded"))
    count = np.abs(enc.quantize(np.array([[1e-9, 1e-9]])) - enc.quantize(np.array([[-1e-9, -1e-9]])))[0]
    assert np.all(np.abs(q_sim[idx] - q_rec) <= count + 1e-12)
