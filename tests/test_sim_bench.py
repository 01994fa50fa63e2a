"""SimulatedBench: command hold, saturation, velocity estimate."""
import math

import numpy as np
import pytest

from ipb_sim.bench import SimulatedBench, VelocityEstimator


def test_command_held_50ms_then_zero():
    bench = SimulatedBench("thesis", rate=500.0)
    bench.command(5.0, 0.0)
    volts = [bench.advance().voltage for _ in range(40)]
    # samples at t = 0, 2, ... ms use the voltage applied over the next period
    assert volts[:25] == [5.0] * 25
    assert volts[26:] == [0.0] * 14


def test_command_saturated():
    bench = SimulatedBench("thesis")
    bench.command(50.0, 0.0)
    assert bench.advance().voltage == 12.0


def test_velocity_estimate_tracks_a_ramp():
    est = VelocityEstimator(0.002, cutoff_hz=50.0)
    for k in range(200):
        v = est.update([0.1 * k * 0.002, -2.0 * k * 0.002])
    np.testing.assert_allclose(v, [0.1, -2.0], rtol=1e-6)


def test_sample_fields_follow_the_contract():
    bench = SimulatedBench("thesis", initial_state=[0.0, 0.3, 0.0, 0.0])
    s = bench.advance()
    assert s.t == pytest.approx(0.002)
    assert abs(s.position[1] - s.true_position[1]) <= math.pi / 10000
    assert not s.limit_left and not s.limit_right


def test_bad_rate():
    with pytest.raises(ValueError, match="rate"):
        SimulatedBench("thesis", rate=0.0)
