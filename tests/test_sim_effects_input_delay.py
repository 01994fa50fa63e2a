"""Input delay: an exact shift for whole samples, continuous in between."""
import numpy as np
import pytest

from ipb_sim.effects.input_delay import InputDelay
from ipb_sim.plant import Plant
from ipb_sim.terms import TermError
from sim_effects_rigs import thesis

DT = 0.002  # s, 500 Hz


def _step_response(delay):
    t = np.arange(0.0, 1.0, DT)
    u = np.where(t >= 0.1, 4.0, 0.0)
    effects = [{"name": "input_delay", "delay": delay}] if delay is not None else []
    return Plant(thesis(effects), compiled=False).simulate([0, 0, 0, 0], t, u)


def test_whole_sample_delay_shifts_the_response_by_exactly_the_delay():
    shift = 10
    plain, delayed = _step_response(None), _step_response(shift * DT)
    np.testing.assert_allclose(delayed[shift:], plain[:-shift], atol=1e-12)
    np.testing.assert_array_equal(delayed[:shift + 50], 0.0)


def test_fractional_delay_lies_between_the_neighbouring_whole_delays():
    early, middle, late = (_step_response(d)[:, 0] for d in (10 * DT, 10.5 * DT, 11 * DT))
    assert np.all(middle <= early + 1e-15) and np.all(middle >= late - 1e-15)
    assert np.max(early - late) > 3e-5  # one 2 ms sample at ~32 mm/s


@pytest.mark.parametrize("fraction", [0.25, 0.5, 0.75])
def test_fractional_delay_gives_the_interval_mean_of_the_delayed_hold(fraction):
    t = np.arange(0.0, 10 * DT, DT)
    u = np.where(np.arange(t.size) >= 4, 1.0, 0.0)
    out = InputDelay(delay=fraction * DT).transform_input(t, u)
    expected = u.copy()
    expected[4] = 1.0 - fraction  # the step enters interval 4 a fraction late
    np.testing.assert_allclose(out, expected, atol=1e-12)


def test_before_the_first_sample_the_first_value_is_held():
    t = np.arange(0.0, 6 * DT, DT)
    u = np.array([2.0, 1.0, 0.0, 0.0, 0.0, 0.0])
    out = InputDelay(delay=2 * DT).transform_input(t, u)
    np.testing.assert_allclose(out, [2.0, 2.0, 2.0, 1.0, 0.0, 0.0], atol=1e-12)


def test_zero_delay_is_the_identity():
    t = np.arange(0.0, 5 * DT, DT)
    u = np.array([1.0, -2.0, 3.0, 0.5, 0.0])
    np.testing.assert_array_equal(InputDelay(delay=0.0).transform_input(t, u), u)


def test_negative_delay_is_rejected():
    with pytest.raises(TermError, match="delay"):
        InputDelay(delay=-0.01)
