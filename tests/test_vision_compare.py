"""Tests of ipb_vision.compare: lag by cross-correlation, error statistics, regions."""
import math

import numpy as np
import pytest

from ipb_vision import compare

TICK = 2 * math.pi / 10000  # encoder resolution [rad], thesis table 4.1 (10000 counts/rev)


def motion(t):
    """Cart sweeping left-centre-right, pendulum swinging with two frequencies."""
    return np.column_stack([0.45 * np.sin(0.8 * t), 1.1 * np.sin(2 * np.pi * 0.7 * t) + 0.3 * np.sin(5.3 * t)])


def series(lag, seconds=12.0, noise=(0.0005, 0.002), drop=0.05, seed=0):
    rng = np.random.default_rng(seed)
    t_e = np.arange(0.0, seconds, 0.002)
    pos_e = motion(t_e)
    pos_e[:, 1] = np.round(pos_e[:, 1] / TICK) * TICK
    t_v = np.arange(0.3, seconds - 0.3, 1 / 60.0)
    pos_v = motion(t_v - lag) + rng.normal(0.0, noise, (len(t_v), 2))
    keep = rng.random(len(t_v)) > drop
    return t_e, pos_e, t_v[keep], pos_v[keep]


@pytest.mark.parametrize("lag", [0.0, 0.0123, 0.1, 0.314, -0.02])
def test_lag_recovered_to_a_millisecond(lag):
    summary, _ = compare.compare(*series(lag))
    assert summary["lag_s"]["angle_xcorr"] == pytest.approx(lag, abs=1e-3)
    assert summary["lag_s"]["cart_xcorr"] == pytest.approx(lag, abs=2e-3)


def test_compensated_errors_are_the_injected_noise():
    summary, _ = compare.compare(*series(0.2, noise=(0.001, math.radians(0.5))))
    comp = summary["angle_error_deg"]["compensated"]
    # Gaussian noise sigma 0.5 deg: RMS 0.5, mean |e| = 0.5 sqrt(2/pi) = 0.399, p95 |e| = 1.96 * 0.5.
    assert comp["rms"] == pytest.approx(0.5, rel=0.06)
    assert comp["mean_abs"] == pytest.approx(0.399, rel=0.06)
    assert comp["p95"] == pytest.approx(0.98, rel=0.08)
    assert summary["angle_error_deg"]["uncompensated"]["rms"] > 10 * comp["rms"]
    assert summary["cart_error_mm"]["compensated"]["rms"] == pytest.approx(1.0, rel=0.06)


def test_latency_curve_minimum_at_the_lag():
    summary, series_ = compare.compare(*series(0.08))
    assert summary["lag_s"]["angle_min_rms_curve"] == pytest.approx(0.08, abs=series_["curve_lags"][1]
                                                                    - series_["curve_lags"][0])


def test_regions_split_by_cart_position():
    summary, series_ = compare.compare(*series(0.05), region_half_width=0.2)
    counts = [summary["regions"][r]["angle_error_deg"]["n"] for r in compare.REGIONS]
    assert all(c > 50 for c in counts) and sum(counts) == summary["angle_error_deg"]["compensated"]["n"]
    x = series_["pos_v"][:, 0]
    assert np.all(x[series_["region"] == 0] < -0.2) and np.all(x[series_["region"] == 2] > 0.2)


def test_error_stats_closed_form():
    s = compare.error_stats([1.0, -3.0, 2.0, 0.0])
    assert (s["n"], s["mean"], s["mean_abs"], s["max"]) == (4, 0.0, 1.5, 3.0)
    assert s["rms"] == pytest.approx(math.sqrt(14 / 4))
    assert math.isnan(compare.error_stats([])["mean"])


def test_angle_errors_wrap():
    t_e = np.array([0.0, 1.0, 2.0])
    pos_e = np.array([[0.0, math.pi - 0.01]] * 3)
    err = compare.errors_at_lag(t_e, pos_e, np.array([0.5, 5.0]), np.array([[0.0, -math.pi + 0.01]] * 2), 0.0)
    assert err[0, 1] == pytest.approx(0.02) and np.isnan(err[1, 1])


@pytest.mark.parametrize("make,message", [
    (lambda: (np.arange(2.0), np.zeros((2, 2)), np.arange(5.0), np.zeros((5, 2))), "at least 3"),
    (lambda: (np.arange(0, 5, 0.01), np.zeros((500, 2)), np.arange(10, 15, 0.1), np.zeros((50, 2))),
     "do not overlap"),
    (lambda: (np.arange(0, 0.5, 0.01), np.ones((50, 2)), np.arange(0, 0.5, 0.02), np.ones((25, 2))), "overlap"),
    (lambda: (np.arange(0, 5, 0.01), np.ones((500, 2)), np.arange(0, 5, 0.02), np.ones((250, 2))), "does not move"),
])
def test_bad_series_raise(make, message):
    with pytest.raises(compare.CompareError, match=message):
        compare.compare(*make())


def test_whole_turn_offsets_do_not_move_the_lag():
    t_e, pos_e, t_v, pos_v = series(0.1)
    pos_v[len(pos_v) // 2:, 1] -= 2 * math.pi  # vision restarted its turn count after a gap
    summary, _ = compare.compare(t_e, pos_e, t_v, pos_v)
    assert summary["lag_s"]["angle_xcorr"] == pytest.approx(0.1, abs=1e-3)
    assert summary["angle_error_deg"]["compensated"]["max"] < 1.0
