"""ipb's rig of the force-driven cart alone that ``independent_plant.CART_FORCE`` simulates.

The cart-only diagnosis tests fit this rig to recordings of that generator: 2 kg, 4 N s/m,
5 N per unit of input (limit 10), encoder 10 000 counts per revolution on a 6 mm pulley.
"""
from ipb_msgs.rig import rig_from_dict

#: The rig as a dict (tests vary single sections of it).
CART_FORCE_RIG = {"name": "cart_force", "gravity": 9.81, "cart": {"mass": 2.0, "viscous_friction": 4.0},
                  "actuator": {"type": "force", "gain": 5.0, "input_limit": 10.0},
                  "encoders": {"counts_per_rev": 10000, "cart_pulley_radius": 0.006}, "track": {"length": 3.0}}


def cart_force_rig(**sections):
    """The rig, with whole sections replaced by ``sections`` (e.g. ``track={"length": 2.0}``)."""
    return rig_from_dict({**CART_FORCE_RIG, **sections})
