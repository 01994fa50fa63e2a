"""Dead-band compensation (ipb_control.deadband) and its place in the ControlLoop."""
import math

import pytest

from ipb_control.deadband import WIDTH_FRACTION, DeadbandCompensation, DeadbandError
from ipb_control.loop import ControlLoop
from ipb_msgs.rig import load_rig


@pytest.mark.parametrize("u", [-7.0, -0.3, -0.1, 0.1, 0.25, 1.0, 11.5])
def test_outside_the_ramp_the_drive_delivers_what_the_law_asked(u):
    comp = DeadbandCompensation(0.5, width=0.1)
    assert comp.command(u) == pytest.approx(u + math.copysign(0.5, u))
    assert comp.delivered(comp.command(u)) == pytest.approx(u)


def test_inside_the_ramp_the_command_is_continuous_and_the_residual_band_is_closed_form():
    u0, w = 0.5, 0.1
    comp = DeadbandCompensation(u0, width=w)
    residual = u0 * w / (w + u0)  # |u| (1 + u0/w) = u0
    assert comp.command(1e-9) == pytest.approx(1e-9 * (1 + u0 / w))
    assert comp.command(0.0) == 0.0 and comp.command(-w) == pytest.approx(-w - u0)
    assert comp.delivered(comp.command(0.99 * residual)) == 0.0
    assert comp.delivered(comp.command(1.01 * residual)) > 0.0


def test_the_default_width_is_a_fraction_of_the_dead_band():
    assert DeadbandCompensation(0.5).width == pytest.approx(WIDTH_FRACTION * 0.5)


@pytest.mark.parametrize("threshold, width", [(-0.1, None), (math.nan, None), (math.inf, None), ("0.5", None),
                                              (0.5, -0.1), (0.5, math.nan)])
def test_bad_dead_bands_are_refused(threshold, width):
    with pytest.raises(DeadbandError):
        DeadbandCompensation(threshold, width)


def test_a_rig_without_a_dead_band_is_not_compensated():
    comp = DeadbandCompensation.from_rig(load_rig("upgraded"))
    assert comp.threshold == 0.0 and comp.command(0.3) == 0.3 and comp.delivered(-0.2) == -0.2


def _rig_with_deadband(u0):
    return load_rig("upgraded").with_overrides({"effects": [{"name": "voltage_deadzone", "threshold": u0}]})


@pytest.mark.parametrize("estimator", ["filtered_difference", "kalman"])
def test_the_loop_commands_the_compensated_voltage_and_tells_the_estimator_what_the_drive_delivered(estimator):
    plain = ControlLoop(load_rig("upgraded"), "lqr", {}, 500.0, estimator=estimator)
    comp = ControlLoop(_rig_with_deadband(0.5), "lqr", {}, 500.0, estimator=estimator)
    seen = []
    comp.estimator.update = (lambda f: lambda t, p, v, u: (seen.append(u), f(t, p, v, u))[1])(comp.estimator.update)
    for loop in (plain, comp):
        loop.on_state(0.0, [0.0, math.pi - 0.01], [0.0, 0.0])
    u_plain = plain.tick(0.002)
    u_comp = comp.tick(0.002)
    assert comp.u_law == pytest.approx(plain.u_law)  # the same law, the same state
    assert abs(u_plain) > 0.1 and u_comp == pytest.approx(u_plain + math.copysign(0.5, u_plain))
    comp.on_state(0.002, [0.0, math.pi - 0.01], [0.0, 0.0])
    assert seen[-1] == pytest.approx(u_plain)  # the model's input: the voltage delivered, not the command
