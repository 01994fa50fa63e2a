"""Tests of benchmarks/diagnose_concealment.py (the suite's concealment measures, used by the
scoring benchmark only): aggregates on closed-form signals, and the criteria."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import diagnose_concealment as cc  # noqa: E402

DT = 0.002
T = np.arange(0.0, 24.0, DT)


def _swing(tau, amp=0.8, period=1.2, t=T):
    return amp * np.exp(-t / tau) * np.cos(2 * math.pi * t / period)


@pytest.mark.parametrize("tau", [5.0, 20.0, 80.0])
def test_decay_time_of_an_exponential_swing(tau):
    # 8 blocks of 3 s hold 2.5 periods each; the block RMS of an exponentially decaying
    # cosine is exp(-t_mid / tau) times a factor that is the same in every block up to
    # the half-period remainder, so the fit returns tau to well under 1 %.
    q = np.stack([np.zeros_like(T), _swing(tau)], axis=1)
    value, se = cc.decay_time(T, q[:, 1])
    assert value == pytest.approx(tau, rel=0.01)
    assert se < 0.01 * tau


def test_decay_time_rejects_a_growing_swing():
    with pytest.raises(cc.ConcealmentError):
        cc.decay_time(T, _swing(-30.0))


def _first_order_cart(u, gain, tau_m, delay=0.0, drift=0.0, v0=0.0):
    """Cart speed of dv/dt = (gain u(t - delay) - v) / tau_m + drift / tau_m, integrated exactly per step."""
    shift = int(round(delay / DT))
    ud = np.concatenate([np.full(shift, u[0]), u[:u.size - shift]]) if shift else u
    a = math.exp(-DT / tau_m)
    v = np.full_like(u, v0)
    for k in range(1, u.size):
        v[k] = a * v[k - 1] + (1 - a) * (gain * ud[k - 1] + drift)
    return np.cumsum(v) * DT


def _steps(seed=0):
    rng = np.random.default_rng(seed)
    u = np.zeros_like(T)
    k = 0.5
    while k < T[-1]:
        hold = rng.uniform(1.0, 2.5)
        u[(T >= k) & (T < k + hold)] = rng.choice([-1, 1]) * rng.uniform(2.0, 6.0)
        k += hold
    return u


@pytest.mark.parametrize("freq", [0.25, 0.5, 1.5])  # whole periods in 24 s
def test_speed_per_volt_and_drift_of_a_first_order_cart(freq):
    # dv/dt = (g u + d - v)/tau driven by u = U sin(w t): in steady state v = d + g U
    # sin(w t - phi) / sqrt(1 + (w tau)^2), phi = atan(w tau), so the least-squares slope
    # of v on u is g cos(phi) / sqrt(1 + (w tau)^2) = g / (1 + (w tau)^2) and the
    # intercept is d.  The run starts in that steady state (no transient).
    gain, tau, drift, w = 0.008, 0.1, 0.001, 2 * math.pi * freq
    u = 4.0 * np.sin(w * T)
    v0 = drift - gain * 4.0 * math.sin(math.atan(w * tau)) / math.sqrt(1 + (w * tau) ** 2)
    x = _first_order_cart(u, gain, tau, drift=drift, v0=v0)
    assert cc.speed_per_volt(T, x, u) == pytest.approx(gain / (1 + (w * tau) ** 2), rel=0.01)
    assert cc.drift_speed(T, x, u) == pytest.approx(drift, rel=0.05)


@pytest.mark.parametrize("delay", [0.0, 0.01, 0.04])
def test_response_lag_grows_by_the_input_delay(delay):
    u = _steps(3)
    base = cc.response_lag(T, _first_order_cart(u, 0.008, 0.1), u)
    lag = cc.response_lag(T, _first_order_cart(u, 0.008, 0.1, delay=delay), u)
    assert lag - base == pytest.approx(delay, abs=0.002)


def test_mean_angle():
    assert cc.mean_angle(T, 0.003 + np.zeros_like(T)) == pytest.approx(0.003)


def test_paired_difference_cancels_what_data_and_model_share():
    # The same swing in data and model: a constant angle offset between them is found
    # exactly, and its block scatter is zero (the swing cancels).
    swing = _swing(30.0)
    q_model = np.stack([np.zeros_like(T), swing], axis=1)
    q_data = np.stack([np.zeros_like(T), swing + 0.002], axis=1)
    diff, se = cc.paired_difference("mean_angle", T, q_data, q_model, np.zeros_like(T))
    assert diff == pytest.approx(0.002) and se == pytest.approx(0.0, abs=1e-12)


def _quantised_swing(tau, seed=1):
    rng = np.random.default_rng(seed)
    step = 2 * math.pi / 10000  # one encoder count [rad]
    return np.stack([np.zeros_like(T), np.floor(_swing(tau) / step + rng.random()) * step], axis=1)


@pytest.mark.parametrize("tau_model, with_refit, matched", [
    (30.0, True, True),     # the true decay: matched
    (30.3, True, True),     # 1 % off, the refit's 0.5 s uncertainty covers it
    (30.3, False, False),   # ... the data's paired blocks alone do not
    (27.0, True, False),    # 10 % off: not concealed
])
def test_decay_time_match_uses_the_rate_difference(tau_model, with_refit, matched):
    q_data = _quantised_swing(30.0)
    q_model = np.stack([np.zeros_like(T), _swing(tau_model)], axis=1)
    # One refit parameter p with the decay time tau_model + p and variance 0.5^2 s^2:
    # linear propagation gives sigma of the decay rate 0.5 / tau^2.
    q_plus = np.stack([np.zeros_like(T), _swing(tau_model + 0.01)], axis=1)
    variants = ([(q_plus, 0.01)], np.array([[0.25]])) if with_refit else None
    (m,) = cc.compare(["decay_time"], T, q_data, q_model, np.zeros_like(T), model_variants=variants)
    assert m.data == pytest.approx(30.0, rel=0.01) and m.model == pytest.approx(tau_model, rel=0.01)
    assert m.difference == pytest.approx(1 / 30.0 - 1 / tau_model, abs=2e-5)
    if with_refit:
        assert m.sigma_refit == pytest.approx(0.5 / tau_model ** 2, rel=0.02)
    assert m.matched is matched


def test_aggregate_match_z_and_relative():
    m = cc.AggregateMatch("mean_angle", "rad", 1.0, 1.1, -0.1, 0.03, 0.04)
    assert m.sigma == pytest.approx(0.05) and m.z == pytest.approx(2.0)
    assert m.matched and m.relative == pytest.approx(0.1)
    assert not cc.AggregateMatch("mean_angle", "rad", 1.0, 1.1, -0.1, 0.04).matched
    assert cc.AggregateMatch("mean_angle", "rad", 1.0, 1.0, 0.0, 0.0).matched


def test_aggregates_for_effects_and_unknowns():
    assert cc.aggregates_for(["track_tilt", "pendulum_encoder_slip"]) == ["drift_speed", "mean_angle"]
    with pytest.raises(cc.ConcealmentError):
        cc.aggregates_for(["warp_drive"])
    with pytest.raises(cc.ConcealmentError):
        cc.aggregate("warp", T, np.zeros((T.size, 2)), np.zeros_like(T))


def test_input_aggregates_need_an_input():
    with pytest.raises(cc.ConcealmentError):
        cc.speed_per_volt(T, np.zeros_like(T), np.zeros_like(T))
    with pytest.raises(cc.ConcealmentError):
        cc.response_lag(T, np.zeros_like(T), np.zeros_like(T))


@pytest.fixture(scope="module")
def null_steps_case():
    """An 8 s null ``steps_swing`` suite case and its nominal refit (the true model family)."""
    from ipb_sim.diagnose import suite
    from ipb_sim.diagnose.candidates import Engine
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_sim.diagnose.pipeline import _specs_for
    from ipb_sim.diagnose.refit import quantisation_rms
    from ipb_msgs.rig import load_rig
    rig = load_rig("thesis")
    stamps, q, t_u, u, _ = suite.simulate_case(suite.Case("n", [], "steps_swing", 7, duration=8.0))
    rec = uniform_recording(stamps, q, t_u, u, name="n")
    specs = _specs_for(rig)
    engine = Engine(rig, rec, specs, quantisation_rms(rig), 0.7,
                    model_specs={k: v for k, v in specs.items() if not v.structural})
    nominal = engine.nominal()
    noise = quantisation_rms(rig)
    ratio = {k: float(np.sqrt(np.mean(nominal.train_residual[:, s] ** 2)) / noise[s])
             for s, k in ((0, "x"), (1, "theta"))}
    return engine.train, nominal, ratio


@pytest.mark.slow  # nominal refit with the numba compile: ~30 s on a loaded 2-core machine
def test_open_loop_prediction_of_the_refit_follows_the_data(null_steps_case):
    rec, nominal, _ = null_steps_case
    q = cc.open_loop_prediction(nominal, rec)
    assert q.shape == rec.q.shape
    # One open-loop run over 5.6 s of a stable (hanging, damped) rig stays close to the data.
    assert np.sqrt(np.mean((q[:, 1] - rec.q[:, 1]) ** 2)) < 0.01
    assert np.sqrt(np.mean((q[:, 0] - rec.q[:, 0]) ** 2)) < 0.002


@pytest.mark.slow
def test_null_case_aggregates_match_and_report_both_criteria(null_steps_case):
    rec, nominal, ratio = null_steps_case
    res = cc.concealment([], rec, nominal, ratio)
    assert res["residual_concealed"] and res["concealed_by"] == ["residual"]
    assert not res["aggregate_concealed"]  # nothing to conceal on a null case
    names = {a["aggregate"] for a in res["aggregates"]}
    assert {"speed_per_volt", "drift_speed", "response_lag", "mean_angle"} <= names
    assert all(a["matched"] for a in res["aggregates"])
    assert all(a["sigma_refit"] > 0 for a in res["aggregates"])
    tilt = cc.concealment(["track_tilt"], rec, nominal, ratio)
    assert [a["aggregate"] for a in tilt["aggregates"]] == ["drift_speed", "mean_angle"]


def _paired_se(names, rec, nominal):
    """The standard errors ``concealment`` hands the aggregate fit: the refit's paired blocks."""
    q_model = cc.open_loop_prediction(nominal, rec)
    return {m.name: m.sigma_data for m in cc.compare(names, rec.t, rec.q, q_model, rec.u)}


@pytest.mark.slow
def test_aggregate_fit_starts_at_the_refit_and_conceals_what_it_already_matches(null_steps_case):
    rec, nominal, _ = null_steps_case
    names = ["response_lag", "speed_per_volt"]
    fit = cc.aggregate_fit(names, rec, nominal, _paired_se(names, rec, nominal))
    assert fit["concealed"] and fit["runs"] == 1
    assert set(fit["factors"]) <= set(cc.TOLERANCE)
    assert all(cc.TOLERANCE[k][0] <= f <= cc.TOLERANCE[k][1] for k, f in fit["factors"].items())


@pytest.mark.slow
def test_aggregate_fit_cannot_hide_a_lag_beyond_the_tolerance(null_steps_case):
    # The data's cart 100 ms late against the refit's input (its response lag is ~85 ms): no
    # moving mass or motor gain within the rig file's tolerance slows the thesis rig that much.
    from dataclasses import replace
    rec, nominal, _ = null_steps_case
    shift = int(round(0.1 / rec.dt))
    q = rec.q.copy()
    q[shift:, 0] = rec.q[:-shift, 0]
    q[:shift, 0] = rec.q[0, 0]
    late = replace(rec, q=q)
    fit = cc.aggregate_fit(["response_lag"], late, nominal, _paired_se(["response_lag"], late, nominal),
                           max_runs=60)
    assert not fit["concealed"]
    assert fit["z"]["response_lag"] > cc.Z_TOLERANCE


def _z_towards(target, width):
    """A z that is 0 at factors ``target`` and grows by 1 per ``width`` of log-factor away from it."""
    return lambda f: {k: abs(math.log(f[k] / v)) / width for k, v in target.items()}


@pytest.mark.parametrize("tolerance, concealed", [({"a": (0.8, 1.3), "b": (0.5, 2.0)}, True),
                                                  ({"a": (0.9, 1.1), "b": (0.5, 2.0)}, False)])
def test_tolerance_search_finds_a_match_inside_the_ranges_only(tolerance, concealed):
    fit = cc.tolerance_search(_z_towards({"a": 1.2, "b": 0.7}, 0.01), tolerance, max_runs=150)
    assert fit["concealed"] is concealed
    assert all(tolerance[k][0] <= f <= tolerance[k][1] for k, f in fit["factors"].items())
    if concealed:
        assert max(fit["z"].values()) <= cc.Z_TOLERANCE and fit["runs"] < 150
        assert fit["factors"]["a"] == pytest.approx(1.2, rel=0.03)
    else:
        assert fit["factors"]["a"] == pytest.approx(1.1, rel=1e-3)  # it ends on the bound


def test_tolerance_search_starts_at_the_given_factors_and_counts_failures_as_far_off():
    calls = []

    def z_of(f):
        calls.append(dict(f))
        return None if f["a"] > 1.0 else {"x": 0.0}
    fit = cc.tolerance_search(z_of, {"a": (0.5, 2.0)}, {"a": 1.5}, max_runs=20)
    assert calls[0] == {"a": 1.5}
    assert fit["concealed"] and fit["factors"]["a"] <= 1.0


def test_tolerance_search_survives_a_failed_first_model_with_several_z():
    def z_of(f):
        return None if f["a"] > 1.0 else {"x": 0.5, "y": 0.1}
    fit = cc.tolerance_search(z_of, {"a": (0.5, 2.0)}, {"a": 1.5}, max_runs=30)
    assert fit["concealed"] and fit["factors"]["a"] <= 1.0 and set(fit["z"]) == {"x", "y"}
