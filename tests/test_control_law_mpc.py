"""The mpc law: closed-form checks of its QP, its constraints, its fallback and a run-time swap."""
import json
import math

import control
import numpy as np
import pytest

from ipb_control.closed_loop import run_closed_loop
from ipb_control.health import WARN, LoopHealth
from ipb_control.kpi import meets_targets, recovery_kpis
from ipb_control.laws.lqr import design_model
from ipb_control.laws.mpc import discretize
from ipb_control.laws.mpc_qp import prediction, unstable_mode
from ipb_control.loop import ControlLoop
from ipb_control.plugin import ControllerError, law_namespace, make_controller, registered_names
from ipb_msgs.rig import load_rig

#: A state 10 deg from upright at rest, in upright-error coordinates [x, theta - pi, x_dot, theta_dot].
TEN_DEG = np.array([0.0, math.radians(10.0), 0.0, 0.0])


@pytest.fixture(scope="module")
def upgraded():
    return load_rig("upgraded")


def up(dev_deg=0.0, x=0.0, xd=0.0, thd=0.0):
    return np.array([x, math.pi + math.radians(dev_deg), xd, thd])


def mpc(rig, **params):
    return make_controller("mpc", rig, params)


def random_states(n, seed, lean_deg=15.0):
    rng = np.random.default_rng(seed)
    scale = np.array([0.1, math.radians(lean_deg), 0.5, 1.0])
    return rng.uniform(-1.0, 1.0, size=(n, 4)) * scale


def test_mpc_is_registered_by_name():
    assert "mpc" in registered_names()
    assert law_namespace("mpc") == "mpc"


def test_terminal_cost_is_python_control_dlqr_on_the_lqr_model(upgraded):
    ctrl = mpc(upgraded)
    Ad, Bd = discretize(*design_model(upgraded), ctrl.dt)
    K, _, _ = control.dlqr(Ad, Bd, np.diag([25.0, 400.0, 0.0, 0.0]), 1.0 / 144.0)  # the rig's lqr weights
    np.testing.assert_allclose(ctrl.K, np.asarray(K).ravel(), rtol=1e-9)


def test_prediction_is_the_model_stepped_with_the_perturbed_lqr(upgraded):
    Ad, Bd = discretize(*design_model(upgraded), 0.04)
    K, _, _ = control.dlqr(Ad, Bd, np.diag([25.0, 400.0, 0.0, 0.0]), 1.0 / 144.0)
    N = 12
    Fs, Ms = prediction(Ad, Bd, K, N)
    rng = np.random.default_rng(3)
    s0, v = random_states(1, 4)[0], rng.normal(size=N)
    s, states = s0.copy(), [s0.copy()]
    for k in range(N):
        s = Ad @ s + Bd[:, 0] * (-(K @ s)[0] + v[k])
        states.append(s.copy())
    np.testing.assert_allclose(Fs @ s0 + Ms @ v, np.concatenate(states), atol=1e-12)


def test_unstable_mode_is_the_left_eigenvector(upgraded):
    Ad, Bd = discretize(*design_model(upgraded), 0.04)
    w, a, b = unstable_mode(Ad, Bd)
    np.testing.assert_allclose(w @ Ad, a * w, atol=1e-12)
    assert a == pytest.approx(math.exp(0.04 * max(np.linalg.eigvals(design_model(upgraded)[0]).real)))
    assert b == pytest.approx(w @ Bd[:, 0])


@pytest.mark.parametrize("horizon", [5, 40, 120])
def test_loose_constraints_give_the_dlqr_first_move(upgraded, horizon):
    # with the Riccati terminal cost the unconstrained optimum is -K_inf s for any horizon
    ctrl = mpc(upgraded, horizon=horizon, u_max=1e5, x_max=50.0, recoverable=0.0, eps=1e-6, max_iter=20000)
    for s in random_states(5, horizon, lean_deg=2.0):
        assert ctrl.update(0.0, s + [0.0, math.pi, 0.0, 0.0]) == pytest.approx(-float(ctrl.K @ s), abs=2e-3)
    assert ctrl.fallbacks() == 0


def test_voltage_bound_is_never_exceeded_by_the_plan_or_the_output(upgraded):
    ctrl = mpc(upgraded)
    N = ctrl.horizon
    for s in random_states(40, 7):
        u = ctrl.update(0.0, s + [0.0, math.pi, 0.0, 0.0])
        assert abs(u) <= ctrl.u_max and math.isfinite(u)
        if ctrl.last.solved:
            plan, _ = ctrl.qp.plan(s)
            assert plan.shape == (N,) and np.max(np.abs(plan)) <= ctrl.u_max + 0.05  # OSQP's eps 1e-3


def plan_peak_cart(ctrl, s):
    """Largest |x| of the plan from ``s`` (upright-error coordinates) [m]."""
    ctrl.update(0.0, s + [0.0, math.pi, 0.0, 0.0])
    assert ctrl.last.solved
    return float(np.max(np.abs(ctrl.qp.plan(s)[1])))


def test_cart_soft_limit_is_kept_where_it_can_be(upgraded):
    loose = plan_peak_cart(mpc(upgraded, x_max=5.0, eps=1e-5, max_iter=20000), TEN_DEG)
    limit = loose - 0.01  # the 10 deg floor of ipb_control.feasibility_bound is 0.177 m: reachable
    tight = plan_peak_cart(mpc(upgraded, x_max=limit, slack_quadratic=1e6, eps=1e-5, max_iter=20000), TEN_DEG)
    assert tight <= limit + 1e-3 < loose


def test_hard_cart_limit_infeasible_start_falls_back_to_the_saturated_lqr(upgraded):
    ctrl = mpc(upgraded, cart_constraint="hard", x_max=0.05)  # 10 deg needs >= 0.177 m of cart
    u = ctrl.update(0.0, up(10.0))
    assert ctrl.last.status.startswith("primal infeasible")
    assert u == pytest.approx(max(-ctrl.u_max, min(ctrl.u_max, -float(ctrl.K @ TEN_DEG))))
    assert ctrl.fallbacks() == 1
    values = ctrl.diagnostics()
    assert values["mpc_fallbacks_total"] == 1 and values["mpc_fallbacks_window"] == 1
    assert "fell back" in values["warning"]
    assert ctrl.diagnostics()["mpc_fallbacks_window"] == 0  # a new window


def test_maximum_iterations_falls_back(upgraded):
    ctrl = mpc(upgraded, max_iter=1)
    u = ctrl.update(0.0, up(12.0))
    assert ctrl.counts["fallback_maximum_iterations_reached"] == 1
    assert abs(u) == pytest.approx(ctrl.u_max)  # the LQR saturates at 12 deg


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_nonfinite_state_gives_zero_volts_and_is_counted(upgraded, bad):
    ctrl = mpc(upgraded)
    assert ctrl.update(0.0, np.array([0.0, math.pi, bad, 0.0])) == 0.0
    assert ctrl.counts["fallback_nonfinite_state"] == 1
    assert ctrl.update(0.0, up(1.0)) != 0.0  # the next finite state is solved again
    assert ctrl.last.solved


@pytest.mark.parametrize("params, message", [
    ({"horizon": 0}, "horizon"), ({"horizon": -5}, "horizon"), ({"horizon": 2.5}, "horizon"),
    ({"dt": 0.0}, "dt"), ({"Q": [1.0, math.nan, 0.0, 0.0]}, "Q"), ({"Q": [1.0, -1.0, 0.0, 0.0]}, "Q"),
    ({"Q": [[1.0, 2.0, 0, 0], [2.0, 1.0, 0, 0], [0, 0, 1.0, 0], [0, 0, 0, 1.0]]}, "Q"),
    ({"R": 0.0}, "R"), ({"R": math.inf}, "R"), ({"slack_quadratic": 0.0}, "slack_quadratic"),
    ({"slack_linear": math.nan}, "slack_linear"), ({"x_max": -0.1}, "x_max"),
    ({"cart_constraint": "maybe"}, "cart_constraint"), ({"max_iter": 0}, "max_iter"),
    ({"recoverable": 1.5}, "recoverable"), ({"no_such": 1}, "unknown parameter")])
def test_bad_parameters_are_refused_in_one_line(upgraded, params, message):
    with pytest.raises(ControllerError, match=message) as err:
        mpc(upgraded, **params)
    assert "\n" not in str(err.value) and str(err.value).startswith(("mpc", "controller 'mpc'"))


def test_refused_parameters_keep_the_running_law(upgraded):
    loop = ControlLoop(upgraded, "mpc", {}, 500.0)
    running = loop.controller
    with pytest.raises(ControllerError, match="horizon"):
        loop.swap("mpc", {"horizon": 0}, t=0.0)
    assert loop.controller is running and loop.controller_name == "mpc"


def test_law_diagnostics_reach_the_health_report():
    health = LoopHealth(0.002)
    health.cycle(0.0, "ok", None)
    level, message, values = health.report("mpc", {"mpc_fallbacks_window": 3, "warning": "mpc fell back in 3"})
    assert level == WARN and message == "mpc fell back in 3" and values["mpc_fallbacks_window"] == 3
    assert "warning" not in values


def test_describe_states_horizon_and_constraints(upgraded):
    text = mpc(upgraded).describe()
    assert "horizon 40 x 0.04 s = 1.6 s" in text and "|u| <= 12 V hard" in text and "0.2 m soft" in text


@pytest.mark.parametrize("theta0", [2.0, 10.0])
def test_mpc_meets_the_thesis_kpis(upgraded, theta0):
    run = run_closed_loop(upgraded, "mpc", {}, theta0, 5.0)
    kpis = recovery_kpis(run.t, run.state[:, 1], run.state[:, 0], run.t, run.u)
    assert meets_targets(kpis) == (True, [])
    assert np.all(np.isfinite(run.u_law)) and np.max(np.abs(run.u_law)) <= 12.0


@pytest.mark.ros
def test_controller_node_swaps_to_mpc_and_reports_it_on_diagnostics(ros_node):
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from conftest import spin_until
    from ipb_bringup.graph import Graph, NodeSpec
    from ipb_msgs import qos

    theta, stamps, status, diagnostics = [], [], [], []
    ros_node.create_subscription(JointState, "/ipb/sim/true_joint_states", lambda m: (
        theta.append(m.position[1]), stamps.append(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec)),
        qos.SENSOR)
    ros_node.create_subscription(String, "/ipb/control/status", lambda m: status.append(json.loads(m.data)),
                                 qos.LATCHED)
    ros_node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: diagnostics.extend(
        {kv.key: kv.value for kv in s.values} for s in m.status if s.name.endswith("control loop")), 10)
    plant = NodeSpec("ipb_sim", "plant", {"rig": "upgraded", "lockstep": True, "wait_for_subscribers": 1,
                                          "wait_for_truth_subscribers": 1,
                                          "initial_state": [0.0, math.pi + math.radians(3.0), 0.0, 0.0]})
    control_node = NodeSpec("ipb_control", "controller", {"rig": "upgraded", "controller": "lqr",
                                                          "trigger": "state", "use_sim_time": True})

    def set_parameter(name, value):
        kind = ParameterType.PARAMETER_STRING if isinstance(value, str) else ParameterType.PARAMETER_INTEGER
        pv = ParameterValue(type=kind, string_value=value) if isinstance(value, str) \
            else ParameterValue(type=kind, integer_value=value)
        future = client.call_async(SetParameters.Request(parameters=[Parameter(name=name, value=pv)]))
        assert spin_until(ros_node, future.done, timeout=10.0)
        return future.result().results[0]

    with Graph([plant, control_node]) as graph:
        assert spin_until(ros_node, lambda: stamps and stamps[-1] > 2.0, timeout=60.0), graph.failed()
        client = ros_node.create_client(SetParameters, "/ipb/ipb_controller/set_parameters")
        assert client.wait_for_service(timeout_sec=10.0)
        assert set_parameter("controller", "mpc").successful
        assert spin_until(ros_node, lambda: status and status[-1]["controller"] == "mpc", timeout=10.0)
        since = status[-1]["law"]["since"]
        assert spin_until(ros_node, lambda: stamps[-1] > since + 1.0, timeout=60.0)
        assert spin_until(ros_node, lambda: any(d.get("controller") == "mpc" and int(d.get("mpc_solves_total", 0))
                                                 for d in diagnostics), timeout=20.0)
        refused = set_parameter("mpc.horizon", 0)  # the node's integer range refuses it, one line
        assert not refused.successful and "\n" not in refused.reason
        after = len(stamps)
        assert spin_until(ros_node, lambda: len(stamps) > after + 250, timeout=60.0)
        assert status[-1]["controller"] == "mpc"
        assert max(abs(math.degrees(math.remainder(th - math.pi, 2 * math.pi))) for th in theta[after:]) < 2.0
    assert not graph.failed() or all(code in (0, -2, 130) for _, code in graph.failed())


@pytest.mark.slow
def test_from_15_deg_the_mpc_settles_sooner_on_less_cart_than_the_lqr(upgraded):
    # the LP floor from 15 deg at 12 V is 0.420 m: neither can keep the 0.20 m budget
    kpis = {}
    for law in ("lqr", "mpc"):
        run = run_closed_loop(upgraded, law, {}, 15.0, 6.0)
        kpis[law] = recovery_kpis(run.t, run.state[:, 1], run.state[:, 0], run.t, run.u)
    assert not kpis["mpc"]["fallen"] and kpis["mpc"]["settling_time_s"] is not None
    assert kpis["mpc"]["settling_time_s"] < kpis["lqr"]["settling_time_s"]
    assert kpis["mpc"]["peak_cart_excursion_m"] < kpis["lqr"]["peak_cart_excursion_m"]


def test_the_15_deg_plan_needs_no_less_cart_than_the_lp_floor(upgraded):
    from ipb_control.feasibility_bound import min_cart_travel

    ctrl = mpc(upgraded, eps=1e-5, max_iter=100000)
    s = np.array([0.0, math.radians(15.0), 0.0, 0.0])
    floor = min_cart_travel(upgraded, 15.0, dt=ctrl.dt, horizon=ctrl.horizon * ctrl.dt).peak_cart_m
    peak = plan_peak_cart(ctrl, s)
    assert floor - 1e-3 <= peak <= floor + 0.01  # the plan is at the physical floor, not below it
