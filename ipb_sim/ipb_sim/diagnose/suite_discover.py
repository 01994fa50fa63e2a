"""Term-discovery suite: physics outside the catalogue, inside and outside the term library (issue 14).

Recordings are made exactly like :mod:`.suite`'s (thesis rig, perturbed
nominal parameters, jittered 500 Hz stamps, quantised encoders, the
excitations of :func:`.suite.excitation`); the hidden physics is a ``term``
effect of the case's rig (so the truth is a rig file ``ipb simulate``
accepts) or, for the offset centre of mass, a changed rig value.

* **Group 1, in the library** (:data:`IN_LIBRARY`): pivot springs (linear,
  stiffening), cos(theta)-dependent pivot damping, pivot friction growing
  with the bearing load, a cart
  spring, position-dependent cart friction, cart friction growing with the
  pendulum's load, a position-dependent motor gain, quadratic cart drag, a
  gravity-like torque (:data:`IN_LIBRARY_LATER`).  The diagnoser must name
  the family with the coefficient within 25 %.
* **Absorbed**: an offset centre of mass, which the nominal refit explains to
  the noise level (:data:`COM_FACTOR`); nothing may be proposed.
* **Group 2, outside both** (:data:`OUTSIDE`): a detent at the pivot, pivot
  cogging, a pivot torque growing with cart position times angle, belt-tooth
  ripple at two pitches, a bump on the track, a magnet at the track centre,
  a quadratic motor characteristic, a Stribeck hump, angle-dependent motor
  gain.  Nothing may be proposed.
* **Nulls** (:data:`NULLS`): no hidden physics.

Sizes are a few times the catalogue suite's (forces of a few hundredths of
a newton on the cart, 1e-4 .. 1e-2 N m at the pivot); each case's
concealment (refit residual over the encoder noise, and the refit's match
of the swing-decay / speed-per-volt / drift / response-lag aggregates) is
measured and printed by ``benchmarks/diagnose_discover_score.py``.
"""
from dataclasses import dataclass, field

import numpy as np

from . import suite


@dataclass
class DiscoverCase:
    """One case: its :class:`suite.Case`, group, and the truth the scoring compares with."""

    case: suite.Case
    group: str                   # "library", "outside", "null", "absorbed" (the refit explains it)
    family: str = ""             # library family of the truth (group "library")
    on: str = ""
    coefficient: float = 0.0     # the truth's coefficient in the library term's form
    extra: dict = field(default_factory=dict)


def _term(on, expression, coefficient):
    return {"name": "term", "on": on, "expression": expression, "coefficient": coefficient}


#: name -> (on, expression, coefficient, family, excitation).
IN_LIBRARY = {
    "pivot_spring_1": ("pivot", "theta", -0.02, "pivot_spring", "steps_swing"),
    "pivot_spring_2": ("pivot", "theta", -0.01, "pivot_spring", "steps_swing"),
    "pivot_stiffening_spring": ("pivot", "theta**3", -0.02, "pivot_stiffening_spring", "steps_swing"),
    "cos_theta_damping": ("pivot", "cos(theta)*theta_dot", -0.002, "angle_dependent_pivot_damping",
                          "steps_swing"),
    "load_dependent_pivot_friction": ("pivot", "cos(theta)*tanh(theta_dot/0.01)", -3e-4,
                                      "load_dependent_pivot_friction", "steps_swing"),
    "cart_spring_1": ("cart", "x", -1.0, "cart_spring", "steps"),
    "cart_spring_2": ("cart", "x", -2.0, "cart_spring", "steps_swing"),
    "position_dependent_cart_friction": ("cart", "x**2*x_dot", -1000.0, "position_dependent_cart_friction",
                                         "steps"),
    "pendulum_load_cart_friction": ("cart", "theta_dot**2*tanh(x_dot/0.005)", -0.02,
                                    "pendulum_load_cart_friction", "steps_swing"),
    "position_dependent_motor_gain": ("cart", "x*u", 0.5, "position_dependent_motor_gain", "steps_swing"),
    "cart_quadratic_drag": ("cart", "x_dot*abs(x_dot)", -50.0, "cart_quadratic_drag", "steps"),
}

#: Library cases added later (seeds after the nulls'): a gravity-like torque, which (unlike the offset
#: centre of mass below) changes m g l without changing m l.
IN_LIBRARY_LATER = {
    "extra_gravity_torque": ("pivot", "sin(theta)", -0.01, "gravity_torque", "steps_swing"),
}

#: Offset centre of mass: com_distance x this factor (inertia about the centre of mass unchanged).
#: Group "absorbed": the nominal refit explains it to the noise level (refit residual 1.0x the
#: encoder noise), because the pivot equation divided by m l,
#: ``(J / m l) theta'' + cos(theta) x'' - g sin(theta) + (b / m l) theta' = 0``, is matched exactly by
#: the refit's free pivot inertia and viscous friction scaled by 1 / COM_FACTOR; only the pendulum's
#: reaction on the cart (4 % of m l theta'') differs, and the drive's back-EMF damping hides it.  The
#: right answer is that nothing is missing (no term proposed).
COM_FACTOR = 1.04

#: name -> (on, expression, coefficient, excitation): physics neither the catalogue nor the library has.
OUTSIDE = {
    "pivot_detent": ("pivot", "tanh(theta/0.005)", -3e-4, "steps_swing"),
    "pivot_cogging": ("pivot", "sin(40*theta)", 3e-4, "steps_swing"),
    "pivot_torque_x_theta": ("pivot", "x*theta", -0.02, "steps_swing"),
    "belt_ripple_2mm": ("cart", "sin(3141.6*x)", 0.05, "steps"),
    "belt_ripple_10mm": ("cart", "sin(628.32*x)", 0.05, "steps"),
    "track_bump": ("cart", "exp(-((x - 0.03)/0.01)**2)", -0.1, "steps"),
    "centre_magnet": ("cart", "tanh(x/0.002)", -0.05, "steps"),
    "quadratic_motor": ("cart", "u*abs(u)", 0.005, "steps"),
    "stribeck_hump": ("cart", "tanh(x_dot/0.002) - tanh(x_dot/0.02)", -0.05, "steps"),
    "angle_dependent_motor_gain": ("cart", "cos(theta)*u", 0.2, "steps_swing"),
}

NULLS = ("swing", "steps", "chirp", "steps_swing")


def discover_cases(seed=0, duration=16.0):
    """Every case of the suite (list of :class:`DiscoverCase`), seeds ``seed * 1000 + 500 + k``."""
    out, k = [], 0

    def seed_k():
        nonlocal k
        k += 1
        return seed * 1000 + 500 + k

    for name, (on, expr, coef, family, exc) in IN_LIBRARY.items():
        out.append(DiscoverCase(suite.Case(name, [_term(on, expr, coef)], exc, seed_k(), duration),
                                "library", family, on, coef))
    s = seed_k()
    perturb = suite.perturbation(np.random.default_rng(s))
    perturb["pendulum.com_distance"] = COM_FACTOR
    base = suite.load_rig("thesis")
    m, l, g = base.pendulum["mass"], base.pendulum["com_distance"], base.gravity
    out.append(DiscoverCase(suite.Case("offset_centre_of_mass", [], "steps_swing", s, duration, perturb),
                            "absorbed", "gravity_torque", "pivot", -m * g * l * (COM_FACTOR - 1)))
    for name, (on, expr, coef, exc) in OUTSIDE.items():
        out.append(DiscoverCase(suite.Case(name, [_term(on, expr, coef)], exc, seed_k(), duration), "outside",
                                on=on, coefficient=coef))
    for j, exc in enumerate(NULLS, 1):
        out.append(DiscoverCase(suite.Case(f"null_{j}_{exc}", [], exc, seed_k(), duration), "null"))
    # Added after the others so that their seeds stay as they were.
    for name, (on, expr, coef, family, exc) in IN_LIBRARY_LATER.items():
        out.append(DiscoverCase(suite.Case(name, [_term(on, expr, coef)], exc, seed_k(), duration),
                                "library", family, on, coef))
    return out
