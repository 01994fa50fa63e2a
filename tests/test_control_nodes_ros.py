"""Controller and calibration nodes in a real multi-process graph over loopback DDS."""
import json
import math

import pytest

from conftest import spin_until
from ipb_bringup.graph import Graph, NodeSpec
from ipb_control.calibration_result import RESULT_TOPIC, STATUS_TOPIC, CalibrationResult

pytestmark = pytest.mark.ros


def _deviation(theta):
    return math.degrees(math.remainder(theta - math.pi, 2 * math.pi))


def test_controller_balances_the_plant_and_swaps_law_at_run_time(ros_node):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from ipb_msgs import qos

    theta = []
    status = []
    stamps = []  # sim time [s] of each theta
    ros_node.create_subscription(JointState, "/ipb/sim/true_joint_states", lambda m: (
        theta.append(m.position[1]), stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)),
        qos.SENSOR)
    ros_node.create_subscription(String, "/ipb/control/status",
                                 lambda m: status.append(json.loads(m.data)), qos.LATCHED)
    # In lockstep on the plant's /clock (as `ipb bringup sim` runs), so a busy machine slows the
    # run down instead of starving the loop: the balance is the law's, not the scheduler's.
    plant = NodeSpec("ipb_sim", "plant", {"rig": "upgraded", "lockstep": True, "wait_for_subscribers": 1,
                                          "wait_for_truth_subscribers": 1,
                                          "initial_state": [0.0, math.pi + math.radians(3.0), 0.0, 0.0]})
    control = NodeSpec("ipb_control", "controller", {"rig": "upgraded", "controller": "lqr", "trigger": "state",
                                                     "use_sim_time": True})
    with Graph([plant, control]) as graph:
        assert spin_until(ros_node, lambda: len(theta) > 1500, timeout=40.0), graph.failed()
        assert abs(_deviation(theta[-1])) < 1.0  # balanced after 3 s
        assert spin_until(ros_node, lambda: stamps[-1] > 5.0, timeout=40.0)  # swap once settled
        client = ros_node.create_client(SetParameters, "/ipb/ipb_controller/set_parameters")
        assert client.wait_for_service(timeout_sec=10.0)
        request = SetParameters.Request(parameters=[Parameter(
            name="controller", value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                    string_value="pid"))])
        future = client.call_async(request)
        assert spin_until(ros_node, future.done, timeout=10.0)
        assert future.result().results[0].successful
        assert spin_until(ros_node, lambda: status and status[-1]["controller"] == "pid", timeout=10.0)
        since = status[-1]["law"]["since"]  # the sim time the law took over
        assert spin_until(ros_node, lambda: stamps[-1] > since + 0.5, timeout=20.0)
        # the swap kept it up: within 5 deg from 0.2 s before to 0.5 s after it (in lockstep the
        # LQR -> PID swap from equilibrium kicked it by 0.7-2.3 deg depending on the moment)
        around = [th for t, th in zip(stamps, theta) if since - 0.2 <= t <= since + 0.5]
        assert len(around) > 100 and max(abs(_deviation(th)) for th in around) < 5.0
        bad = client.call_async(SetParameters.Request(parameters=[Parameter(
            name="controller", value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                                    string_value="no_such_law"))]))
        assert spin_until(ros_node, bad.done, timeout=10.0)
        assert not bad.result().results[0].successful
        assert "unknown controller" in bad.result().results[0].reason
    assert not graph.failed() or all(code in (0, -2, 130) for _, code in graph.failed())


def test_calibration_node_homes_against_the_simulated_switches(ros_node):
    from std_msgs.msg import String
    from ipb_msgs import qos

    results, statuses = [], []
    ros_node.create_subscription(String, RESULT_TOPIC, lambda m: results.append(m.data), qos.LATCHED)
    ros_node.create_subscription(String, STATUS_TOPIC, lambda m: statuses.append(json.loads(m.data)),
                                 qos.LATCHED)
    plant = NodeSpec("ipb_sim", "plant", {"rig": "upgraded", "initial_state": [0.3, 0.0, 0.0, 0.0]})
    # 3.9 V: a 0.5 m/s seek keeps the test short (switch read one 10 ms sample late: 5 mm)
    calib = NodeSpec("ipb_control", "calibration", {"rig": "upgraded", "seek_voltage": 3.9})
    with Graph([plant, calib]) as graph:
        done = lambda: results and statuses and statuses[-1]["phase"] == "done"  # noqa: E731
        assert spin_until(ros_node, done, timeout=60.0), (statuses[-1:], graph.failed())
    res = CalibrationResult.from_json(results[-1])
    assert res.track_length_m == pytest.approx(1.48, abs=0.015)
    assert res.x_offset_m == pytest.approx(0.0, abs=0.01)
    assert "calibrated: track" in statuses[-1]["message"]


def test_limit_switch_latches_zero_volts_until_the_reset_service(ros_node):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Float64, String
    from std_srvs.srv import Trigger
    from ipb_msgs import qos
    from ipb_msgs.convert import make_joint_state

    volts, status = [], []
    ros_node.create_subscription(Float64, "/ipb/motor/voltage", lambda m: volts.append(m.data), qos.COMMAND)
    ros_node.create_subscription(String, "/ipb/control/status",
                                 lambda m: status.append(json.loads(m.data)), qos.LATCHED)
    states = ros_node.create_publisher(JointState, "/ipb/joint_states", qos.SENSOR)
    right = ros_node.create_publisher(Bool, "/ipb/limit/right", qos.LATCHED)
    ros_node.create_timer(0.002, lambda: states.publish(make_joint_state(0.0, [0.0, math.pi], [0.0, 0.0])))
    control = NodeSpec("ipb_control", "controller", {"rig": "upgraded", "controller": "profile",
                                                     "profile.kind": "step", "profile.amplitude": 3.0})
    with Graph([control]) as graph:
        assert spin_until(ros_node, lambda: volts and volts[-1] == 3.0, timeout=30.0), graph.failed()
        right.publish(Bool(data=True))
        assert spin_until(ros_node, lambda: status and status[-1]["latched"] == "limit_right", timeout=5.0)
        right.publish(Bool(data=False))
        n = len(volts)
        assert spin_until(ros_node, lambda: len(volts) > n + 100, timeout=5.0)
        assert set(volts[n:]) == {0.0}  # released, still latched
        client = ros_node.create_client(Trigger, "/ipb/control/reset")
        assert client.wait_for_service(timeout_sec=10.0)
        future = client.call_async(Trigger.Request())
        assert spin_until(ros_node, future.done, timeout=5.0)
        assert future.result().success and "limit_right" in future.result().message
        assert spin_until(ros_node, lambda: volts[-1] == 3.0, timeout=5.0)


def test_state_trigger_watchdog_commands_zero_while_stale_and_resumes(ros_node):
    """``trigger:=state``: the watchdog timer brings 0 V at the control rate once states stop."""
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, String
    from ipb_msgs import qos
    from ipb_msgs.convert import make_joint_state

    volts, status, sending = [], [], [True]
    ros_node.create_subscription(Float64, "/ipb/motor/voltage", lambda m: volts.append(m.data), qos.COMMAND)
    ros_node.create_subscription(String, "/ipb/control/status",
                                 lambda m: status.append(json.loads(m.data)), qos.LATCHED)
    states = ros_node.create_publisher(JointState, "/ipb/joint_states", qos.SENSOR)
    stamp = [0.0]

    def send():
        if sending[0]:
            stamp[0] += 0.01
            states.publish(make_joint_state(stamp[0], [0.0, math.pi], [0.0, 0.0]))

    ros_node.create_timer(0.01, send)
    control = NodeSpec("ipb_control", "controller", {"rig": "upgraded", "controller": "profile", "rate": 100.0,
                                                     "trigger": "state", "profile.kind": "step",
                                                     "profile.amplitude": 3.0})
    with Graph([control]) as graph:
        assert spin_until(ros_node, lambda: volts and volts[-1] == 3.0, timeout=30.0), graph.failed()
        sending[0] = False
        assert spin_until(ros_node, lambda: status and status[-1]["reason"] == "stale_state", timeout=10.0)
        # 0 V every period while no state comes (the commands keep coming: the watchdog ticks)
        assert spin_until(ros_node, lambda: set(volts[-20:]) == {0.0}, timeout=10.0)
        n = len(volts)
        assert spin_until(ros_node, lambda: len(volts) > n + 20, timeout=10.0)
        assert set(volts[n:]) == {0.0}
        sending[0] = True
        assert spin_until(ros_node, lambda: volts[-1] == 3.0 and status[-1]["reason"] == "ok", timeout=10.0)
        n = len(volts)  # and goes on answering the states (the watchdog watches again)
        assert spin_until(ros_node, lambda: len(volts) > n + 20 and volts[-1] == 3.0, timeout=10.0)
