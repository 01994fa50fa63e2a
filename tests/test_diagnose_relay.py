"""A relay-feedback recording of a cart alone with unequal friction in the two directions.

The recording comes from ``tests/independent_relay.py`` (no ipb_sim import): a force-driven
cart (2 kg, 4 N s/m, 5 N per unit) held near a stepping set point by a relay with hysteresis,
dry friction 0.7 N moving towards +x and 0.3 N towards -x, 20 s at 150 Hz.  While the cart
moves that is 0.5 N of symmetric friction plus a constant -0.2 N, which a tilt or an amplifier
offset would add alike: the diagnosis must find both parts and name the three causes, with the
friction in each direction that the unequal-friction cause means.
"""
import pytest

from cart_force_rig import cart_force_rig
from independent_plant import CART_FORCE
from independent_relay import RelayCart, set_point_steps
from ipb_sim.diagnose.data import uniform_recording
from ipb_sim.diagnose.pipeline import diagnose

RATE = 150.0
F_PLUS, F_MINUS = 0.7, 0.3  # N


@pytest.fixture(scope="module")
def result():
    rig = cart_force_rig()
    t, q, u = RelayCart(CART_FORCE, F_PLUS, F_MINUS, rate_hz=RATE).record(set_point_steps(int(20 * RATE), RATE))
    return diagnose(uniform_recording(t, q, t, u, name="relay"), rig, discover=False).result


def test_the_relay_loop_reverses_the_cart_in_both_directions():
    t, q, u = RelayCart(CART_FORCE, F_PLUS, F_MINUS, rate_hz=RATE).record(set_point_steps(int(20 * RATE), RATE))
    assert q[:, 0].min() < -0.04 and q[:, 0].max() > 0.04
    assert (u > 0).mean() > 0.3 and (u < 0).mean() > 0.3


def test_both_parts_of_the_unequal_friction_are_found(result):
    found = {f["effect"]: f for f in result["findings"]}
    assert set(found) == {"cart_coulomb_friction", "track_tilt"}
    assert found["cart_coulomb_friction"]["parameters"]["force"] == pytest.approx(0.5 * (F_PLUS + F_MINUS), rel=0.05)
    force = found["track_tilt"]["constant_force"]
    assert force["force"] == pytest.approx(0.5 * (F_MINUS - F_PLUS), rel=0.05)
    split = force["unequal_friction"]
    assert split["friction_plus"] == pytest.approx(F_PLUS, rel=0.05)
    assert split["friction_minus"] == pytest.approx(F_MINUS, rel=0.05)


def test_the_constant_force_names_its_three_causes_and_the_experiment(result):
    tilt = next(f for f in result["findings"] if f["effect"] == "track_tilt")
    words = tilt["summary"]
    assert words.startswith("A constant force of ") and "track tilt of" in words
    assert "amplifier offset of" in words and "friction unequal in the two directions (" in words and "N moving towards +x" in words
    assert tilt["experiment"] in words and "spirit level" in tilt["experiment"]
