"""Coulomb (dry) friction at the pivot and on the cart, smoothly regularised.

Ideal Coulomb friction ``-F_c sign(v)`` is discontinuous at ``v = 0``: a
fixed-step RK4 integrator (500 Hz, 2 ms) loses its order there and the
sign flips every step while the body is at rest (chatter).  We use

    F = -F_c tanh(v / v_eps)

which equals ``-F_c sign(v)`` to within 0.1 % for ``|v| > 4 v_eps`` and is
smooth, so RK4 keeps its accuracy.  Near ``v = 0`` it acts as a viscous
damper of coefficient ``F_c / v_eps``; explicit RK4 stays stable while
``h F_c / (v_eps m_eff) < 2.78`` (real-axis stability limit).  The defaults
below keep that far from the limit for the rigs shipped here (thesis:
pendulum ``J = 0.0107 kg m^2``, 0.01 N m -> ``h lambda = 0.19``; cart
``M = 316 kg`` incl. reflected motor inertia) and even for a bare 1 kg cart
with 1 N friction (``h lambda = 0.4``).  The price: no true stiction; a body
near rest creeps with speed ``~ v_eps * (applied / F_c)`` instead of sticking.
``v_eps`` is far below what the encoders resolve at 500 Hz (one count per
sample is 0.31 rad/s at the pivot, 1.9 mm/s at the cart), so the creep is
invisible in recorded data.
"""
import math

from ..terms import Term
from ._checks import require_nonnegative

#: Regularisation speed of the pivot friction [rad/s].
PENDULUM_SPEED_EPS = 0.01
#: Regularisation speed of the cart friction [m/s].
CART_SPEED_EPS = 0.005


class PendulumCoulombFriction(Term):
    """Dry friction torque at the pivot, ``tau = -T tanh(theta' / 0.01 rad/s)`` (T = ``torque``).

    Under it a free swing about hanging loses a fixed amplitude per cycle,
    ``4 T / (m g l)`` rad (small angles), instead of a fixed fraction.
    """

    name = "pendulum_coulomb_friction"
    param_names = ("torque",)
    units = {"torque": "N m"}
    zero_force_param = "torque"

    def __init__(self, **params):
        super().__init__(**params)
        require_nonnegative(self, "torque")

    @staticmethod
    def force(x, th, xd, thd, u, p, i):
        return 0.0, -p[i] * math.tanh(thd / 0.01)  # PENDULUM_SPEED_EPS (numba needs a literal)


class CartCoulombFriction(Term):
    """Dry friction force on the cart, ``F = -F_c tanh(x' / 0.005 m/s)`` (F_c = ``force``)."""

    name = "cart_coulomb_friction"
    param_names = ("force",)
    units = {"force": "N"}
    zero_force_param = "force"

    def __init__(self, **params):
        super().__init__(**params)
        require_nonnegative(self, "force")

    @staticmethod
    def force(x, th, xd, thd, u, p, i):
        return -p[i] * math.tanh(xd / 0.005), 0.0  # CART_SPEED_EPS
