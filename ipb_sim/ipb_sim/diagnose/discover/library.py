"""The library of candidate terms the residual force is regressed on (documented and extensible).

Every :class:`LibraryTerm` is a force on the cart or a torque at the pivot,
``coefficient * expression`` in the language of :mod:`ipb_sim.expression`
(so a selected term is, word for word, a ``term`` effect of the rig file),
with the words a report uses for it.  ``family`` names the physics (what
the suite scores); ``sign`` tells the words which sign of the coefficient
they describe (``-1``: the words are for a negative coefficient, e.g. a
restoring spring ``-k theta``).

=========================  =====  ===================================  ============================
expression                 on     family                               words (for the usual sign)
=========================  =====  ===================================  ============================
``theta``                  pivot  pivot_spring                         restoring torque ∝ angle
``theta**3``               pivot  pivot_stiffening_spring              restoring torque ∝ angle³
``sin(theta)``             pivot  gravity_torque                       gravity torque differs (m g l)
``x``                      pivot  pivot_torque_cart_position           torque ∝ cart position
``x_dot``                  pivot  pivot_torque_cart_speed              torque ∝ cart speed
``u``                      pivot  pivot_torque_input                   torque ∝ motor input
``cos(theta)*theta_dot``   pivot  angle_dependent_pivot_damping        damping ∝ cos θ
``cos(theta)*tanh(..)``    pivot  load_dependent_pivot_friction        dry friction ∝ bearing load
``tanh(theta_dot/0.01)``   pivot  pivot_coulomb (catalogue)            dry pivot friction
``theta_dot*abs(..)``      pivot  pivot_quadratic_drag (catalogue)     air drag
``x``                      cart   cart_spring                          restoring force ∝ position
``x**3``                   cart   cart_stiffening_spring               restoring force ∝ position³
``x**2*x_dot``             cart   position_dependent_cart_friction     viscous friction ∝ x²
``abs(x)*tanh(..)``        cart   position_dependent_cart_coulomb      dry friction ∝ |x|
``theta_dot**2*tanh(..)``  cart   pendulum_load_cart_friction          dry friction ∝ θ̇² (load)
``cos(theta)*tanh(..)``    cart   pendulum_weight_cart_friction        dry friction ∝ cos θ
``x_dot*abs(x_dot)``       cart   cart_quadratic_drag                  quadratic drag
``x*u``                    cart   position_dependent_motor_gain        motor force varies along x
``sin(theta)``             cart   cart_force_pendulum_angle            force ∝ sin θ
``theta_dot**2*sin(..)``   cart   centripetal_coupling                 centripetal reaction (m l)
``tanh(x_dot/0.005)``      cart   cart_coulomb (catalogue)             dry cart friction
=========================  =====  ===================================  ============================

Forms that equal another one plus a nominal feature are left out (e.g.
``theta**2*theta_dot`` is ``2 (theta_dot - cos(theta)*theta_dot)`` to third
order, and ``theta_dot`` is the nominal viscous friction): two columns that
are the same after the projection below only let the regression fit noise
with a cancelling pair.

The nominal model's own terms (inertias, viscous frictions, motor gain and
back-EMF, encoder offset) are not in the library: they are projected out of
the regression (:mod:`.sparse_fit`) because the nominal refit already fits
them.  Catalogue effects are in it so a catalogue-like residual is not
mistaken for new physics (they are never proposed as a ``term``: the
catalogue search already tried them).

**Adding a term.**  Register your own with :func:`add` in a module you
import before diagnosing, the way you add an effect plug-in::

    from ipb_sim.diagnose.discover.library import LibraryTerm, add
    add(LibraryTerm("pivot", "sin(2*theta)", "pivot_double_angle",
                    "a torque periodic twice per turn", "N m", hint="an eccentric mass", sign=1))
"""
from dataclasses import dataclass

from ipb_msgs.errors import IpbError

from ...expression import array_function, canonical

ON = ("cart", "pivot")


@dataclass(frozen=True)
class LibraryTerm:
    """One candidate term (module docstring).

    Parameters
    ----------
    on : str
        ``"cart"`` (force [N]) or ``"pivot"`` (torque [N m]).
    expression : str
        In :mod:`ipb_sim.expression`'s language.
    family : str
        Short name of the physics (scored by the discovery suite).
    words : str
        What the term is, for the usual sign of its coefficient.
    unit : str
        Unit of the coefficient.
    hint : str
        Where it may come from on a bench ("" for none).
    sign : int
        Sign of the coefficient the words describe (+1 or -1).
    catalogue : str
        Name of the catalogue effect with this form ("" if none): never proposed.
    dissipative : bool
        A friction or drag: with the sign ``sign`` it takes energy out of the motion at every
        state, with the other sign it would put energy in.  Such a fit is not that friction
        (it stands in for something else, e.g. a drive nonlinearity) and is never a finding.
    """

    on: str
    expression: str
    family: str
    words: str
    unit: str
    hint: str = ""
    sign: int = -1
    catalogue: str = ""
    dissipative: bool = False

    def function(self):
        """``f(x, theta, x_dot, theta_dot, u) -> array`` of the expression."""
        return array_function(self.expression)

    @property
    def key(self):
        """``(on, canonical expression)``."""
        return self.on, canonical(self.expression)


class LibraryError(IpbError, ValueError):
    """A library term is malformed or already present."""


_CART_EPS = "0.005"   # the catalogue's Coulomb regularisation speeds (ipb_sim.effects.coulomb)
_PIV_EPS = "0.01"

_TERMS = [
    LibraryTerm("pivot", "theta", "pivot_spring", "a restoring torque proportional to the pendulum angle",
                "N m/rad", "a spring at the pivot, e.g. the encoder cable"),
    LibraryTerm("pivot", "theta**3", "pivot_stiffening_spring",
                "a restoring torque growing with the cube of the pendulum angle", "N m/rad^3",
                "a stiffening spring at the pivot (a cable that tightens at large angles)"),
    LibraryTerm("pivot", "sin(theta)", "gravity_torque",
                "an extra gravity-like torque proportional to sin(theta)", "N m",
                "m g l differs from the rig file (centre of mass further from the pivot, or a heavier rod)"),
    LibraryTerm("pivot", "x", "pivot_torque_cart_position", "a torque on the pendulum proportional to the "
                "cart position", "N m/m", "a cable from the track to the pendulum", sign=1),
    LibraryTerm("pivot", "x_dot", "pivot_torque_cart_speed", "a torque on the pendulum proportional to the "
                "cart speed", "N m s/m", "air flow or a cable dragged by the cart", sign=1),
    LibraryTerm("pivot", "u", "pivot_torque_input", "a torque on the pendulum proportional to the motor "
                "input", "N m/V", "motor vibration or electrical cross-talk into the angle", sign=1),
    LibraryTerm("pivot", "cos(theta)*theta_dot", "angle_dependent_pivot_damping",
                "pivot damping that varies with the angle as cos(theta)", "N m s/rad",
                "a bearing whose drag depends on the rod's weight on it"),
    LibraryTerm("pivot", f"cos(theta)*tanh(theta_dot/{_PIV_EPS})", "load_dependent_pivot_friction",
                "dry pivot friction proportional to the rod's weight on the bearing (cos theta)", "N m",
                "a bearing whose friction grows with its load"),
    LibraryTerm("pivot", f"tanh(theta_dot/{_PIV_EPS})", "pivot_coulomb", "dry (Coulomb) friction at the pivot",
                "N m", catalogue="pendulum_coulomb_friction"),
    LibraryTerm("pivot", "theta_dot*abs(theta_dot)", "pivot_quadratic_drag", "quadratic air drag on the "
                "pendulum", "N m s^2", catalogue="pendulum_air_drag"),
    LibraryTerm("cart", "x", "cart_spring", "a restoring force proportional to the cart position", "N/m",
                "a cable or spring pulling the cart back to the track centre"),
    LibraryTerm("cart", "x**3", "cart_stiffening_spring", "a restoring force growing with the cube of the "
                "cart position", "N/m^3", "a cable that tightens near the track ends"),
    LibraryTerm("cart", "x**2*x_dot", "position_dependent_cart_friction", "viscous cart friction growing "
                "with the distance from the track centre (x^2)", "N s/m^3",
                "a rail that is dirtier or tighter towards its ends", dissipative=True),
    LibraryTerm("cart", f"abs(x)*tanh(x_dot/{_CART_EPS})", "position_dependent_cart_coulomb",
                "dry cart friction growing with the distance from the track centre", "N/m",
                "a rail that is tighter towards its ends", dissipative=True),
    LibraryTerm("cart", f"theta_dot**2*tanh(x_dot/{_CART_EPS})", "pendulum_load_cart_friction",
                "dry cart friction growing with the pendulum's centripetal load (theta_dot^2)", "N s^2/rad^2",
                "cart bearings loaded by the swinging pendulum", dissipative=True),
    LibraryTerm("cart", f"cos(theta)*tanh(x_dot/{_CART_EPS})", "pendulum_weight_cart_friction",
                "dry cart friction that follows the pendulum's weight on the cart (cos theta)", "N",
                "cart bearings loaded by the pendulum"),
    LibraryTerm("cart", "x_dot*abs(x_dot)", "cart_quadratic_drag", "quadratic drag on the cart", "N s^2/m^2",
                "air drag or a cable dragged along", dissipative=True),
    LibraryTerm("cart", "x*u", "position_dependent_motor_gain", "a motor force per volt that changes along "
                "the track", "N/(V m)", "a belt whose tension (or a pulley whose radius) varies along the track",
                sign=1),
    LibraryTerm("cart", "sin(theta)", "cart_force_pendulum_angle", "a force on the cart proportional to "
                "sin(theta)", "N", "a cable between the pendulum and the cart", sign=1),
    LibraryTerm("cart", "theta_dot**2*sin(theta)", "centripetal_coupling", "an extra centripetal reaction of "
                "the pendulum on the cart (theta_dot^2 sin theta)", "N s^2/rad^2",
                "m l (pendulum mass times centre-of-mass distance) differs from the rig file", sign=1),
    LibraryTerm("cart", f"tanh(x_dot/{_CART_EPS})", "cart_coulomb", "dry (Coulomb) friction on the cart", "N",
                catalogue="cart_coulomb_friction"),
]


def terms(on=None):
    """The library's terms (all, or those acting ``on`` the cart / the pivot), in order."""
    return [t for t in _TERMS if on is None or t.on == on]


def add(term):
    """Add a :class:`LibraryTerm` (checks its expression); returns it."""
    if term.on not in ON:
        raise LibraryError(f"on must be one of {ON}, got {term.on!r}")
    if term.sign not in (1, -1):
        raise LibraryError("sign must be +1 or -1")
    if any(t.key == term.key for t in _TERMS):
        raise LibraryError(f"the library already has {term.on}: {term.expression}")
    term.function()  # raises ExpressionError when the expression is outside the language
    _TERMS.append(term)
    return term


def remove(term):
    """Remove a previously added term (tests, notebooks)."""
    _TERMS[:] = [t for t in _TERMS if t.key != term.key]
