"""The score test that ranks the library's terms in the shooting problem (issue 14)."""
import numpy as np
import pytest


@pytest.mark.slow
def test_score_test_ranks_a_hidden_cart_drag_first_with_its_size():
    """Quadratic cart drag (the inverse-dynamics force estimate misses it on the stiff drive)."""
    from ipb_msgs.rig import load_rig
    from ipb_sim.diagnose import suite
    from ipb_sim.diagnose.candidates import Engine
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_sim.diagnose.discover import force_estimate, score_test
    from ipb_sim.diagnose.pipeline import _specs_for
    from ipb_sim.diagnose.refit import quantisation_rms
    rig = load_rig("thesis")
    case = suite.Case("drag", [{"name": "term", "on": "cart", "expression": "x_dot*abs(x_dot)",
                                "coefficient": -50.0}], "steps", 11, duration=16.0)
    stamps, q, t_u, u, _ = suite.simulate_case(case)
    rec = uniform_recording(stamps, q, t_u, u, name="drag")
    noise = quantisation_rms(rig)
    engine = Engine(rig, rec, {}, noise, model_specs=_specs_for(rig))
    base = engine.nominal()
    ranked = score_test.rank(engine, base, force_estimate.estimate(base, rec, noise))
    assert ranked[0].term.expression == "x_dot*abs(x_dot)"
    assert ranked[0].delta_bic >= 10
    assert ranked[0].coefficient == pytest.approx(-50.0, rel=0.5)
    assert [r.share for r in ranked] == sorted((r.share for r in ranked), reverse=True)
    assert all(np.isfinite(r.coefficient) for r in ranked)
