"""Tests of ipb_sim.diagnose.suite: the concealed-effect suite's composition and sensing."""
from collections import Counter

import numpy as np
import pytest

from ipb_sim.diagnose import suite
from ipb_sim.effects import CATALOGUE
from ipb_msgs.rig import load_rig
from ipb_sim.sensors import Encoders


def test_suite_has_40_cases_singles_pairs_and_nulls():
    cases = suite.suite_cases()
    assert len(cases) >= 40
    singles = Counter(c.effects[0]["name"] for c in cases if len(c.effects) == 1)
    assert set(singles) == set(CATALOGUE) and min(singles.values()) >= 3
    assert sum(len(c.effects) == 2 for c in cases) >= 5
    assert sum(not c.effects for c in cases) >= 8
    assert len({c.name for c in cases}) == len(cases)
    assert {c.excitation for c in cases} == {"swing", "steps", "chirp", "steps_swing"}


def test_case_is_deterministic_jittered_and_quantised():
    case = suite.Case("c", [{"name": "input_delay", "delay": 0.001}], "steps", 42, duration=3.0)
    a = suite.simulate_case(case)
    b = suite.simulate_case(suite.Case("c", [{"name": "input_delay", "delay": 0.001}], "steps", 42, duration=3.0))
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    stamps, q, t_u, u, _ = a
    jitter = stamps - t_u
    assert 20e-6 < np.std(jitter) < 80e-6 and np.max(np.abs(jitter)) <= 4 * suite.JITTER_S + 1e-12
    enc = Encoders(load_rig("thesis"))
    cells = q / np.array([enc.x_step, enc.theta_step]) - 0.5
    np.testing.assert_allclose(cells, np.round(cells), atol=1e-6)


@pytest.mark.parametrize("kind", ["swing", "steps", "chirp", "steps_swing"])
def test_excitations_respect_the_voltage_limit(kind):
    t = np.arange(0, 10, 0.002)
    u, theta0 = suite.excitation(kind, t, np.random.default_rng(0), 12.0)
    assert np.max(np.abs(u)) <= 12.0
    assert (np.any(u != 0)) == (kind != "swing")
    assert (theta0 != 0) == (kind in ("swing", "steps_swing"))


def test_written_case_reads_back(tmp_path):
    from ipb_sim.diagnose.data import load_bag_recording
    case = suite.Case("w", [], "steps", 1, duration=2.0)
    entry = suite.write_case(case, tmp_path)
    rec = load_bag_recording(tmp_path / entry["bag"])
    assert rec.duration == pytest.approx(2.0, abs=0.01)
    assert np.max(np.abs(rec.u)) > 0


def test_write_suite_sets_every_cases_length(tmp_path):
    from ipb_sim.diagnose.data import load_bag_recording
    man = suite.write_suite(tmp_path, only=["null_1_"], duration=3.0)
    assert [c["name"] for c in man["cases"]] == ["null_1_swing"]
    assert load_bag_recording(tmp_path / man["cases"][0]["bag"]).duration == pytest.approx(3.0, abs=0.01)


def test_random_slips_become_explicit_whole_count_events_at_reversals():
    from ipb_sim.effects import cart_reversal_times
    spec = {"name": "pendulum_encoder_slip", "random_share": 0.5, "max_counts": 3}
    make = lambda: suite.Case("s", [dict(spec)], "steps_swing", 11, duration=24.0)  # noqa: E731
    case = make()
    stamps, q, t_u, u, states = suite.simulate_case(case)
    (entry,) = case.effects
    assert "random_share" not in entry
    times = [entry[f"time_{k}"] for k in range(1, 25) if f"time_{k}" in entry]
    sizes = np.array([entry[f"size_{k}"] for k in range(1, 25) if f"size_{k}" in entry])
    rev = cart_reversal_times(t_u, states[:, 0])
    assert 0 < len(times) <= rev.size and set(times) <= set(rev)
    counts = sizes / (2 * np.pi / 10000)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert np.all((np.abs(counts) >= 1) & (np.abs(counts) <= 3))
    again = make()
    suite.simulate_case(again)
    assert again.effects == case.effects  # deterministic


def test_suite_has_random_slips_and_delay_friction_pairs():
    names = [c.name for c in suite.suite_cases()]
    assert sum(n.startswith("pendulum_encoder_slip_random") for n in names) == 3
    assert sum(n.startswith("pair_input_delay_") for n in names) == 3
