"""Safety envelope: each rule with its closed-form threshold."""
import math

import pytest

from ipb_control import envelope as env
from ipb_control.envelope import EnvelopeError, SafetyEnvelope
from ipb_msgs.rig import load_rig

UP = [0.0, math.pi, 0.0, 0.0]
PERIOD = 0.002


def make(**kw):
    opts = {"voltage_limit": 12.0, "period": PERIOD}
    opts.update(kw)
    return SafetyEnvelope(**opts)


@pytest.mark.parametrize("u, expected, reason", [
    (5.0, 5.0, env.OK), (12.0, 12.0, env.OK), (30.0, 12.0, env.SATURATED), (-30.0, -12.0, env.SATURATED),
    (math.nan, 0.0, env.NONFINITE), (math.inf, 0.0, env.NONFINITE), (-math.inf, 0.0, env.NONFINITE),
    ("junk", 0.0, env.NONFINITE),
])
def test_saturation_and_nonfinite(u, expected, reason):
    assert make().apply(u, UP, 0.0) == (expected, reason)


@pytest.mark.parametrize("age, expected", [(2.9 * PERIOD, 4.0), (3.0 * PERIOD, 4.0), (3.1 * PERIOD, 0.0),
                                           (math.inf, 0.0)])
def test_stale_state_after_three_periods(age, expected):
    volts, reason = make().apply(4.0, UP, age)
    assert volts == expected
    assert reason == (env.OK if expected else env.STALE)


def test_no_state_yet_is_stale():
    assert make().apply(4.0, None, 0.0) == (0.0, env.STALE)


@pytest.mark.parametrize("side", ["left", "right"])
def test_limit_switch_latches_until_reset(side):
    e = make()
    assert e.apply(4.0, UP, 0.0, **{side: True}) == (0.0, f"limit_{side}")
    # released, still latched
    assert e.apply(4.0, UP, 0.0) == (0.0, f"limit_{side}")
    e.reset()
    assert e.apply(4.0, UP, 0.0) == (4.0, env.OK)


def test_reset_while_switch_still_pressed_latches_again():
    e = make()
    e.apply(1.0, UP, 0.0, left=True)
    e.reset()
    assert e.apply(1.0, UP, 0.0, left=True) == (0.0, env.LIMIT_LEFT)


@pytest.mark.parametrize("x, v, trips", [
    (0.60, 0.0, False),            # inside, at rest
    (0.60, 0.5, True),             # stop at 0.60 + 0.5 * 0.1 * 1.5 = 0.675 > 0.65
    (0.60, 0.3, False),            # stop at 0.645 < 0.65
    (0.60, -2.0, False),           # moving inward
    (0.66, -0.1, True),            # already beyond
    (-0.60, -0.5, True),           # left side, moving out
])
def test_soft_limits_with_braking_margin(x, v, trips):
    e = make(soft_limits=(-0.65, 0.65), brake_time=0.1, brake_factor=1.5)
    volts, reason = e.apply(3.0, [x, math.pi, v, 0.0], 0.0)
    assert (reason == env.SOFT_LIMIT) == trips
    assert volts == (0.0 if trips else 3.0)


def test_soft_limit_trip_is_latched():
    e = make(soft_limits=(-0.65, 0.65), brake_time=0.1)
    e.apply(3.0, [0.7, math.pi, 0.0, 0.0], 0.0)
    assert e.apply(3.0, UP, 0.0) == (0.0, env.SOFT_LIMIT)
    e.reset()
    assert e.apply(3.0, UP, 0.0) == (3.0, env.OK)


@pytest.mark.parametrize("dev_deg, upright_only, expected", [
    (29.0, True, 2.0), (31.0, True, 0.0), (-31.0, True, 0.0), (150.0, False, 2.0),
])
def test_deviation_cutoff_only_for_upright_laws(dev_deg, upright_only, expected):
    state = [0.0, math.pi + math.radians(dev_deg), 0.0, 0.0]
    volts, reason = make().apply(2.0, state, 0.0, upright_only=upright_only)
    assert volts == expected
    if not expected:
        assert reason == env.DEVIATION


def test_dynamic_braking_time_of_the_thesis_rig():
    rig = load_rig("thesis")
    a = rig.actuator
    r = a["pulley_radius"]
    mass = rig.cart["mass"] + rig.pendulum["mass"] + a["inertia"] / r ** 2
    damping = a["torque_constant"] * a["back_emf_constant"] / (a["resistance"] * r ** 2) \
        + a["damping"] / r ** 2 + rig.cart["viscous_friction"]
    assert env.dynamic_braking_time(rig) == pytest.approx(mass / damping)
    # the motor's measured mechanical time constant is 0.0986 s (thesis eq. 3.15)
    assert env.dynamic_braking_time(rig) == pytest.approx(0.0986, rel=0.05)


@pytest.mark.parametrize("kw", [{"voltage_limit": 0}, {"period": -1}, {"soft_limits": (1, -1)},
                                {"brake_time": -0.1}, {"deviation_cutoff": math.nan}])
def test_bad_configuration(kw):
    with pytest.raises(EnvelopeError):
        make(**kw)
