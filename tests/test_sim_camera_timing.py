"""Tests of ipb_sim.camera.timing: frame grid, dropped frames, injected lag, state history."""
import numpy as np
import pytest

from ipb_sim.camera import timing


def test_frames_on_the_grid_one_per_period():
    clock = timing.FrameClock(fps=50.0)
    times = [clock.due(t) for t in np.arange(0.0, 0.1, 0.002)]
    taken = [t for t in times if t is not None]
    np.testing.assert_allclose(taken, [0.0, 0.02, 0.04, 0.06, 0.08], atol=1e-12)
    assert clock.dropped == 0


def test_late_samples_drop_frames_instead_of_queueing():
    clock = timing.FrameClock(fps=100.0)
    assert clock.due(0.0) == 0.0
    assert clock.due(0.0355) == pytest.approx(0.03)  # 0.01 and 0.02 were missed
    assert clock.dropped == 2
    assert clock.due(0.0399) is None


def test_lag_shifts_the_shown_state():
    assert timing.FrameClock(60.0, lag=0.05).shown_time(1.0) == pytest.approx(0.95)


@pytest.mark.parametrize("fps,lag", [(0.0, 0.0), (60.0, -0.01), (60.0, float("inf"))])
def test_bad_clock_raises(fps, lag):
    with pytest.raises(timing.CameraTimingError):
        timing.FrameClock(fps, lag)


def test_history_interpolates_and_forgets():
    hist = timing.StateHistory(horizon=0.1)
    for t in np.arange(0.0, 0.3, 0.01):
        hist.append(t, [t, 2 * t, 1.0, 2.0])
    np.testing.assert_allclose(hist.at(0.255), [0.255, 0.51, 1.0, 2.0])
    assert hist.at(0.1) is None  # older than the horizon
    assert hist.at(0.5) is None  # in the future
    hist.append(0.2, [9, 9, 9, 9])  # out of order: ignored
    assert hist.latest == pytest.approx(0.29)


def test_history_refuses_to_bridge_lost_samples():
    hist = timing.StateHistory(horizon=1.0)
    for t in (0.0, 0.002, 0.004, 0.2, 0.202):
        hist.append(t, [t, 0.0, 0.0, 0.0])
    assert hist.at(0.003, max_gap=0.02)[0] == pytest.approx(0.003)
    assert hist.at(0.1, max_gap=0.02) is None
    assert hist.at(0.1)[0] == pytest.approx(0.1)  # without a limit it interpolates
