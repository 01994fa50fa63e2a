"""Cart-travel floor: closed-form kinematic limit, bound vs achievable, the thesis motor, bad input."""
import math

import numpy as np
import pytest

from ipb_control import feasibility as fz
from ipb_control.feasibility_bound import BoundError, kinematic_cart_travel, min_cart_travel
from ipb_msgs.rig import load_rig

#: Input hold [s] of these tests: coarser than the search's 5 ms (faster), same answers to ~1 mm.
DT = 0.01


@pytest.fixture(scope="module")
def thesis():
    return load_rig("thesis")


@pytest.fixture(scope="module")
def geared(thesis):
    return fz.scaled_motor_rig(thesis, 6.25, 24.0)


def test_kinematic_travel_is_theta0_times_pivot_inertia_over_m_l(thesis):
    # J = 0.005 + 0.085 * 0.2585^2 = 0.010680 kg m^2 about the pivot; J / (m l) = 0.48606 m
    assert kinematic_cart_travel(thesis, 15.0) == pytest.approx(math.radians(15) * 0.48606, rel=1e-4)
    assert kinematic_cart_travel(thesis, -15.0) == kinematic_cart_travel(thesis, 15.0)


def test_unlimited_supply_approaches_the_kinematic_travel(geared):
    got = min_cart_travel(geared, 15.0, dt=DT, terminal="rest", voltage_limit=1e5)
    # friction and the finite horizon cost a little more than the frictionless closed form
    assert kinematic_cart_travel(geared, 15.0) <= got.peak_cart_m <= 1.05 * kinematic_cart_travel(geared, 15.0)


def test_lower_bound_meets_the_achievable_travel(geared):
    low = min_cart_travel(geared, 15.0, dt=DT)
    high = min_cart_travel(geared, 15.0, dt=DT, terminal="rest")
    assert low.peak_cart_m <= high.peak_cart_m + 1e-9
    assert high.peak_cart_m - low.peak_cart_m < 1e-3
    # a 24 V supply costs far more travel than the kinematic limit, and more than the 0.2 m target
    assert low.peak_cart_m > 0.2 > kinematic_cart_travel(geared, 15.0)


def test_optimal_input_stays_within_the_supply_and_ends_at_rest(geared):
    res = min_cart_travel(geared, 10.0, dt=DT, terminal="rest")
    assert np.max(np.abs(res.u)) <= 24.0 + 1e-6
    assert res.peak_cart_m == pytest.approx(np.max(np.abs(res.state[:, 0])))
    np.testing.assert_allclose(res.state[-1, 1:], 0.0, atol=1e-7)
    np.testing.assert_allclose(res.state[0], [0.0, math.radians(10.0), 0.0, 0.0])


def test_half_the_lean_needs_at_most_half_the_travel(geared):
    # the feasible set is convex and symmetric: a scaled trajectory stays within the supply
    full = min_cart_travel(geared, 10.0, dt=DT).peak_cart_m
    half = min_cart_travel(geared, 5.0, dt=DT).peak_cart_m
    assert half <= full / 2 + 1e-9


def test_thesis_motor_catches_1_deg_but_no_input_catches_3_deg(thesis):
    assert min_cart_travel(thesis, 1.0, dt=DT).feasible
    three = min_cart_travel(thesis, 3.0, dt=DT)
    assert not three.feasible and three.peak_cart_m is None


def test_a_speed_limit_costs_travel_and_is_respected(geared):
    free = min_cart_travel(geared, 3.0, dt=DT)
    capped = min_cart_travel(geared, 3.0, dt=DT, speed_limit=0.19)
    assert free.peak_speed_mps > 0.19
    assert capped.peak_cart_m > free.peak_cart_m
    assert capped.peak_speed_mps <= 0.19 + 1e-6


@pytest.mark.parametrize("kw, message", [({"terminal": "nope"}, "terminal"), ({"dt": 0.0}, "dt"),
                                         ({"horizon": 0.01}, "horizon")])
def test_bad_arguments(geared, kw, message):
    with pytest.raises(BoundError, match=message):
        min_cart_travel(geared, 5.0, **kw)


def test_needs_a_dc_motor(thesis):
    force_rig = thesis.with_overrides({"actuator": {"type": "force", "gain": 1.0}})
    with pytest.raises(BoundError, match="dc_motor"):
        min_cart_travel(force_rig, 5.0)
