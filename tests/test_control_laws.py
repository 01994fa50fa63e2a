"""Control laws: LQR against python-control, the thesis's table 3.11, PID rules, profile, swing-up."""
import math

import control
import numpy as np
import pytest

from ipb_control.closed_loop import run_closed_loop
from ipb_control.laws import lqr as lqr_mod
from ipb_control.laws.basic import ProfileController
from ipb_control.laws.pid import PIDController, ThesisPIDController
from ipb_control.laws.swingup import SwingUpController, accel_to_input
from ipb_control.plugin import ControllerError, make_controller
from ipb_sim.plant import Plant
from ipb_msgs.rig import load_rig
from ipb_sim.terms import DCMotor


@pytest.fixture(scope="module")
def thesis():
    return load_rig("thesis")


@pytest.fixture(scope="module")
def upgraded():
    return load_rig("upgraded")


def up(dev_deg=0.0, x=0.0, xd=0.0, thd=0.0):
    return np.array([x, math.pi + math.radians(dev_deg), xd, thd])


# --- LQR ---------------------------------------------------------------------
@pytest.mark.parametrize("rig_name", ["thesis", "upgraded"])
def test_lqr_gain_is_python_control_lqr_on_the_voltage_model(rig_name):
    rig = load_rig(rig_name)
    A, B = Plant(rig).linearize([0.0, math.pi, 0.0, 0.0], 0.0)
    # Bryson defaults; the upgraded preset has the weights the motor search tuned for it
    weights = lqr_mod.PRESET_WEIGHTS.get(rig_name, {"Q": [100.0, 400.0, 0.0, 0.0], "R": 1 / 144})
    Q, R = np.diag(weights["Q"]), np.array([[weights["R"]]])
    K_ref, _, _ = control.lqr(A, B, Q, R)
    ctrl = make_controller("lqr", rig)
    np.testing.assert_allclose(ctrl.K, np.asarray(K_ref).ravel(), rtol=1e-9)
    # closed loop about upright is stable
    assert np.all(np.linalg.eigvals(A - B @ ctrl.K.reshape(1, 4)).real < 0)
    # x is a pure integrator state: K_x = -sqrt(Q_x / R)
    assert ctrl.K[0] == pytest.approx(-math.sqrt(weights["Q"][0] / weights["R"]))


def test_voltage_model_contains_the_motor(thesis):
    A, B = lqr_mod.design_model(thesis)
    a = thesis.actuator
    r = a["pulley_radius"]
    mass = Plant(thesis).cart_mass_total  # cart + Jm / r^2
    assert mass == pytest.approx(thesis.cart["mass"] + a["inertia"] / r ** 2)
    # with the pendulum at upright the cart row is dominated by back-EMF damping
    m, l, J = thesis.pendulum["mass"], thesis.pendulum["com_distance"], Plant(thesis).pivot_inertia
    det = (mass + m) * J - (m * l) ** 2
    b_emf = a["torque_constant"] * a["back_emf_constant"] / (a["resistance"] * r ** 2) + a["damping"] / r ** 2
    assert B[2, 0] == pytest.approx(J * a["torque_constant"] / (a["resistance"] * r) / det, rel=1e-5)
    assert A[2, 2] == pytest.approx(-J * (b_emf + thesis.cart["viscous_friction"]) / det, rel=1e-5)


def test_thesis_table_3_11_is_reproduced():
    K = lqr_mod.thesis_force_gains().ravel()
    np.testing.assert_allclose(K, lqr_mod.THESIS_TABLE_3_11, rtol=2e-4, atol=1e-5)


def test_thesis_gain_maps_to_plant_order():
    np.testing.assert_array_equal(lqr_mod.thesis_to_plant_order([1, 2, 3, 4]), [3, 1, 4, 2])


def test_thesis_force_model_sign_matches_ours(thesis):
    # a positive force tips the pendulum CCW (positive theta) in both models
    A_t, B_t = lqr_mod.thesis_force_model()
    assert B_t[1, 0] > 0
    _, B = lqr_mod.design_model(thesis)
    assert B[3, 0] > 0


@pytest.mark.parametrize("force, xd", [(1.4, 0.0), (-3.0, 0.05), (0.0, -0.09)])
def test_force_to_voltage_inverts_the_motor_term(thesis, force, xd):
    a = thesis.actuator
    volts = lqr_mod.force_to_voltage(thesis, force, xd)
    f, _ = DCMotor.force(0.0, 0.0, xd, 0.0, volts, [a[k] for k in DCMotor.param_names], 0)
    assert f == pytest.approx(force)


def test_lqr_pushes_the_cart_under_the_bob(upgraded):
    ctrl = make_controller("lqr", upgraded)
    # positive deviation leans the bob to -x: the cart must be driven to -x
    assert ctrl.update(0.0, up(2.0)) < 0
    assert ctrl.update(0.0, up(-2.0)) > 0


@pytest.mark.parametrize("params, message", [
    ({"Q": [1, 2, 3]}, "Q must be"), ({"R": 0.0}, "R must be"), ({"design": "magic"}, "design"),
    ({"K": [1, 2]}, "K must be"), ({"Q": [-1, 1, 1, 1]}, "Q must be"),
])
def test_lqr_bad_parameters(upgraded, params, message):
    with pytest.raises(ControllerError, match=message):
        make_controller("lqr", upgraded, params)


def test_explicit_gain_overrides_the_design(upgraded):
    ctrl = make_controller("lqr", upgraded, {"K": [0.0, 10.0, 0.0, 0.0]})
    assert ctrl.update(0.0, up(math.degrees(0.1))) == pytest.approx(-1.0)


@pytest.mark.parametrize("theta0", [1.0, 5.0])
def test_lqr_stabilises_the_upgraded_rig(upgraded, theta0):
    run = run_closed_loop(upgraded, "lqr", {}, theta0, 4.0)
    assert abs(math.remainder(run.state[-1, 1] - math.pi, 2 * math.pi)) < math.radians(0.5)
    assert np.max(np.abs(run.state[:, 0])) < 0.2


# --- thesis PID ----------------------------------------------------------------
def thesis_pid(thesis, **params):
    ctrl = ThesisPIDController()
    ctrl.reset(thesis, params)
    return ctrl


@pytest.mark.parametrize("dev_deg", [0.0, 0.3, -0.39, 30.01, -30.01, -45.0, 90.0])
def test_thesis_pid_brakes_outside_its_band(thesis, dev_deg):
    ctrl = thesis_pid(thesis)
    ctrl.start(0.0, up(1.0), None)
    assert ctrl.update(0.008, up(dev_deg)) == 0.0


def test_thesis_pid_proportional_and_clamp(thesis):
    ctrl = thesis_pid(thesis, ki=0.0, kd=0.0)
    ctrl.start(0.0, up(0.2), None)
    assert ctrl.update(0.008, up(0.2 + 0.0)) == 0.0  # in the dead band
    assert ctrl.update(0.016, up(0.3)) == 0.0
    assert ctrl.update(0.024, up(-0.35)) == 0.0
    # 0.39 deg * 30.04 V/deg would be within the band; 0.41 deg -> 12.3 V clamps to -12
    assert ctrl.update(0.032, up(0.41)) == pytest.approx(-12.0)
    small = thesis_pid(thesis, kp=10.0, ki=0.0, kd=0.0)
    small.start(0.0, up(0.5), None)
    assert small.update(0.008, up(0.5)) == pytest.approx(-5.0)


def test_thesis_pid_integral_and_derivative(thesis):
    ctrl = thesis_pid(thesis, kp=0.0, ki=2.0, kd=0.1)
    ctrl.start(0.0, up(1.0), None)
    # e = 1 deg for 0.01 s -> I = 0.02 deg s; de/dt = 0 -> u = -(2 * 0.01)
    assert ctrl.update(0.01, up(1.0)) == pytest.approx(-0.02)
    # e jumps to 2 deg over 0.01 s: I += 0.02, D = 0.1 * 100 = 10
    assert ctrl.update(0.02, up(2.0)) == pytest.approx(-(2.0 * 0.03 + 10.0))


def test_thesis_pid_dead_band_clears_the_integral(thesis):
    ctrl = thesis_pid(thesis, kp=0.0, ki=1.0, kd=0.0)
    ctrl.start(0.0, up(1.0), None)
    ctrl.update(1.0, up(1.0))
    assert ctrl.cum_error == pytest.approx(1.0)
    ctrl.update(1.1, up(0.1))
    assert ctrl.cum_error == 0.0


def test_thesis_pid_firmware_scaling_reproduces_the_unit_bug(thesis):
    ctrl = thesis_pid(thesis, firmware_scaling=True)
    assert ctrl.ki == pytest.approx(63.9e-6)
    assert ctrl.kd == pytest.approx(0.0452e6)


# --- modern PID ----------------------------------------------------------------
def modern_pid(rig, **params):
    ctrl = PIDController()
    ctrl.reset(rig, params)
    return ctrl


def test_modern_pid_proportional_sign(upgraded):
    ctrl = modern_pid(upgraded, kp=10.0, ki=0.0, kd=0.0)
    ctrl.start(0.0, up(0.0), None)
    assert ctrl.update(0.002, up(math.degrees(0.1))) == pytest.approx(-1.0)


def test_modern_pid_derivative_on_measurement_filtered(upgraded):
    ctrl = modern_pid(upgraded, kp=0.0, ki=0.0, kd=1.0, derivative_cutoff_hz=10.0)
    ctrl.start(0.0, up(0.0, thd=0.0), None)
    dt = 0.002
    u = ctrl.update(dt, up(0.0, thd=1.0))
    alpha = 1 - math.exp(-2 * math.pi * 10.0 * dt)
    assert u == pytest.approx(-alpha)  # first-order low-pass of the measured rate


def test_modern_pid_anti_windup_bounds_the_integrator(upgraded):
    ctrl = modern_pid(upgraded, kp=0.0, ki=100.0, kd=0.0, tracking_time=0.05)
    ctrl.start(0.0, up(0.0), None)
    t = 0.0
    for _ in range(5000):  # 10 s at a constant 0.5 rad error: unbounded without anti-windup
        t += 0.002
        u = ctrl.update(t, up(math.degrees(0.5)))
    assert u == pytest.approx(-upgraded.voltage_limit)
    # back-calculation equilibrium: ki e = (u - u_sat) / Tt -> |I| = limit + ki e Tt
    assert abs(ctrl.integral) == pytest.approx(upgraded.voltage_limit + 100.0 * 0.5 * 0.05, rel=1e-3)


def test_modern_pid_bumpless_start(upgraded):
    ctrl = modern_pid(upgraded)
    state = up(3.0, thd=0.2)
    ctrl.start(1.0, state, 4.2)
    assert ctrl.update(1.0, state) == pytest.approx(4.2)


def test_modern_pid_balances_the_upgraded_rig(upgraded):
    run = run_closed_loop(upgraded, "pid", {}, 5.0, 1.0)
    dev = np.degrees(np.remainder(run.state[:, 1], 2 * math.pi) - math.pi)
    assert np.max(np.abs(dev[-100:])) < 0.5  # angle held; the angle-only PID lets the cart drift


# --- profile -------------------------------------------------------------------
@pytest.mark.parametrize("params, tau, expected", [
    ({"kind": "step", "amplitude": 3.0, "delay": 1.0, "offset": 0.5}, 0.5, 0.5),
    ({"kind": "step", "amplitude": 3.0, "delay": 1.0, "offset": 0.5}, 1.5, 3.5),
    ({"kind": "step", "amplitude": 3.0, "duration": 2.0}, 2.5, 0.0),
    ({"kind": "steps", "levels": [1.0, -2.0, 4.0], "hold": 0.5}, 1.2, 4.0),
    ({"kind": "steps", "levels": [1.0, -2.0, 4.0], "hold": 0.5}, 1.6, 1.0),
    ({"kind": "sine", "amplitude": 2.0, "frequency": 0.25}, 1.0, 2.0),
    ({"kind": "square", "amplitude": 2.0, "frequency": 0.25}, 3.0, -2.0),
    # chirp 0 -> 2 Hz over 2 s: phase 2 pi (0 t + 0.5 t^2) = pi / 2 at t = 0.5^0.5 * 1
    ({"kind": "chirp", "amplitude": 1.0, "f0": 0.0, "f1": 2.0, "duration": 2.0}, math.sqrt(0.5), 1.0),
])
def test_profile_values(thesis, params, tau, expected):
    ctrl = ProfileController()
    ctrl.reset(thesis, params)
    ctrl.start(10.0, up(), None)
    assert ctrl.update(10.0 + tau, up()) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("params", [{"kind": "noise"}, {"kind": "chirp", "duration": 0.0},
                                    {"kind": "steps", "levels": []}, {"amplitude": math.nan}])
def test_profile_rejects_bad_parameters(thesis, params):
    with pytest.raises(ControllerError):
        ProfileController().reset(thesis, params)


# --- swing-up ------------------------------------------------------------------
def test_swingup_energy_is_mgl_upright_and_minus_mgl_hanging(upgraded):
    ctrl = SwingUpController()
    ctrl.reset(upgraded, {})
    mgl = ctrl.m * ctrl.g * ctrl.l
    assert ctrl.energy(up()) == pytest.approx(mgl)
    assert ctrl.energy([0.0, 0.0, 0.0, 0.0]) == pytest.approx(-mgl)


@pytest.mark.parametrize("accel, xd", [(2.0, 0.0), (-1.0, 0.3)])
def test_accel_to_input_inverts_the_cart_model(upgraded, accel, xd):
    cart_only = upgraded.with_overrides({"pendulum": None})
    volts = accel_to_input(cart_only, accel, xd)
    assert Plant(cart_only).derivatives([0.0, 0.0, xd, 0.0], volts)[2] == pytest.approx(accel)


def test_swingup_reaches_upright_and_stays_on_the_track(upgraded):
    run = run_closed_loop(upgraded, "swingup", {}, state0=[0.0, 0.01, 0.0, 0.0], duration=12.0)
    dev = np.degrees(np.remainder(run.state[:, 1], 2 * math.pi) - math.pi)
    assert np.max(np.abs(dev[-1000:])) < 1.0  # balanced for the last 2 s
    assert np.max(np.abs(run.state[:, 0])) < upgraded.track["length"] / 2


def test_lqr_describe_reports_the_gain(upgraded):
    ctrl = make_controller("lqr", upgraded, {"K": [-1.0, 2.0, -3.0, 4.0]})
    assert "K = [-1, 2, -3, 4] V per SI unit" in ctrl.describe()
    assert make_controller("pid", upgraded, {"kp": 5.0}).describe().startswith("pid ")
