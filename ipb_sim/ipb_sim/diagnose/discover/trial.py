"""Fit a proposed term into the model and score it exactly like a catalogue effect.

The term becomes a ``term`` effect (what the improved rig carries,
:mod:`ipb_sim.effects.expression_term`; in the fit, one coefficient of the
shared library term of :mod:`.library_term`) appended to the reference model (the nominal refit plus any catalogue
findings); its coefficient is fitted *together with* the nominal parameters
and the findings' parameters by the same multiple-shooting problem, scored
on the held-out part by :meth:`Engine.evidence` and accepted by
:func:`ipb_sim.diagnose.verdict.is_finding` (held-out gain, significance,
ΔBIC: the catalogue's criteria, unchanged).
"""
import copy

from ..catalogue import EffectSpec
from ..model import FitModel
from . import library_term

#: Levenberg-Marquardt iterations of a trial (the catalogue's 12 stopped a cart spring at +33 %: the
#: nominal refit had absorbed part of it into the drive parameters, and walking back takes longer).
MAX_ITER = 30


def _spec(label, lib_term):
    return EffectSpec(label, lib_term.words, f"the form {lib_term.expression} on the {lib_term.on}", (),
                      grid=lambda ctx: [], scale=lambda ctx, start: {}, structural=True)


def fit_term(engine, base, lib_term, start, max_iter=MAX_ITER):
    """Score of ``base`` plus ``lib_term`` (a LibraryTerm) with coefficient started at ``start``.

    Returns ``(label, score)``; ``label`` is the term's name in the model
    (``term_<on>_<hash>``), its fitted coefficient ``score.values[label + ".coefficient"]``.
    The model is ``base``'s plus the one :mod:`.library_term` term (if ``base`` has it not yet)
    and the handle of this coefficient: every trial shares one compiled plant.
    """
    extra = list(base.model.terms[len(base.model.base_terms):])
    if not any(t.name == library_term.NAME for t in extra):
        extra.append(library_term.library_term())
    handle = library_term.DiscoveredTerm(lib_term)
    label = handle.name
    engine.specs.setdefault(label, _spec(label, lib_term))
    model = FitModel(engine.rig, extra + [handle])
    model.free = copy.deepcopy(base.model.free)
    library_term.add_coefficient(model, lib_term, max(0.3 * abs(start), 1e-12))
    values = dict(base.values)
    values[f"{label}.coefficient"] = float(start)
    names = engine.nominal_names(model)
    for e in base.effects:
        fixed = engine.specs[e].fixed
        names += [f"{e}.{k}" for k in model.terms[model.term_index(e)].param_names if k not in fixed]
    names.append(f"{label}.coefficient")
    prob = engine.problem(model)
    fit = prob.fit(values, names, states=base.states, max_nfev=max_iter)
    score = engine._finish(tuple(base.effects) + (label,), model, {**values, **fit.values}, fit)
    return label, score


def rig_effect(score, label):
    """The rig ``effects:`` entry (``name: term``) of the fitted term ``label`` in ``score``."""
    term = score.model.terms[score.model.term_index(label)]
    return {"name": "term", "on": term.on, "expression": term.expression,
            "coefficient": float(score.values[f"{label}.coefficient"])}
