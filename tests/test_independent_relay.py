"""Closed-form checks of the independent relay-feedback cart generator (tests/independent_relay.py)."""
import numpy as np
import pytest

from independent_plant import CART_FORCE
from independent_relay import RelayCart, set_point_steps

F_PLUS, F_MINUS = 0.7, 0.3


@pytest.mark.parametrize("v, u, expected", [
    (1.0, 0.0, (-4.0 - F_PLUS) / 2.0),        # moving +x: friction F_plus against it
    (-1.0, 0.0, (4.0 + F_MINUS) / 2.0),       # moving -x: friction F_minus against it
    (0.0, 0.2, 5.0 * 0.2 / 2.0),              # at rest the smoothed friction is zero
    (0.0, 50.0, 5.0 * 10.0 / 2.0),            # the command saturates at u_max
])
def test_acceleration_has_the_friction_of_the_direction_of_motion(v, u, expected):
    cart = RelayCart(CART_FORCE, F_PLUS, F_MINUS)
    assert cart.accel(v, u) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("sign, friction", [(1.0, F_PLUS), (-1.0, F_MINUS)])
def test_a_far_set_point_drives_the_cart_to_its_terminal_speed(sign, friction):
    # relay always on: gain A = b v + F  ->  v = (5 * 0.5 - F) / 4 (time constant 0.5 s: settled by 5 s)
    rate = 150.0
    t, q, u = RelayCart(CART_FORCE, F_PLUS, F_MINUS, rate_hz=rate).record(np.full(int(6 * rate), sign * 10.0))
    speed = (q[-1, 0] - q[-1 - int(rate), 0]) / 1.0  # over the last second
    assert speed == pytest.approx(sign * (2.5 - friction) / 4.0, rel=1e-3)
    assert u[0] == 0.0 and np.all(u[1:] == sign * 0.5)  # one sample of computation


def test_the_relay_switches_only_outside_its_hysteresis():
    rate, h = 150.0, 0.004
    r = set_point_steps(int(20 * rate), rate)
    t, q, u = RelayCart(CART_FORCE, F_PLUS, F_MINUS, rate_hz=rate).record(r, hysteresis=h)
    switch = np.nonzero(np.diff(u))[0] + 1  # u[k] was computed from reading k - 1
    e = r[switch - 1] - q[switch - 1, 0]
    assert switch.size > 10 and np.all(np.abs(e) > h) and np.all(np.sign(e) == np.sign(u[switch]))
