"""ControlLoop.set_armed, behind the controller's ``armed`` parameter (the panel's arm/disarm; no ROS)."""
import math

import pytest

from ipb_control.loop import DISARMED, ControlLoop
from ipb_msgs.rig import load_rig


@pytest.fixture
def balancing():
    loop = ControlLoop(load_rig("upgraded"), "lqr", {}, rate=500.0)
    loop.on_state(0.0, [0.0, math.pi + 0.05], [0.0, 0.0])
    return loop


def test_a_disarmed_loop_commands_0v_and_says_so(balancing):
    assert balancing.tick(0.0) != 0.0 and balancing.reason in ("ok", "saturated")
    balancing.set_armed(False)
    balancing.on_state(0.002, [0.0, math.pi + 0.05], [0.0, 0.0])
    assert balancing.tick(0.002) == 0.0 and balancing.reason == DISARMED


def test_arming_again_restarts_the_law_from_0v_and_trips_still_win(balancing):
    balancing.set_armed(False)
    balancing.on_state(0.002, [0.0, math.pi + 0.05], [0.0, 0.0])
    balancing.tick(0.002)
    balancing.set_armed(True)
    balancing.on_state(0.004, [0.0, math.pi + 0.05], [0.0, 0.0])
    assert balancing.tick(0.004) != 0.0 and balancing.reason in ("ok", "saturated")
    balancing.set_armed(False)
    balancing.on_limits(right=True)
    balancing.on_state(0.006, [0.0, math.pi + 0.05], [0.0, 0.0])
    assert balancing.tick(0.006) == 0.0 and balancing.reason == "limit_right"
