"""Tests of ipb_sim.diagnose.candidates: the held-out scoring and the multi-start candidate fit."""
import numpy as np
import pytest

from ipb_msgs.rig import load_rig
from ipb_sim.diagnose import suite
from ipb_sim.diagnose.candidates import SCREEN_ITER, SCREEN_KEEP, Engine
from ipb_sim.diagnose.data import uniform_recording
from ipb_sim.diagnose.pipeline import _specs_for
from ipb_sim.diagnose.refit import quantisation_rms, stride_for
from ipb_sim.diagnose.shooting import ShootingProblem


def _engine(effects, excitation="steps", seed=3, duration=14.0):
    rig = load_rig("thesis")
    stamps, q, t_u, u, _ = suite.simulate_case(suite.Case("t", effects, excitation, seed, duration=duration))
    rec = uniform_recording(stamps, q, t_u, u, name="t")
    specs = _specs_for(rig)
    return Engine(rig, rec, specs, quantisation_rms(rig), 0.7,
                  model_specs={k: v for k, v in specs.items() if not v.structural})


@pytest.fixture(scope="module")
def delayed():
    engine = _engine([{"name": "input_delay", "delay": 0.006}])
    return engine, engine.nominal()


def test_fit_part_rows_of_the_held_out_residual_are_the_fits_own(delayed):
    engine, nominal = delayed
    cand = engine.fit(("track_tilt",), nominal, grid_effect="track_tilt")
    assert np.array_equal(cand.holdout_residual[:engine.cut], cand.train_residual)


def test_held_out_part_alone_scores_as_the_whole_recording_did(delayed):
    """The held-out error of the held-out part simulated alone matches a states-only refit of the
    whole recording (the former scoring) within 2 %: the fit part's states were optimal already."""
    engine, nominal = delayed
    whole = ShootingProblem(nominal.model, engine.rec, engine.weights, engine.segment_s(),
                            stride_for(engine.rec), cut=engine.cut)
    states = whole.initial_states(nominal.values)
    k = int(np.searchsorted(whole.bounds, engine.cut))
    states[:k] = nominal.states[:k]
    r = whole.fit(nominal.values, [], states=states, max_nfev=8).residual[engine.cut:]
    w = engine.weights
    former = float(np.sum((r[:, 0] * w[0]) ** 2 + (r[:, 1] * w[1]) ** 2))
    assert nominal.holdout_cost == pytest.approx(former, rel=0.02)


def test_multi_start_fit_goes_on_from_the_cheapest_starts_only_and_finds_the_delay(delayed, monkeypatch):
    engine, nominal = delayed
    calls = []
    real = ShootingProblem.fit

    def counted(self, values, names, *a, **k):
        if names:  # not the held-out scoring (states only)
            calls.append(k.get("max_nfev"))
        return real(self, values, names, *a, **k)

    monkeypatch.setattr(ShootingProblem, "fit", counted)
    cand = engine.fit(("input_delay",), nominal, grid_effect="input_delay")
    starts = calls.count(SCREEN_ITER)
    assert starts == 3  # the delay's three start groups (short, middle, long)
    assert len(calls) == starts + SCREEN_KEEP  # only the SCREEN_KEEP cheapest go on
    assert cand.values["input_delay.delay"] == pytest.approx(0.006, rel=0.05)
