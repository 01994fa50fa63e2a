"""Tests of the multi-start screening stretch (ipb_sim.diagnose.screening)."""
import numpy as np
import pytest

from ipb_sim.diagnose.screening import LONGER_THAN, window

DT = 0.002


def _bounds(seconds, segment_s):
    n = int(round(seconds / DT)) + 1
    nseg = int(round(seconds / segment_s))
    return np.linspace(0, n - 1, nseg + 1).round().astype(np.int64), n


@pytest.mark.parametrize("where_s", [3.0, 40.0, 100.0])
def test_the_stretch_covers_the_largest_residual(where_s):
    bounds, n = _bounds(112.0, 2.0)
    rng = np.random.default_rng(3)
    residual = rng.normal(scale=1e-4, size=(n, 2))
    k = int(where_s / DT)
    residual[k:k + 500, 1] += 0.01  # one second of mismatch
    first, stop = window(bounds, DT, residual, np.array([1e3, 1e2]), (0, 1), length_s=10.0)
    assert (bounds[stop] - bounds[first]) * DT >= 10.0 - 2 * DT
    assert bounds[first] <= k and k + 500 <= bounds[stop]


@pytest.mark.parametrize("seconds", [8.0, 10.0, LONGER_THAN * 10.0])
def test_a_short_fit_part_is_screened_whole(seconds):
    bounds, n = _bounds(seconds, 0.22)
    assert window(bounds, DT, np.ones((n, 2)), np.ones(2), (0, 1), length_s=10.0) is None
