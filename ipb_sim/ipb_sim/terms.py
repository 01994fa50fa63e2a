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

Register it with :func:`register` so rig files can name it.
"""
import math

import numpy as np
from ipb_msgs.errors import IpbError


class TermError(IpbError, ValueError):
    """A term was given unknown, missing or non-finite parameters."""


_REGISTRY = {}


def register(cls):
    """Class decorator: make a term available to rig files by ``cls.name``."""
    if not cls.name:
        raise TermError(f"{cls.__name__} has no name")
    _REGISTRY[cls.name] = cls
    return cls


def term_class(name):
    """The registered term class called ``name``; raises :class:`TermError`."""
    if name not in _REGISTRY:
        # Effect plug-ins register on import.
        import importlib
        try:
            importlib.import_module("ipb_sim.effects")
        except ImportError:
            pass
    try:
        return _REGISTRY[name]
    except KeyError:
        raise TermError(f"unknown term {name!r} (known: {', '.join(sorted(_REGISTRY))})") from None


def registered_names():
    """Names of all registered terms."""
    term_class("cart_viscous_friction")
    return sorted(_REGISTRY)


class Term:
    """Base class of every plant term; see the module docstring."""

    name = ""
    param_names = ()
    units = {}
    #: True when the term changes the generalised forces (``force`` is used).
    has_force = True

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


@register
class CartViscousFriction(Term):
    """Viscous friction on the cart, ``F = -b x'`` (b = ``coefficient`` [N s/m])."""

    name = "cart_viscous_friction"
    param_names = ("coefficient",)
    units = {"coefficient": "N s/m"}

    @staticmethod
    def force(x, th, xd, thd, u, p, i):
        return -p[i] * xd, 0.0


@register
class PendulumViscousFriction(Term):
    """Viscous friction at the pivot, ``tau = -b theta'`` (b = ``coefficient`` [N m s/rad])."""

    name = "pendulum_viscous_friction"
    param_names = ("coefficient",)
    units = {"coefficient": "N m s/rad"}

    @staticmethod
    def force(x, th, xd, thd, u, p, i):
        return 0.0, -p[i] * thd


@register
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


@register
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
