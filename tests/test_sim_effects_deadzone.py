"""Voltage dead zone: nothing below the threshold, a shifted input above it."""
import numpy as np
import pytest

from ipb_sim.effects.deadzone import VoltageDeadzone
from ipb_sim.plant import Plant
from ipb_sim.terms import TermError
from sim_effects_rigs import thesis

THRESHOLD = 0.8  # V


@pytest.mark.parametrize("u, expected", [(0.0, 0.0), (0.5, 0.0), (-0.8, 0.0), (0.8, 0.0),
                                         (1.0, 0.2), (-3.0, -2.2), (12.0, 11.2)])
def test_transform_input_is_the_standard_dead_zone(u, expected):
    out = VoltageDeadzone(threshold=THRESHOLD).transform_input(np.zeros(1), np.array([u]))
    assert out[0] == pytest.approx(expected)


def test_inputs_below_threshold_leave_the_bench_at_rest():
    plant = Plant(thesis([{"name": "voltage_deadzone", "threshold": THRESHOLD}]), compiled=False)
    t = np.arange(0.0, 2.0, 0.002)
    u = 0.79 * np.sin(2 * np.pi * 1.3 * t)
    np.testing.assert_array_equal(plant.simulate([0, 0, 0, 0], t, u), 0.0)


def test_inputs_above_threshold_act_as_the_shifted_voltage():
    t = np.arange(0.0, 1.0, 0.002)
    u = np.where(t < 0.5, 3.0, -2.0)
    with_zone = Plant(thesis([{"name": "voltage_deadzone", "threshold": THRESHOLD}]),
                      compiled=False).simulate([0, 0, 0, 0], t, u)
    shifted = Plant(thesis(), compiled=False).simulate([0, 0, 0, 0], t, u - np.sign(u) * THRESHOLD)
    np.testing.assert_allclose(with_zone, shifted, atol=1e-12)


def test_negative_threshold_is_rejected():
    with pytest.raises(TermError, match="threshold"):
        VoltageDeadzone(threshold=-0.1)
