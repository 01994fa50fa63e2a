"""The one plant term holding every library coefficient (issue 14: one compile for every trial)."""
import math

import pytest

from ipb_msgs.rig import load_rig
from ipb_sim import integrator
from ipb_sim.diagnose.discover import library, library_term
from ipb_sim.diagnose.model import FitModel
from ipb_sim.effects.expression_term import ExpressionTerm

STATES = [(0.05, 0.3, -0.2, 1.5, 2.0), (-0.12, -2.0, 0.4, -0.3, -5.0), (0.0, 0.0, 0.0, 0.0, 0.0)]


@pytest.mark.parametrize("lib_term", [t for t in library.terms() if not t.catalogue], ids=lambda t: t.expression)
@pytest.mark.parametrize("state", STATES)
def test_one_coefficient_is_that_term_effect(lib_term, state):
    term = library_term.library_term()
    p = [0.0] * len(term.param_names)
    p[term.param_names.index(term.coefficient_name(lib_term))] = -0.7
    ref = ExpressionTerm(on=lib_term.on, expression=lib_term.expression, coefficient=-0.7)
    got = term.force(*state, p, 0)
    want = ref.force(*state, [-0.7], 0)
    assert got == pytest.approx(want, rel=1e-12, abs=1e-15)


def test_catalogue_forms_are_not_in_it():
    names = library_term.library_class().param_names
    assert len(names) == len([t for t in library.terms() if not t.catalogue]) == len(set(names))


def test_every_trial_shares_the_compiled_plant_and_the_handle_points_at_its_slot():
    rig = load_rig("thesis")
    spring, drag = library.terms("pivot")[0], [t for t in library.terms("cart") if t.family == "cart_quadratic_drag"][0]
    models = []
    for lib_terms in ([spring], [spring, drag]):
        handles = [library_term.DiscoveredTerm(t) for t in lib_terms]
        model = FitModel(rig, [library_term.library_term()] + handles)
        for t in lib_terms:
            library_term.add_coefficient(model, t, 1.0)
        models.append(model)
    # Handles have no force: the integrator's compile key (the force terms) is the same object.
    assert integrator.build(models[0].terms) is integrator.build(models[1].terms)
    model = models[1]
    params, *_ = model.arrays({f"{library_term.label('pivot', 'theta')}.coefficient": -0.02,
                               f"{library_term.label('cart', drag.expression)}.coefficient": -50.0})
    k = model.term_index(library_term.NAME)
    lib = model.terms[k]
    off = model.offsets[k]
    assert params[off + lib.param_names.index(lib.coefficient_name(spring))] == -0.02
    assert params[off + lib.param_names.index(lib.coefficient_name(drag))] == -50.0
    assert math.fsum(params[off:off + len(lib.param_names)]) == pytest.approx(-50.02)
    handle = model.terms[model.term_index(library_term.label("pivot", "theta"))]
    assert (handle.on, handle.expression, handle.has_force) == ("pivot", "theta", False)
