"""A track that is not level: gravity has a component along it.

Let the track be turned by ``alpha`` (= ``angle`` [rad]) counter-clockwise
seen from the camera, i.e. positive ``alpha`` raises the +x end.  In track
coordinates gravity is ``g (-sin alpha, -cos alpha)``; ``theta`` stays
measured from the track's normal.  A point at track coordinates ``(a, b)``
is at height ``a sin alpha + b cos alpha``, so with the bob at
``(x + l sin theta, -l cos theta)`` the potential energy is

    V = (m_c + m) g x sin(alpha) - m g l cos(theta + alpha)

where ``m_c`` is the mass that *translates* with the cart (``cart.mass``; the
motor's reflected inertia has no weight along the track).  The nominal model
already contains ``-m g l cos(theta)``, so this term adds the difference as
generalised forces ``-dV/dq``:

    F   = -(m_c + m) g sin(alpha)
    tau = -m g l (sin(theta + alpha) - sin(theta))

Consequences checked in the tests: with the cart held, the pendulum hangs at
``theta = -alpha`` (plumb); a frictionless cart with no reflected inertia
slides down at ``g sin(alpha)`` with the pendulum staying normal to the track.
The term reads ``m_c, m, l, g`` from the plant's ``core`` array
(``uses_core``), so refits of those stay consistent.
"""
import math

from ..terms import Term


class TrackTilt(Term):
    """Track inclined by ``angle`` [rad] (positive raises the +x end)."""

    name = "track_tilt"
    param_names = ("angle",)
    units = {"angle": "rad"}
    zero_force_param = "angle"
    uses_core = True

    @staticmethod
    def force(x, th, xd, thd, u, p, i, core):
        a = p[i]
        m, l, g, m_cart = core[1], core[2], core[4], core[7]
        return (-(m_cart + m) * g * math.sin(a),
                -m * g * l * (math.sin(th + a) - math.sin(th)))

    def potential_energy(self, x, th, core):
        """Tilt's change of the potential energy [J] relative to a level track."""
        a = self.params["angle"]
        m, l, g, m_cart = core[1], core[2], core[4], core[7]
        return (m_cart + m) * g * x * math.sin(a) - m * g * l * (math.cos(th + a) - math.cos(th))
