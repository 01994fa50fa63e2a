"""Closed-loop recordings (the controller in the loop) through the diagnoser.

The recordings here come from an independently written generator: its own
cart-pole + DC-motor equations (written from the thesis's model, not from
``ipb_sim``), its own fixed-step RK4 integrator, its own LQR design
(``scipy.linalg.solve_continuous_are``), its own filtered-difference
velocity and encoder quantisation.  Nothing of ``ipb_sim`` is imported to
make them, so a shared mistake of plant model and fitter cannot flatter the
result.  The ``upgraded`` rig's values (its YAML) are the generator's
nominal values; the truth differs from them by a few percent.
"""
import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

# --- the independent generator (no ipb_sim import) ----------------------------------------------
UPGRADED = {"M": 0.7087, "m": 0.085, "l": 0.2585, "I": 0.005, "B1": 0.001, "B2": 0.0008, "g": 9.81,
            "Kt": 0.0625625, "Kb": 0.0625625, "R": 4.5562, "Jm": 9.05214e-05, "Dm": 5.92761e-05,
            "r": 0.006, "Vmax": 12.0, "counts": 10000, "r_enc": 0.006}
RATE = 500.0


def _coefficients(p):
    M = p["M"] + p["Jm"] / p["r"] ** 2
    J = p["I"] + p["m"] * p["l"] ** 2
    ku = p["Kt"] / (p["R"] * p["r"])
    cx = p["B1"] + p["Kt"] * p["Kb"] / (p["R"] * p["r"] ** 2) + p["Dm"] / p["r"] ** 2
    return M, J, ku, cx


def _deriv(s, V, p):
    M, J, ku, cx = _coefficients(p)
    x, th, xd, thd = s
    m, l, g = p["m"], p["l"], p["g"]
    F = ku * V - cx * xd
    tau = -p["B2"] * thd
    c, sn = math.cos(th), math.sin(th)
    D = (M + m) * J - (m * l * c) ** 2
    xdd = (J * (F + m * l * sn * thd ** 2) - m * l * c * (tau - m * g * l * sn)) / D
    thdd = ((M + m) * (tau - m * g * l * sn) - m * l * c * (F + m * l * sn * thd ** 2)) / D
    return np.array([xd, thd, xdd, thdd])


def _lqr(p, Q=(100.0, 400.0, 0.0, 0.0), R=1.0 / 144.0):
    M, J, ku, cx = _coefficients(p)
    m, l, g, B2 = p["m"], p["l"], p["g"], p["B2"]
    D = (M + m) * J - (m * l) ** 2
    A = np.array([[0, 0, 1, 0], [0, 0, 0, 1],
                  [0, m * m * g * l * l / D, -J * cx / D, -m * l * B2 / D],
                  [0, (M + m) * m * g * l / D, -m * l * cx / D, -(M + m) * B2 / D]])
    B = np.array([[0.0], [0.0], [J * ku / D], [m * l * ku / D]])
    P = solve_continuous_are(A, B, np.diag(Q), np.array([[R]]))
    return (B.T @ P / R).reshape(-1)


def independent_closed_loop(truth, duration=20.0, seed=0, substeps=4, delay_samples=0, pushes=None):
    """``(t, q_measured, u)``: LQR (designed on the rig values) balancing ``truth``, steps + dither.

    ``delay_samples``: the plant receives each logged command that many samples late.
    ``pushes``: ``{time s: pendulum rate jump rad/s}``, a tap on the rod just before that sample.
    """
    rng = np.random.default_rng(seed)
    K = _lqr(UPGRADED)
    n = int(duration * RATE)
    dt = 1.0 / RATE
    t = np.arange(n) * dt
    x_ref = np.where(((t - 1.0) // 3.0).astype(int) % 2 == 0, 0.08, -0.08) * (t >= 1.0)
    dither = np.repeat(rng.choice([-1.5, 1.5], size=n // 25 + 1), 25)[:n]
    res_x = 2 * math.pi * UPGRADED["r_enc"] / UPGRADED["counts"]
    res_th = 2 * math.pi / UPGRADED["counts"]
    s = np.array([0.0, math.pi + 0.02, 0.0, 0.0])
    q = np.empty((n, 2))
    u = np.empty(n)
    prev, vel = None, np.zeros(2)
    alpha = 1.0 - math.exp(-2 * math.pi * 80.0 * dt)
    taps = {int(round(tp * RATE)): jump for tp, jump in (pushes or {}).items()}
    for k in range(n):
        if k in taps:
            s = s + np.array([0.0, 0.0, 0.0, taps[k]])
        meas = np.array([np.round(s[0] / res_x) * res_x, np.round(s[1] / res_th) * res_th])
        q[k] = meas
        if prev is not None:
            vel += alpha * ((meas - prev) / dt - vel)
        prev = meas
        e = np.array([meas[0] - x_ref[k], meas[1] - math.pi, vel[0], vel[1]])
        u[k] = float(np.clip(-K @ e + dither[k], -UPGRADED["Vmax"], UPGRADED["Vmax"]))
        applied = u[k - delay_samples] if k >= delay_samples else 0.0
        h = dt / substeps
        for _ in range(substeps):
            k1 = _deriv(s, applied, truth)
            k2 = _deriv(s + 0.5 * h * k1, applied, truth)
            k3 = _deriv(s + 0.5 * h * k2, applied, truth)
            k4 = _deriv(s + h * k3, applied, truth)
            s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return t, q, u


TRUTH = {**UPGRADED, "Kt": 0.97 * UPGRADED["Kt"], "B2": 0.8 * UPGRADED["B2"], "I": 1.02 * UPGRADED["I"]}


@pytest.fixture(scope="module")
def recording():
    from ipb_sim.diagnose.data import uniform_recording
    t, q, u = independent_closed_loop(TRUTH)
    assert np.ptp(q[:, 0]) < 0.4 and np.max(np.abs(q[:, 1] - math.pi)) < 0.3  # it balanced
    return uniform_recording(t, q, t, u, name="independent LQR")


def _engine(rec):
    from ipb_sim.diagnose.candidates import Engine
    from ipb_sim.diagnose.pipeline import _specs_for
    from ipb_sim.diagnose.refit import quantisation_rms
    from ipb_msgs.rig import load_rig
    rig = load_rig("upgraded")
    specs = _specs_for(rig)
    return Engine(rig, rec, specs, quantisation_rms(rig), 0.7,
                  model_specs={k: v for k, v in specs.items() if not v.structural})


def test_balancing_recording_gets_segments_of_one_unstable_time_constant(recording):
    from ipb_sim.diagnose.refit import segment_length, unstable_time_constant
    model = _engine(recording).model_for(())
    tau = unstable_time_constant(model)
    assert tau == pytest.approx(0.224, rel=0.05)  # upgraded rig: lambda_max = 4.47 / s
    assert segment_length(model, recording) == pytest.approx(tau)
    assert segment_length(model) > 1.0  # a free swing keeps its 1.5 periods


def test_nominal_refit_on_an_independent_closed_loop_recording(recording):
    engine = _engine(recording)
    nominal = engine.nominal()
    noise = engine.noise_rms
    train = np.sqrt(np.mean(nominal.train_residual ** 2, axis=0)) / noise
    hold = np.sqrt(np.mean(nominal.holdout_residual[engine.cut:] ** 2, axis=0)) / noise
    assert np.all(train < 2.0) and np.all(hold < 2.0)
    v = nominal.values
    assert v["actuator.torque_constant"] == pytest.approx(TRUTH["Kt"], rel=0.03)
    assert v["pendulum.viscous_friction"] == pytest.approx(TRUTH["B2"], rel=0.25)
    J = TRUTH["I"] + TRUTH["m"] * TRUTH["l"] ** 2
    assert v["pendulum.pivot_inertia"] == pytest.approx(J, rel=0.01)
    from ipb_sim.diagnose import guards
    assert guards.refit_failure(nominal, noise, engine.cut, recording.q) is None


@pytest.mark.slow
def test_full_diagnosis_of_an_independent_null_recording_finds_nothing(recording):
    from ipb_sim.diagnose.pipeline import diagnose
    from ipb_msgs.rig import load_rig
    res = diagnose(recording, load_rig("upgraded")).to_json()
    assert res["findings"] == []
    assert res["fit"]["nominal"]["failure"] is None


def test_a_recording_with_the_motor_leads_swapped_gets_the_could_not_fit_verdict(recording):
    # The voltage logged with the wrong sign: the cart moves against the recorded volts, which no
    # positive motor gain describes; the refit drives the torque constant to its bound (issue
    # 10's 1e-9 N m/A), the verdict says so, names it, and nothing is reported on top of it.
    from ipb_sim.diagnose.data import Recording
    from ipb_sim.diagnose.pipeline import diagnose
    from ipb_msgs.rig import load_rig
    swapped = Recording(recording.t, recording.q, -recording.u, "swapped motor leads")
    res = diagnose(swapped, load_rig("upgraded"), effects=["cart_coulomb_friction"]).to_json()
    assert res["findings"] == []
    assert res["fit"]["verdict"].startswith("the nominal model could not be fitted")
    assert res["fit"]["nominal"]["failure"]


def test_a_large_input_delay_is_found_where_the_nominal_refit_alone_fails_the_guard():
    # 5 samples (10 ms) of delay on a balancing run: the nominal model alone leaves far more than
    # the guard's limit (issue 10: such cases came back "could not fit"); the search finds the
    # delay, the model with it passes the guard, and the verdict says both.
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_sim.diagnose.pipeline import diagnose
    from ipb_msgs.rig import load_rig
    t, q, u = independent_closed_loop(TRUTH, duration=12.0, seed=3, delay_samples=5)
    rec = uniform_recording(t, q, t, u, name="independent LQR, 10 ms input delay")
    res = diagnose(rec, load_rig("upgraded"), effects=["input_delay", "cart_coulomb_friction"],
                   discover=False).to_json()
    nominal = res["fit"]["nominal"]
    assert nominal["failure_without_findings"]  # the nominal refit alone fails the guard
    assert nominal["failure"] is None
    assert [f["effect"] for f in res["findings"]][:1] == ["input_delay"]
    assert res["findings"][0]["parameters"]["delay"] == pytest.approx(0.010, abs=0.002)
    assert "with these findings it does" in res["fit"]["verdict"]


def test_pushes_on_an_independent_balancing_run_are_found_and_the_refit_fits_to_the_noise():
    # Taps on the rod (rate jumps the plant has no term for) at three instants: the refit finds
    # them at their samples, starts a segment at each, and fits as well as without taps.
    from ipb_sim.diagnose.data import uniform_recording
    taps = {2.0: 0.5, 6.004: -0.6, 9.7: 0.45}
    t, q, u = independent_closed_loop(TRUTH, duration=12.0, seed=5, pushes=taps)
    engine = _engine(uniform_recording(t, q, t, u, name="independent LQR, three taps"))
    nominal = engine.nominal()
    np.testing.assert_allclose(engine.rec.meta["kicks"], sorted(taps), atol=2.5 / RATE)
    np.testing.assert_allclose(engine.rec.meta["kick_sizes"], [taps[k] for k in sorted(taps)], rtol=0.2)
    noise = engine.noise_rms
    train = np.sqrt(np.mean(nominal.train_residual ** 2, axis=0)) / noise
    hold = np.sqrt(np.mean(nominal.holdout_residual[engine.cut:] ** 2, axis=0)) / noise
    assert np.all(train < 2.0) and np.all(hold < 2.0)
    assert nominal.values["actuator.torque_constant"] == pytest.approx(TRUTH["Kt"], rel=0.03)
