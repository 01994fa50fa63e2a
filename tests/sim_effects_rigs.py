"""Small rigs for the effect tests (helper, not a test module).

Numbers are the thesis rig's (ipb_msgs/rigs/thesis.yaml) unless a test needs
a simpler system with a closed-form answer (no friction, no motor inertia).
"""
import copy

from ipb_msgs.rig import load_rig, rig_from_dict

THESIS = load_rig("thesis").to_dict()


def thesis(effects=(), **overrides):
    """The thesis rig with ``effects`` and dotted overrides."""
    data = copy.deepcopy(THESIS)
    data["effects"] = [dict(e) for e in effects]
    rig = rig_from_dict(data)
    return rig.with_overrides(overrides) if overrides else rig


def swing_rig(effects=(), viscous=0.0):
    """Thesis pendulum on a fixed cart, no actuator, pivot friction ``viscous`` [N m s/rad]."""
    data = copy.deepcopy(THESIS)
    data.pop("actuator")
    data["cart"]["fixed"] = True
    data["pendulum"]["viscous_friction"] = viscous
    data["effects"] = [dict(e) for e in effects]
    return rig_from_dict(data)


def force_rig(effects=(), pendulum=True, cart_mass=1.0):
    """Frictionless cart driven by an ideal force (1 N per unit), optionally with the pendulum."""
    data = copy.deepcopy(THESIS)
    data["actuator"] = {"type": "force", "gain": 1.0}
    data["cart"] = {"mass": cart_mass, "viscous_friction": 0.0, "fixed": False}
    if pendulum:
        data["pendulum"]["viscous_friction"] = 0.0
    else:
        data.pop("pendulum")
    data["track"]["length"] = 1e3  # no end stops in reach
    data["effects"] = [dict(e) for e in effects]
    return rig_from_dict(data)
