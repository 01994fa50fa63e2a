"""ipb_sim.pacing: a bounded catch-up, then a uniformly slower clock, counted."""
import math

import pytest

from ipb_sim.pacing import Pacer


def test_on_time_ticks_hand_out_one_sample_each():
    p = Pacer(0.002)
    p.start(100.0)
    assert [p.due(100.0 + 0.002 * k) for k in range(1, 501)] == [1] * 500
    assert p.sim_t == pytest.approx(1.0) and p.late == 0 and p.slips == 0
    assert p.realtime_factor == pytest.approx(1.0)


def test_a_short_stall_is_caught_up_in_one_burst():
    p = Pacer(0.002, max_lag=0.02)
    p.start(0.0)
    assert p.due(0.010) == 5  # 10 ms late: caught up
    assert p.late == 4 and p.slips == 0 and p.t0_wall == 0.0


def test_a_long_stall_slips_the_clock_by_what_exceeds_the_lag():
    p = Pacer(0.002, max_lag=0.02)
    p.start(0.0)
    assert p.due(0.5) == 10        # only max_lag of it caught up
    assert p.slips == 1 and p.slipped_wall == pytest.approx(0.48)
    assert p.next_due() == pytest.approx(0.502)  # then on the slipped grid
    assert p.due(0.502) == 1


@pytest.mark.parametrize("factor", [0.25, 0.6, 0.9])
def test_a_machine_that_delivers_only_part_of_real_time_is_reported_as_such(factor):
    """Ticks every 2 ms but each can only step a fraction of the samples due: uniform slow-down."""
    p = Pacer(0.002, max_lag=0.01)
    p.start(0.0)
    wall = 0.0
    for _ in range(5000):
        wall += 0.002 / factor  # each sample takes 1/factor periods of wall time
        assert p.due(wall, limit=1) <= 1
    assert p.realtime_factor == pytest.approx(factor, rel=0.02)
    assert p.recent_factor == pytest.approx(factor, rel=0.02)
    # sim time advances in whole samples only: nothing skipped
    assert p.sim_t == pytest.approx(0.002 * round(p.sim_t / 0.002))


def test_time_scale_runs_faster_than_real_time():
    p = Pacer(0.002, time_scale=2.0)
    p.start(0.0)
    assert p.due(0.001) == 1 and p.due(0.01) == 9  # 20 ms of sim time in 10 ms
    assert p.realtime_factor == pytest.approx(2.0)


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        Pacer(0.0)
    assert math.isnan(Pacer(0.002).realtime_factor)


def test_a_pacer_that_paced_nothing_says_so_without_nan():
    text = Pacer(0.002).describe()
    assert text == "0 samples paced (no real-time factor)" and "nan" not in text
