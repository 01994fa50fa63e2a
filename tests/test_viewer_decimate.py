"""ipb_bringup.viewer.decimate: at most max_rate samples per second of stamp time."""
import numpy as np
import pytest

from ipb_bringup.viewer.decimate import DecimateError, Decimator


@pytest.mark.parametrize("rate_in,rate_out,expected", [(500.0, 60.0, 56), (1000.0, 60.0, 59), (30.0, 60.0, 30)])
def test_a_fast_stream_is_cut_to_the_rate(rate_in, rate_out, expected):
    d = Decimator(rate_out)
    stamps = np.arange(0.0, 1.0, 1.0 / rate_in)
    passed = [t for t in stamps if d.due(t)]
    assert len(passed) == expected  # 500 Hz -> every 9th sample (18 ms >= 1/60 s)
    assert np.all(np.diff(passed) >= 1.0 / rate_out - 1e-12)


def test_time_going_back_starts_over():
    d = Decimator(60.0)
    assert d.due(5.0) and not d.due(5.001)
    assert d.due(0.0)  # a bag played again from its start


def test_infinite_rate_passes_everything_and_bad_rates_are_refused():
    d = Decimator(float("inf"))
    assert all(d.due(t) for t in (0.0, 0.0, 1e-9))
    with pytest.raises(DecimateError):
        Decimator(0.0)
