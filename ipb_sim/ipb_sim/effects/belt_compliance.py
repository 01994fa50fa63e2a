"""Elastic timing belt between the drive pulley and the cart.

The nominal model treats the belt as rigid: the motor's reflected inertia
``J_m / r^2`` moves with the cart.  A real GT2 belt stretches, so the motor
side (pulley angle times radius, ``x_motor``) and the cart are two masses
joined by a spring-damper of stiffness ``k`` [N/m] and damping ``c`` [N s/m]:

    M_motor x_motor'' = F_motor(u, x_motor') - F_belt
    (cart-pendulum equations with F + F_belt on the cart)
    F_belt = k (x_motor - x) + c (x_motor' - x')

This needs two extra states; there is no honest 4-state equivalent because
the resonance (``sqrt(k / m_eff)`` with the reduced mass
``m_eff = M_motor M_cart / (M_motor + M_cart)``) is a mode of its own.  The
term therefore has no ``force``: it sets ``compliant_drive`` and the
integrator (:mod:`ipb_sim.integrator`) switches to the 6-state model, in
which the actuator terms (``dc_motor``) push the motor side at the
motor-side speed and every other force acts on the cart.  It needs a
``dc_motor`` actuator with ``inertia > 0``.  Explicit RK4 at step ``h`` is
stable for ``h sqrt(k / m_eff) < 2.8``: at 2 ms that allows ``k`` up to about
1.4e6 N/m on the thesis cart (``m_eff`` between the bare 0.71 kg cart and 0.79 kg
with the pendulum; the 315 kg reflected motor inertia barely moves).
"""
from ..terms import Term, TermError
from ._checks import require_nonnegative


class BeltCompliance(Term):
    """Belt spring ``stiffness`` [N/m] and ``damping`` [N s/m] between motor pulley and cart."""

    name = "belt_compliance"
    param_names = ("stiffness", "damping")
    units = {"stiffness": "N/m", "damping": "N s/m"}
    has_force = False
    compliant_drive = True

    def __init__(self, **params):
        super().__init__(**params)
        require_nonnegative(self, "damping")
        if self.params["stiffness"] <= 0:
            raise TermError(f"{self.name}.stiffness must be positive, got {self.params['stiffness']!r}")
