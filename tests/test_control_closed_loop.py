"""In-process closed loop: command delay, trips ending the run."""
import numpy as np
import pytest

from ipb_control import envelope as env
from ipb_control.closed_loop import initial_state, run_closed_loop
from ipb_msgs.rig import load_rig


@pytest.fixture(scope="module")
def rig():
    return load_rig("upgraded")


def test_initial_state_is_at_rest_from_upright():
    np.testing.assert_allclose(initial_state(90.0, 0.1), [0.1, 1.5 * np.pi, 0.0, 0.0])


@pytest.mark.parametrize("delay", [0, 3])
def test_command_delay_holds_the_motor_for_that_many_samples(rig, delay):
    run = run_closed_loop(rig, "profile", {"kind": "step", "amplitude": 6.0}, state0=[0, 0, 0, 0],
                          duration=0.02, rate=500.0, command_delay=delay)
    moving = np.flatnonzero(np.abs(run.state[:, 2]) > 0)
    assert moving[0] == delay + 1  # the command of sample k moves the cart by sample k + 1


def test_run_ends_at_a_latched_trip(rig):
    # drive right at 6 V from near the right switch: the limit switch trips and ends the run
    run = run_closed_loop(rig, "profile", {"kind": "step", "amplitude": 6.0},
                          state0=[0.70, 0.0, 0.0, 0.0], duration=5.0)
    assert run.reasons[-1] == env.LIMIT_RIGHT
    assert run.t[-1] < 1.0 and run.u[-1] == 0.0
