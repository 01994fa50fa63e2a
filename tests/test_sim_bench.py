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


def test_a_voltage_pulse_adds_to_the_command_for_its_duration_then_stops():
    bench = SimulatedBench("thesis", rate=500.0)
    bench.command(2.0, 0.0)
    bench.pulse(3.0, 0.01)  # 5 samples of 2 ms
    volts = []
    for k in range(10):
        bench.command(2.0, bench.t)
        volts.append(bench.advance().voltage)
    assert volts == [5.0] * 5 + [2.0] * 5


def test_a_pulse_is_saturated_with_the_command_and_acts_on_a_stale_one():
    bench = SimulatedBench("thesis", rate=500.0)
    bench.command(10.0, 0.0)
    bench.pulse(10.0, 0.004)
    assert bench.advance().voltage == 12.0  # the thesis rig's 12 V supply
    idle = SimulatedBench("thesis", rate=500.0)  # no command ever: 0 V, the pulse alone
    idle.pulse(-4.0, 0.002)
    assert [idle.advance().voltage for _ in range(2)] == [-4.0, 0.0]
    assert idle.timeouts == 0


@pytest.mark.parametrize("volts, seconds", [(math.nan, 0.1), (math.inf, 0.1), (25.0, 0.1), (3.0, 0.0),
                                            (3.0, -1.0), (3.0, 2.5), (3.0, math.nan)])
def test_bad_pulses_are_refused(volts, seconds):
    from ipb_sim.bench import PulseError

    bench = SimulatedBench("thesis")
    with pytest.raises(PulseError):
        bench.pulse(volts, seconds)
    assert bench.advance().voltage == 0.0
