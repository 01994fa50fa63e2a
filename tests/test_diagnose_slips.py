"""Tests of ipb_sim.diagnose.slips: steps of the residual at cart reversals."""
import numpy as np
import pytest

from ipb_sim.diagnose.slips import MIN_Z, detect_slips, step_at

COUNT = 2 * np.pi / 10000
T = np.arange(0.0, 20.0, 0.002)
REV = np.arange(0.7, 19.5, 1.0)


def _residual(rng, steps):
    """Smooth misfit (a slow swing error), quantisation-like noise, and ``steps`` {time: size}."""
    r = 3 * COUNT * np.sin(2 * np.pi * 0.6 * T) + rng.uniform(-0.5, 0.5, T.size) * COUNT
    for tk, sk in steps.items():
        r += sk * (T >= tk)
    return r


def test_a_clean_step_is_measured_exactly():
    r = 0.004 * (T >= 5.0) + 0.001 * (T - 5.0)
    step, se = step_at(T, r, int(np.searchsorted(T, 5.0)), 2000, 3000)
    assert step == pytest.approx(0.004, abs=1e-12) and se == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_step_equals_two_least_squares_lines(seed):
    # The closed-form lines against numpy's least squares on the same windows.
    rng = np.random.default_rng(seed)
    r = _residual(rng, {5.0: 3 * COUNT})
    k, lo, hi = int(np.searchsorted(T, 5.0)), 2440, 2575
    coef = []
    for a, b in ((lo, k), (k, hi)):
        X = np.stack([np.ones(b - a), T[a:b] - T[k]], axis=1)
        c, *_ = np.linalg.lstsq(X, r[a:b], rcond=None)
        coef.append((c[0], r[a:b] - X @ c, np.linalg.inv(X.T @ X)[0, 0]))
    e = np.concatenate([coef[0][1], coef[1][1]])
    from ipb_sim.diagnose.slips import _autocorrelation_time
    se = np.sqrt((coef[0][2] + coef[1][2]) * (e @ e) / (e.size - 4) * _autocorrelation_time(e))
    step, got_se = step_at(T, r, k, lo, hi)
    assert step == pytest.approx(coef[1][0] - coef[0][0], rel=1e-9)
    assert got_se == pytest.approx(se, rel=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_slips_are_found_with_their_sizes(seed):
    rng = np.random.default_rng(seed)
    hit = REV[rng.random(REV.size) < 0.5]
    sizes = rng.integers(1, 5, hit.size) * rng.choice([-1, 1], hit.size) * COUNT
    # The slip happens a few samples after the detected reversal (a slow turn).
    times = hit + rng.uniform(-0.04, 0.04, hit.size)
    found_t, found_s, table = detect_slips(T, _residual(rng, dict(zip(times, sizes))), REV, COUNT)
    assert found_t.size == hit.size
    np.testing.assert_allclose(found_t, times, atol=0.006)
    np.testing.assert_allclose(found_s, sizes, atol=0.25 * COUNT)
    assert len(table) == REV.size


def test_no_slip_in_noise_and_a_smooth_misfit():
    rng = np.random.default_rng(7)
    found = [detect_slips(T, _residual(rng, {}), REV, COUNT)[0].size for _ in range(5)]
    assert found == [0] * 5  # 95 reversals tested, each at |z| >= MIN_Z


def test_sub_count_steps_are_not_slips():
    r = 0.2 * COUNT * (T >= REV[3])  # significant (noise-free) but smaller than half a count
    assert detect_slips(T, r, REV, COUNT)[0].size == 0
    assert MIN_Z >= 4
