"""Plug-in terms of the plant model: every force, torque and input/output effect.

A term is a small class (template method pattern).  The plant sums the
generalised forces of its terms; a term may also reshape the input before the
plant sees it or the measurement after.  To add physics, subclass
:class:`Term`, set ``name``, ``param_names`` and ``units``, and override what
applies::

    force(x, th, xd, thd, u, p, i) -> (F [N], tau [N m])
        static, pure scalar math on floats (it is compiled by numba); the
        term's parameters are ``p[i]``, ``p[i + 1]``, ... in ``param_names``
        order, ``u`` is the saturated input (V for a DC motor).
    added_cart_inertia() -> kg        mass moving with the cart (reflected inertia)
    transform_input(t, u) -> u        on whole input arrays (delays, dead zones)
    transform_measurement(t, q) -> q  on (n, 2) measured [x, theta] arrays

Rig files name a term the way they name a control law (one idiom,
:mod:`ipb_msgs.plugins`): the built-in table :data:`BUILTIN` (the nominal
terms and the effect catalogue, :mod:`ipb_sim.effects`), a name an installed
package adds in the entry-point group ``ipb.effects``, or
``my_pkg.my_module:MyTerm`` written out.  To add your own effect:

1. subclass :class:`Term` in your module (``name``, ``param_names``,
   ``units``, and the methods above that apply; raise :class:`TermError` on
   bad parameters);
2. either write ``name: my_pkg.my_module:MyTerm`` in the rig's ``effects:``
   list, or give it a short name in your package's ``setup.py``:
   ``entry_points={"ipb.effects": ["my_term = my_pkg.my_module:MyTerm"]}``
   and ``pip install -e .`` it;
3. ``ipb rig check my_rig.yaml`` and ``ipb simulate`` use it; a test in the
   style of ``tests/test_sim_effects_*.py`` checks it against a closed form.
"""
import math

import numpy as np
from ipb_msgs.errors import IpbError

from ipb_msgs.plugins import plugin_names, resolve


class TermError(IpbError, ValueError):
    """A term was given unknown, missing or non-finite parameters."""


#: Entry-point group through which installed packages add term names.
ENTRY_POINT_GROUP = "ipb.effects"

#: Built-in terms: the nominal model's, then the effect catalogue (``ipb_sim.effects``).
BUILTIN = {
    "cart_viscous_friction": "ipb_sim.terms:CartViscousFriction",
    "pendulum_viscous_friction": "ipb_sim.terms:PendulumViscousFriction",
    "dc_motor": "ipb_sim.terms:DCMotor",
    "force_actuator": "ipb_sim.terms:ForceActuator",
    "pendulum_coulomb_friction": "ipb_sim.effects.coulomb:PendulumCoulombFriction",
    "cart_coulomb_friction": "ipb_sim.effects.coulomb:CartCoulombFriction",
    "pendulum_air_drag": "ipb_sim.effects.air_drag:PendulumAirDrag",
    "input_delay": "ipb_sim.effects.input_delay:InputDelay",
    "voltage_deadzone": "ipb_sim.effects.deadzone:VoltageDeadzone",
    "pendulum_encoder_slip": "ipb_sim.effects.encoder_slip:PendulumEncoderSlip",
    "belt_compliance": "ipb_sim.effects.belt_compliance:BeltCompliance",
    "track_tilt": "ipb_sim.effects.track_tilt:TrackTilt",
    # ``coefficient * expression`` on the cart or the pivot: what ipb diagnose's term search writes.
    "term": "ipb_sim.effects.expression_term:ExpressionTerm",
}


def term_class(name):
    """The term class called ``name`` (see the module docstring); raises :class:`TermError`."""
    cls = resolve(name, BUILTIN, ENTRY_POINT_GROUP, TermError, "term")
    if not (isinstance(cls, type) and issubclass(cls, Term)):
        raise TermError(f"term {name!r}: {cls!r} is not a subclass of ipb_sim.terms.Term")
    return cls


def registered_names():
    """Built-in term names plus those installed packages add through :data:`ENTRY_POINT_GROUP`."""
    return plugin_names(BUILTIN, ENTRY_POINT_GROUP)


class Term:
    """Base class of every plant term; see the module docstring."""

    name = ""
    param_names = ()
    units = {}
    #: True when the term changes the generalised forces (``force`` is used).
    has_force = True
    #: Name of a parameter at whose value 0 ``force`` returns exactly ``(0, 0)`` for finite
    #: states (a size: a friction force, a tilt angle), or None.  The compiled integrator
    #: skips the term then (:mod:`ipb_sim.integrator`).
    zero_force_param = None

    def __init__(self, **params):
        missing = [k for k in self.param_names if k not in params]
        unknown = [k for k in params if k not in self.param_names]
        if missing or unknown:
            raise TermError(f"{self.name}: missing {missing} / unknown {unknown} parameters "
                            f"(expects {list(self.param_names)})")
        for key, value in params.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise TermError(f"{self.name}.{key} must be a finite number, got {value!r}")
        self.params = {k: float(params[k]) for k in self.param_names}

    def param_values(self):
        """Parameters as a list in ``param_names`` order."""
        return [self.params[k] for k in self.param_names]

    def to_dict(self):
        """Rig-file form ``{"name": ..., <param>: value}``."""
        return {"name": self.name, **self.params}

    def added_cart_inertia(self):
        """Mass [kg] this term adds to the cart coordinate (0 by default)."""
        return 0.0

    @staticmethod
    def force(x, th, xd, thd, u, p, i):
        """Generalised force ``(F [N], tau [N m])``; zero by default."""
        return 0.0, 0.0

    def transform_input(self, t, u):
        """Input array as the plant receives it; identity by default."""
        return u

    def transform_measurement(self, t, q):
        """Measured ``[x, theta]`` array as the sensors report it; identity by default."""
        return q

    def __repr__(self):
        args = ", ".join(f"{k}={v:g}" for k, v in self.params.items())
        return f"{type(self).__name__}({args})"


class CartViscousFriction(Term):
    """Viscous friction on the cart, ``F = -b x'`` (b = ``coefficient`` [N s/m])."""

    name = "cart_viscous_friction"
    param_names = ("coefficient",)
    units = {"coefficient": "N s/m"}

    @staticmethod
    def force(x, th, xd, thd, u, p, i):
        return -p[i] * xd, 0.0


class PendulumViscousFriction(Term):
    """Viscous friction at the pivot, ``tau = -b theta'`` (b = ``coefficient`` [N m s/rad])."""

    name = "pendulum_viscous_friction"
    param_names = ("coefficient",)
    units = {"coefficient": "N m s/rad"}

    @staticmethod
    def force(x, th, xd, thd, u, p, i):
        return 0.0, -p[i] * thd


class DCMotor(Term):
    """DC gear motor driving the cart through a pulley of radius r.

    With inductance neglected the armature current is ``(V - Kb w) / R`` and
    ``w = x' / r``, so the belt force is
    ``F = Kt/(R r) V - (Kt Kb/(R r^2) + Dm/r^2) x'``; the rotor and gearbox
    inertia ``Jm`` moves with the cart as ``Jm / r^2``.  Constants are at the
    gearbox output shaft.
    """

    name = "dc_motor"
    param_names = ("torque_constant", "back_emf_constant", "resistance", "inertia",
                   "damping", "pulley_radius")
    units = {"torque_constant": "N m/A", "back_emf_constant": "V s/rad", "resistance": "ohm",
             "inertia": "kg m^2", "damping": "N m s/rad", "pulley_radius": "m"}

    def __init__(self, **params):
        super().__init__(**params)
        for key in ("resistance", "pulley_radius"):
            if self.params[key] <= 0:
                raise TermError(f"{self.name}.{key} must be positive")

    def added_cart_inertia(self):
        return self.params["inertia"] / self.params["pulley_radius"] ** 2

    @staticmethod
    def force(x, th, xd, thd, u, p, i):
        kt, kb, res, _jm, dm, r = p[i], p[i + 1], p[i + 2], p[i + 3], p[i + 4], p[i + 5]
        return kt / (res * r) * u - (kt * kb / (res * r * r) + dm / (r * r)) * xd, 0.0

    def current(self, u, xd):
        """Armature current [A] at voltage ``u`` [V] and cart speed ``xd`` [m/s]."""
        kb, res, r = (self.params[k] for k in ("back_emf_constant", "resistance", "pulley_radius"))
        return (np.asarray(u) - kb * np.asarray(xd) / r) / res


class ForceActuator(Term):
    """An ideal force (or current-controlled) drive, ``F = gain * u``."""

    name = "force_actuator"
    param_names = ("gain",)
    units = {"gain": "N per input unit"}

    @staticmethod
    def force(x, th, xd, thd, u, p, i):
        return p[i] * u, 0.0


def nominal_terms(rig):
    """The terms a rig's nominal model is made of, then its ``effects``."""
    terms = [CartViscousFriction(coefficient=rig.cart["viscous_friction"])]
    if rig.has_pendulum:
        terms.append(PendulumViscousFriction(coefficient=rig.pendulum["viscous_friction"]))
    act = rig.actuator
    if act is not None and act["type"] == "dc_motor":
        terms.append(DCMotor(**{k: act[k] for k in DCMotor.param_names}))
    elif act is not None:
        terms.append(ForceActuator(gain=act["gain"]))
    for spec in rig.effects:
        spec = dict(spec)
        terms.append(term_class(spec.pop("name"))(**spec))
    return terms
