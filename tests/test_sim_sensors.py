"""Encoder quantisation and limit switches."""
import math

import numpy as np
import pytest

from ipb_msgs.rig import load_rig
from ipb_sim.sensors import Encoders, LimitSwitches

RIG = load_rig("thesis")


def test_steps_from_counts_per_rev_and_pulley():
    enc = Encoders(RIG)
    assert enc.theta_step == pytest.approx(2 * math.pi / 10000)
    assert enc.x_step == pytest.approx(2 * math.pi * 0.006 / 10000)


def test_quantisation_error_is_within_half_a_count_and_uniform():
    rng = np.random.default_rng(7)
    enc = Encoders(RIG)
    q = rng.uniform([-0.7, -10.0], [0.7, 10.0], size=(20000, 2))
    err = enc.quantize(q) - q
    steps = np.array([enc.x_step, enc.theta_step])
    assert np.all(np.abs(err) <= steps / 2 + 1e-12)
    np.testing.assert_allclose(err.std(axis=0), enc.noise_rms, rtol=0.03)


@pytest.mark.parametrize("theta, count", [(0.0, 0), (1e-9, 0), (-1e-9, -1), (2 * math.pi, 10000)])
def test_counts_are_floor(theta, count):
    assert Encoders(RIG).counts(np.array([[0.0, theta]]))[0, 1] == count


@pytest.mark.parametrize("x, pressed", [(0.0, (False, False)), (-0.74, (True, False)),
                                        (0.739, (False, False)), (0.75, (False, True))])
def test_limit_switches_at_track_ends(x, pressed):
    assert LimitSwitches(RIG).pressed(x) == pressed
