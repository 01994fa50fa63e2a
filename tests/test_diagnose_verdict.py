"""Tests of ipb_sim.diagnose.verdict: finding criteria, ranking, ties, separating experiments."""
from types import SimpleNamespace

import numpy as np
import pytest

from ipb_sim.diagnose import verdict
from ipb_sim.diagnose.catalogue import SPECS
from ipb_sim.diagnose.search import Candidate

GOOD = {"heldout_improvement": 0.4, "heldout_t": 5.0, "heldout_lr": 100.0, "delta_bic": 50.0,
        "parameter_z": 10.0}


@pytest.mark.parametrize("change", [{"heldout_improvement": 0.01}, {"heldout_t": 1.0, "heldout_lr": 5.0},
                                    {"delta_bic": 2.0}])
def test_each_criterion_can_veto_a_finding(change):
    assert verdict.is_finding(GOOD)
    assert not verdict.is_finding({**GOOD, **change})


@pytest.mark.parametrize("change", [{"heldout_t": 1.0}, {"heldout_lr": 5.0}])
def test_either_heldout_significance_test_suffices(change):
    assert verdict.is_finding({**GOOD, **change})


def test_rank_orders_by_heldout_gain_and_drops_non_findings():
    items = [Candidate("a", None, {**GOOD, "heldout_improvement": 0.2}), Candidate("b", None, GOOD),
             Candidate("c", None, {**GOOD, "heldout_t": 0.0, "heldout_lr": 0.0})]
    assert [c.name for c in verdict.rank(items)] == ["b", "a"]


def test_a_size_on_its_lower_bound_is_never_a_finding():
    # Issue 10: "cart Coulomb friction, force = 0 +- 0.0035 N, cuts the held-out error by 27 %".
    assert not verdict.is_finding({**GOOD, "at_lower_bound": 1.0})
    assert verdict.rank([Candidate("a", None, {**GOOD, "at_lower_bound": 1.0})]) == []


def _score(blocks):
    return SimpleNamespace(holdout_blocks=np.asarray(blocks, dtype=float))


def test_equal_heldout_errors_are_a_tie_and_clear_differences_are_not():
    rng = np.random.default_rng(0)
    base = rng.uniform(1, 2, 12)
    best = Candidate("a", _score(base), GOOD)
    same = Candidate("b", _score(base + rng.normal(0, 0.01, 12)), {**GOOD, "heldout_improvement": 0.39})
    worse = Candidate("c", _score(base + 0.5), {**GOOD, "heldout_improvement": 0.39})
    weak = Candidate("d", _score(base), {**GOOD, "heldout_improvement": 0.1})
    assert verdict.tie(best, same)
    assert not verdict.tie(best, worse)
    assert not verdict.tie(best, weak)
    assert not verdict.tie(best, same, correlation=0.1)  # they explain different residual parts


def test_separating_experiment_known_pair_and_fallback():
    known = verdict.separating_experiment("voltage_deadzone", "cart_coulomb_friction", SPECS)
    assert "velocity" in known
    fallback = verdict.separating_experiment("input_delay", "track_tilt", SPECS)
    assert SPECS["input_delay"].signature in fallback


@pytest.mark.parametrize("pairs, words", [(0, "needs more than one effect"), (3, "3 pair(s)")])
def test_unexplained_verdict_says_whether_pairs_were_tried(pairs, words):
    text = verdict.unexplained(7.2, ", most at pendulum velocity reversals", pairs)
    assert text.startswith("no catalogue effect explains the remaining mismatch") and "7x" in text
    assert words in text


@pytest.mark.parametrize("flag", ["at_upper_bound", "implausible"])
def test_an_effect_at_the_edge_or_outside_of_its_physical_range_is_never_a_finding(flag):
    assert verdict.is_finding(GOOD)
    assert not verdict.is_finding({**GOOD, flag: 1.0})
