"""Tests of ipb_sim.diagnose.data: resampling onto a uniform grid, the sample clock, bag errors."""
import numpy as np
import pytest

from ipb_sim.diagnose.data import Recording, load_bag_recording, sample_clock, uniform_recording
from ipb_sim.diagnose.errors import DiagnoseError


def test_sample_clock_recovers_interval_despite_jitter():
    rng = np.random.default_rng(1)
    k = np.arange(20000)
    t = 0.3 + 0.002 * k + rng.normal(0, 50e-6, k.size)
    dt, t0 = sample_clock(t)
    assert dt == pytest.approx(0.002, rel=1e-7)
    assert t0 == pytest.approx(0.3, abs=5e-6)


def test_sample_clock_counts_dropped_samples():
    k = np.delete(np.arange(5000), [100, 101, 2000])
    dt, t0 = sample_clock(0.001 * k)
    assert dt == pytest.approx(0.001, rel=1e-12)


def test_input_is_zero_order_held_and_positions_interpolated():
    t = np.arange(1000) * 0.002
    q = np.stack([t, 2 * t], axis=1)
    t_u = np.array([0.0, 1.0])
    u = np.array([3.0, -1.0])
    rec = uniform_recording(t, q, t_u, u)
    assert rec.dt == pytest.approx(0.002)
    np.testing.assert_allclose(rec.q[:, 1], 2 * rec.t, atol=1e-12)
    np.testing.assert_allclose(rec.u[rec.t < 1.0 - 1e-6], 3.0, rtol=1e-9)
    np.testing.assert_allclose(rec.u[rec.t >= 1.0 - 1e-9], -1.0, rtol=1e-9)


def test_input_is_the_interval_mean_when_ticks_are_offset():
    t = np.arange(1000) * 0.002
    t_u = np.arange(1000) * 0.002 + 0.0005  # commands a quarter sample late
    u = np.where(np.arange(1000) >= 500, 4.0, 0.0)
    rec = uniform_recording(t, np.zeros((1000, 2)), t_u, u)
    k = 500
    assert rec.u[k - 1] == pytest.approx(0.0)
    assert rec.u[k] == pytest.approx(3.0)  # 4 V for the last three quarters of the interval
    assert rec.u[k + 1] == pytest.approx(4.0)


def test_unsorted_duplicate_stamps_are_cleaned_and_theta_unwrapped():
    t = np.arange(800) * 0.002
    theta = np.angle(np.exp(1j * 5 * t))  # wraps at +-pi
    q = np.stack([np.zeros_like(t), theta], axis=1)
    order = np.random.default_rng(0).permutation(t.size)
    rec = uniform_recording(np.concatenate([t[order], t[:5]]), np.concatenate([q[order], q[:5]]))
    np.testing.assert_allclose(rec.q[:, 1], 5 * rec.t, atol=1e-9)


@pytest.mark.parametrize("n", [10, 399])
def test_too_short_recordings_are_rejected(n):
    with pytest.raises(DiagnoseError, match="samples"):
        uniform_recording(np.arange(n) * 0.002, np.zeros((n, 2)))


def test_split_keeps_the_first_fraction_for_fitting():
    rec = Recording(np.arange(1000) * 0.002, np.zeros((1000, 2)), np.zeros(1000))
    fit, held = rec.split(0.7)
    assert (fit.t.size, held.t.size) == (700, 300)
    assert held.t[0] == rec.t[700]


def test_missing_bag_is_a_diagnose_error(tmp_path):
    with pytest.raises(DiagnoseError, match="no such file"):
        load_bag_recording(tmp_path / "nope.mcap")


def test_corrupt_bag_is_a_diagnose_error(tmp_path):
    path = tmp_path / "bad.mcap"
    path.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    with pytest.raises(DiagnoseError):
        load_bag_recording(path)


def _bag(path, with_voltage=True, with_joints=True, n=600):
    from ipb_msgs.bag import BagWriter
    from ipb_msgs import contract
    with BagWriter(path) as bag:
        for k in range(n):
            t = 0.002 * k
            if with_voltage:
                bag.write_float64(contract.MOTOR_VOLTAGE, t, 1.5)
            if with_joints:
                bag.write_joint_state(contract.JOINT_STATES, t, [0.001 * k, 0.1])
            elif k == 0:
                bag.write_bool(contract.LIMIT_LEFT, t, False)
    return path


def test_bag_round_trip(tmp_path):
    rec = load_bag_recording(_bag(tmp_path / "ok.mcap"))
    assert rec.t.size == 600
    np.testing.assert_allclose(rec.q[:, 0], 0.5 * rec.t, atol=1e-9)
    np.testing.assert_allclose(rec.u, 1.5, rtol=1e-9)


def test_bag_without_joint_states(tmp_path):
    with pytest.raises(DiagnoseError, match="/ipb/joint_states"):
        load_bag_recording(_bag(tmp_path / "nj.mcap", with_joints=False))


def test_bag_without_voltage_for_a_driven_rig(tmp_path):
    path = _bag(tmp_path / "nv.mcap", with_voltage=False)
    with pytest.raises(DiagnoseError, match="/ipb/motor/voltage"):
        load_bag_recording(path, needs_input=True)
    assert np.all(load_bag_recording(path, needs_input=False).u == 0.0)
