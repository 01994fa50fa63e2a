"""Tests of ipb_sim.diagnose.localise: windows and state regions of a residual."""
import numpy as np
import pytest

from ipb_sim.diagnose import localise


def test_window_finds_an_injected_burst():
    t = np.arange(0, 20, 0.002)
    rng = np.random.default_rng(3)
    r = np.zeros((t.size, 2))
    r[:, 1] = rng.normal(0, 1e-4, t.size)
    burst = (t > 12.0) & (t < 13.0)
    r[burst, 1] += 2e-3 * np.sin(40 * t[burst])
    win = localise.windows(t, r, (1,), np.array([1e-6, 1e-4]))
    assert win, "no window found"
    assert win[0]["signal"] == "theta"
    assert 11.5 < win[0]["start"] < 12.3 and 12.7 < win[0]["end"] < 13.5
    assert win[0]["rms"] > 1e-3


def test_even_residual_gives_no_window():
    t = np.arange(0, 10, 0.002)
    r = np.random.default_rng(0).normal(0, 1e-4, (t.size, 2))
    assert localise.windows(t, r, (0, 1), np.array([1e-4, 1e-4])) == []


def test_residual_at_velocity_reversals_is_located():
    t = np.arange(0, 20, 0.002)
    theta = 0.5 * np.sin(2 * np.pi * 0.7 * t)
    thd = np.gradient(theta, t)
    q = np.stack([np.zeros_like(t), theta], axis=1)
    r = np.zeros((t.size, 2))
    r[:, 1] = 1e-3 * np.exp(-(thd / 0.1) ** 2)  # only where the rate is near zero
    reg = localise.regions(t, q, np.zeros_like(t), r, (1,), mode=1)
    assert reg[0]["region"] == "at pendulum velocity reversals"
    assert reg[0]["ratio"] > 3


def test_residual_after_voltage_steps_is_located():
    t = np.arange(0, 20, 0.002)
    u = np.where((t % 4) < 2, 3.0, -3.0)
    x = np.cumsum(u) * 1e-5
    q = np.stack([x, np.zeros_like(t)], axis=1)
    r = np.zeros((t.size, 2))
    since = t % 2
    r[:, 0] = 1e-4 * (since < 0.3)
    reg = localise.regions(t, q, u, r, (0,), mode=2)
    assert any(x["region"] == "right after each voltage step" and x["ratio"] > 3 for x in reg)


@pytest.mark.parametrize("signal,text", [("x", "mm"), ("theta", "mrad")])
def test_describe_uses_signal_units(signal, text):
    lines = localise.describe([{"start": 1.0, "end": 2.0, "signal": signal, "rms": 1e-3}], [])
    assert text in lines[0] and "1 " in lines[0]
