"""Kalman estimator: the quantisation noise, python-control's gains, the fallback band, bad input."""
import math

import numpy as np
import pytest

from independent_plant import THESIS, Generator
from ipb_control.estimator import VelocityEstimator
from ipb_control.estimators import EstimatorError, KalmanEstimator, make_estimator
from ipb_msgs.rig import load_rig

DT = 0.002
RIG = load_rig("upgraded")


@pytest.fixture(scope="module")
def kf():
    return KalmanEstimator().fit(RIG, DT)


def test_measurement_noise_is_one_count_uniform(kf):
    step = 2 * math.pi / 10000  # upgraded.yaml: 10000 counts/rev, cart pulley 6 mm
    assert kf.measurement_variances_[0] == pytest.approx((step * 0.006) ** 2 / 12, rel=1e-12)
    assert kf.measurement_variances_[1] == pytest.approx(step ** 2 / 12, rel=1e-12)


def test_explicit_measurement_noise_is_used():
    est = KalmanEstimator(cart_noise_m=1e-4, angle_noise_rad=2e-3).fit(RIG, DT)
    assert est.measurement_variances_ == pytest.approx((1e-8, 4e-6))


def test_predictor_gain_is_model_times_current_estimate_gain(kf):
    """dlqe's L (predictor form) equals Ad M of the current-estimate form the filter runs."""
    np.testing.assert_allclose(kf.L_, kf.Ad_ @ kf.M_, rtol=1e-9, atol=1e-12)
    C = np.eye(2, 4)
    np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(kf.Ad_ - kf.L_ @ C)),
                               np.sort_complex(kf.poles_), atol=1e-9)
    assert np.all(np.abs(kf.poles_) < 1)


def test_discrete_model_is_the_zoh_of_the_design_model(kf):
    from scipy.linalg import expm

    from ipb_control.laws.lqr import design_model

    A, B = design_model(RIG)
    big = np.zeros((5, 5))
    big[:4, :4], big[:4, 4:] = A, B
    E = expm(big * DT)
    np.testing.assert_allclose(kf.Ad_, E[:4, :4], atol=1e-12)
    np.testing.assert_allclose(kf.Bd_, E[:4, 4], atol=1e-12)


def test_at_rest_upright_the_estimate_stays_at_the_measurement(kf):
    """Upright at rest with 0 V is an equilibrium of the model: nothing to correct."""
    kf.reset()
    for k in range(500):
        s = kf.update(k * DT, (0.01, math.pi), (math.nan, math.nan), 0.0)
    assert kf.active
    np.testing.assert_allclose(s, [0.01, math.pi, 0.0, 0.0], atol=1e-12)


def test_a_step_of_one_count_is_followed_without_overshooting_the_measurement(kf):
    """The pendulum measured one count off upright, then still: the estimate moves toward it."""
    kf.reset()
    step = 2 * math.pi / 10000
    kf.update(0.0, (0.0, math.pi), (math.nan, math.nan), 0.0)
    phis = [kf.update(k * DT, (0.0, math.pi + step), (math.nan, math.nan), 0.0)[1] - math.pi
            for k in range(1, 20)]
    assert 0 < phis[0] < step
    assert all(0 < p < 1.5 * step for p in phis)


def test_theta_keeps_the_measurements_turn_count():
    """Two turns more in the measurement: the same estimate, two turns more."""
    wound, plain = KalmanEstimator().fit(RIG, DT), KalmanEstimator().fit(RIG, DT)
    turns = 2 * 2 * math.pi
    for k in range(200):
        theta = math.pi + 0.01 * math.sin(20 * k * DT)
        a = wound.update(k * DT, (0.0, theta + turns), (math.nan, math.nan), 0.3)
        b = plain.update(k * DT, (0.0, theta), (math.nan, math.nan), 0.3)
        assert a[1] - turns == pytest.approx(b[1], abs=1e-9)
        np.testing.assert_allclose(a[[0, 2, 3]], b[[0, 2, 3]], atol=1e-9)


def test_outside_the_band_it_is_the_filtered_difference_and_hands_over_from_it():
    est = KalmanEstimator(band_deg=10.0).fit(RIG, DT)
    fd = VelocityEstimator(est.cutoff_hz)
    omega = 2.0  # rad/s, rising toward upright from 30 deg below
    for k in range(200):
        t = k * DT
        pos = (0.0, math.pi - math.radians(30) + omega * t)
        s = est.update(t, pos, (math.nan, math.nan), 0.0)
        ref = fd.update(t, pos, (math.nan, math.nan))
        if abs(pos[1] - math.pi) > math.radians(10):
            assert not est.active
            np.testing.assert_array_equal(s, ref)
        else:
            entered = est.active
            break
    assert entered
    assert s[3] == pytest.approx(ref[3], rel=1e-9)  # first sample in the band: the fallback's rate
    assert s[1] == pytest.approx(pos[1], abs=1e-12)


def test_missed_samples_are_predicted_with_the_held_command(kf):
    """Two stamps 3 periods apart: the filter predicts twice, then corrects (equals 3 single steps)."""
    a, b = KalmanEstimator().fit(RIG, DT), KalmanEstimator().fit(RIG, DT)
    y = (0.0, math.pi)
    a.update(0.0, y, (math.nan,) * 2, 0.0)
    b.update(0.0, y, (math.nan,) * 2, 0.0)
    out = a.update(3 * DT, y, (math.nan,) * 2, 2.0)
    s = np.array(b._s)
    for _ in range(2):
        s = b.Ad_ @ s + b.Bd_ * 2.0
    prior = b.Ad_ @ s + b.Bd_ * 2.0
    post = prior + b.M_ @ (np.array([0.0, 0.0]) - prior[:2])
    np.testing.assert_allclose(out, [post[0], math.pi + post[1], post[2], post[3]], atol=1e-12)
    assert np.array_equal(a.update(3 * DT, y, (math.nan,) * 2, 2.0), out)  # same stamp: unchanged


def test_velocity_on_an_independent_plant_beats_the_filtered_difference():
    """Falling from 1 deg on the independent generator (no ipb_sim code): rate error RMS."""
    bench = dict(THESIS, Kt=0.0625625, Kb=0.0625625, Jm=9.05214e-05, Dm=5.92761e-05)
    gen = Generator(bench, rate_hz=500.0)
    n = 250
    u = 1.0 * np.sin(2 * math.pi * 3.0 * np.arange(n) * DT)
    states = gen.simulate(u, [0.0, math.pi + math.radians(1.0), 0.0, 0.0])
    q = gen.sense(states)
    est, fd = KalmanEstimator().fit(RIG, DT), VelocityEstimator(80.0)
    err_kf, err_fd = [], []
    for k in range(n):
        s = est.update(k * DT, q[k], (math.nan,) * 2, u[k - 1] if k else 0.0)
        r = fd.update(k * DT, q[k], (math.nan,) * 2)
        if k >= 50:
            err_kf.append(s[3] - states[k, 3])
            err_fd.append(r[3] - states[k, 3])
    assert est.active
    rms_kf, rms_fd = np.sqrt(np.mean(np.square(err_kf))), np.sqrt(np.mean(np.square(err_fd)))
    assert rms_kf < 0.5 * rms_fd


@pytest.mark.parametrize("options, match", [
    ({"process_noise_v": -0.1}, "process_noise_v must be a finite standard deviation"),
    ({"pivot_noise": math.nan}, "pivot_noise must be a finite"),
    ({"angle_noise_rad": -1e-3}, "angle_noise_rad must be"),
    ({"process_noise_v": "loud"}, "process_noise_v must be a number"),
    ({"band_deg": 0.0}, "band_deg must be in"),
    ({"process_noise_v": 0.0, "pivot_noise": 0.0}, "does not stabilise the filter"),
])
def test_bad_noise_is_refused_with_the_reason(options, match):
    with pytest.raises(EstimatorError, match=match):
        make_estimator("kalman", RIG, 500.0, options=options)


@pytest.mark.parametrize("name, options, match", [
    ("luenberger", {}, "estimator must be one of filtered_difference, kalman"),
    ("kalman", {"gain": 1.0}, "unknown option 'gain'"),
])
def test_unknown_estimator_or_option(name, options, match):
    with pytest.raises(EstimatorError, match=match):
        make_estimator(name, RIG, 500.0, options=options)


def test_pivot_noise_alone_reaches_every_mode():
    est = make_estimator("kalman", RIG, 500.0, options={"process_noise_v": 0.0, "pivot_noise": 1.0})
    assert np.max(np.abs(est.poles_)) < 1 - 1e-6


def test_make_estimator_builds_both():
    assert isinstance(make_estimator("filtered_difference", RIG, 500.0, 40.0), VelocityEstimator)
    est = make_estimator("kalman", RIG, 250.0, options={"process_noise_v": 0.2})
    assert est.dt_ == pytest.approx(0.004) and est.process_noise_v == 0.2
    assert "kalman" in est.describe()


def test_a_primed_filtered_difference_continues_as_a_warm_one():
    warm, primed = VelocityEstimator(80.0), VelocityEstimator(80.0)
    for k in range(10):
        s = warm.update(k * DT, (0.001 * k, math.pi + 0.002 * k * k), (math.nan,) * 2)
    primed.prime(9 * DT, (0.001 * 9, math.pi + 0.002 * 81), s[2:])
    np.testing.assert_array_equal(primed.update(10 * DT, (0.010, math.pi + 0.2), (math.nan,) * 2),
                                  warm.update(10 * DT, (0.010, math.pi + 0.2), (math.nan,) * 2))


def test_leaving_the_band_the_fallback_starts_from_the_filters_rate():
    """Falling through the band's edge at 2 rad/s: the first fallback rate is near 2, not 0."""
    est = KalmanEstimator(band_deg=10.0).fit(RIG, DT)
    omega = 2.0
    last_rate = None
    for k in range(200):
        phi = omega * k * DT
        s = est.update(k * DT, (0.0, math.pi + phi), (math.nan, math.nan), 0.0)
        if not est.active:
            break
        last_rate = s[3]
    assert math.degrees(phi) > 10.0 and last_rate > 1.0
    alpha = 1 - math.exp(-2 * math.pi * est.cutoff_hz * DT)  # one step of the first-order filter
    assert s[3] == pytest.approx(last_rate + alpha * (omega - last_rate), rel=1e-9)
