"""Tests of ipb_sim.diagnose.ties: the tie rule on scripted fits (no simulation)."""
from types import SimpleNamespace

import numpy as np
import pytest

from ipb_sim.diagnose import ties
from ipb_sim.diagnose.search import Candidate

GOOD = {"heldout_improvement": 0.3, "heldout_t": 5.0, "heldout_lr": 50.0, "delta_bic": 30.0,
        "fit_improvement": 0.2}
BAD = {"heldout_improvement": 0.0, "heldout_t": 0.1, "heldout_lr": 0.5, "delta_bic": -3.0,
       "fit_improvement": 0.001}


def _finding(name, gain=0.4):
    score = SimpleNamespace(effects=(name,), holdout_blocks=np.array([1.0, 2.0, 3.0, 4.0]))
    return Candidate(name, score, {**GOOD, "heldout_improvement": gain})


class Engine:
    """``fit`` returns the effects; ``evidence`` looks up whether the newcomer adds to the base."""

    def __init__(self, adds):
        self.adds = adds  # {(newcomer, base): bool}
        self.fits = []

    def fit(self, effects, start, grid_effect=None):
        self.fits.append((tuple(effects), grid_effect))
        return SimpleNamespace(effects=tuple(effects), newcomer=grid_effect, base=start.effects[0])

    def evidence(self, cand, ref):
        return GOOD if self.adds[(cand.newcomer, cand.base)] else BAD


@pytest.mark.parametrize("delay_adds,belt_adds,outcome", [
    (True, False, ties.KEEP_FIRST),
    (False, True, ties.KEEP_SECOND),
    (True, True, ties.BOTH),
])
def test_each_is_fitted_on_top_of_the_other(delay_adds, belt_adds, outcome):
    engine = Engine({("input_delay", "belt_compliance"): delay_adds,
                     ("belt_compliance", "input_delay"): belt_adds})
    got, record = ties.head_to_head(engine, _finding("input_delay"), _finding("belt_compliance"), 0.9)
    assert got == outcome
    assert sorted(engine.fits) == [(("belt_compliance", "input_delay"), "input_delay"),
                                   (("input_delay", "belt_compliance"), "belt_compliance")]
    assert record["on_top"]["input_delay"]["finding"] == delay_adds


def test_neither_adding_is_a_tie_only_when_the_held_out_gains_match():
    engine = Engine({("a", "b"): False, ("b", "a"): False})
    assert ties.head_to_head(engine, _finding("a", 0.40), _finding("b", 0.38), 0.9)[0] == ties.TIE
    assert ties.head_to_head(engine, _finding("a", 0.40), _finding("b", 0.10), 0.9)[0] == ties.KEEP_FIRST


def test_resolve_swaps_to_the_explanation_that_covers_the_other():
    # A soft belt ranks first, but a delay explains the belt's gain and more: the delay is kept.
    engine = Engine({("input_delay", "belt_compliance"): True, ("belt_compliance", "input_delay"): False,
                     ("track_tilt", "input_delay"): True})
    ranked = [_finding("belt_compliance", 0.38), _finding("input_delay", 0.30), _finding("track_tilt", 0.1)]
    corr = {frozenset(("belt_compliance", "input_delay")): 0.95}
    best, dropped, tied, records = ties.resolve(
        engine, None, ranked, lambda a, b: corr.get(frozenset((a.effects[0], b.effects[0])), 0.1))
    assert best.name == "input_delay" and dropped == ["belt_compliance"] and tied == []
    assert len(records) == 1 and records[0]["outcome"] == ties.KEEP_SECOND  # the tilt is uncorrelated
