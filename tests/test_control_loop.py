"""ControlLoop: staleness, swaps (bumpless), a failing plug-in, calibration offsets, the estimator."""
import math

import numpy as np
import pytest

from ipb_control import envelope as env
from ipb_control.estimator import VelocityEstimator
from ipb_control.loop import CONTROLLER_ERROR, ControlLoop
from ipb_control.plugin import Controller, ControllerError
from ipb_msgs.rig import load_rig

RATE = 500.0
DT = 1.0 / RATE


class Constant(Controller):
    name = "constant"
    defaults = {"volts": 2.0}

    def update(self, t, state):
        return self.params["volts"]


class Broken(Controller):
    name = "broken"

    def update(self, t, state):
        raise RuntimeError("boom")


class Flaky(Controller):
    """Raises ``math domain error`` while ``Flaky.fail`` is set, else 1 V."""
    name = "flaky"
    fail = True

    def update(self, t, state):
        return math.sqrt(-1.0) if Flaky.fail else 1.0


@pytest.fixture(scope="module")
def rig():
    return load_rig("upgraded")


def feed(loop, t, dev_deg=2.0, x=0.0, vel=(0.0, 0.0)):
    loop.on_state(t, [x, math.pi + math.radians(dev_deg)], list(vel))


def test_output_is_zero_before_any_state(rig):
    loop = ControlLoop(rig, f"{__name__}:Constant", {}, RATE)
    assert loop.tick(0.0) == 0.0
    assert loop.reason == env.STALE


def test_stale_after_three_periods_without_a_state(rig):
    loop = ControlLoop(rig, f"{__name__}:Constant", {}, RATE)
    feed(loop, 0.0)
    assert [loop.tick(k * DT) for k in range(1, 5)] == [2.0, 2.0, 2.0, 0.0]
    assert loop.reason == env.STALE
    feed(loop, 5 * DT)
    assert loop.tick(6 * DT) == 2.0


def test_stall_of_the_controller_itself_is_not_stale(rig):
    # a late timer tick followed by the queued states: one tick without a new state, not stale
    loop = ControlLoop(rig, f"{__name__}:Constant", {}, RATE)
    feed(loop, 0.0)
    assert loop.tick(0.05) == 2.0  # 25 periods late, but only one tick since the state
    for k in range(25):
        feed(loop, (k + 1) * DT)
    assert loop.tick(0.052) == 2.0


def test_answering_arrivals_does_not_count_periods(rig):
    loop = ControlLoop(rig, f"{__name__}:Constant", {}, RATE)
    feed(loop, 0.0)
    for _ in range(10):
        assert loop.tick(0.0, timer=False) == 2.0
    assert loop.fresh()
    for _ in range(4):
        loop.timer_tick()
    assert not loop.fresh()


def test_failing_plugin_gives_zero_and_the_error(rig):
    loop = ControlLoop(rig, f"{__name__}:Broken", {}, RATE)
    feed(loop, 0.0)
    assert loop.tick(0.0) == 0.0
    assert loop.reason == CONTROLLER_ERROR
    assert "boom" in loop.last_error


def test_swap_to_pid_is_bumpless(rig):
    loop = ControlLoop(rig, "lqr", {}, RATE)
    t = 0.0
    feed(loop, t, dev_deg=0.5, vel=(0.01, 0.05))  # within the voltage limit of the upgraded rig's LQR
    u_lqr = loop.tick(t)
    assert loop.reason == env.OK
    loop.swap("pid", {}, t=t)
    t += DT
    feed(loop, t, dev_deg=0.5, vel=(0.01, 0.05))
    assert loop.tick(t) == pytest.approx(u_lqr, abs=0.05)
    assert loop.controller_name == "pid"


def test_bad_swap_keeps_the_running_law(rig):
    loop = ControlLoop(rig, "lqr", {}, RATE)
    with pytest.raises(ControllerError):
        loop.swap("no_such_law", {}, t=0.0)
    assert loop.controller_name == "lqr"


def test_trip_stops_the_law_and_reset_restarts_it(rig):
    loop = ControlLoop(rig, f"{__name__}:Constant", {}, RATE)
    feed(loop, 0.0)
    loop.on_limits(right=True)
    assert loop.tick(0.0) == 0.0
    assert loop.reason == env.LIMIT_RIGHT
    loop.on_limits(right=False)
    feed(loop, DT)
    assert loop.tick(DT) == 0.0
    loop.reset_safety()
    feed(loop, 2 * DT)
    assert loop.tick(2 * DT) == 2.0


def test_calibration_offset_and_soft_limits(rig):
    loop = ControlLoop(rig, f"{__name__}:Constant", {}, RATE)
    loop.set_calibration(-0.70, (-0.65, 0.65))
    feed(loop, 0.0, x=1.0)  # raw 1.0 m is 0.30 m from the centre
    assert loop.state[0] == pytest.approx(0.30)
    assert loop.tick(0.0) == 2.0
    feed(loop, DT, x=1.40)
    assert loop.tick(DT) == 0.0
    assert loop.reason == env.SOFT_LIMIT


def test_velocity_is_estimated_when_missing():
    est = VelocityEstimator(cutoff_hz=math.inf)
    est.update(0.0, [0.0, 1.0], [math.nan, math.nan])
    state = est.update(0.01, [0.001, 1.02], [math.nan, math.nan])
    np.testing.assert_allclose(state[2:], [0.1, 2.0])
    # a message velocity wins
    state = est.update(0.02, [0.002, 1.04], [0.5, math.nan])
    np.testing.assert_allclose(state[2:], [0.5, 2.0])


def test_velocity_filter_is_first_order():
    est = VelocityEstimator(cutoff_hz=10.0)
    est.update(0.0, [0.0, 0.0], [math.nan] * 2)
    state = est.update(0.01, [0.01, 0.0], [math.nan] * 2)
    assert state[2] == pytest.approx(1.0 * (1 - math.exp(-2 * math.pi * 10.0 * 0.01)))


def test_error_clears_once_the_law_recovers(rig):
    loop = ControlLoop(rig, f"{__name__}:Flaky", {}, RATE)
    Flaky.fail = True
    feed(loop, 0.0)
    assert loop.tick(0.0) == 0.0 and loop.last_error == "ValueError: math domain error"
    Flaky.fail = False
    feed(loop, DT)
    assert loop.tick(DT) == 1.0
    assert loop.reason == env.OK and loop.last_error == ""


def test_kalman_estimator_gets_the_voltage_that_went_out(rig):
    """The filter's prediction uses the last post-envelope command: 12 V out moves the estimate."""
    loops = {u: ControlLoop(rig, f"{__name__}:Constant", {"volts": u}, RATE, estimator="kalman")
             for u in (0.0, 12.0)}
    for u, loop in loops.items():
        for k in range(3):
            feed(loop, k * DT, dev_deg=0.0, vel=(math.nan, math.nan))
            loop.tick(k * DT)
    assert loops[0.0].estimator.name == "kalman"
    assert loops[0.0].state[2] == pytest.approx(0.0, abs=1e-12)
    assert loops[12.0].state[2] > 1e-3  # the model's cart speeds up under +12 V


def test_bad_estimator_keeps_the_running_one(rig):
    from ipb_control.estimators import EstimatorError

    loop = ControlLoop(rig, "lqr", {}, RATE, estimator="kalman")
    old = loop.estimator
    with pytest.raises(EstimatorError, match="process_noise_v"):
        loop.set_estimator("kalman", {"process_noise_v": -1.0})
    assert loop.estimator is old and loop.estimator_name == "kalman"
    loop.set_estimator("filtered_difference")
    assert isinstance(loop.estimator, VelocityEstimator) and loop.estimator_name == "filtered_difference"
