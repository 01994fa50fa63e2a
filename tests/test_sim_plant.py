"""Plant model: physics checks with closed-form answers (docs/plant-model.md)."""
import math

import control
import numpy as np
import pytest

from ipb_sim import dynamics
from ipb_sim.plant import Plant, PlantError
from ipb_msgs.rig import load_rig

THESIS = load_rig("thesis")


def frictionless(rig=THESIS, **extra):
    """The thesis rig with every dissipative term and the motor removed."""
    data = rig.to_dict()
    data["cart"]["viscous_friction"] = 0.0
    data["pendulum"]["viscous_friction"] = 0.0
    data.pop("actuator")
    data["encoders"]["cart_pulley_radius"] = 0.006
    for key, value in extra.items():
        section, _, name = key.partition("__")
        data[section][name] = value
    from ipb_msgs.rig import rig_from_dict
    return rig_from_dict(data)


@pytest.mark.parametrize("compiled", [True, False])
def test_energy_conserved_without_friction(compiled):
    # Large swing with a free, light cart: strong coupling, 10 s at 500 Hz.
    plant = Plant(frictionless(cart__mass=0.3), compiled=compiled)
    if compiled:
        plant.compile()
    t = np.arange(0.0, 10.0 + 1e-9, 0.002)
    traj = plant.simulate([0.0, 2.5, 0.0, 0.0], t, 0.0)
    e = plant.energy(traj)
    scale = plant.core[1] * plant.core[4] * plant.core[2]  # m g l: the swing's energy scale
    assert np.max(np.abs(e - e[0])) / scale < 1e-6
    assert np.ptp(traj[:, 0]) > 0.05  # the cart really moved


def zero_crossing_period(t, theta):
    s = np.sign(theta)
    idx = np.where((s[:-1] < 0) & (s[1:] >= 0))[0]
    # linear interpolation of upward crossings
    tc = t[idx] - theta[idx] * (t[idx + 1] - t[idx]) / (theta[idx + 1] - theta[idx])
    return np.mean(np.diff(tc))


def test_small_angle_period_matches_closed_form():
    rig = frictionless(cart__fixed=True)
    plant = Plant(rig)
    t = np.arange(0.0, 20.0, 0.002)
    traj = plant.simulate([0.0, math.radians(0.5), 0.0, 0.0], t, 0.0)
    p = rig.pendulum
    expected = 2 * math.pi * math.sqrt((p["inertia_com"] + p["mass"] * p["com_distance"] ** 2)
                                       / (p["mass"] * rig.gravity * p["com_distance"]))
    assert zero_crossing_period(t, traj[:, 1]) == pytest.approx(expected, rel=1e-3)
    assert plant.small_angle_period() == pytest.approx(expected, rel=1e-12)


def analytic_upright(plant):
    M, m, l, J, g = plant.core[:5]
    r = plant.rig.actuator
    k_u = r["torque_constant"] / (r["resistance"] * r["pulley_radius"])
    c_x = (plant.rig.cart["viscous_friction"]
           + r["torque_constant"] * r["back_emf_constant"] / (r["resistance"] * r["pulley_radius"] ** 2)
           + r["damping"] / r["pulley_radius"] ** 2)
    b2 = plant.rig.pendulum["viscous_friction"]
    D = (M + m) * J - (m * l) ** 2
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [0, m * m * g * l * l / D, -J * c_x / D, -m * l * b2 / D],
                  [0, (M + m) * m * g * l / D, -m * l * c_x / D, -(M + m) * b2 / D]])
    B = np.array([[0], [0], [J * k_u / D], [m * l * k_u / D]])
    return A, B


def test_linearization_matches_closed_form_and_python_control():
    plant = Plant("thesis")
    A, B = plant.linearize()
    A_ref, B_ref = analytic_upright(plant)
    np.testing.assert_allclose(A, A_ref, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(B, B_ref, rtol=1e-5, atol=1e-12)
    sys = control.nlsys(lambda t, x, u, params: plant.derivatives(x, u[0]), None,
                        inputs=1, outputs=4, states=4)
    lin = control.linearize(sys, [0.0, math.pi, 0.0, 0.0], [0.0])
    np.testing.assert_allclose(lin.A, A_ref, rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(lin.B, B_ref, rtol=1e-4, atol=1e-9)


def test_hanging_stable_upright_unstable():
    plant = Plant("thesis")
    A_down, _ = plant.linearize([0.0, 0.0, 0.0, 0.0])
    A_up, _ = plant.linearize()
    assert np.max(np.linalg.eigvals(A_down).real) <= 1e-9
    up = np.linalg.eigvals(A_up).real
    assert np.sum(up > 1e-6) == 1
    # the unstable pole of a pendulum on a near-immovable cart: sqrt(m g l / J)
    M, m, l, J, g = plant.core[:5]
    assert up.max() == pytest.approx(math.sqrt(m * g * l / J), rel=0.02)


def test_friction_never_adds_energy():
    rng = np.random.default_rng(1)
    plant = Plant("thesis")
    passive = [t for t in plant.terms if t.name != "dc_motor"]
    states = rng.uniform([-0.7, -np.pi, -2, -20], [0.7, np.pi, 2, 20], size=(200, 4))
    for term in passive:
        i = sum(len(t.param_names) for t in plant.terms[: plant.terms.index(term)])
        power = [term.force(*s, 0.0, plant.params, i)[0] * s[2]
                 + term.force(*s, 0.0, plant.params, i)[1] * s[3] for s in states]
        assert max(power) <= 0.0
    # and along a trajectory with the motor shorted (0 V: back-EMF braking)
    t = np.arange(0.0, 5.0, 0.002)
    traj = plant.simulate([0.1, 2.0, 0.3, 0.0], t, 0.0)
    assert np.all(np.diff(plant.energy(traj)) <= 1e-12)


def test_thesis_state_matrix_adds_energy():
    """§3.3.5's matrix (thesis numbers, g = 0) has an unstable friction mode; ours does not."""
    M, m, l, I, B1, B2, g = 0.7087, 0.085, 0.2585, 0.005, 0.001, 0.0008, 0.0
    a = M + m - m * m * l * l / (I + m * l * l)
    b = m * l - (M + m) * (I + m * l * l) / (m * l)
    A_thesis = np.array([[0, 1, 0, 0],
                         [(M + m) * g / b, (M + m) * B2 / (m * l * b), 0, B1 / b],
                         [0, 0, 0, 1],
                         [m * m * l * l * g / (a * (I + m * l * l)), m * l * B1 / (a * (I + m * l * l)), 0, B1 / a]])
    assert np.max(np.linalg.eigvals(A_thesis).real) > 0
    rig = frictionless().with_overrides({"gravity": 1e-12, "cart.mass": M,
                                         "cart.viscous_friction": B1,
                                         "pendulum.viscous_friction": B2})
    A_ours, _ = Plant(rig).linearize([0.0, math.pi, 0.0, 0.0])
    assert np.max(np.linalg.eigvals(A_ours).real) <= 1e-9


@pytest.mark.parametrize("state", [[0.1, 0.3, 0.5, -2.0], [-0.4, 2.9, -1.0, 4.0], [0.0, -1.2, 0.2, 0.1]])
def test_inverse_dynamics_round_trip(state):
    """Forces that produce given accelerations, fed forward, give those accelerations back."""
    M, m, l, J, g = 1.3, 0.085, 0.2585, 0.0107, 9.81
    x, th, xd, thd = state
    xdd, thdd = 0.7, -3.1
    F = (M + m) * xdd + m * l * math.cos(th) * thdd - m * l * math.sin(th) * thd ** 2
    tau = m * l * math.cos(th) * xdd + J * thdd + m * g * l * math.sin(th)
    got = dynamics.accelerations(th, thd, F, tau, M, m, l, J, g, dynamics.CART_AND_PENDULUM)
    assert got == pytest.approx((xdd, thdd), rel=1e-12)


def test_compiled_matches_python():
    t = np.arange(0.0, 3.0, 0.002)
    u = 6.0 * np.sign(np.sin(2 * np.pi * 0.7 * t))
    a = Plant("thesis").compile().simulate([0.0, 0.4, 0.0, 0.0], t, u)
    b = Plant("thesis", compiled=False).simulate([0.0, 0.4, 0.0, 0.0], t, u)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)


def test_voltage_saturates_at_rig_limit():
    plant = Plant("thesis")
    s = [0.0, math.pi, 0.0, 0.0]
    np.testing.assert_allclose(plant.derivatives(s, 100.0), plant.derivatives(s, 12.0))
    assert plant.saturate(np.nan) == 0.0


def test_end_stop_stops_cart_and_conserves_pendulum_momentum():
    rig = frictionless(cart__mass=0.3)
    plant = Plant(rig)
    x_stop = rig.track["length"] / 2 + rig.track["end_stop_margin"]
    s = plant.step([x_stop - 1e-4, 0.3, 1.0, 0.0], 0.0, 0.002)
    assert s[0] == pytest.approx(x_stop) and s[2] == 0.0
    m, l, J = plant.core[1], plant.core[2], plant.core[3]
    # momentum m l cos(th) x' + J th' just before the stop ~ J th' after
    assert J * s[3] == pytest.approx(m * l * math.cos(0.3) * 1.0, rel=0.05)


@pytest.mark.parametrize("bad, message", [
    ([0, 0, 0], "state must be 4"), ([0, np.nan, 0, 0], "state must be 4")])
def test_bad_state_rejected(bad, message):
    with pytest.raises(PlantError, match=message):
        Plant("thesis").derivatives(bad, 0.0)


@pytest.mark.parametrize("t", [[0.0, 0.1, 0.1], [0.2, 0.1], []])
def test_bad_time_rejected(t):
    with pytest.raises(PlantError):
        Plant("thesis").simulate([0, 0, 0, 0], t, 0.0)


def test_cart_only_and_force_input_rigs():
    data = THESIS.to_dict()
    data.pop("pendulum")
    data["actuator"] = {"type": "force", "gain": 2.0}
    from ipb_msgs.rig import rig_from_dict
    plant = Plant(rig_from_dict(data))
    t = np.arange(0.0, 0.5 + 1e-9, 0.002)  # stays clear of the end stop
    traj = plant.simulate([0.0, 0.0, 0.0, 0.0], t, 1.0)
    b1, M = data["cart"]["viscous_friction"], data["cart"]["mass"]
    # x(t) for M x'' = F - b x' from rest: (F/b)(t - (M/b)(1 - exp(-b t / M)))
    expected = (2.0 / b1) * (0.5 - (M / b1) * (1 - math.exp(-b1 * 0.5 / M)))
    assert traj[-1, 0] == pytest.approx(expected, rel=1e-6)
    assert np.all(traj[:, 1] == 0.0)


def test_short_jobs_do_not_compile_long_ones_do():
    plant = Plant("thesis")
    plant.simulate([0.0, 0.4, 0.0, 0.0], np.arange(0.0, 1.0, 0.002), 0.0)
    plant.linearize()
    assert plant._fast is None
    from ipb_sim.plant import COMPILE_THRESHOLD
    plant.simulate([0.0, 0.4, 0.0, 0.0], np.arange(COMPILE_THRESHOLD + 1) * 0.002, 0.0)
    assert plant._fast is not None
