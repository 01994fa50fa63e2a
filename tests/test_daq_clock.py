"""Firmware clock -> host time mapping: offset, drift, jitter, wrap, reset."""
import numpy as np
import pytest

from ipb_daq.clock import ClockError, ClockMapper


def synthetic(n, drift_ppm, offset_s, start_us=0, seed=0, min_delay=150e-6, rate_hz=1000.0):
    """Firmware stamps of a clock running (1 + drift) fast and arrivals with positive jitter."""
    rng = np.random.default_rng(seed)
    t_true = np.arange(n) / rate_hz                            # host time of each sample [s]
    fw_us = (start_us + np.round(t_true * (1 + drift_ppm * 1e-6) * 1e6)).astype(np.int64)
    delay = min_delay + rng.exponential(400e-6, n)             # USB/OS: positive, heavy tail
    host = offset_s + t_true + delay
    return fw_us, host, offset_s + t_true + min_delay


@pytest.mark.parametrize("drift_ppm", [-2000.0, -100.0, 0.0, 300.0, 5000.0])
def test_mapped_time_tracks_sample_time_plus_min_delay(drift_ppm):
    fw, host, ideal = synthetic(60_000, drift_ppm, offset_s=1.7e9)
    m = ClockMapper()
    mapped = np.array([m.update(int(r) & 0xFFFFFFFF, h) for r, h in zip(fw, host)])
    settled = slice(5000, None)                                # after the first 5 s
    err = mapped[settled] - ideal[settled]
    assert np.max(np.abs(err)) < 30e-6
    assert np.all(mapped[settled] <= host[settled])
    assert np.all(np.diff(mapped) > 0)
    assert m.drift_ppm == pytest.approx(drift_ppm, abs=5.0)


def test_micros_wrap_is_unwrapped():
    fw, host, ideal = synthetic(20_000, 100.0, offset_s=5.0, start_us=2**32 - 3_000_000)
    m = ClockMapper()
    mapped = np.array([m.update(int(r) & 0xFFFFFFFF, h) for r, h in zip(fw, host)])
    assert m.resets == 0
    assert np.max(np.abs(mapped[5000:] - ideal[5000:])) < 30e-6
    assert np.all(np.diff(mapped[5000:]) > 0)


def test_firmware_reset_restarts_mapping():
    m = ClockMapper()
    for k in range(2000):
        m.update(50_000_000 + 1000 * k, 100.0 + k * 1e-3)
    t = m.update(1000, 102.5)                                  # board rebooted: micros() small again
    assert m.resets == 1
    assert t == pytest.approx(102.5)


def test_stamps_stay_increasing_when_the_first_arrivals_are_late():
    m = ClockMapper()
    # a burst of stale samples (read late, all at once), then prompt ones
    out = [m.update(1000 * k, 10.0) for k in range(50)]
    out += [m.update(1000 * k, 9.95 + k * 1e-3 + 1e-4) for k in range(50, 400)]
    assert np.all(np.diff(out) > 0)
    assert out[-1] == pytest.approx(9.95 + 399e-3 + 1e-4, abs=1e-6)


def test_bad_parameters():
    with pytest.raises(ClockError):
        ClockMapper(window_s=1.0, block_s=2.0)
