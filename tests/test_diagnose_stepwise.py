"""The stepwise revisits after the greedy search (ipb_sim.diagnose.stepwise), on a scripted engine.

The engine's fits are stand-ins that only carry their effect set; whether an
effect is a finding on top of a model, and the signature correlation, come
from tables, so each test states the situation of the closed-loop suite it
stands for and checks the decision.
"""
from dataclasses import dataclass

import numpy as np
import pytest

from ipb_sim.diagnose import stepwise
from ipb_sim.diagnose.search import Candidate


@dataclass(eq=False)
class FakeScore:
    effects: tuple
    holdout_blocks: np.ndarray = None


class ScriptedEngine:
    """``gain[(effect, frozenset(base))]``: held-out gain of ``effect`` on top of ``base``."""

    specs = {}  # no effect spec: no physical-range check

    def __init__(self, gain):
        self.gain = gain
        self.fits = []

    def fit(self, effects, start, grid_effect=None, max_iter=12):
        self.fits.append(tuple(effects))
        return FakeScore(tuple(effects), np.zeros(4))

    def refit_without(self, score, names, max_iter=12):
        return self.fit(tuple(e for e in score.effects if e not in names), score)

    def evidence(self, cand, ref):
        (new,) = [e for e in cand.effects if e not in ref.effects]
        g = self.gain[(new, frozenset(ref.effects))]
        return {"heldout_improvement": g, "heldout_t": 5.0 if g > 0.02 else 0.1,
                "heldout_lr": 100.0 if g > 0.02 else 0.0, "delta_bic": 50.0 if g > 0.02 else -5.0,
                "at_lower_bound": 0.0}


def make(engine, name, score, ref):
    return Candidate(name, score, engine.evidence(score, ref))


def say(msg):
    pass


def _single(name, gain):
    return Candidate(name, FakeScore((name,), np.zeros(4)), {"heldout_improvement": gain})


PIVOT = "pendulum_coulomb_friction"


def _belt_then_friction(belt_on_top, delay_on_top, delay_alone, delay):
    """Recontest of findings [belt, pivot Coulomb] against the delay it beat; the gains on top of
    the other (belt / delay with the friction) and of the delay with the friction alone."""
    gain = {("belt_compliance", frozenset({PIVOT, "input_delay"})): belt_on_top,
            ("input_delay", frozenset({PIVOT, "belt_compliance"})): delay_on_top,
            ("belt_compliance", frozenset({PIVOT})): 0.8,
            ("input_delay", frozenset({PIVOT})): delay_alone}
    final = FakeScore(("belt_compliance", PIVOT))
    findings = [Candidate("belt_compliance", FakeScore(("belt_compliance",)), {}), Candidate(PIVOT, final, {})]
    return final, stepwise.recontest(ScriptedEngine(gain), findings, final, [delay], lambda a, b: 0.99, make, say)


def test_recontest_swaps_a_belt_that_only_won_while_the_friction_was_unmodelled():
    # closed-loop pair "pivot Coulomb + 4 ms delay": the belt won the tie rule against the delay
    # alone; on top of the friction the delay explains what the belt does and the belt adds nothing
    delay = _single("input_delay", 0.83)
    _, (out, new_final, ties, records) = _belt_then_friction(0.001, 0.05, 0.8, delay)
    assert [c.name for c in out] == ["input_delay", PIVOT]
    assert set(new_final.effects) == {"input_delay", PIVOT}
    assert out[0].evidence is delay.evidence  # the first finding keeps its evidence against the nominal
    assert ties == [] and records[0]["outcome"] == "keep_second"
    assert records[0]["on_top_of"] == [PIVOT]


def test_recontest_keeps_the_first_finding_when_it_still_wins():
    final, (out, new_final, _, records) = _belt_then_friction(0.05, 0.001, 0.75, _single("input_delay", 0.8))
    assert [c.name for c in out] == ["belt_compliance", PIVOT]
    assert new_final is final and records[0]["outcome"] == "keep_first"


def test_recontest_does_nothing_for_a_single_finding():
    engine = ScriptedEngine({})
    final = FakeScore(("input_delay",))
    findings = [Candidate("input_delay", final, {})]
    out, new_final, ties, records = stepwise.recontest(engine, findings, final, [_single("belt_compliance", 0.8)],
                                                       lambda a, b: 0.99, make, say)
    assert out == findings and new_final is final and records == [] and engine.fits == []


def test_backward_drops_the_belt_that_the_delay_and_the_tilt_explain():
    # closed-loop pair "6 ms delay + track tilt": belt and delay were both accepted before the
    # tilt was modelled; with delay and tilt in the model the belt adds nothing
    gain = {("belt_compliance", frozenset({"input_delay", "track_tilt"})): 0.002,
            ("input_delay", frozenset({"belt_compliance", "track_tilt"})): 0.04,
            ("track_tilt", frozenset({"belt_compliance", "input_delay"})): 0.6,
            ("input_delay", frozenset({"track_tilt"})): 0.8,
            ("track_tilt", frozenset({"input_delay"})): 0.6}
    engine = ScriptedEngine(gain)
    final = FakeScore(("belt_compliance", "input_delay", "track_tilt"))
    findings = [Candidate(n, final, {}) for n in final.effects]
    out, new_final, records = stepwise.backward(engine, findings, final, make, say)
    assert [c.name for c in out] == ["input_delay", "track_tilt"]
    assert set(new_final.effects) == {"input_delay", "track_tilt"}
    dropped = [r["effect"] for r in records if r["dropped"]]
    assert dropped == ["belt_compliance"]


@pytest.mark.parametrize("gains, kept", [
    ((0.001, 0.002), ["b"]),   # both redundant: the weaker goes first, then b alone stays
    ((0.3, 0.2), ["a", "b"]),  # both add to the other: both stay
])
def test_backward_removes_one_finding_per_pass(gains, kept):
    gain = {("a", frozenset({"b"})): gains[0], ("b", frozenset({"a"})): gains[1]}
    engine = ScriptedEngine(gain)
    final = FakeScore(("a", "b"))
    out, new_final, _ = stepwise.backward(engine, [Candidate("a", final, {}), Candidate("b", final, {})],
                                          final, make, say)
    assert [c.name for c in out] == kept
    assert set(new_final.effects) == set(kept)
