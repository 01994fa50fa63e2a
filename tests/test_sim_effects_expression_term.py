"""The generic ``term`` effect: rig round trip, plant force, simulate."""
import numpy as np
import pytest

from ipb_sim.effects.expression_term import ExpressionTerm, label, term_effect
from ipb_sim.plant import Plant
from ipb_msgs.rig import load_rig
from ipb_sim.terms import TermError, nominal_terms


def _rig(effect):
    return load_rig("thesis").with_overrides({"effects": [effect]})


def test_rig_file_round_trip(tmp_path):
    eff = term_effect("pivot", "theta", -0.0061)
    rig = _rig(eff)
    path = tmp_path / "r.yaml"
    rig.save(str(path))
    again = load_rig(str(path))
    assert list(again.effects) == [eff]
    term = nominal_terms(again)[-1]
    assert isinstance(term, ExpressionTerm) and term.name == label("pivot", "theta")
    assert term.to_dict() == eff


def test_force_matches_the_expression():
    plant = Plant(_rig(term_effect("pivot", "theta", -0.02)), compiled=False)
    ref = Plant(load_rig("thesis"), compiled=False)
    s = np.array([0.1, 0.4, 0.0, 0.0])
    (f1, t1), (f0, t0) = plant.generalized_forces(s, 0.0), ref.generalized_forces(s, 0.0)
    assert f1 == pytest.approx(f0) and t1 - t0 == pytest.approx(-0.02 * 0.4)


def test_compiled_and_python_simulations_agree():
    rig = _rig(term_effect("cart", "x**2*x_dot", -1000.0))
    t = np.arange(0, 2.0, 0.002)
    u = np.where(t > 0.2, 3.0, 0.0)
    a = Plant(rig, compiled=False)._py[2](np.array([0.0, 0.3, 0, 0]), t, u, Plant(rig).params,
                                         Plant(rig).core, 0.002)
    b = Plant(rig).compile()._run(np.array([0.0, 0.3, 0, 0]), t, u, Plant(rig).params, Plant(rig).core, 0.002)
    assert np.allclose(a, b, atol=1e-12)


def test_distinct_expressions_are_distinct_terms():
    a = ExpressionTerm(on="pivot", expression="theta", coefficient=1.0)
    b = ExpressionTerm(on="pivot", expression="theta**3", coefficient=1.0)
    c = ExpressionTerm(on="pivot", expression=" theta ", coefficient=2.0)
    assert type(a) is not type(b) and type(a) is type(c)


@pytest.mark.parametrize("params", [
    {"on": "pivot", "expression": "__import__('os')", "coefficient": 1.0},
    {"on": "wheel", "expression": "x", "coefficient": 1.0},
    {"on": "cart", "expression": "x", "coefficient": float("nan")},
    {"on": "cart", "expression": "x"},
    {"on": "cart", "expression": "x", "coefficient": 1.0, "extra": 2.0},
])
def test_bad_terms_are_rejected(params):
    with pytest.raises(TermError):
        ExpressionTerm(**params)
