"""Homing state machine against a pure fake cart and against the simulated bench."""
import math

import pytest

from ipb_control import calibration as cal
from ipb_control.calibration import Homing, HomingConfig
from ipb_control.calibration_result import CalibrationResult, CalibrationResultError
from ipb_sim.bench import SimulatedBench
from ipb_msgs.rig import load_rig

DT = 0.01


class FakeCart:
    """x' = gain * V, switches at ``left`` and ``right`` (raw encoder frame)."""

    def __init__(self, x=0.3, left=-0.5, right=0.9, gain=0.05):
        self.x, self.left, self.right, self.gain = x, left, right, gain

    def switches(self):
        return self.x <= self.left, self.x >= self.right

    def step(self, volts):
        self.x = min(self.right + 0.01, max(self.left - 0.01, self.x + self.gain * volts * DT))


def run_fake(homing, cart, limit_s=200.0):
    t = 0.0
    while not homing.finished and t < limit_s:
        left, right = cart.switches()
        cart.step(homing.update(t, cart.x, left, right))
        t += DT
    return t


def test_homing_on_a_fake_cart_measures_the_track():
    homing = Homing(HomingConfig(seek_voltage=6.0, soft_margin=0.05, metres_per_count=1e-4))
    cart = FakeCart()
    run_fake(homing, cart)
    assert homing.phase == cal.DONE, homing.message
    res = homing.result
    # switch positions are sampled one step late at most: 0.05 * 6 * 0.01 = 3 mm
    assert res.track_length_m == pytest.approx(1.4, abs=0.007)
    assert res.track_length_counts == round(res.track_length_m / 1e-4)
    assert res.x_offset_m == pytest.approx(-0.2, abs=0.004)
    assert res.soft_limits_m[1] == pytest.approx(res.track_length_m / 2 - 0.05)
    assert cart.x + res.x_offset_m == pytest.approx(0.0, abs=0.003)


def test_never_reached_switch_aborts_with_the_motor_off():
    homing = Homing(HomingConfig(seek_timeout=2.0))
    cart = FakeCart(gain=0.0)  # motor disconnected: the cart never moves
    run_fake(homing, cart)
    assert homing.phase == cal.ABORTED
    assert "left switch not reached within 2.0 s" in homing.message
    assert homing.update(100.0, cart.x, False, False) == 0.0


def test_wrong_switch_aborts():
    homing = Homing(HomingConfig())
    cart = FakeCart(gain=-0.05)  # motor polarity reversed: "left" drives right
    run_fake(homing, cart)
    assert homing.phase == cal.ABORTED
    assert "right switch pressed while driving left" in homing.message


def test_stale_joint_state_aborts():
    homing = Homing(HomingConfig(stale_timeout=0.5))
    homing.update(0.0, 0.0, False, False)
    assert homing.update(1.0, 0.0, False, False, state_age=0.8) == 0.0
    assert homing.phase == cal.ABORTED
    assert "no JointState" in homing.message


def test_implausible_track_aborts():
    homing = Homing(HomingConfig(min_length=0.5))
    cart = FakeCart(x=0.0, left=-0.1, right=0.1)
    run_fake(homing, cart)
    assert homing.phase == cal.ABORTED
    assert "implausible" in homing.message


@pytest.mark.parametrize("field", ["seek_voltage", "pause", "soft_margin"])
def test_bad_config(field):
    with pytest.raises(cal.HomingError):
        HomingConfig(**{field: -1.0})


@pytest.mark.parametrize("rig_name, volts", [("thesis", 12.0), ("upgraded", 0.1 / (1.07657 / 12))])
def test_seek_voltage_for_a_slow_seek(rig_name, volts):
    assert cal.config_for_rig(load_rig(rig_name)).seek_voltage == pytest.approx(volts, rel=1e-3)


def test_config_for_rig_timeouts_from_no_load_speed():
    rig = load_rig("thesis")
    c = cal.config_for_rig(rig, seek_voltage=6.0)
    a = rig.actuator
    speed = a["pulley_radius"] * a["torque_constant"] * 6.0 / (
        a["torque_constant"] * a["back_emf_constant"] + a["resistance"] * a["damping"])
    assert c.seek_timeout == pytest.approx(2 * (1.48 + 0.04) / speed + 5.0)
    assert c.metres_per_count == pytest.approx(2 * math.pi * 0.006 / 10000)


@pytest.mark.parametrize("rig_name", ["upgraded", "thesis"])
def test_homing_against_the_simulated_bench(rig_name):
    rig = load_rig(rig_name)
    bench = SimulatedBench(rig, rate=1 / DT, initial_state=(0.25, 0.0, 0.0, 0.0), compiled=False)
    homing = Homing(cal.config_for_rig(rig))  # seeks at 0.1 m/s (the thesis rig tops out at 0.096)
    sample = bench._sample(0.0)
    while not homing.finished and sample.t < 200.0:
        volts = homing.update(sample.t, sample.position[0], sample.limit_left, sample.limit_right)
        bench.command(volts, sample.t)
        sample = bench.advance()
    assert homing.phase == cal.DONE, homing.message
    res = homing.result
    half = rig.track["length"] / 2
    # the bench's switches sit at +-L/2 in a frame centred on the track (the encoder reads x)
    assert res.track_length_m == pytest.approx(rig.track["length"], abs=0.005)
    assert res.x_offset_m == pytest.approx(0.0, abs=0.003)
    assert res.soft_limits_m == pytest.approx((-(half - 0.05), half - 0.05), abs=0.003)
    assert abs(bench.state[0]) < 0.005


def test_result_json_round_trip_and_validation():
    res = CalibrationResult(1.48, 39270, 0.001, (-0.69, 0.69))
    assert CalibrationResult.from_json(res.to_json()) == res
    with pytest.raises(CalibrationResultError):
        CalibrationResult.from_json('{"track_length_m": 1}')
    with pytest.raises(CalibrationResultError):
        CalibrationResult.from_json(CalibrationResult(1.48, 1, 0.0, (0.5, -0.5)).to_json())
