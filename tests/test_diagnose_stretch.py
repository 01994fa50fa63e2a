"""Tests of ipb_sim.diagnose.stretch: a long recording's candidates tried on a stretch first."""
from types import SimpleNamespace

import numpy as np
import pytest

from ipb_sim.diagnose import stretch, suite
from ipb_sim.diagnose.candidates import Engine
from ipb_sim.diagnose.data import uniform_recording
from ipb_sim.diagnose.pipeline import diagnose
from ipb_msgs.rig import load_rig


@pytest.mark.parametrize("burst", [(0, 40), (300, 350), (930, 1000)])
def test_window_holds_the_burst_of_residual(burst):
    residual = np.zeros((1000, 2))
    residual[burst[0]:burst[1], 1] = 1.0
    i0, i1 = stretch.window(residual, np.ones(2), (0, 1), dt=0.01, length_s=1.0)
    assert i1 - i0 == 100
    assert i0 <= burst[0] and burst[1] <= i1


def test_window_weighs_only_the_measured_signals():
    residual = np.zeros((1000, 2))
    residual[100:150, 0] = 5.0   # x: not measured
    residual[700:720, 1] = 0.1
    i0, i1 = stretch.window(residual, np.ones(2), (1,), dt=0.01, length_s=1.0)
    assert i0 <= 700 and 720 <= i1


def test_window_of_a_short_residual_is_all_of_it():
    assert stretch.window(np.ones((50, 2)), np.ones(2), (0, 1), dt=0.01, length_s=1.0) == (0, 50)


@pytest.mark.parametrize("gain,bic,supported", [
    (0.01, -20.0, True),            # half the held-out bar
    (0.009, 10.0, True),            # the information criterion's whole bar
    (0.009, 9.9, False),
    (-0.02, 146.0, True),           # the decaying swing's pivot friction
    (float("nan"), float("nan"), False),
])
def test_support_is_either_half_of_the_finding_bar(gain, bic, supported):
    assert stretch._supported({"heldout_improvement": gain, "delta_bic": bic}) is supported


def test_a_fit_part_not_longer_than_the_limit_is_searched_whole():
    engine = SimpleNamespace(train=SimpleNamespace(duration=stretch.LONG_FIT_S))
    assert stretch.prescreen(engine, None, {}, print) is None


@pytest.fixture(scope="module")
def long_diagnosis():
    """40 s of voltage steps with hidden cart Coulomb friction (the suite's largest).

    Made 'long' by a fit part of more than 20 s, with a 12 s stretch.
    """
    case = suite.Case("t", [{"name": "cart_coulomb_friction", "force": 0.035}], "steps", 3, duration=40.0)
    stamps, q, t_u, u, _ = suite.simulate_case(case)
    rec = uniform_recording(stamps, q, t_u, u, name="t")
    lines, fits = [], []
    real_fit = Engine.fit

    def fit(self, effects, start, grid_effect=None, max_iter=12, warm=None):
        fits.append((self.rec.t.size, tuple(effects), grid_effect, warm is not None, max_iter))
        return real_fit(self, effects, start, grid_effect=grid_effect, max_iter=max_iter, warm=warm)
    mp = pytest.MonkeyPatch()
    mp.setattr(stretch, "LONG_FIT_S", 20.0)
    mp.setattr(stretch, "STRETCH_S", 12.0)
    mp.setattr(Engine, "fit", fit)
    try:
        diag = diagnose(rec, load_rig("thesis"), progress=lines.append,
                        effects=["cart_coulomb_friction", "track_tilt", "pendulum_coulomb_friction"])
    finally:
        mp.undo()
    return diag.to_json(), lines, {"n": rec.t.size, "fits": fits}


def test_the_hidden_effect_goes_on_to_all_data_and_is_found(long_diagnosis):
    res, _, _ = long_diagnosis
    pre = res["fit"]["stretch"]
    assert pre is not None and pre["end"] - pre["start"] == pytest.approx(12.0, abs=0.05)
    assert "cart_coulomb_friction" in pre["kept"]
    assert [f["effect"] for f in res["findings"]] == ["cart_coulomb_friction"]
    assert res["findings"][0]["parameters"]["force"] == pytest.approx(0.035, rel=0.1)


def test_what_the_stretch_decided_is_reported_as_skipped_with_its_evidence(long_diagnosis):
    res, lines, _ = long_diagnosis
    pre = res["fit"]["stretch"]
    skipped = {c["effect"]: c["skipped"] for c in res["fit"]["candidates"] if "skipped" in c}
    assert set(pre["skipped"]) == {name for name, why in skipped.items() if why.startswith("decided on the stretch")}
    assert set(pre["kept"]) | set(pre["skipped"]) == {"cart_coulomb_friction", "track_tilt",
                                                      "pendulum_coulomb_friction"}
    fitted = {c["effect"] for c in res["fit"]["candidates"] if "skipped" not in c}
    assert fitted == set(pre["kept"])
    assert any(line.startswith("long recording: ") and "go on to all data" in line for line in lines)
    assert any(line.startswith("  stretch: [1/3] ") for line in lines)


def test_the_fits_on_all_data_are_those_without_the_stretch(long_diagnosis):
    # Each kept effect is fitted on all data from its own grid, as by --whole: the stretch only
    # removes candidates (a start from the stretch's fit led the independent generator's 160 s
    # null into a stiff belt's basin, a false finding with a 17 % held-out gain).
    res, _, calls = long_diagnosis
    alone = {(effects[0], warmed) for n, effects, grid, warmed, _ in calls["fits"]
             if n == calls["n"] and len(effects) == 1 and grid == effects[0]}
    assert alone == {(name, False) for name in res["fit"]["stretch"]["kept"]}
    on_stretch = {effects[0] for n, effects, grid, warmed, _ in calls["fits"]
                  if n < calls["n"] and len(effects) == 1 and grid == effects[0] and not warmed}
    assert on_stretch == {"cart_coulomb_friction", "track_tilt", "pendulum_coulomb_friction"}


def test_the_stretch_only_screens_and_all_data_decide(long_diagnosis):
    from ipb_sim.diagnose.search import FINAL_MAX_ITER
    _, _, calls = long_diagnosis
    refits = [(n < calls["n"], effects) for n, effects, grid, _, max_iter in calls["fits"]
              if grid is None and max_iter >= min(30, FINAL_MAX_ITER)]
    assert refits and all(not on_stretch for on_stretch, _ in refits)  # polished and converged: all data only
    assert ((False, ("cart_coulomb_friction",))) in refits


def test_a_short_recording_has_no_stretch():
    case = suite.Case("t", [], "steps", 3, duration=8.0)
    stamps, q, t_u, u, _ = suite.simulate_case(case)
    res = diagnose(uniform_recording(stamps, q, t_u, u, name="t"), load_rig("thesis"),
                   effects=["track_tilt"]).to_json()
    assert res["fit"]["stretch"] is None


def test_whole_fits_every_candidate_on_all_data(monkeypatch):
    monkeypatch.setattr(stretch, "LONG_FIT_S", 5.0)
    monkeypatch.setattr(stretch, "STRETCH_S", 4.0)
    case = suite.Case("t", [], "steps", 3, duration=12.0)
    stamps, q, t_u, u, _ = suite.simulate_case(case)
    rec = uniform_recording(stamps, q, t_u, u, name="t")
    res = diagnose(rec, load_rig("thesis"), effects=["track_tilt"], whole=True).to_json()
    assert res["fit"]["stretch"] is None
    assert [c["effect"] for c in res["fit"]["candidates"] if "skipped" not in c] == ["track_tilt"]


def test_the_cli_flag_reaches_the_settings():
    from ipb_sim.diagnose import batch
    args = SimpleNamespace(fit_fraction=0.7, effects=None, discover=None, whole=True)
    assert batch.settings_of(args).whole is True


def _ev(gain, bic):
    return {"heldout_improvement": gain, "delta_bic": bic, "heldout_t": 0.0}


def test_what_goes_on_to_all_data():
    from ipb_sim.diagnose.search import Candidate, SearchResult
    found = SearchResult(
        findings=[Candidate("friction", None, _ev(0.3, 50.0))],
        scored=[Candidate(n, None, _ev(g, b)) for n, g, b in (
            ("friction", 0.3, 50.0), ("delay", -0.015, -4.0), ("tilt", 0.001, -5.0), ("slip", 0.0, 12.0),
            ("belt", 0.004, 3.0), ("drag", 0.0, -9.0), ("deadzone", -0.1, -20.0))],
        on_top=[{"effect": "delay", "on": ["friction"], "heldout_improvement": 0.03, "delta_bic": 15.0},
                {"effect": "tilt", "on": ["friction"], "heldout_improvement": 0.002, "delta_bic": 1.0}],
        pairs=[{"effects": ["belt", "drag"], "heldout_improvement": 0.011, "delta_bic": -11.0}],
        skipped={"air": "its fit failed: singular"})
    names = ["friction", "delay", "tilt", "slip", "belt", "drag", "deadzone", "air", "new"]
    kept, skipped = stretch.sent_on(found, names, 10.0, 50.0)
    assert set(kept) == {"friction", "delay", "slip", "belt", "drag", "air", "new"}
    assert set(skipped) == {"tilt", "deadzone"}
    assert kept["delay"].startswith("on top of friction on the stretch: held-out error -3.0 %")
    assert skipped["tilt"].startswith("decided on the stretch 10.0 .. 50.0 s: held-out error -0.1 %")
