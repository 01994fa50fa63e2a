"""Parameter constancy of a proposed term (ipb_sim.diagnose.discover.constancy, issue 14)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from ipb_sim.diagnose.discover import constancy
from ipb_sim.diagnose.errors import DiagnoseError


@pytest.mark.parametrize("fit,s_fit,held,s_held,z,constant", [
    (-0.02, 3e-4, -0.02, 4e-4, 0.0, True),             # the same number
    (-0.02, 3e-4, -0.0215, 4e-4, -3.0, True),           # exactly MAX_Z: kept
    (-0.02, 3e-4, -0.0216, 4e-4, -3.2, False),          # just beyond
    (1.115e-3, 4.9e-6, 8.137e-4, 2.4e-5, -12.31, False),  # the detent's cubic, rounded
    (0.5, 0.0, 0.5, 0.0, 0.0, True),                    # no noise, no drift
])
def test_z_and_verdict_in_closed_form(fit, s_fit, held, s_held, z, constant):
    c = constancy.Constancy(fit, s_fit, held, s_held)
    assert c.z == pytest.approx(z, abs=0.01)
    assert c.drift == pytest.approx(held / fit - 1)
    assert c.constant is constant
    js = c.to_json()
    assert js["constant"] is constant and js["z"] == pytest.approx(z, abs=0.01)


@pytest.mark.parametrize("held", [math.nan, math.inf])
def test_a_failed_refit_is_not_constant(held):
    assert not constancy.Constancy(-0.02, 3e-4, held, 4e-4).constant


def test_zero_error_with_a_drift_is_infinitely_significant():
    c = constancy.Constancy(1.0, 0.0, 1.1, 0.0)
    assert c.z == math.inf and not c.constant
    assert c.to_json()["z"] is None and c.to_json()["constant"] is False   # strict JSON: no inf


def test_too_short_a_recording_is_a_diagnose_error():
    engine = SimpleNamespace(train=SimpleNamespace(t=np.arange(5.0), name="short"))
    with pytest.raises(DiagnoseError, match="too few samples"):
        constancy.conditional_coefficient(engine, None, "term_x.coefficient")


def _diagnose(name):
    from ipb_msgs.rig import load_rig
    from ipb_sim.diagnose import suite
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_sim.diagnose.pipeline import diagnose
    from ipb_sim.diagnose.suite_discover import discover_cases
    (dc,) = [d for d in discover_cases() if d.case.name == name]
    stamps, q, t_u, u, _ = suite.simulate_case(dc.case)
    rec = uniform_recording(stamps, q, t_u, u, name=name)
    return diagnose(rec, load_rig("thesis"), discover=True, effects=[]).result


@pytest.mark.slow
def test_a_detent_is_not_proposed_as_a_cubic_spring():
    """The suite's pivot detent (seeded): its theta**3 stand-in passes the held-out test, not this one."""
    res = _diagnose("pivot_detent")
    assert res["discovered"] == []
    tried = res["fit"]["discovery"]["tried"]
    cubic = [t for t in tried if t["expression"] == "theta**3"][0]
    assert cubic["evidence"]["heldout_improvement"] > 0.3      # the held-out test alone would accept it
    assert cubic["constancy"]["constant"] is False and abs(cubic["constancy"]["z"]) > 3
    assert "not constant" in res["fit"]["verdict"]


@pytest.mark.slow
def test_a_pivot_spring_keeps_its_coefficient_on_the_held_out_part():
    res = _diagnose("pivot_spring_1")
    (d,) = res["discovered"]
    assert d["expression"] == "theta" and d["coefficient"] == pytest.approx(-0.02, rel=0.05)
    (t,) = [t for t in res["fit"]["discovery"]["tried"] if t["expression"] == "theta"]
    assert t["constancy"]["constant"] and abs(t["constancy"]["drift"]) < 0.02
