"""Tests of the held-parameter part of a finding's interval (ipb_sim.diagnose.intervals)."""
import math

import numpy as np
import pytest
from scipy import sparse

from ipb_sim.diagnose.intervals import RIG_VALUE_TOLERANCE, held_sensitivity, rig_value_sigma
from ipb_sim.diagnose.refit import MAX_RELATIVE_STDERR


@pytest.mark.parametrize("n_states", [0, 3])
def test_sensitivity_is_the_least_squares_response_to_the_held_value(n_states):
    # Linear model r = y - A p - C s - b h: refitting p and s after a change dh of h moves p by
    # -(coefficients of p in the regression of b on [A C]) dh, in closed form by lstsq.
    rng = np.random.default_rng(4)
    n, ng = 60, 2
    A = rng.normal(size=(n, ng))
    C = rng.normal(size=(n, n_states))
    b = A @ np.array([0.7, -1.2]) + 0.3 * rng.normal(size=n) + (C @ np.ones(n_states) if n_states else 0.0)
    jac = sparse.csr_matrix(-np.hstack([A, C]))
    sens = held_sensitivity(jac, ng, -b[:, None])
    coef = np.linalg.lstsq(np.hstack([A, C]), b, rcond=None)[0][:ng]
    np.testing.assert_allclose(sens[:, 0], -coef, rtol=1e-9, atol=1e-12)


def test_sensitivity_of_a_held_value_the_fit_does_not_feel_is_zero():
    rng = np.random.default_rng(5)
    A = rng.normal(size=(30, 2))
    q, _ = np.linalg.qr(A, mode="complete")
    b = q[:, 2]  # orthogonal to both parameter columns
    sens = held_sensitivity(sparse.csr_matrix(A), 2, b[:, None])
    np.testing.assert_allclose(sens, 0.0, atol=1e-12)


@pytest.mark.parametrize("name, value, expected", [
    ("actuator.torque_constant", 0.0626, 0.0626 * 0.2 / math.sqrt(12.0)),
    ("cart.moving_mass", -2.0, 2.0 * 0.3 / math.sqrt(12.0)),
    ("pendulum.viscous_friction", 1e-3, 1e-3 * 1.5 / math.sqrt(12.0)),
    ("actuator.resistance", 4.0, 4.0 * MAX_RELATIVE_STDERR),
    ("pendulum.encoder_offset", 0.0, 1e-3 * MAX_RELATIVE_STDERR),
])
def test_rig_value_sigma_is_the_uniform_spread_of_its_tolerance(name, value, expected):
    assert rig_value_sigma(name, value) == pytest.approx(expected, rel=1e-12)


def test_tolerances_contain_the_rig_value():
    assert all(low < 1.0 < high for low, high in RIG_VALUE_TOLERANCE.values())
