"""The diagnoser on the real MultiArm free-swing recording (skipped when ../shared is absent).

A check, not training data: it asserts how the search behaves (pairs are tried
when no single effect is a finding, every finding meets the criteria against
the model without it, the improved model does not predict the held-out part
worse), not which physics comes out.
"""
import pytest

from conftest import REAL_MULTIARM, import_real_multiarm


@pytest.mark.slow
@pytest.mark.skipif(not REAL_MULTIARM.is_dir(), reason="real MultiArm recording not present")
def test_real_free_swing_tries_pairs_when_no_single_effect_passes(tmp_path):
    from ipb_sim.diagnose import verdict
    from ipb_sim.diagnose.data import load_bag_recording
    from ipb_sim.diagnose.pipeline import diagnose
    from ipb_msgs.rig import load_rig

    import_real_multiarm(tmp_path / "swing.mcap")
    res = diagnose(load_bag_recording(tmp_path / "swing.mcap", needs_input=False),
                   load_rig("multiarm_single")).to_json()
    tried = [c for c in res["fit"]["candidates"] if "skipped" not in c]
    assert {c["effect"] for c in tried} == {"pendulum_coulomb_friction", "pendulum_air_drag"}
    if not any(c["finding"] for c in tried):
        assert [sorted(p["effects"]) for p in res["fit"]["pairs"]] == [
            ["pendulum_air_drag", "pendulum_coulomb_friction"]]
    for f in res["findings"]:
        assert verdict.is_finding(f["evidence"])
    hold = res["fit"]["holdout"]
    if res["findings"]:
        assert hold["improvement"] > 0.0 and hold["improved_rms"]["theta"] < hold["nominal_rms"]["theta"]
    else:
        assert hold["improvement"] == 0.0
