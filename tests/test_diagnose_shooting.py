"""Tests of ipb_sim.diagnose.shooting / lm / refit on noise-free simulated data (closed answers)."""
import numpy as np
import pytest

from ipb_sim.diagnose.candidates import autocorrelation_time
from ipb_sim.diagnose.data import Recording
from ipb_sim.diagnose.lm import levenberg_marquardt
from ipb_sim.diagnose.model import FitModel
from ipb_sim.diagnose.refit import quantisation_rms, refit_nominal
from ipb_sim.diagnose.shooting import ShootingProblem
from ipb_sim.plant import Plant
from ipb_msgs.rig import load_rig


@pytest.fixture(scope="module")
def rig():
    return load_rig("thesis")


def _recording(rig, duration=8.0, theta0=0.8):
    t = np.arange(0.0, duration, 0.002)
    u = np.where((t % 3) < 1.5, 3.0, -3.0) * (t > 0.5)
    s = Plant(rig).simulate([0.0, theta0, 0.0, 0.0], t, u)
    return Recording(t, s[:, :2], u), s


def test_exact_model_has_zero_residual_from_true_states(rig):
    rec, s = _recording(rig)
    model = FitModel(rig)
    model.add_nominal_params()
    prob = ShootingProblem(model, rec, [1e4, 1e3], segment_s=2.0, stride=3)
    states = s[prob.bounds[:-1]]
    r = prob._residual_vector(model.nominal_values(), states)
    assert np.max(np.abs(r)) < 1e-6


def test_jacobian_matches_finite_differences(rig):
    rec, s = _recording(rig, duration=4.0)
    model = FitModel(rig)
    model.add_nominal_params()
    prob = ShootingProblem(model, rec, [1e4, 1e3], segment_s=1.0, stride=7)
    names = ["pendulum.viscous_friction", "pendulum.pivot_inertia"]
    values = model.nominal_values()
    states = s[prob.bounds[:-1]] * 1.001
    z = prob.pack(values, states, names)
    captured = {}

    def fake_lm(fun, jac, z0, lo, hi, max_iter, ftol, final_jac=True):
        captured["J"] = jac(z0)
        captured["fun"] = fun
        from ipb_sim.diagnose.lm import LMResult
        return LMResult(z0, fun(z0), captured["J"], 0.0, 1, 1)

    import ipb_sim.diagnose.shooting as shooting
    real = shooting.levenberg_marquardt
    shooting.levenberg_marquardt = fake_lm
    try:
        prob.fit(values, names, states=states)
    finally:
        shooting.levenberg_marquardt = real
    J, fun = captured["J"], captured["fun"]
    J = J.toarray() if hasattr(J, "toarray") else J  # sparse (block-arrow) Jacobian
    for col in (0, 1, len(names) + 1, len(names) + 4 + 2):
        h = 1e-5
        zp, zm = z.copy(), z.copy()
        zp[col] += h
        zm[col] -= h
        numeric = (fun(zp) - fun(zm)) / (2 * h)
        np.testing.assert_allclose(J[:, col], numeric, rtol=2e-2, atol=1e-3 * np.max(np.abs(numeric)) + 1e-9)


def test_refit_recovers_perturbed_nominal_parameters(rig):
    true = rig.with_overrides({"pendulum.viscous_friction": 0.0011, "actuator.torque_constant": 0.66})
    rec, _ = _recording(true, duration=10.0)
    model = FitModel(rig)
    model.add_nominal_params()
    fit, _ = refit_nominal(model, rec, quantisation_rms(rig))
    assert fit.values["pendulum.viscous_friction"] == pytest.approx(0.0011, rel=0.02)
    assert fit.values["actuator.torque_constant"] == pytest.approx(0.66, rel=0.02)


def test_levenberg_marquardt_solves_a_bounded_linear_problem():
    A = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    b = np.array([1.0, 4.0, 3.0])
    res = levenberg_marquardt(lambda x: A @ x - b, lambda x: A, np.zeros(2), np.array([-10, -10.0]),
                              np.array([10.0, 1.5]), max_iter=50, ftol=1e-12)
    # Unbounded optimum is (1, 2); with x1 <= 1.5 the constrained optimum is x0 = (1 + 3 - 1.5) / 2.
    assert res.x[1] == pytest.approx(1.5)
    assert res.x[0] == pytest.approx(1.25, abs=1e-6)


def test_autocorrelation_time_of_white_and_smoothed_noise():
    rng = np.random.default_rng(0)
    white = rng.normal(size=20000)
    assert autocorrelation_time(white) == pytest.approx(1.0, abs=0.2)
    smooth = np.convolve(white, np.ones(10) / 10, mode="same")
    # A 10-sample moving average has integrated autocorrelation time 10.
    assert autocorrelation_time(smooth) == pytest.approx(10.0, rel=0.25)


def test_a_measurement_only_column_is_not_simulated_and_equals_the_simulated_one(rig, monkeypatch):
    # The encoder offset moves only the measurement: its Jacobian column re-measures the
    # unperturbed motion, bit for bit what a simulation at the perturbed value gives.
    rec, s = _recording(rig, duration=3.0)
    model = FitModel(rig)
    model.add_nominal_params()
    assert model.measurement_only("pendulum.encoder_offset")
    assert not model.measurement_only("pendulum.pivot_inertia")
    prob = ShootingProblem(model, rec, [1e4, 1e3], segment_s=1.0, stride=7)
    names = ["pendulum.encoder_offset", "pendulum.pivot_inertia"]
    states = s[prob.bounds[:-1]] * 1.001
    import ipb_sim.diagnose.shooting as shooting
    from ipb_sim.diagnose.lm import LMResult
    real_simulate, real_rule = ShootingProblem.simulate, FitModel.measurement_only
    calls = [0]

    def counted(self, *a, **k):
        calls[0] += 1
        return real_simulate(self, *a, **k)

    def one_jacobian(fun, jac, z0, lo, hi, max_iter, ftol, final_jac=True):
        return LMResult(z0, fun(z0), jac(z0), 0.0, 1, 1)

    monkeypatch.setattr(ShootingProblem, "simulate", counted)
    monkeypatch.setattr(shooting, "levenberg_marquardt", one_jacobian)
    runs = {}
    for rule in ("measured again", "simulated"):
        if rule == "simulated":
            monkeypatch.setattr(FitModel, "measurement_only", lambda self, name: False)
        calls[0] = 0
        runs[rule] = (prob.fit(model.nominal_values(), names, states=states).jac.toarray(), calls[0])
    monkeypatch.setattr(FitModel, "measurement_only", real_rule)
    assert np.array_equal(runs["measured again"][0], runs["simulated"][0])
    assert runs["simulated"][1] - runs["measured again"][1] == 1  # the offset's column
