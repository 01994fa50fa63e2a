"""Tests of ipb_sim.diagnose.result: a cart-only tilt is reported as the constant force it is."""
import math

import numpy as np
import pytest

from independent_plant import CART_FORCE, Generator, square_wave
from ipb_sim.diagnose.data import uniform_recording
from ipb_sim.diagnose.pipeline import diagnose
from ipb_sim.diagnose.result import CONSTANT_FORCE_EXPERIMENT

TILT = 0.01  # rad


@pytest.fixture(scope="module")
def finding():
    from ipb_msgs.rig import rig_from_dict
    rig = rig_from_dict({"name": "cart_force", "gravity": 9.81, "cart": {"mass": 2.0, "viscous_friction": 4.0},
                         "actuator": {"type": "force", "gain": 5.0, "input_limit": 10.0},
                         "encoders": {"counts_per_rev": 10000, "cart_pulley_radius": 0.006},
                         "track": {"length": 3.0}})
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
