"""Tilted track: plumb equilibrium, sliding acceleration, energy with the tilt potential."""
import math

import numpy as np
import pytest

from ipb_sim.plant import Plant
from sim_effects_rigs import force_rig, swing_rig, thesis

ANGLE = 0.02  # rad, +x end raised


def test_held_cart_pendulum_hangs_plumb():
    plant = Plant(swing_rig([{"name": "track_tilt", "angle": ANGLE}]), compiled=False)
    assert plant.derivatives([0, -ANGLE, 0, 0], 0.0)[3] == pytest.approx(0.0, abs=1e-12)
    m, l, J, g = plant.core[1], plant.core[2], plant.core[3], plant.core[4]
    assert plant.derivatives([0, 0, 0, 0], 0.0)[3] == pytest.approx(-m * g * l * math.sin(ANGLE) / J)


def test_frictionless_cart_slides_down_at_g_sin_alpha_with_pendulum_normal_to_track():
    plant = Plant(force_rig([{"name": "track_tilt", "angle": ANGLE}]), compiled=False)
    xdd, thdd = plant.derivatives([0.0, 0.0, 0.0, 0.0], 0.0)[2:]
    assert xdd == pytest.approx(-plant.core[4] * math.sin(ANGLE), rel=1e-12)
    assert thdd == pytest.approx(0.0, abs=1e-12)


def test_reflected_motor_inertia_has_no_weight_along_the_track():
    """Thesis rig at rest, theta = 0: solve (M + m) x'' + m l th'' = F, m l x'' + J th'' = tau."""
    plant = Plant(thesis([{"name": "track_tilt", "angle": ANGLE}]), compiled=False)
    M, m, l, J, g, m_cart = (plant.core[k] for k in (0, 1, 2, 3, 4, 7))
    F = -(m_cart + m) * g * math.sin(ANGLE)
    tau = -m * g * l * math.sin(ANGLE)
    expected = np.linalg.solve([[M + m, m * l], [m * l, J]], [F, tau])
    np.testing.assert_allclose(plant.derivatives([0, 0, 0, 0], 0.0)[2:], expected, rtol=1e-10)
    assert M > 100 * m_cart  # the motor's reflected inertia dominates the thesis cart


def test_energy_with_tilt_potential_is_conserved_without_friction():
    plant = Plant(force_rig([{"name": "track_tilt", "angle": ANGLE}]), compiled=False,
                  max_step=0.0005)
    t = np.linspace(0.0, 2.0, 2001)
    s = plant.simulate([0, 0.4, 0.1, 0.0], t, 0.0)
    energy = plant.energy(s)
    assert np.ptp(energy) < 1e-8 * np.max(np.abs(energy))
    assert s[-1, 0] < -0.1  # it did slide downhill


def test_level_track_changes_nothing():
    t = np.arange(0.0, 1.0, 0.002)
    u = np.where(t > 0.2, 3.0, 0.0)
    tilted = Plant(thesis([{"name": "track_tilt", "angle": 0.0}]), compiled=False)
    np.testing.assert_allclose(tilted.simulate([0, 0.1, 0, 0], t, u),
                               Plant(thesis(), compiled=False).simulate([0, 0.1, 0, 0], t, u),
                               atol=1e-14)
