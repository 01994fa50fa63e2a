"""Tests of ipb_sim.diagnose.model: which parameters a nominal refit frees."""
import numpy as np

from cart_force_rig import CART_FORCE_RIG as CART_FORCE
from ipb_sim.diagnose.model import FitModel
from ipb_sim.plant import Plant
from ipb_msgs.rig import load_rig, rig_from_dict


def test_a_cart_alone_cannot_tell_its_mass_from_its_drive_gain():
    # Scaling gain, friction, mass and an added constant force (a tilt) together leaves the motion alone.
    t = np.arange(0, 4, 1 / 150)
    u = 0.5 * np.sign(np.sin(np.pi * t))
    runs = []
    for s in (1.0, 2.0):
        rig = rig_from_dict({**CART_FORCE, "cart": {"mass": 2.0 * s, "viscous_friction": 4.0 * s},
                             "actuator": {"type": "force", "gain": 5.0 * s, "input_limit": 10.0},
                             "effects": [{"name": "track_tilt", "angle": 0.01}]})
        runs.append(Plant(rig).simulate([0, 0, 0, 0], t, u))
    np.testing.assert_allclose(runs[0], runs[1], atol=1e-12)


def test_cart_only_refit_holds_the_mass_cart_and_pendulum_frees_it():
    cart = FitModel(rig_from_dict(CART_FORCE))
    cart.add_nominal_params()
    assert "cart.moving_mass" not in cart.free and "actuator.gain" in cart.free
    full = FitModel(load_rig("thesis"))
    full.add_nominal_params()
    assert "cart.moving_mass" in full.free
