"""Counts -> metres/radians with the rig's encoder data; wrapping counters."""
import math

import numpy as np
import pytest

from ipb_daq.conversions import ConversionError, CountScale, WrapCounter
from ipb_msgs.rig import load_rig
from ipb_sim.sensors import Encoders


def test_thesis_scale_closed_form():
    s = CountScale.from_rig(load_rig("thesis"))
    # 10000 counts/rev, 6 mm pulley: 2 pi 0.006 / 10000 m and 2 pi / 10000 rad per count
    assert s.x_step == pytest.approx(2 * math.pi * 0.006 / 10000)
    assert s.theta_step == pytest.approx(2 * math.pi / 10000)
    assert s.pendulum_angle(5000) == pytest.approx(math.pi + 0.5 * s.theta_step)


@pytest.mark.parametrize("counts", [(0, 0), (-1, -1), (12345, -5000), (-265258, 25000)])
def test_agrees_with_simulator_encoder_model(counts):
    rig = load_rig("thesis")
    want = Encoders(rig).positions(np.array(counts))
    assert CountScale.from_rig(rig).positions(*counts) == pytest.approx(tuple(want), abs=1e-12)


def test_zero_and_signs():
    s = CountScale(1000, 0.01, cart_zero=100, cart_sign=-1, pendulum_sign=-1)
    step = 2 * math.pi * 0.01 / 1000
    assert s.cart_position(100) == pytest.approx(-0.5 * step)
    assert s.cart_position(200) == pytest.approx(-100.5 * step)
    assert s.pendulum_angle(250) == pytest.approx(-250.5 * 2 * math.pi / 1000)


@pytest.mark.parametrize("kwargs", [dict(counts_per_rev=0, cart_pulley_radius=0.01),
                                    dict(counts_per_rev=100, cart_pulley_radius=-1.0),
                                    dict(counts_per_rev=100, cart_pulley_radius=0.01, cart_sign=2)])
def test_bad_values_raise(kwargs):
    with pytest.raises(ConversionError):
        CountScale(**kwargs)


def test_wrap_counter_unwraps_u16():
    w = WrapCounter(16)
    incs = [w.update(v) for v in (65530, 65535, 3, 10)]
    assert incs == [0, 5, 4, 7] and w.total == 16
