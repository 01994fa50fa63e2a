"""Quadratic air drag at the pivot: energy loss per cycle (8/3) c w^2 A^3."""
import math

import numpy as np
import pytest

from ipb_sim.effects.air_drag import PendulumAirDrag
from ipb_sim.plant import Plant
from ipb_sim.terms import TermError
from sim_effects_rigs import swing_rig

COEFFICIENT = 2e-4  # N m s^2: loses well under 1 % of the energy per cycle at these amplitudes


def _loss_over_one_period(amplitude):
    plant = Plant(swing_rig([{"name": "pendulum_air_drag", "coefficient": COEFFICIENT}]),
                  compiled=False, max_step=0.0005)
    period = plant.small_angle_period()
    t = np.linspace(0.0, period, 2001)
    s = plant.simulate([0, amplitude, 0, 0], t, 0.0)
    return plant, plant.energy(s[0]) - plant.energy(s[-1])


@pytest.mark.parametrize("amplitude", [0.02, 0.05])
def test_energy_loss_per_cycle_matches_closed_form(amplitude):
    plant, loss = _loss_over_one_period(amplitude)
    omega = 2 * math.pi / plant.small_angle_period()
    assert loss == pytest.approx(8.0 / 3.0 * COEFFICIENT * omega ** 2 * amplitude ** 3, rel=0.01)


def test_energy_loss_scales_with_amplitude_cubed():
    _, small = _loss_over_one_period(0.02)
    _, large = _loss_over_one_period(0.04)
    assert large / small == pytest.approx(8.0, rel=0.01)


@pytest.mark.parametrize("rate", [-3.0, -0.1, 0.0, 0.2, 5.0])
def test_torque_opposes_motion_quadratically(rate):
    f, tau = PendulumAirDrag.force(0.0, 0.0, 0.0, rate, 0.0, np.array([0.5]), 0)
    assert f == 0.0
    assert tau == pytest.approx(-0.5 * rate * abs(rate))


def test_negative_coefficient_is_rejected():
    with pytest.raises(TermError, match="coefficient"):
        PendulumAirDrag(coefficient=-1.0)
