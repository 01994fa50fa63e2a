"""Dead zone of the motor drive: small commands do not move the motor.

H-bridge drivers and gear motors with static friction do not respond to
small voltages.  We use the standard continuous dead zone

    u_eff = 0                      for |u| <= u_0
    u_eff = u - u_0 sign(u)        for |u| >  u_0

(u_0 = ``threshold`` [V]); continuous in both ``u`` and ``u_0`` so it can be
fitted with gradient methods.  It acts on the commanded input array in
:meth:`ipb_sim.plant.Plant.simulate` (before saturation); ``Plant.step`` and
``Plant.derivatives`` take the input as already transformed.
"""
import numpy as np

from ..terms import Term
from ._checks import require_nonnegative


class VoltageDeadzone(Term):
    """Input dead zone of half-width ``threshold`` [V] (input units for a force rig)."""

    name = "voltage_deadzone"
    param_names = ("threshold",)
    units = {"threshold": "V"}
    has_force = False

    def __init__(self, **params):
        super().__init__(**params)
        require_nonnegative(self, "threshold")

    def transform_input(self, t, u):
        u = np.asarray(u, dtype=float)
        u0 = self.params["threshold"]
        return np.sign(u) * np.maximum(np.abs(u) - u0, 0.0)
