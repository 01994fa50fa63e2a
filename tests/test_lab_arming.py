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


def test_disarmed_has_its_own_envelope_code_and_is_no_trip(balancing):
    from ipb_control import health
    from ipb_control.nodes.controller_node import REASON_CODES
    from ipb_msgs.contract import ENVELOPE_REASONS

    # Published on /ipb/control/envelope_reason as its index; 255 would mean "unknown reason".
    assert REASON_CODES[DISARMED] == ENVELOPE_REASONS.index("disarmed") == len(ENVELOPE_REASONS) - 1
    watch = health.LoopHealth(period=0.002)
    watch.cycle(0.0, DISARMED, None)
    level, message, _ = watch.report("lqr")
    assert level == health.OK and message == "lqr: disarmed"
