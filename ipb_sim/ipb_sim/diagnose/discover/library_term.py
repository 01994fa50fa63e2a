"""Every library term in one plant term, so the term search compiles the plant once.

A ``term`` effect per proposal (:mod:`ipb_sim.effects.expression_term`) is
its own numba-compiled class, and every new combination of classes
recompiles the whole integrator (8-10 s on the 2-core machine, measured with
cProfile on the suite's ``pivot_spring_1``: three such compiles were 30 s of
a 60 s diagnosis).  :func:`library_term` instead builds one term whose
parameters are the coefficients of *all* the library's (non-catalogue)
terms, named like the ``term`` effect they become (``term_<on>_<hash>``,
:func:`ipb_sim.effects.expression_term.label`).  A coefficient at exactly 0
is skipped at run time, so the term with one coefficient free *is* the model
with that one ``term`` effect; with two free, the model with both.  The
class is cached by the library's content: one compile per process and model
structure serves every candidate, the "on top" trials, the score test
(:mod:`.score_test`) and every later diagnosis.  In a model each accepted
coefficient has a :class:`DiscoveredTerm` handle (no force of its own)
named like the ``term`` effect, so the rest of the diagnosis sees the
usual label and parameter (``term_pivot_e5e8450f.coefficient``), and the
improved rig carries each accepted term as a ``term`` effect.
"""
import math

from ...effects.expression_term import label
from ...expression import scalar_source
from ...terms import Term
from ..model import FreeParam
from . import library

#: The term's name in a model (and the prefix of its coefficients' fit parameters).
NAME = "discover_library"

_CLASSES = {}


class LibraryTerms(Term):
    """``sum_k c_k * expression_k`` over the library's terms on the cart (N) and the pivot (N m)."""

    name = NAME
    lib_terms = ()

    def coefficient_name(self, lib_term):
        """The parameter name of ``lib_term``'s coefficient (the ``term`` effect's label)."""
        return label(lib_term.on, lib_term.expression)

    def lib_term(self, key):
        """The :class:`~.library.LibraryTerm` whose coefficient is the parameter ``key``."""
        return self.lib_terms[self.param_names.index(key)]


def _force_source(lib_terms):
    lines = ["def force(x, th, xd, thd, u, p, i):", "    f = 0.0", "    tau = 0.0"]
    for k, t in enumerate(lib_terms):
        lines += [f"    c = p[i + {k}]", "    if c != 0.0:",
                  f"        {'f' if t.on == 'cart' else 'tau'} += c * ({scalar_source(t.expression)})"]
    lines.append("    return f, tau")
    return "\n".join(lines) + "\n"


def library_class(lib_terms=None):
    """The :class:`LibraryTerms` subclass for ``lib_terms`` (default: the library's non-catalogue terms)."""
    lib_terms = tuple(t for t in (library.terms() if lib_terms is None else lib_terms) if not t.catalogue)
    key = tuple(t.key for t in lib_terms)
    if key not in _CLASSES:
        scope = {"math": math}
        exec(compile(_force_source(lib_terms), "<ipb library term>", "exec"), scope)  # noqa: S102 - checked trees
        names = tuple(label(t.on, t.expression) for t in lib_terms)
        _CLASSES[key] = type(f"LibraryTerms_{len(_CLASSES)}", (LibraryTerms,),
                             {"param_names": names, "lib_terms": lib_terms,
                              "units": {n: t.unit for n, t in zip(names, lib_terms)},
                              "force": staticmethod(scope["force"])})
    return _CLASSES[key]


def library_term(lib_terms=None):
    """A :class:`LibraryTerms` instance with every coefficient 0 (no force until one is set)."""
    cls = library_class(lib_terms)
    return cls(**{k: 0.0 for k in cls.param_names})


class DiscoveredTerm(Term):
    """The handle of one library coefficient in a model: ``name`` ``term_<on>_<hash>``, no force of its own.

    Its fit parameter ``<name>.coefficient`` points at the coefficient's slot
    in the :class:`LibraryTerms` term (:func:`add_coefficient`), so the
    diagnosis sees a ``term`` effect by its usual label and parameter, while
    the compiled plant stays the one of the library term (a term without a
    force placed after it does not change the integrator's compile key).
    """

    param_names = ("coefficient",)
    has_force = False

    def __init__(self, lib_term):
        self.name = label(lib_term.on, lib_term.expression)
        self.on, self.expression, self.lib_term = lib_term.on, lib_term.expression, lib_term
        self.units = {"coefficient": lib_term.unit}
        super().__init__(coefficient=0.0)


def add_coefficient(model, lib_term, scale):
    """Free ``lib_term``'s coefficient in ``model`` (which has a :class:`LibraryTerms` and the handle)."""
    k = model.term_index(NAME)
    lib = model.terms[k]
    name = label(lib_term.on, lib_term.expression)
    j = lib.param_names.index(name)
    model.free[f"{name}.coefficient"] = FreeParam(f"{name}.coefficient", lib_term.unit,
                                                  ("param", model.offsets[k] + j), 0.0, scale)
    return name
