"""The generic ``term`` effect: ``coefficient * expression`` as a force on the cart or a torque at the pivot.

Rig-file form (what ``ipb diagnose`` writes for a discovered term)::

    effects:
      - {name: term, on: pivot, expression: "theta", coefficient: -0.0061}

``on`` is ``cart`` (the term adds ``coefficient * expression`` [N] to the
cart force) or ``pivot`` (it adds that many N m to the pivot torque).
``expression`` is in the whitelisted language of :mod:`ipb_sim.expression`
(state variables ``x, theta, x_dot, theta_dot`` and the input ``u``); it is
parsed and checked, never evaluated as Python text.  The coefficient's
unit is the force's unit over the expression's (e.g. N m/rad for
``theta`` at the pivot).

Each distinct ``(on, expression)`` becomes its own small term class (its
``force`` is compiled by numba like any other term); the class is cached,
so one expression compiles once per process.  ``Term.name`` of an instance
is ``term_<on>_<hash>`` (unique per expression, so a model may carry
several), while :meth:`ExpressionTerm.to_dict` writes ``name: term``.
"""
import hashlib
import math

from ..expression import ExpressionError, canonical, force_function
from ..terms import Term, TermError

_CLASSES = {}


def label(on, expression):
    """The per-expression term name ``term_<on>_<8 hex digits>`` (no dots: fit-parameter safe)."""
    digest = hashlib.sha1(f"{on}:{canonical(expression)}".encode()).hexdigest()[:8]
    return f"term_{on}_{digest}"


def _subclass(on, expression):
    key = (on, canonical(expression))
    if key not in _CLASSES:
        force = force_function(key[1], on)
        unit = "N per unit of the expression" if on == "cart" else "N m per unit of the expression"
        _CLASSES[key] = type(f"ExpressionTerm_{label(*key)}", (ExpressionTerm,),
                             {"name": label(*key), "force": staticmethod(force),
                              "units": {"coefficient": unit}, "expression": key[1], "on": on})
    return _CLASSES[key]


class ExpressionTerm(Term):
    """``coefficient * expression`` on the cart (N) or at the pivot (N m); see the module docstring."""

    name = "term"
    param_names = ("coefficient",)
    units = {"coefficient": "per unit of the expression"}
    expression = ""
    on = ""

    def __new__(cls, **params):
        if cls is ExpressionTerm:
            on, expression = params.get("on"), params.get("expression")
            if on not in ("cart", "pivot"):
                raise TermError(f"term.on must be 'cart' or 'pivot', got {on!r}")
            try:
                cls = _subclass(on, expression)
            except ExpressionError as exc:
                raise TermError(f"term.expression: {exc}") from None
        return object.__new__(cls)

    def __init__(self, **params):
        params = dict(params)
        on, expression = params.pop("on", None), params.pop("expression", None)
        if on != self.on or expression is None or canonical(expression) != self.expression:
            raise TermError(f"term: on/expression {on!r}/{expression!r} do not match {self.name}")
        super().__init__(**params)

    def to_dict(self):
        """Rig-file form ``{"name": "term", "on", "expression", "coefficient"}``."""
        return {"name": "term", "on": self.on, "expression": self.expression,
                "coefficient": self.params["coefficient"]}

    def __repr__(self):
        return f"ExpressionTerm(on={self.on!r}, expression={self.expression!r}, " \
               f"coefficient={self.params['coefficient']:g})"


def term_effect(on, expression, coefficient):
    """Rig ``effects:`` entry of a ``term`` (checks the expression)."""
    if not math.isfinite(coefficient):
        raise TermError("term.coefficient must be finite")
    return ExpressionTerm(on=on, expression=expression, coefficient=float(coefficient)).to_dict()
