"""SimulatedBench: command hold, saturation, velocity estimate."""
import math

import numpy as np
import pytest

from ipb_sim.bench import SimulatedBench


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


def test_velocity_is_the_filtered_difference_of_the_encoders():
    bench = SimulatedBench("thesis", initial_state=[0.0, 0.3, 0.0, 0.0])
    samples = [bench.advance() for _ in range(500)]
    # after the filter settles it follows the true rate to within a few counts per sample
    errs = [abs(s.velocity[1] - s.true_velocity[1]) for s in samples[100:]]
    assert max(errs) < 0.2


def test_sample_fields_follow_the_contract():
    bench = SimulatedBench("thesis", initial_state=[0.0, 0.3, 0.0, 0.0])
    s = bench.advance()
    assert s.t == pytest.approx(0.002)
    assert abs(s.position[1] - s.true_position[1]) <= math.pi / 10000
    assert not s.limit_left and not s.limit_right


def test_bad_rate():
    with pytest.raises(ValueError, match="rate"):
        SimulatedBench("thesis", rate=0.0)
