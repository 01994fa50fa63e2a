"""The panel's LQR -> PID swap: PID's bumpless transfer fades instead of sitting in the integrator."""
import math

import pytest

from ipb_control.laws.pid import TRANSFER_TIME, PIDController
from ipb_msgs.rig import load_rig

STATE = [0.0, math.pi + math.radians(1.0), 0.0, 0.0]  # still, 1 deg from upright


def _pid(**params):
    ctrl = PIDController()
    ctrl.reset(load_rig("upgraded"), {"ki": 0.0, "kd": 0.0, **params})
    return ctrl


def test_the_first_output_is_the_previous_laws_voltage_and_the_difference_fades():
    ctrl = _pid(transfer_time=0.05)
    own = -120.0 * math.radians(1.0)  # kp phi, the PID's own output
    ctrl.start(1.0, STATE, 2.0)
    assert ctrl.update(1.0, STATE) == pytest.approx(2.0)
    # after one fade time, e^-1 of the difference is left
    assert ctrl.update(1.05, STATE) == pytest.approx(own + (2.0 - own) * math.exp(-1.0))
    assert ctrl.update(2.0, STATE) == pytest.approx(own, abs=1e-6)
    assert ctrl.integral == 0.0


def test_transfer_time_0_holds_the_difference_in_the_integrator_as_before():
    ctrl = _pid(transfer_time=0.0, ki=600.0)
    ctrl.start(1.0, STATE, 2.0)
    assert ctrl.update(1.0, STATE) == pytest.approx(2.0)
    assert ctrl.transfer == 0.0 and ctrl.integral != 0.0


def test_the_default_fade_and_a_negative_one_refused():
    assert PIDController.defaults["transfer_time"] == TRANSFER_TIME > 0
    with pytest.raises(ValueError, match="transfer_time"):
        _pid(transfer_time=-1.0)
