"""Tests of ipb_sim.diagnose.result: a cart-only tilt is reported as the constant force it is."""
import math

import numpy as np
import pytest

from cart_force_rig import cart_force_rig
from independent_plant import CART_FORCE, Generator, square_wave
from ipb_sim.diagnose.data import uniform_recording
from ipb_sim.diagnose.pipeline import diagnose
from ipb_sim.diagnose.result import CONSTANT_FORCE_EXPERIMENT

TILT = 0.01  # rad


@pytest.fixture(scope="module")
def finding():
    rig = cart_force_rig()
    rate = 150.0
    gen = Generator(CART_FORCE, {"tilt": TILT}, rate_hz=rate, seed=10)
    t, q, u = gen.record(square_wave(int(8 * rate), rate, 0.5, 2.0))
    res = diagnose(uniform_recording(t, q, t, u, name="tilt"), rig, effects=["track_tilt"], discover=False).result
    assert res["findings"] and res["findings"][0]["effect"] == "track_tilt"
    return res["findings"][0]


def test_a_cart_only_tilt_is_a_constant_force_of_any_of_three_causes(finding):
    force = finding["constant_force"]
    true_force = -CART_FORCE["cart_mass"] * CART_FORCE["g"] * math.sin(TILT)
    assert force["force"] == pytest.approx(true_force, rel=0.25)
    # the amplifier offset that makes the same force (the gain is what the data determine with it)
    assert force["amplifier_offset"] == pytest.approx(true_force / CART_FORCE["gain"], rel=0.25)
    words = finding["summary"]
    assert words.startswith("A constant force of ") and "tilt" in words and "amplifier offset of" in words
    assert "unequal in the two directions" in words and CONSTANT_FORCE_EXPERIMENT in words
    assert np.isfinite(force["stderr"]) and force["stderr"] > 0


@pytest.mark.parametrize("force, dry, expected", [
    # friction 0.7 N moving +x and 0.3 N moving -x: mean 0.5 N plus a constant -0.2 N on +x
    (-0.2, (0.5, 0.01), {"friction_plus": 0.7, "friction_minus": 0.3}),
    (0.2, (0.5, 0.01), {"friction_plus": 0.3, "friction_minus": 0.7}),
    # all the friction one way: the constant force equals the mean
    (-0.25, (0.25, 0.01), {"friction_plus": 0.5, "friction_minus": 0.0}),
    # a constant force larger than the dry friction would need a negative friction one way
    (-0.5, (0.2, 0.01), None),
    (0.3, None, None),
    # ... unless it is within two standard errors of the friction found
    (-0.21, (0.2, 0.01), {"friction_plus": 0.41, "friction_minus": 0.0}),
])
def test_unequal_friction_is_the_symmetric_friction_plus_the_constant_force(force, dry, expected):
    from ipb_sim.diagnose.result import unequal_friction
    got = unequal_friction(force, 0.01, dry)
    if expected is None:
        assert got is None
    else:
        assert got == pytest.approx(expected, abs=1e-12)


def test_a_tilt_alone_is_no_unequal_friction(finding):
    # the fixture's recording has no dry friction: a constant force of 0.2 N cannot be friction
    assert finding["constant_force"]["unequal_friction"] is None
    assert "not friction unequal" in finding["summary"]
