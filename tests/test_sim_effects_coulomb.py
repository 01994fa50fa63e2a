"""Coulomb friction terms: linear amplitude decay, stopping distance, regularisation."""
import math

import numpy as np
import pytest

from ipb_sim.effects import coulomb
from ipb_sim.plant import Plant
from ipb_sim.terms import TermError
from sim_effects_rigs import force_rig, swing_rig


def _peaks(theta):
    """Absolute values of the local extrema of ``theta``."""
    k = np.where((np.abs(theta[1:-1]) >= np.abs(theta[:-2]))
                 & (np.abs(theta[1:-1]) > np.abs(theta[2:])))[0] + 1
    return np.abs(theta[k])


def test_pendulum_coulomb_swing_obeys_the_half_cycle_energy_balance():
    """Between turning points A_n, A_{n+1}: m g l (cos A_{n+1} - cos A_n) = T (A_n + A_{n+1})."""
    torque = 0.002
    plant = Plant(swing_rig([{"name": "pendulum_coulomb_friction", "torque": torque}]),
                  compiled=False)
    t = np.arange(0.0, 8.0, 0.002)
    theta = plant.simulate([0, 0.2, 0, 0], t, 0.0)[:, 1]
    peaks = np.concatenate([[0.2], _peaks(theta)])[:8]
    m, l, g = plant.core[1], plant.core[2], plant.core[4]
    potential_drop = m * g * l * (np.cos(peaks[1:]) - np.cos(peaks[:-1]))
    work = torque * (peaks[:-1] + peaks[1:])
    np.testing.assert_allclose(potential_drop, work, rtol=0.02)


def test_pendulum_coulomb_decay_is_linear_in_amplitude():
    torque = 0.002
    plant = Plant(swing_rig([{"name": "pendulum_coulomb_friction", "torque": torque}]),
                  compiled=False)
    t = np.arange(0.0, 8.0, 0.002)
    peaks = _peaks(plant.simulate([0, 0.2, 0, 0], t, 0.0)[:, 1])[:8]
    drops = -np.diff(peaks)
    m, l, g = plant.core[1], plant.core[2], plant.core[4]
    # Small-angle answer 2 T / (m g l) per half cycle; the same for every half cycle.
    np.testing.assert_allclose(drops, 2 * torque / (m * g * l), rtol=0.03)


def test_cart_coulomb_stops_a_sliding_cart_at_the_closed_form_distance():
    force, mass, v0 = 0.5, 1.0, 0.4
    plant = Plant(force_rig([{"name": "cart_coulomb_friction", "force": force}], pendulum=False,
                            cart_mass=mass), compiled=False)
    t = np.arange(0.0, 1.5, 0.002)
    s = plant.simulate([0, 0, v0, 0], t, 0.0)
    stop_time = mass * v0 / force
    assert s[-1, 0] == pytest.approx(mass * v0 ** 2 / (2 * force), rel=0.01)
    k = np.searchsorted(t, 0.5 * stop_time)
    assert s[k, 2] == pytest.approx(0.5 * v0, rel=0.01)  # constant deceleration F_c / M


@pytest.mark.parametrize("speed, fraction", [(4 * coulomb.CART_SPEED_EPS, 0.999),
                                             (-4 * coulomb.CART_SPEED_EPS, 0.999),
                                             (0.0, 0.0)])
def test_cart_coulomb_regularisation_reaches_full_force_beyond_four_eps(speed, fraction):
    term = coulomb.CartCoulombFriction(force=2.0)
    f, tau = term.force(0.0, 0.0, speed, 0.0, 0.0, np.array([2.0]), 0)
    assert tau == 0.0
    assert -f * math.copysign(1.0, speed) >= 2.0 * fraction
    assert abs(f) <= 2.0


def test_literal_speed_eps_in_kernels_match_the_documented_constants():
    p = np.array([1.0])
    _, tau = coulomb.PendulumCoulombFriction.force(0, 0, 0, coulomb.PENDULUM_SPEED_EPS, 0, p, 0)
    f, _ = coulomb.CartCoulombFriction.force(0, 0, coulomb.CART_SPEED_EPS, 0, 0, p, 0)
    assert tau == pytest.approx(-math.tanh(1.0))
    assert f == pytest.approx(-math.tanh(1.0))


@pytest.mark.parametrize("name, key", [("pendulum_coulomb_friction", "torque"),
                                       ("cart_coulomb_friction", "force")])
def test_negative_friction_is_rejected(name, key):
    from ipb_sim.terms import term_class
    with pytest.raises(TermError, match=key):
        term_class(name)(**{key: -0.1})
