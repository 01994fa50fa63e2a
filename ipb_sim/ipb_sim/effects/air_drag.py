"""Quadratic aerodynamic drag on the swinging pendulum.

A rod or bob moving through air at Reynolds numbers of a few thousand feels
a drag force ``~ rho C_d A v^2 / 2``, i.e. a pivot torque quadratic in the
rate: ``tau = -c theta' |theta'|``.  Over one small swing
``theta = A sin(w t)`` it removes ``(8/3) c w^2 A^3`` joules, so its share of
the decay grows with amplitude (viscous loss grows as ``A^2``, Coulomb as
``A``): that is its signature.
"""
from ..terms import Term
from ._checks import require_nonnegative


class PendulumAirDrag(Term):
    """Pivot torque ``-c theta' |theta'|`` (c = ``coefficient`` [N m s^2])."""

    name = "pendulum_air_drag"
    param_names = ("coefficient",)
    units = {"coefficient": "N m s^2"}
    zero_force_param = "coefficient"

    def __init__(self, **params):
        super().__init__(**params)
        require_nonnegative(self, "coefficient")

    @staticmethod
    def force(x, th, xd, thd, u, p, i):
        return 0.0, -p[i] * thd * abs(thd)
