"""Filtered-difference velocity: exact on ramps, first-order response, quantised input."""
import math

import numpy as np
import pytest

from ipb_msgs.velocity import FilteredDifference, VelocityError


@pytest.mark.parametrize("dt", [1e-3, 0.7e-3])
def test_ramp_converges_geometrically_to_slope(dt):
    f = FilteredDifference(cutoff_hz=50.0, n=2)
    v_true = np.array([0.3, -2.0])
    alpha = 1 - math.exp(-2 * math.pi * 50.0 * dt)
    for k in range(200):
        v = f.update(k * dt, v_true * k * dt)
    # v_k = v_true (1 - (1 - alpha)^k) after k differences from v_0 = 0
    assert v == pytest.approx(v_true * (1 - (1 - alpha) ** 199), rel=1e-9)


def test_sine_gain_matches_first_order_lowpass():
    fc, f0, dt = 20.0, 5.0, 1e-3
    filt = FilteredDifference(cutoff_hz=fc, n=1)
    t = np.arange(0, 4.0, dt)
    v = np.array([filt.update(tk, [math.sin(2 * math.pi * f0 * tk)])[0] for tk in t])
    tail = v[len(t) // 2:]
    gain = (tail.max() - tail.min()) / 2 / (2 * math.pi * f0)
    assert gain == pytest.approx(1 / math.sqrt(1 + (f0 / fc) ** 2), rel=0.01)


def test_quantised_constant_speed_noise_is_reduced():
    step, dt, speed = 2 * math.pi / 10000, 1e-3, 1.0        # pendulum counts, 1 rad/s
    raw, filt = FilteredDifference(math.inf, 1), FilteredDifference(20.0, 1)
    out_raw, out_f = [], []
    for k in range(3000):
        q = [math.floor(speed * k * dt / step) * step]
        out_raw.append(raw.update(k * dt, q)[0])
        out_f.append(filt.update(k * dt, q)[0])
    assert np.mean(out_f[1000:]) == pytest.approx(speed, rel=0.01)
    assert np.std(out_f[1000:]) < 0.3 * np.std(out_raw[1000:])


def test_repeated_stamp_keeps_last_velocity_and_bad_cutoff_raises():
    f = FilteredDifference(50.0, 1)
    f.update(0.0, [0.0])
    v1 = f.update(0.001, [0.001])
    assert f.update(0.001, [5.0]) == pytest.approx(v1)
    with pytest.raises(VelocityError):
        FilteredDifference(0.0)


@pytest.mark.parametrize("cutoff", [20.0, math.inf])
def test_float_step_matches_array_update(cutoff):
    rng = np.random.default_rng(3)
    a, b = FilteredDifference(cutoff, 2), FilteredDifference(cutoff, 2)
    t = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 50))
    for tk, q in zip(t, rng.normal(size=(50, 2))):
        stepped = b.step(tk, (q[0], q[1]))
        assert isinstance(stepped, tuple)
        assert a.update(tk, q) == pytest.approx(np.array(stepped), rel=1e-12, abs=1e-12)
