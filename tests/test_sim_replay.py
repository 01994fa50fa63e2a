"""Open-loop replay (`ipb simulate`): a recorded voltage through the thesis rig."""
import math

import numpy as np
import pytest

from conftest import ipb_command
from ipb_msgs import bag
from ipb_sim.plant import Plant
from ipb_sim.replay import ReplayError, initial_state, replay, zoh
from ipb_msgs.rig import load_rig
from test_sim_plant import frictionless, zero_crossing_period


def record(path, rig, state0, t_cmd, u_cmd, duration, rate=500.0, seed=0):
    """A synthetic 'recording': the rig driven by a voltage profile, encoder-quantised."""
    from ipb_sim.sensors import Encoders

    rng = np.random.default_rng(seed)
    plant = Plant(rig)
    t = np.arange(0.0, duration, 1.0 / rate)
    states = plant.simulate(state0, t, zoh(t_cmd, u_cmd, t))
    q = Encoders(plant.rig).quantize(states[:, :2])
    with bag.BagWriter(path) as w:
        for k in range(len(t)):
            w.write_joint_state("/ipb/joint_states", 1000.0 + t[k], q[k])
        for tc, uc in zip(t_cmd, u_cmd):
            w.write_float64("/ipb/motor/voltage", 1000.0 + tc + rng.uniform(0, 1e-4), uc)
    return t, states


def test_zoh_holds_each_command():
    np.testing.assert_allclose(zoh(np.array([1.0, 2.0]), np.array([5.0, -3.0]),
                                   np.array([0.5, 1.0, 1.5, 2.0, 9.0])), [0, 5, 5, -3, -3])


def test_initial_velocity_from_difference_when_absent():
    t = np.arange(6) * 0.01
    pos = np.stack([0.2 * t, 1.0 - 3.0 * t], axis=1)
    s0 = initial_state(t, pos, np.full_like(pos, np.nan))
    np.testing.assert_allclose(s0, [0.0, 1.0, 0.2, -3.0], atol=1e-12)


def test_replay_needs_two_samples():
    with pytest.raises(ReplayError):
        replay("thesis", [0.0], np.zeros((1, 2)), np.zeros((1, 2)), [], [])


def test_simulate_cli_replays_voltage_profile_and_passes_period_test(tmp_path, ros_env):
    """A voltage pulse then free swing on the thesis rig: the replay reproduces the recording,
    and its free swing has the small-angle period (cart nearly immovable: 316 kg reflected)."""
    rig = load_rig("thesis")
    t_cmd = np.arange(0.0, 12.0, 0.002)
    u_cmd = np.where(t_cmd < 0.5, 12.0, 0.0)  # shove, then let it swing
    rec = tmp_path / "rec.mcap"
    record(rec, rig, [0.0, 0.02, 0.0, 0.0], t_cmd, u_cmd, duration=12.0)
    out = tmp_path / "sim.mcap"
    proc = ipb_command("simulate", "--rig", "thesis", "--input", str(rec), "--out", str(out), env=ros_env)
    assert proc.returncode == 0, proc.stderr
    t_rec, pos_rec, _ = bag.read_joint_states(rec)
    t_sim, pos_sim, _ = bag.read_joint_states(out)
    np.testing.assert_array_equal(t_sim, t_rec)  # same stamps
    assert np.sqrt(np.mean((pos_sim - pos_rec) ** 2, axis=0))[1] < 2e-3
    # period of the free swing after the pulse
    t_true, s_true, _ = bag.read_joint_states(out, "/ipb/sim/true_joint_states")
    swing = t_true - t_true[0] > 2.0
    period = zero_crossing_period(t_true[swing], s_true[swing, 1])
    M, m, l, J, g = Plant(rig).core[:5]
    # cart held: 2 pi sqrt(J/(m g l)); free cart of mass M: J -> J - (m l)^2/(M + m)
    expected = 2 * math.pi * math.sqrt((J - (m * l) ** 2 / (M + m)) / (m * g * l))
    assert abs(np.max(s_true[swing, 1])) < math.radians(10)
    assert period == pytest.approx(expected, rel=2e-3)


def test_frictionless_replay_conserves_energy(tmp_path, ros_env):
    rig = frictionless(cart__mass=0.3)
    path = tmp_path / "rig.yaml"
    rig.save(path)
    rec = tmp_path / "rec.mcap"
    record(rec, rig, [0.0, 2.0, 0.0, 0.0], np.array([0.0]), np.array([0.0]), duration=10.0)
    out = tmp_path / "sim.mcap"
    assert ipb_command("simulate", "--rig", str(path), "--input", str(rec), "--out", str(out),
                       env=ros_env).returncode == 0
    _, q, v = bag.read_joint_states(out, "/ipb/sim/true_joint_states")
    e = Plant(rig).energy(np.hstack([q, v]))
    m, g, l = rig.pendulum["mass"], rig.gravity, rig.pendulum["com_distance"]
    # initial velocity comes from quantised positions, so compare with the run's own start
    assert np.max(np.abs(e - e[0])) / (m * g * l) < 1e-6


@pytest.mark.parametrize("args, expect", [
    (["--input", "missing.mcap", "--out", "x.mcap"], "cannot read"),
    (["--rig", "nonexistent", "--input", "x.mcap", "--out", "y.mcap"], "no such preset")])
def test_simulate_cli_errors_are_one_line(tmp_path, ros_env, args, expect):
    proc = ipb_command("simulate", *args, env=ros_env)
    assert proc.returncode == 2
    assert expect in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
